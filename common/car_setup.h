// A scenario file (common/scenario.h, docs/scenarios.md) as a game of N cars takes it
// (common/car_problem.h): every lane, every conflict point, each car's lane and start (its modes
// are enumerated from the starts as written), horizon, dt and the vehicle constants into the
// game's parameters, each car's target speed and control bounds into its costs.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/car_problem.h"
#include "common/scenario.h"
#include "common/strategy.h"

namespace mpog {

struct CarsSetup {
  Scenario scenario;               // as loaded
  CarsParams params;               // for CarProblem<N>, N = scenario.cars.size()
  std::vector<Strategy> strategy;  // each car's, from the file
  double beta = 1.0;
};

// The limits for the loader: up to kMaxPlayers cars, the known strategies.
ScenarioLimits cars_scenario_limits();

// Throws ScenarioError (naming the file and the key) for what the game cannot take: no car, more
// than kMaxPlayers, an unknown strategy, and the mode table's errors (ModeTable::enumerate: more
// passing orders than kMaxModes, more conflict points than kMaxConflicts).
CarsSetup cars_setup(const Scenario& scenario);

// load_scenario(name_or_path, scenario_dir(), cars_scenario_limits()) then cars_setup().
CarsSetup load_cars_setup(const std::string& name_or_path);

// The game's table of passing orders (ModeTable::enumerate of the setup's conflicts and cars) and
// every entry's key ("merge:0<2<1"), by entry: what names a mode to a user.
ModeTable mode_table(const CarsParams& params);
std::vector<std::string> order_keys(const CarsParams& params);

// Each car's start state on its lane (s, n, speed from jittered_starts(scenario, seed); seed 0:
// as written), aligned with the lane.
std::vector<CarState> car_starts(const CarsSetup& setup, uint64_t seed);

// The joint state of N cars from their starts (car_starts).
template <int N>
typename CarDims<N>::State joint_state(const std::vector<CarState>& cars) {
  typename CarDims<N>::State x = CarDims<N>::State::Zero();
  for (int i = 0; i < N; ++i) {
    x.template segment<car::kStateDim>(CarDims<N>::state_offset(i)) =
        cars[static_cast<std::size_t>(i)];
  }
  return x;
}

}  // namespace mpog
