#include "tests/fuzz/tracker_rig.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "common/merge_scenario.h"
#include "hw/vesc.h"
#include "nodes/setup.h"
#include "tests/fuzz/fuzz_target.h"

namespace mpog::fuzz {

namespace {

const MergeSetup& setup() {
  static const MergeSetup s = load_merge_setup("merge2");
  return s;
}

// tracker_params scans the lanes for the safety layer's zones (1 cm steps): once per process.
const nodes::TrackerParams& car0_tracker_params() {
  static const nodes::TrackerParams p = nodes::tracker_params(setup(), 0);
  return p;
}

}  // namespace

TrackerRig::TrackerRig()
    : params_(car0_tracker_params()), vesc_config_(nodes::vesc_client_config(setup(), 0)) {
  quiet_logging();
  static uint64_t counter = 0;
  const std::string uri = "mem:fuzz-tracker-" + std::to_string(counter++);
  // The rig drains both members every tick (a few frames each way), so a queue of 256 frames never
  // fills; the default 4096 frames are zeroed at every open (a third of a Release smoke's time).
  hw::CanBusOptions bus_options;
  bus_options.mem_queue_frames = 256;
  car_bus_ = hw::open_can_bus(uri, bus_options);
  vesc_bus_ = hw::open_can_bus(uri, bus_options);
  car_bus_->set_filters(hw::vesc_feedback_filters(vesc_config_.controller_id));  // as the service
  clock_.set_ns(kStartNs);
  vesc_ = std::make_unique<hw::VescClient>(car_bus_.get(), vesc_config_, &clock_);
  node_ = std::make_unique<nodes::TrackerNode>(params_, vesc_.get(), &clock_);
  // The limits, from the configuration (not from the client's conversions under test).
  auto erpm = [&](double v) {
    return std::clamp(vesc_config_.speed_to_erpm_gain * v + vesc_config_.speed_to_erpm_offset,
                      vesc_config_.erpm_min, vesc_config_.erpm_max);
  };
  auto servo = [&](double a) {
    return std::clamp(
        vesc_config_.steering_angle_to_servo_gain * a + vesc_config_.steering_angle_to_servo_offset,
        vesc_config_.servo_min, vesc_config_.servo_max);
  };
  erpm_lo_ = std::min(erpm(0.0), erpm(params_.max_speed_mps));
  erpm_hi_ = std::max(erpm(0.0), erpm(params_.max_speed_mps));
  servo_lo_ = std::min(servo(-params_.max_steer_rad), servo(params_.max_steer_rad));
  servo_hi_ = std::max(servo(-params_.max_steer_rad), servo(params_.max_steer_rad));
}

nodes::VehicleState TrackerRig::state(double x, double v) const {
  nodes::VehicleState s;
  s.car_id = static_cast<uint8_t>(params_.car);
  s.stamp_ns = clock_.now_ns();
  s.seq = static_cast<uint32_t>(clock_.now_ns() / kTickNs);
  s.px_m = x;
  s.speed_mps = v;
  return s;
}

nodes::EgoPlan TrackerRig::plan(double x, double v) const {
  nodes::EgoPlan p;
  p.car_id = static_cast<uint8_t>(params_.car);
  p.stamp_ns = clock_.now_ns();
  p.seq = static_cast<uint32_t>(clock_.now_ns() / kTickNs);
  p.start_stamp_ns = clock_.now_ns();
  p.dt_s = 0.05;
  p.num_points = 20;
  for (int k = 0; k < p.num_points; ++k) {
    nodes::PlanPoint& q = p.points[static_cast<std::size_t>(k)];
    q.px_m = x + v * 0.05 * k;
    q.speed_mps = v;
  }
  return p;
}

void TrackerRig::tick_and_check() {
  namespace vesc = hw::vesc;
  clock_.advance_ns(kTickNs);
  node_->tick();
  int rpm = 0, servo = 0;
  hw::CanFrame f;
  while (vesc_bus_->receive(&f, hw::CanBus::kNoWait) == hw::CanStatus::kOk) {
    const auto d = vesc::decode_command(f, vesc_config_.controller_id);
    require(d.ok(), "a frame the tracker sent is not a well-formed VESC command");
    require(d.value.target_id == vesc_config_.controller_id,
            "a command not addressed to the car's controller");
    require(std::isfinite(d.value.value), "a non-finite command value");
    if (d.value.kind == vesc::CommandKind::kRpm) {
      ++rpm;
      // int32 ERPM: rounding moves the value by at most half a step.
      require(d.value.value >= erpm_lo_ - 0.5 && d.value.value <= erpm_hi_ + 0.5,
              "an ERPM outside [erpm(0), erpm(max_speed_mps)]");
    } else if (d.value.kind == vesc::CommandKind::kServoPos) {
      ++servo;
      const double q = 0.5 / vesc::kServoScale + 1e-12;
      require(d.value.value >= servo_lo_ - q && d.value.value <= servo_hi_ + q,
              "a servo position outside the steering limits");
    } else {
      fail("a command kind the tracker never sends");
    }
    ++commands_;
  }
  require(rpm <= 1 && servo <= 1, "more than one speed or steering command in one tick");
  const nodes::TrackerStatus& st = node_->status();
  require(std::isfinite(st.speed_cmd_mps) && st.speed_cmd_mps >= 0.0 &&
              st.speed_cmd_mps <= params_.max_speed_mps,
          "TrackerStatus.speed_cmd_mps outside [0, max_speed_mps]");
  require(std::isfinite(st.steer_cmd_rad) && std::abs(st.steer_cmd_rad) <= params_.max_steer_rad,
          "TrackerStatus.steer_cmd_rad outside the steering limit");
}

}  // namespace mpog::fuzz
