// Car 0's tracker of the merge2 scenario, built as mpog-tracker builds it (nodes/setup.h:
// tracker_params, vesc_client_config; the service's default keys are TrackerParams' defaults), on
// a mem: CAN bus whose second member is the VESC's side, on a manual clock; and the oracle every
// tracker-facing fuzz target applies after each tick ("nothing malformed reaches the motor"):
// every frame the tracker sent decodes (hw/vesc.h, the real decoder) as a SET_RPM or a servo
// position addressed to the car's controller, with a finite value inside the configured limits
// (the ERPM of a speed in [0, max_speed_mps], the servo position of a steering angle within
// +-max_steer_rad and [servo_min, servo_max]), at most one of each per tick.
#pragma once

#include <cstdint>
#include <memory>

#include "common/clock.h"
#include "hw/can_bus.h"
#include "hw/vesc_client.h"
#include "nodes/tracker_node.h"
#include "nodes/types.h"

namespace mpog::fuzz {

class TrackerRig {
 public:
  static constexpr int64_t kStartNs = 10'000'000'000;  // the manual clock at construction
  static constexpr int64_t kTickNs = 10'000'000;       // the state rate, 100 Hz

  TrackerRig();  // a new bus and tracker (one per input: runs are independent)

  nodes::TrackerNode& node() { return *node_; }
  ManualClock& clock() { return clock_; }
  hw::CanBus& vesc_side() { return *vesc_bus_; }  // what the VESC would send: feedback frames
  const nodes::TrackerParams& params() const { return params_; }
  const hw::VescClientConfig& vesc_config() const { return vesc_config_; }

  // A valid own state at the clock's now: at (x, 0), heading +x, at speed v.
  nodes::VehicleState state(double x, double v) const;
  // A valid plan at the clock's now: 20 points at 0.05 s along +x from x at speed v.
  nodes::EgoPlan plan(double x, double v) const;

  // Advances the clock by kTickNs, ticks the tracker and checks every frame it sent (require()).
  void tick_and_check();
  uint64_t commands_checked() const { return commands_; }

 private:
  nodes::TrackerParams params_;
  hw::VescClientConfig vesc_config_;
  ManualClock clock_;
  std::unique_ptr<hw::CanBus> car_bus_, vesc_bus_;
  std::unique_ptr<hw::VescClient> vesc_;
  std::unique_ptr<nodes::TrackerNode> node_;
  double erpm_lo_ = 0.0, erpm_hi_ = 0.0;  // the ERPM of [0, max_speed_mps], clamped
  double servo_lo_ = 0.0, servo_hi_ = 0.0;
  uint64_t commands_ = 0;
};

}  // namespace mpog::fuzz
