// The MPOGames policy step for one car of the merge (the paper's Section IV, MATH.md section 4):
// estimate the other car's controls from consecutive observed states, update the belief over the
// modes with each mode's MaxEnt Gaussian policy (or the naive Gaussian measurement model on each
// mode's predicted trajectory), and compute the car's control by the chosen strategy.
//
// The planner runs faster than the NE solves: it indexes each mode's solution by the time elapsed
// since the state that mode was solved from. Time is passed in (nanoseconds); no clocks, no I/O.
// Every call after construction is allocation-free.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>

#include "common/belief.h"
#include "common/merge.h"
#include "common/qmdp.h"

namespace mpog {

// The strategies of the paper's Sections V and VI.
enum class Strategy {
  kMpogames,  // QMDP over the belief
  kMl,        // the most likely mode's policy
  kNoInf,     // a single NE from a neutral start, no inference
  kYield,     // NoInf with the initialisation biased to yielding
  kNoYield,   // NoInf with the initialisation biased to going first
};
const char* to_string(Strategy s);
std::optional<Strategy> parse_strategy(const std::string& name);
// "mpogames, ml, noinf, yield, noyield"
const char* strategy_names();

enum class Inference {
  kMaxEnt,  // likelihood of the estimated controls under each mode's MaxEnt policy (eq. 15)
  kNaive,   // Gaussian measurement model on each mode's predicted positions (Peters et al.)
};

// The modes a strategy solves for `car`: mpogames/ml both equilibria (index = who goes first,
// car 0 first at 0), noinf one neutral mode, yield/noyield one biased mode.
int strategy_num_modes(Strategy s);
MergeModeKind strategy_mode_kind(Strategy s, int car, int z);

struct PlannerParams {
  int car = kEgo;  // which car this planner drives (its ego)
  Strategy strategy = Strategy::kMpogames;
  Inference inference = Inference::kMaxEnt;
  double naive_sigma_m = 0.3;  // std of the naive measurement model on positions
  double stale_after_s = 0.5;  // modes older than this are stale (flagged)
};

// One set of mode solutions and the time of the state they were solved from.
struct ModeSet {
  static constexpr int kMaxModes = 2;
  int num_modes = 0;
  std::array<const LqGameSolution<MergeDims>*, kMaxModes> modes{};
  std::array<bool, kMaxModes> valid{};
  int64_t base_ns = 0;  // time of the state the modes were solved from
};

struct PlannerStep {
  bool ok = false;                          // a control was computed from valid modes
  bool stale = false;                       // the modes are older than stale_after_s
  CarControl control = CarControl::Zero();  // [dzeta, a], clipped to the bounds
  std::array<double, ModeSet::kMaxModes> belief{};
  int mode_used = -1;  // ML / NoInf: the mode followed; MPOGames: the argmax
  int tau = 0;         // time index into the modes
};

struct PlannerCounters {
  int64_t steps = 0;
  int64_t belief_updates = 0;
  int64_t degenerate_updates = 0;    // all likelihoods underflowed: belief kept
  int64_t invalid_observations = 0;  // non-finite observed state: dropped
  int64_t failed_policies = 0;       // no valid mode / indefinite blend
};

class MergePlanner {
 public:
  // Throws std::invalid_argument naming the bad value (car not 0/1, sigma <= 0, ...).
  MergePlanner(const MergeProblem* problem, const PlannerParams& params);

  const PlannerParams& params() const { return params_; }
  const PlannerCounters& counters() const { return counters_; }
  const ModeBelief<ModeSet::kMaxModes>& belief() const { return belief_; }

  // New modes from the NE solver. The first valid set also sets the prior belief from the modes'
  // values (b_0 ∝ exp(-beta sum_i V^i)); later sets keep the belief (modes keep their meaning).
  void set_modes(const ModeSet& modes);

  // A new observation of both cars at time t_ns: re-projected onto the lanes, then (from the
  // second one on) the other car's controls are estimated from the previous observation and the
  // belief is updated with the policies at the previous observation. Bad samples are dropped.
  void observe(int64_t t_ns, const MergeState& x);

  // The car's control at time t_ns from the latest observation.
  PlannerStep act(int64_t t_ns);

  // The other car's controls estimated at the last update (exact inversion of the integrators).
  const CarControl& estimated_other_control() const { return u_other_hat_; }

  // Estimate of car i's controls between two observed states dt_s apart: the speed and the
  // steering angle are pure integrators of [a, dzeta] in the model, so zero-order-hold controls
  // are recovered exactly from their differences.
  static CarControl estimate_controls(const MergeState& x_prev, const MergeState& x, int car,
                                      double dt_s);

 private:
  int time_index(int64_t t_ns) const;
  void update_belief(const MergeState& x_prev, int64_t t_prev_ns, const MergeState& x,
                     int64_t t_ns);

  const MergeProblem* problem_;
  PlannerParams params_;
  ModeSet modes_;
  ModeBelief<ModeSet::kMaxModes> belief_;
  bool prior_set_ = false;
  bool has_obs_ = false;
  MergeState obs_ = MergeState::Zero();
  int64_t obs_ns_ = 0;
  CarControl u_other_hat_ = CarControl::Zero();
  PlannerCounters counters_;
};

}  // namespace mpog
