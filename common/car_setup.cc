#include "common/car_setup.h"

#include <stdexcept>

#include "common/merge_scenario.h"
#include "common/vehicle.h"

namespace mpog {

ScenarioLimits cars_scenario_limits() {
  ScenarioLimits l;
  l.max_cars = kMaxPlayers;
  for (int i = 0; i < num_strategies(); ++i) {
    l.strategies.emplace_back(to_string(static_cast<Strategy>(i)));
  }
  return l;
}

CarsSetup cars_setup(const Scenario& s) {
  auto fail = [&](const std::string& key, const std::string& value, const std::string& reason) {
    throw ScenarioError(s.source, 0, key, value, reason);
  };
  const int n = static_cast<int>(s.cars.size());
  if (n < 1 || n > kMaxPlayers) {
    fail("cars", std::to_string(n),
         "a game has 1 to " + std::to_string(kMaxPlayers) + " cars in this build");
  }
  CarsSetup m;
  m.scenario = s;
  m.beta = s.beta;
  CarsParams& p = m.params;
  for (const ScenarioLane& lane : s.lanes) p.lanes.push_back(lane.lane);
  for (const ScenarioConflict& c : s.conflicts) {
    p.conflicts.push_back(GameConflict{c.name, c.lanes, c.s_m});
  }
  p.game = scenario_game_params(s);
  p.contact_distance_m = vehicle::contact_distance_m(s.vehicle.radius_m);
  for (int k = 0; k < n; ++k) {
    const ScenarioCar& car = s.cars[static_cast<std::size_t>(k)];
    p.cars.push_back(GameCar{car.lane, car.start_s_m});
    p.costs.push_back(scenario_car_cost(s, k));
    const std::optional<Strategy> st = parse_strategy(car.strategy);
    if (!st) fail("cars[" + std::to_string(k) + "].strategy", car.strategy, "unknown strategy");
    m.strategy.push_back(*st);
  }
  try {
    (void)ModeTable::enumerate(p.conflicts, p.cars, static_cast<int>(p.lanes.size()));
  } catch (const std::invalid_argument& e) {
    fail("conflicts", std::to_string(s.conflicts.size()) + " conflict point(s)", e.what());
  }
  return m;
}

std::vector<CarState> car_starts(const CarsSetup& setup, uint64_t seed) {
  std::vector<CarState> out;
  for (const CarStart& c : jittered_starts(setup.scenario, seed)) {
    out.push_back(car_state_on_lane(setup.params.lanes[static_cast<std::size_t>(c.lane)], c.s_m,
                                    c.n_m, c.speed_mps));
  }
  return out;
}

CarsSetup load_cars_setup(const std::string& name_or_path) {
  return cars_setup(load_scenario(name_or_path, scenario_dir(), cars_scenario_limits()));
}

ModeTable mode_table(const CarsParams& params) {
  return ModeTable::enumerate(params.conflicts, params.cars, static_cast<int>(params.lanes.size()));
}

std::vector<std::string> order_keys(const CarsParams& params) {
  const ModeTable table = mode_table(params);
  std::vector<std::string> keys;
  for (int z = 0; z < table.num_modes(); ++z) keys.push_back(table.key(z));
  return keys;
}

}  // namespace mpog
