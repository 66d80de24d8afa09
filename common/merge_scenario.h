// A scenario file (common/scenario.h, docs/scenarios.md) as the two-car merge game takes it: the
// lanes and the conflict point become the MergeScenario, horizon, dt and the vehicle constants the
// game's parameters, each car's target speed and control bounds its costs; the cars' starts,
// strategies and VESC ids, beta, the rates and the vehicle constants ride along for the
// simulator, the plant and the services. Every entry point (mpog-sim, mpog-plant, the services,
// deploy/launch.sh) loads its scenario through load_merge_setup, so one file drives them all.
#pragma once

#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "common/merge.h"
#include "common/planner.h"
#include "common/scenario.h"

namespace mpog {

// A road: lanes meeting at one conflict point (two lanes merging; an intersection box of more
// lanes crossing), with 2 to kMaxPlayers cars on them (each on its lane, in the file's order).
// What the plant, the trackers' safety layer, the recorder and the simulator take; the farms and
// the planners play the same file as a game of N cars (common/car_setup.h).
struct MergeSetup {
  Scenario scenario;  // as loaded
  Road road;          // every lane and the conflict point's arclength on each
  // The lanes and the merge point (params.scenario), the game's parameters, and cars 0 and 1's
  // costs: the paper's two-car problem (MergeProblem) on these lanes, which the core's solver
  // tests and benchmarks run.
  MergeParams params;
  std::vector<Strategy> strategy;  // each car's, from the file
  double beta = 1.0;
  int num_cars() const { return static_cast<int>(strategy.size()); }
};

// A scenario's game parameters (horizon, dt, wheelbase, a stopped car's deceleration) and car k's
// cost (its target speed, the vehicle's limits): what the two-car merge (merge_setup) and the
// games of N cars (common/car_setup.h) both take from the file.
CarGameParams scenario_game_params(const Scenario& scenario);
CarCostParams scenario_car_cost(const Scenario& scenario, int car);

// The merge road's limits for the loader: up to kMaxPlayers cars, the known strategies.
ScenarioLimits merge_scenario_limits();

// Throws ScenarioError (naming the file and the offending key) for what a road cannot take: fewer
// than two lanes or cars, not exactly one conflict point, a conflict point that not every lane
// passes, cars 0 and 1 not on lanes 0 and 1, or a conflict point at different arclengths on
// lanes 0 and 1 (more than 1 cm apart: the two-car problem's merge point).
MergeSetup merge_setup(const Scenario& scenario);

// <the running executable's directory>/../share/mpog: <prefix>/share/mpog for an installed tool,
// <build>/share/mpog for one in <build>/bin ("" when /proc/self/exe cannot be read).
std::string executable_share_dir();

// Where scenario NAMEs are found: $MPOG_SCENARIO_DIR if set; else, for an executable installed in
// <prefix>/bin, <prefix>/share/mpog/scenarios; else the source tree's deploy/scenarios.
std::string scenario_dir();

// load_scenario(name_or_path, scenario_dir(), merge_scenario_limits()) then merge_setup().
MergeSetup load_merge_setup(const std::string& name_or_path);

// The default scenario of every entry point.
inline constexpr const char* kDefaultScenario = "merge2";

// A VESC's id and the vehicle's conversions into a VESC config: hw::VescClientConfig (the
// tracker's) and sim::VescEmulatorConfig (the plant's) alike, so both ends use the file's numbers.
template <typename VescConfig>
void set_vesc(const ScenarioVehicle& v, int vesc_id, VescConfig* c) {
  c->controller_id = static_cast<uint8_t>(vesc_id);
  c->speed_to_erpm_gain = v.speed_to_erpm_gain;
  c->speed_to_erpm_offset = v.speed_to_erpm_offset;
  c->steering_angle_to_servo_gain = v.steering_angle_to_servo_gain;
  c->steering_angle_to_servo_offset = v.steering_angle_to_servo_offset;
}

// The VESC's command timeout and what it does then (brake with the file's current, or coast when
// that is 0), into an emulated VESC's config (sim::VescEmulatorConfig).
template <typename VescEmulatorConfig>
void set_vesc_timeout(const ScenarioVehicle& v, VescEmulatorConfig* c) {
  using Mode = decltype(c->timeout_mode);
  c->timeout = std::chrono::nanoseconds(std::llround(v.vesc_timeout_s * 1e9));
  c->timeout_mode = v.vesc_timeout_brake_current_a > 0.0 ? Mode::kBrake : Mode::kCoast;
  c->timeout_brake_current_a = v.vesc_timeout_brake_current_a;
}

// Each car's start (its lane, s, n, speed), jittered by jittered_starts(seed) (seed 0: as
// written).
std::vector<CarStart> merge_starts(const MergeSetup& setup, uint64_t seed);

}  // namespace mpog
