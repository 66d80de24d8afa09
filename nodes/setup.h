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
// [safety], the vehicle's radius, each lane's conflict point and where it comes within two radii
// of another lane and parts from them again: lane_zone).
TrackerParams tracker_params(const MergeSetup& setup, int car);
// Where two lanes of a road come within 2 radius_m of each other at equal progress p = s -
// conflict_s: start_m, the first p (<= 0) at which two cars there would touch, and end_m, the
// first p (>= 0) from which they stay apart again (infinity when the lanes stay together: a
// merge's shared lane).
struct LaneZone {
  double start_m = 0.0;
  double end_m = 0.0;
};
LaneZone lane_zone(const Road& road, int a, int b, double radius_m);
// Crossing lanes a and b (their zone ends: they part again): the progress interval on lane a from
// which a car there is within two radii of some point of lane b (scanned at 1 cm along both lanes
// within 3 m of their conflict points); start >= end (both 0) where they do not cross or stay
// joined.
LaneZone lane_box(const Road& road, int a, int b, double radius_m);
// The car's VESC id and the vehicle's conversions.
hw::VescClientConfig vesc_client_config(const MergeSetup& setup, int car);

}  // namespace mpog::nodes
