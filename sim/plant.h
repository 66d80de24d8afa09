// The mock plant's simulation (what mpog-plant runs in real time): every car of a scenario with its
// kinematic bicycle (common/bicycle.h) integrated at a fixed step, each car driven either by an
// emulated VESC (sim/vesc_emulator.h) or by a scripted speed/steering profile; collisions and
// scenario events. No DDS, no sockets, no clock of its own: the caller passes time in and moves
// frames between the emulators and the buses (sim/plant_runner.h does that in real time).
//
// Car model: the bicycle's control is u = [steering rate, acceleration]. Each step the plant
// chooses u so that the bicycle's speed v and steering angle zeta end the step exactly at the
// VESC's lagged motor speed (ERPM through the F1TENTH gain) and lagged servo angle (or the
// script's values): the first-order lags live in the emulator, the kinematics in the bicycle.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "common/bicycle.h"
#include "common/lane.h"
#include "common/vehicle.h"
#include "nodes/types.h"
#include "sim/vesc_emulator.h"

namespace mpog::sim {

// A piecewise-linear time table of speed and steering angle, held constant after the last point
// (and before the first). Times strictly increasing, starting at >= 0.
struct ScriptPoint {
  double t_s = 0.0;
  double speed_mps = 0.0;
  double steer_rad = 0.0;
};

class SpeedProfile {
 public:
  SpeedProfile() = default;
  // Throws std::invalid_argument naming the bad point (empty, non-finite, times not increasing,
  // |steer| > kMaxSteerRad).
  explicit SpeedProfile(std::vector<ScriptPoint> points);
  // "T,V,STEER;T,V,STEER;..." (';' or newlines between points, '#' comments, blank lines ok).
  static SpeedProfile parse(const std::string& text);
  // The file's contents through parse(); the error names the file.
  static SpeedProfile load(const std::string& path);

  static constexpr double kMaxSteerRad = 0.6;

  bool empty() const { return points_.empty(); }
  const std::vector<ScriptPoint>& points() const { return points_; }
  // Allocation-free.
  ScriptPoint at(double t_s) const;

 private:
  std::vector<ScriptPoint> points_;
};

struct PlantCarConfig {
  uint8_t car_id = 0;  // the VehicleState key
  int lane = 0;        // lane of the road
  double start_s_m = 1.5;
  double start_n_m = 0.0;
  double start_speed_mps = 0.0;
  // A car with a VESC is driven over CAN; one without follows `script` (or, without a script,
  // holds its start speed).
  bool has_vesc = true;
  VescEmulatorConfig vesc;
  SpeedProfile script;
  // Scripted cars only: steer = the lane-keeping law atan(L kappa(s)) - kLaneGainN n - kLaneGainXi
  // xi plus the script's steering as an offset (false: the script's steering alone).
  bool follow_lane = true;
  static constexpr double kLaneGainN = 1.0;   // rad per m of lateral offset
  static constexpr double kLaneGainXi = 1.2;  // rad per rad of heading error
};

struct PlantConfig {
  // The lanes and their conflict point (a scenario file: MergeSetup::road; default the
  // compiled-in merge's).
  Road road = Road::of(MergeScenario::make(MergeGeometry()));
  double wheelbase_m = vehicle::kWheelbaseM;
  double rate_hz = 200.0;  // integration rate; >= kMinRateHz
  double car_radius_m = vehicle::kRadiusM;
  std::vector<PlantCarConfig> cars;

  // Two cars touch closer than this between their centres (the plant's collision events).
  double contact_distance_m() const { return vehicle::contact_distance_m(car_radius_m); }

