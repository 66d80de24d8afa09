#include "tests/fuzz/vesc_ends.h"

#include <cmath>

#include "common/merge_scenario.h"
#include "hw/vesc.h"
#include "tests/fuzz/fuzz_target.h"

namespace mpog::fuzz {

namespace {

const MergeSetup& setup() {
  static const MergeSetup s = load_merge_setup("merge2");
  return s;
}

sim::VescEmulatorConfig plant_config() {
  const MergeSetup& s = setup();
  sim::VescEmulatorConfig c;
  set_vesc(s.scenario.vehicle, s.scenario.cars[0].vesc_id, &c);
  set_vesc_timeout(s.scenario.vehicle, &c);
  return c;
}

}  // namespace

uint8_t car0_vesc_id() {
  return static_cast<uint8_t>(setup().scenario.cars[0].vesc_id);
}

VescEnds::VescEnds() {
  plant_ns_ = tracker_.clock().now_ns();
  plant_ = std::make_unique<sim::VescEmulator>(plant_config(), 0.0, plant_ns_);
  next_tick_ns_ = plant_ns_ + TrackerRig::kTickNs;
}

void VescEnds::step_plant(int64_t now_ns, double dt_s) {
  plant_->step(now_ns, dt_s);
  const sim::VescEmulatorConfig& c = plant_->config();
  require(
      std::isfinite(plant_->erpm()) && plant_->erpm() >= c.erpm_min && plant_->erpm() <= c.erpm_max,
      "the emulated VESC's ERPM left [erpm_min, erpm_max]");
  require(std::isfinite(plant_->servo()) && plant_->servo() >= c.servo_min - 1e-12 &&
              plant_->servo() <= c.servo_max + 1e-12,
          "the emulated VESC's servo left [servo_min, servo_max]");
  require(std::isfinite(plant_->current_a()), "the emulated VESC's current is not finite");
  hw::CanFrame status[sim::VescEmulator::kMaxStatusFrames];
  const int n = plant_->due_status(now_ns, status);
  for (int k = 0; k < n; ++k) {
    require(hw::vesc::decode_feedback(status[k], c.controller_id).ok(),
            "the emulated VESC sent a STATUS that does not decode");
  }
}

void VescEnds::deliver(const hw::CanFrame& frame, int64_t dt_ns) {
  // The plant: classify, count, step.
  const sim::VescEmulatorCounters before = plant_->counters();
  const int64_t now = plant_ns_ + dt_ns;
  const sim::VescEmulator::FrameResult r = plant_->handle_frame(frame, now);
  const sim::VescEmulatorCounters& after = plant_->counters();
  const uint64_t applied = (after.motor_commands - before.motor_commands) +
                           (after.servo_commands - before.servo_commands);
  const uint64_t ignored = after.ignored_frames - before.ignored_frames;
  const uint64_t malformed = after.malformed_frames - before.malformed_frames;
  const uint64_t unsupported = after.unsupported_commands - before.unsupported_commands;
  require(applied + ignored + malformed + unsupported == 1,
          "the emulated VESC counts each frame exactly once");
  switch (r.outcome) {
    case sim::FrameOutcome::kApplied:
      require(applied == 1, "an applied frame is counted as a command");
      break;
    case sim::FrameOutcome::kIgnored:
      require(ignored == 1, "an ignored frame is counted as ignored");
      break;
    case sim::FrameOutcome::kMalformed:
      require(malformed == 1, "a malformed frame is counted as malformed");
      break;
    case sim::FrameOutcome::kUnsupported:
      require(unsupported == 1, "an unsupported command is counted as such");
      break;
  }
  step_plant(now, static_cast<double>(dt_ns) * 1e-9);
  plant_ns_ = now;

  // The tracker: the frame arrives from the VESC's side (the bus refuses what no bus carries:
  // dlc > 8), then the ticks due by now, each with a fresh own state and plan.
  tracker_.vesc_side().send(frame, hw::CanBus::kNoWait);
  while (next_tick_ns_ <= now) {
    tracker_.clock().set_ns(next_tick_ns_ - TrackerRig::kTickNs);
    tracker_.node().on_state(tracker_.state(0.0, 1.0));
    tracker_.node().on_plan(tracker_.plan(0.0, 1.0));
    tracker_.tick_and_check();  // advances the clock to next_tick_ns_
    next_tick_ns_ += TrackerRig::kTickNs;
    const nodes::TrackerStatus& st = tracker_.node().status();
    require(std::isfinite(st.vesc_speed_mps), "the tracker's VESC speed is not finite");
  }
}

}  // namespace mpog::fuzz
