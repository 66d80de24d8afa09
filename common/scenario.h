// Scenario files (docs/scenarios.md): a scenario's lanes (centreline points, fitted with
// Lane::from_points), its conflict points (merges and intersection boxes), its cars and their
// starts, the game's horizon, step and beta, the services' rates, the start jitter and the vehicle
// constants, read from TOML (toml++). Every default lives here, once: today's compiled-in values
// (BicycleParams, CarCostParams, the VESC gains of sim/vesc_emulator.h and services/tracker).
// Validation is complete at load time; every error is a ScenarioError naming file, line, key and
// value. Game core only: no DDS, no services, no planner (the known strategy names come in through
// ScenarioLimits).
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "common/lane.h"
#include "common/vehicle.h"

namespace mpog {

// The exit code a main uses for a scenario that does not load (a usage error, like a bad flag).
inline constexpr int kScenarioErrorExitCode = 2;

// A scenario that does not load: what() reads "FILE:LINE: KEY = VALUE: REASON" (": KEY = VALUE"
// left out when there is no key, " = VALUE" when there is no value, ":LINE" when line is 0, i.e.
// the file could not be read), e.g.
//   deploy/scenarios/x.toml:12: cars[1].start_speed_mps = nan: not a finite number
class ScenarioError : public std::runtime_error {
 public:
  ScenarioError(std::string file, int line, std::string key, std::string value, std::string reason);

  const std::string& file() const { return file_; }
  int line() const { return line_; }               // 1-based; 0 = no line
  const std::string& key() const { return key_; }  // dotted path, e.g. "cars[1].start_speed_mps"
  const std::string& value() const { return value_; }  // as written: 2.5, "bogus", nan, [...]
  const std::string& reason() const { return reason_; }