  static constexpr double kMinRateHz = 200.0;
  static constexpr int kMaxCars = mpog::kMaxCars;
};

// Throws std::invalid_argument naming the bad value (rate, radius, car ids duplicated or > 31,
// lanes, controller ids shared by two cars, the VESC configs).
void validate(const PlantConfig& config);

enum class PlantEventKind : uint8_t {
  kTimeoutEngaged,    // car's VESC: no motor command for the timeout
  kTimeoutCleared,    // car's VESC: a motor command after a timeout (or the first command)
  kPassedMerge,       // car's s crossed its lane's conflict point (value: speed, m/s)
  kCollision,         // car and other closer than the sum of radii (value: centre distance, m)
  kCollisionCleared,  // ... and apart again
};
const char* to_string(PlantEventKind kind);

struct PlantEvent {
  PlantEventKind kind = PlantEventKind::kTimeoutEngaged;
  int64_t t_ns = 0;  // plant time
  int car = 0;       // index into PlantConfig::cars
  int other = -1;    // the other car of a collision
  double value = 0.0;
};

class Plant {
 public:
  static constexpr int kEventCapacity = 256;

  // Throws std::invalid_argument (validate()). Plant time starts at start_ns.
  explicit Plant(const PlantConfig& config, int64_t start_ns = 0);
  Plant(const Plant&) = delete;
  Plant& operator=(const Plant&) = delete;

  // Moves the start of plant time to now_ns (>= time_ns()) before the first step: the cars stay at
  // their starts until then (PlantRunnerOptions::hold_until_commanded). Throws std::logic_error
  // after a step.
  void restart_at(int64_t now_ns);
  // Integrates whole steps until the next step would pass now_ns. Returns the steps taken.
  // Allocation-free.
  int advance_to(int64_t now_ns);
  // One step of 1 / rate_hz.
  void step();

  // Hands a received frame to car `car`'s VESC (a car without one ignores it). Allocation-free.
  VescEmulator::FrameResult handle_frame(int car, const hw::CanFrame& frame, int64_t now_ns);

  int num_cars() const { return static_cast<int>(cars_.size()); }
  int64_t time_ns() const { return t_ns_; }
  int64_t start_ns() const { return start_ns_; }
  int64_t step_ns() const { return step_ns_; }
  uint64_t steps() const { return steps_; }
  const PlantConfig& config() const { return config_; }
  const Road& road() const { return config_.road; }
  // Null for a scripted car.
  VescEmulator* vesc(int car) { return cars_[car].vesc.get(); }
  const VescEmulator* vesc(int car) const { return cars_[car].vesc.get(); }
  const CarState& state(int car) const { return cars_[car].x; }
  // Car `car`'s measured state as a VehicleState (stamp_ns and seq left 0: the caller stamps it).
  nodes::VehicleState output(int car) const;
  bool in_collision(int a, int b) const;
  uint64_t collisions() const { return collisions_; }

  // Moves up to `max` pending events, oldest first, into out; returns how many. Events beyond
  // kEventCapacity before they are taken are dropped (counted in events_dropped()).
  int take_events(PlantEvent* out, int max);
  uint64_t events_dropped() const { return events_dropped_; }

 private:
  struct Car {
    PlantCarConfig config;
    std::unique_ptr<Bicycle> bicycle;
    std::unique_ptr<VescEmulator> vesc;
    CarState x = CarState::Zero();
    double accel_mps2 = 0.0;
    bool passed_merge = false;
  };
  void push(const PlantEvent& e);
  double lane_keeping_steer(const Car& car) const;
  void check_collisions();

  PlantConfig config_;
  std::vector<Car> cars_;
  int64_t start_ns_ = 0;
  int64_t t_ns_ = 0;
  int64_t step_ns_ = 0;
  double dt_s_ = 0.0;
  uint64_t steps_ = 0;
  std::vector<uint8_t> contact_;  // n x n, 1 while in contact
  uint64_t collisions_ = 0;
  std::array<PlantEvent, kEventCapacity> events_{};
  int event_head_ = 0;
  int event_count_ = 0;
  uint64_t events_dropped_ = 0;
};

}  // namespace mpog::sim
