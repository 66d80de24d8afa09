#include "nodes/setup.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "common/vehicle.h"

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
  p.rate_hz = setup.scenario.rates.planner_hz;
  return p;
}

TrackerParams tracker_params(const MergeSetup& setup, int car) {
  TrackerParams p;
  p.car = car;
  p.num_cars = static_cast<int>(setup.scenario.cars.size());
  p.wheelbase_m = setup.scenario.vehicle.wheelbase_m;
  p.max_steer_rad = setup.scenario.vehicle.max_steer_rad;
  p.rate_hz = setup.scenario.rates.state_hz;
  p.horizon_s = setup.scenario.horizon * setup.scenario.dt_s;
  SafetyParams& f = p.safety;
  const ScenarioSafety& s = setup.scenario.safety;
  f.enabled = s.enabled;
  f.max_decel_mps2 = s.max_decel_mps2;
  f.reaction_time_s = s.reaction_time_s;
  f.margin_m = s.margin_m;
  f.radius_m = setup.scenario.vehicle.radius_m;
  const Road& road = setup.road;
  const int n = static_cast<int>(road.lanes.size());
  f.num_lanes = n;
  for (int l = 0; l < n; ++l) {
    const std::size_t ls = static_cast<std::size_t>(l);
    f.conflict_s_m[ls] = road.conflict_s_m[ls];
    f.zone_start_m[ls] = 0.0;
    f.zone_end_m[ls] = 0.0;
    for (int o = 0; o < n; ++o) {
      if (o == l) continue;
      const LaneZone z = lane_zone(road, l, o, f.radius_m);
      f.zone_start_m[ls] = std::min(f.zone_start_m[ls], z.start_m);
      f.zone_end_m[ls] = std::max(f.zone_end_m[ls], z.end_m);
      const LaneZone box = lane_box(road, l, o, f.radius_m);
      f.box_start_m[ls][static_cast<std::size_t>(o)] = box.start_m;
      f.box_end_m[ls][static_cast<std::size_t>(o)] = box.end_m;
    }
  }
  return p;
}

LaneZone lane_zone(const Road& road, int a, int b, double radius_m) {
  // Two cars at equal progress p (s - conflict_s) on lanes a and b: from the start of the lanes
  // toward the conflict point, the first p at which they would be closer than two radii; past
  // it, the first p from which they stay apart (scanned to the shorter lane's end: infinity when
  // they are still within two radii there, as on a merge's shared lane).
  const Lane& la = road.lanes[static_cast<std::size_t>(a)];
  const Lane& lb = road.lanes[static_cast<std::size_t>(b)];
  const double ca = road.conflict_s_m[static_cast<std::size_t>(a)];
  const double cb = road.conflict_s_m[static_cast<std::size_t>(b)];
  const double step = 0.01;
  auto close = [&](double p) {
    const LanePoint pa = la.at(ca + p);
    const LanePoint pb = lb.at(cb + p);
    return std::hypot(pa.x_m - pb.x_m, pa.y_m - pb.y_m) < vehicle::contact_distance_m(radius_m);
  };
  LaneZone z;
  for (double p = -std::min(ca, cb); p < 0.0; p += step) {
    if (close(p)) {
      z.start_m = p;
      break;
    }
  }
  const double last = std::min(la.length_m() - ca, lb.length_m() - cb);
  z.end_m = 0.0;
  for (double p = 0.0; p <= last; p += step) {
    if (close(p)) z.end_m = p + step;
  }
  if (close(last)) z.end_m = std::numeric_limits<double>::infinity();
  return z;
}

LaneZone lane_box(const Road& road, int a, int b, double radius_m) {
  LaneZone box;
  if (!std::isfinite(lane_zone(road, a, b, radius_m).end_m)) return box;  // joined: a merge
  const Lane& la = road.lanes[static_cast<std::size_t>(a)];
  const Lane& lb = road.lanes[static_cast<std::size_t>(b)];
  const double ca = road.conflict_s_m[static_cast<std::size_t>(a)];
  const double cb = road.conflict_s_m[static_cast<std::size_t>(b)];
  constexpr double kReach = 3.0, kStep = 0.01;
  const double lo_a = std::max(-ca, -kReach), hi_a = std::min(la.length_m() - ca, kReach);
  const double lo_b = std::max(-cb, -kReach), hi_b = std::min(lb.length_m() - cb, kReach);
  std::vector<LanePoint> pb;
  for (double q = lo_b; q <= hi_b; q += kStep) pb.push_back(lb.at(cb + q));
  const double limit2 = 4.0 * radius_m * radius_m;
  bool found = false;
  for (double p = lo_a; p <= hi_a; p += kStep) {
    const LanePoint pa = la.at(ca + p);
    bool close = false;
    for (const LanePoint& q : pb) {
      const double dx = pa.x_m - q.x_m, dy = pa.y_m - q.y_m;
      if (dx * dx + dy * dy < limit2) {
        close = true;
        break;
      }
    }
    if (!close) continue;
    if (!found) box.start_m = p;
    found = true;
    box.end_m = p + kStep;
  }
  return box;
}

hw::VescClientConfig vesc_client_config(const MergeSetup& setup, int car) {
  hw::VescClientConfig c;
  set_vesc(setup.scenario.vehicle, setup.scenario.cars[static_cast<std::size_t>(car)].vesc_id, &c);
  return c;
}

}  // namespace mpog::nodes