 private:
  std::string file_;
  int line_ = 0;
  std::string key_;
  std::string value_;
  std::string reason_;
};

// What the build can run: the loader checks the cars against it.
struct ScenarioLimits {
  int max_cars = 2;                     // the game's number of players (CarGame<2> today)
  std::vector<std::string> strategies;  // the known strategy names; a car's must be one of them
};

struct ScenarioLane {
  std::string name;
  std::vector<Lane::Point> points;  // the centreline as written, in driving order
  double width_m = 0.8;
  double ds_m = 0.05;  // knot spacing of the fitted splines
  Lane lane;           // Lane::from_points(points, width_m, ds_m)
};

// A point where 2..kMaxLanes (common/limits.h) distinct lanes meet: a merge (two lanes joining) or
// an intersection box (three or more lanes passing one point; two lanes crossing are a conflict
// too). The three vectors have one entry per lane, in the order the file lists them.
struct ScenarioConflict {
  std::string name;
  std::vector<std::string> lane_names;
  std::vector<int> lanes;  // indices into Scenario::lanes
  double x_m = 0.0;        // as declared
  double y_m = 0.0;
  std::vector<double> s_m;  // arclength of the point on each lane (by projection)
};

struct ScenarioCar {
  int id = 0;    // 0 .. cars - 1; Scenario::cars is sorted by id
  int lane = 0;  // index into Scenario::lanes
  double start_s_m = 0.0;
  double start_n_m = 0.0;  // lateral offset, positive to the left
  double start_speed_mps = 0.0;
  double target_speed_mps = 2.0;  // CarCostParams::target_speed_mps
  int vesc_id = 0;                // CAN id of the car's VESC, 0..254
  std::string strategy;           // one of ScenarioLimits::strategies
};

// Loop rates of the stack. The tracker has none: it ticks on every new state (state_hz).
struct ScenarioRates {
  double plant_hz = 200.0;
  double state_hz = 100.0;
  double planner_hz = 50.0;
  double farm_hz = 10.0;
};

// Amplitudes of the randomised starts (jittered_starts): uniform in [-a, +a].
struct ScenarioJitter {
  double start_s_m = 0.15;
  double start_speed_mps = 0.1;
};

struct ScenarioVehicle {
  double wheelbase_m = vehicle::kWheelbaseM;     // BicycleParams::wheelbase_m
  double max_steer_rad = vehicle::kMaxSteerRad;  // CarCostParams::max_steer_rad
  double radius_m = vehicle::kRadiusM;  // collision: centre distance below the sum of the radii
  // VESC conversions (sim/vesc_emulator.h, services/tracker): erpm = gain * speed + offset,
  // servo = gain * angle + offset.
  double speed_to_erpm_gain = vehicle::kSpeedToErpmGain;
  double speed_to_erpm_offset = vehicle::kSpeedToErpmOffset;
  double steering_angle_to_servo_gain = vehicle::kSteeringAngleToServoGain;
  double steering_angle_to_servo_offset = vehicle::kSteeringAngleToServoOffset;
  // Hard control bounds (CarCostParams).
  double accel_min_bound_mps2 = -3.0;
  double accel_max_bound_mps2 = 3.0;
  double steer_rate_bound_radps = 3.2;
  // The VESC's command timeout and its brake current then (0: it coasts), configured on the
  // VESC itself (VESC Tool: App Settings, General); the plant's emulated VESCs use them.
  double vesc_timeout_s = vehicle::kVescTimeoutS;
  double vesc_timeout_brake_current_a = vehicle::kVescTimeoutBrakeCurrentA;
};

// The tracker's safety layer (docs/stack.md, "Safety layer"): it brakes at max_decel_mps2 when the
// distance to a car ahead in a shared or conflicting lane, less the braking distances at that
// deceleration after reaction_time_s, drops below margin_m; it does not depend on the game.
struct ScenarioSafety {
  bool enabled = true;
  double max_decel_mps2 = 2.5;   // (0, 20]
  double reaction_time_s = 0.1;  // [0, 2]: the stack's delay from a state to the motor
  double margin_m = 0.1;         // >= 0, shorter than every lane
};

struct Scenario {
  std::string name;
  std::string description;  // free text, optional
  std::string source;       // the file it was read from (or the source given to parse_scenario)
  std::vector<ScenarioLane> lanes;
  std::vector<ScenarioConflict> conflicts;
  std::vector<ScenarioCar> cars;
  int horizon = 60;    // steps (CarGameParams::horizon)
  double dt_s = 0.05;  // BicycleParams::dt_s
  double beta = 1.0;   // the belief's inverse temperature
  ScenarioRates rates;
  ScenarioJitter jitter;
  ScenarioVehicle vehicle;
  ScenarioSafety safety;
};

// Tolerance of the conflict check: each of a conflict's lanes (2..kMaxLanes of them, each named
// once) must pass within this distance of the declared point.
inline constexpr double kConflictToleranceM = 0.05;

// Parses and validates a scenario; `source` names it in errors (and Scenario::source). Throws
// ScenarioError.
Scenario parse_scenario(std::string_view text, const std::string& source,
                        const ScenarioLimits& limits);

// A NAME (no '/' and no ".toml" suffix) loads `<search_dir>/NAME.toml`; anything else is a path.
// Throws ScenarioError (also when the file cannot be read).
Scenario load_scenario(const std::string& name_or_path, const std::string& search_dir,
                       const ScenarioLimits& limits);

// One car's start.
struct CarStart {
  int car = 0;   // ScenarioCar::id
  int lane = 0;  // index into Scenario::lanes
  double s_m = 0.0;
  double n_m = 0.0;
  double speed_mps = 0.0;
};

// Every car's start (in Scenario::cars order), start_s and start speed each moved by an
// independent uniform offset in [-jitter, +jitter]. Deterministic: a std::mt19937_64 seeded with
// `seed`, two draws per car in car order (s first), each u = (draw >> 11) * 2^-53 in [0, 1) mapped
// to (2u - 1) * amplitude, so the same seed gives the same starts on every platform. Seed 0 means
// no jitter (the nominal starts, exactly). s is clamped to [0, lane length], the speed to >= 0;
// the overlap check of the loader is not repeated.
std::vector<CarStart> jittered_starts(const Scenario& scenario, uint64_t seed);

}  // namespace mpog
