#include "common/merge_scenario.h"

#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <sstream>
#include <string>

namespace mpog {

namespace {

bool is_dir(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

[[noreturn]] void fail(const Scenario& s, const std::string& key, const std::string& value,
                       const std::string& reason) {
  throw ScenarioError(s.source, 0, key, value, reason);
}

}  // namespace

ScenarioLimits merge_scenario_limits() {
  ScenarioLimits l;
  l.max_cars = kMaxPlayers;
  for (int i = 0; i < num_strategies(); ++i) {
    l.strategies.emplace_back(to_string(static_cast<Strategy>(i)));
  }
  return l;
}

CarGameParams scenario_game_params(const Scenario& s) {
  CarGameParams g;
  g.horizon = s.horizon;
  g.bicycle.dt_s = s.dt_s;
  g.bicycle.wheelbase_m = s.vehicle.wheelbase_m;
  // A car stopped by its stack brakes as the safety layer assumes.
  g.fixed_decel_mps2 = s.safety.max_decel_mps2;
  return g;
}

CarCostParams scenario_car_cost(const Scenario& s, int k) {
  const ScenarioCar& car = s.cars[static_cast<std::size_t>(k)];
  CarCostParams cost;
  cost.target_speed_mps = car.target_speed_mps;
  cost.max_steer_rad = s.vehicle.max_steer_rad;
  cost.accel_min_bound_mps2 = s.vehicle.accel_min_bound_mps2;
  cost.accel_max_bound_mps2 = s.vehicle.accel_max_bound_mps2;
  cost.steer_rate_bound_radps = s.vehicle.steer_rate_bound_radps;
  return cost;
}

MergeSetup merge_setup(const Scenario& s) {
  if (s.lanes.size() < 2) {
    fail(s, "lanes", std::to_string(s.lanes.size()), "a road takes at least 2 lanes");
  }
  if (s.cars.size() < 2) {
    fail(s, "cars", std::to_string(s.cars.size()), "a road takes at least 2 cars");
  }
  if (s.conflicts.size() != 1) {
    fail(s, "conflicts", std::to_string(s.conflicts.size()),
         "a road takes exactly 1 conflict point (a merge or an intersection box)");
  }
  for (int k = 0; k < 2; ++k) {
    if (s.cars[static_cast<std::size_t>(k)].lane != k) {
      fail(s, "cars[" + std::to_string(k) + "].lane",
           s.lanes[static_cast<std::size_t>(s.cars[static_cast<std::size_t>(k)].lane)].name,
           "the merge drives cars 0 and 1 on lanes 0 and 1 (car 0 on the first lane)");
    }
  }
  const ScenarioConflict& c = s.conflicts[0];
  if (c.lanes.size() != s.lanes.size()) {
    std::string names;
    for (const std::string& name : c.lane_names) {
      names += (names.empty() ? "\"" : ", \"") + name + "\"";
    }
    fail(s, "conflicts[0].lanes", "[" + names + "]",
         "a road's conflict point takes every one of its " + std::to_string(s.lanes.size()) +
             " lanes, got " + std::to_string(c.lanes.size()));
  }
  std::vector<double> s_on(s.lanes.size(), 0.0);
  for (std::size_t j = 0; j < c.lanes.size(); ++j)
    s_on[static_cast<std::size_t>(c.lanes[j])] = c.s_m[j];
  if (std::abs(s_on[0] - s_on[1]) > 0.01) {
    std::ostringstream v;
    v << s_on[0] << " and " << s_on[1];
    fail(s, "conflicts[0]", v.str(),
         "a road needs its conflict point at the same arclength on lanes 0 and 1 (within 1 cm: "
         "the two-car problem's merge point)");
  }

  MergeSetup m;
  m.scenario = s;
  m.beta = s.beta;
  MergeParams& p = m.params;
  p.scenario = MergeScenario{};
  p.scenario.lanes[0] = s.lanes[0].lane;
  p.scenario.lanes[1] = s.lanes[1].lane;
  p.scenario.merge_s_m = 0.5 * (s_on[0] + s_on[1]);
  for (const ScenarioLane& lane : s.lanes) m.road.lanes.push_back(lane.lane);
  m.road.conflict_s_m = s_on;
  p.game = scenario_game_params(s);
  for (int k = 0; k < 2; ++k) p.costs[static_cast<std::size_t>(k)] = scenario_car_cost(s, k);
  for (std::size_t k = 0; k < s.cars.size(); ++k) {
    const ScenarioCar& car = s.cars[k];
    const std::optional<Strategy> st = parse_strategy(car.strategy);
    if (!st) fail(s, "cars[" + std::to_string(k) + "].strategy", car.strategy, "unknown strategy");
    m.strategy.push_back(*st);
  }
  return m;
}

std::string executable_share_dir() {
  char exe[4096];
  const ssize_t n = ::readlink("/proc/self/exe", exe, sizeof(exe) - 1);
  if (n <= 0) return "";
  std::string dir(exe, static_cast<std::size_t>(n));
  dir = dir.substr(0, dir.find_last_of('/'));
  return dir + "/../share/mpog";
}

std::string scenario_dir() {
  if (const char* env = std::getenv("MPOG_SCENARIO_DIR"); env != nullptr && *env != '\0') {
    return env;
  }
  // An installed executable (<prefix>/bin) reads <prefix>/share/mpog/scenarios.
  if (const std::string share = executable_share_dir(); !share.empty()) {
    const std::string installed = share + "/scenarios";
    if (is_dir(installed)) return installed;
  }
  return MPOG_SOURCE_SCENARIO_DIR;
}

MergeSetup load_merge_setup(const std::string& name_or_path) {
  return merge_setup(load_scenario(name_or_path, scenario_dir(), merge_scenario_limits()));
}

std::vector<CarStart> merge_starts(const MergeSetup& setup, uint64_t seed) {
  return jittered_starts(setup.scenario, seed);
}

}  // namespace mpog
