// Strategies (the paper's Sections V and VI): what a car's stack does with the merge's local Nash
// equilibria. A strategy says which modes the car's NE farm solves (how each is initialised) and
// how its planner weighs the solved modes each tick (from the belief over them). The farm
// (nodes/farm_node.h), the planner (common/planner.h) and the planner node's plan rollout ask
// the strategy, and nothing else switches on it.
//
// Adding a strategy: one file in common/strategies/ defining a MergeStrategy and a function
// returning it, and one line in common/strategies/registry.cc's list. Its Strategy id is its
// place in the list (the wire carries it as a uint8); the built-ins below have names in code.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "common/limits.h"
#include "common/merge.h"
#include "common/orders.h"

namespace mpog {

// A strategy's id: its index in the registry. The built-ins, in registry order.
enum class Strategy : uint8_t {
  kMpogames = 0,  // QMDP over the belief
  kMl = 1,        // the most likely mode's policy
  kNoInf = 2,     // a single NE from a neutral start, no inference
  kYield = 3,     // NoInf with the initialisation biased to yielding
  kNoYield = 4,   // NoInf with the initialisation biased to going first
};

// How the planner weighs the modes this tick.
struct ModeWeights {
  bool ok = false;                         // some mode is valid
  std::array<double, kMaxModes> weight{};  // >= 0, sum 1 over the valid modes
  int mode_used = -1;                      // the mode followed (the argmax for a blend)
};

class MergeStrategy {
 public:
  virtual ~MergeStrategy() = default;
  virtual const char* name() const = 0;
  virtual const char* summary() const = 0;
  // The modes the car's farm solves in its game of N cars (common/car_problem.h): entries of the
  // game's table of passing orders, or kNeutralOrder for a start in which every car holds its
  // speed; 1..kMaxModes of them. Mode z of the farm (and of the planner's belief) is entry z of
  // this list.
  virtual std::vector<int> orders(const ModeTable& table, int car) const = 0;
  // The weights from the belief (probability[z] of mode z, 1 for a single mode) over the valid
  // modes. Invalid modes get none; ok is false when no mode is valid.
  virtual ModeWeights weigh(const std::array<double, kMaxModes>& probability,
                            const std::array<bool, kMaxModes>& valid, int num_modes) const = 0;
};

// The registry (common/strategies/registry.cc).
int num_strategies();
// Throws std::invalid_argument for an id outside the registry.
const MergeStrategy& strategy(Strategy id);
const char* to_string(Strategy s);
std::optional<Strategy> parse_strategy(const std::string& name);
// "mpogames, ml, noinf, yield, noyield": every registered name, in order.
const char* strategy_names();

// Building blocks for strategies: the argmax of the valid modes' probabilities (-1: none valid);
// the weights of a blend over the valid modes by their probabilities; one-hot weights on a mode.
int most_likely_valid(const std::array<double, kMaxModes>& probability,
                      const std::array<bool, kMaxModes>& valid, int num_modes);
ModeWeights belief_weights(const std::array<double, kMaxModes>& probability,
                           const std::array<bool, kMaxModes>& valid, int num_modes);
ModeWeights one_hot(int mode);

}  // namespace mpog
