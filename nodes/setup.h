// The nodes' parameters from a scenario (common/merge_scenario.h): what the services' mains and
// the simulator both build their nodes from, so a scenario file means the same in both. The
// services then apply their config keys (tuning that is not the scenario's: plan_steps,
// lookahead, timeouts, ...); the simulator runs these as they are.
#pragma once

#include "common/car_setup.h"
#include "common/merge_scenario.h"
#include "hw/vesc_client.h"
#include "nodes/farm_node.h"
#include "nodes/planner_node.h"
#include "nodes/tracker_node.h"

namespace mpog::nodes {

// The car's strategy and beta; solves from the joint state one planner period old.
FarmParams farm_params(const CarsSetup& setup, int car);
// The car's strategy.
PlannerNodeParams planner_params(const CarsSetup& setup, int car);
// The vehicle's wheelbase and steering limit, the number of cars, the safety layer (the scenario's
// [safety], the vehicle's radius, each lane's conflict point and where the lanes come within two
// radii of each other).
TrackerParams tracker_params(const MergeSetup& setup, int car);
// Where the merge's lanes come within 2 radius_m of each other: the first progress p = s - merge_s
// (<= 0) at which two cars at equal progress on the two lanes would touch.
double merge_zone_start_m(const MergeScenario& scenario, double radius_m);
// The car's VESC id and the vehicle's conversions.
hw::VescClientConfig vesc_client_config(const MergeSetup& setup, int car);

}  // namespace mpog::nodes
