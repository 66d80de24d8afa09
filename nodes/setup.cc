#include "nodes/setup.h"

#include <cmath>

namespace mpog::nodes {

FarmParams farm_params(const CarsSetup& setup, int car) {
  FarmParams p;
  p.car = car;
  p.strategy = setup.strategy[static_cast<std::size_t>(car)];
  p.beta = setup.beta;
  p.base_age_s = 1.0 / setup.scenario.rates.planner_hz;
  return p;
}

PlannerNodeParams planner_params(const CarsSetup& setup, int car) {
  PlannerNodeParams p;
  p.car = car;
  p.strategy = setup.strategy[static_cast<std::size_t>(car)];
  return p;
}

TrackerParams tracker_params(const MergeSetup& setup, int car) {
  TrackerParams p;
  p.car = car;
  p.num_cars = static_cast<int>(setup.scenario.cars.size());
  p.wheelbase_m = setup.scenario.vehicle.wheelbase_m;
  p.max_steer_rad = setup.scenario.vehicle.max_steer_rad;
  SafetyParams& f = p.safety;
  const ScenarioSafety& s = setup.scenario.safety;
  f.enabled = s.enabled;
  f.max_decel_mps2 = s.max_decel_mps2;
  f.reaction_time_s = s.reaction_time_s;
  f.margin_m = s.margin_m;
  f.radius_m = setup.scenario.vehicle.radius_m;
  const MergeScenario& m = setup.params.scenario;
  f.num_lanes = 2;
  const double zone = merge_zone_start_m(m, f.radius_m);
  for (int l = 0; l < 2; ++l) {
    f.conflict_s_m[static_cast<std::size_t>(l)] = m.merge_s_m;
    f.zone_start_m[static_cast<std::size_t>(l)] = zone;
  }
  return p;
}

double merge_zone_start_m(const MergeScenario& m, double radius_m) {
  // From the start of the lanes toward the merge point, the first progress (s - merge_s) at which
  // two cars at equal progress on the two lanes would be closer than two radii.
  const double step = 0.01;
  for (double p = -m.merge_s_m; p < 0.0; p += step) {
    const LanePoint a = m.lanes[0].at(m.merge_s_m + p);
    const LanePoint b = m.lanes[1].at(m.merge_s_m + p);
    if (std::hypot(a.x_m - b.x_m, a.y_m - b.y_m) < 2.0 * radius_m) return p;
  }
  return 0.0;
}

hw::VescClientConfig vesc_client_config(const MergeSetup& setup, int car) {
  hw::VescClientConfig c;
  set_vesc(setup.scenario.vehicle, setup.scenario.cars[static_cast<std::size_t>(car)].vesc_id, &c);
  return c;
}

}  // namespace mpog::nodes
