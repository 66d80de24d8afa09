#include "nodes/setup.h"

namespace mpog::nodes {

FarmParams farm_params(const MergeSetup& setup, int car) {
  FarmParams p;
  p.car = car;
  p.strategy = setup.strategy[static_cast<std::size_t>(car)];
  p.beta = setup.beta;
  p.base_age_s = 1.0 / setup.scenario.rates.planner_hz;
  return p;
}

PlannerNodeParams planner_params(const MergeSetup& setup, int car) {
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
  return p;
}

hw::VescClientConfig vesc_client_config(const MergeSetup& setup, int car) {
  hw::VescClientConfig c;
  set_vesc(setup.scenario.vehicle, setup.scenario.cars[static_cast<std::size_t>(car)].vesc_id, &c);
  return c;
}

}  // namespace mpog::nodes
