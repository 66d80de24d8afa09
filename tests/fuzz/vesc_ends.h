// Both ends of a car's CAN bus under hostile frames, shared by can_frame_fuzz and cannelloni_fuzz:
// the plant's emulated VESC of car 0 (sim/vesc_emulator.h, configured from the merge2 scenario
// as mpog-plant configures it: set_vesc, set_vesc_timeout), which receives what a tracker (or an
// intruder) sends, and car 0's tracker (tracker_rig.h), whose VESC client receives what the VESC
// side sends. Each frame goes to both; deliver() checks the properties:
//  - the emulator classifies every frame once (applied, ignored, malformed or unsupported, each
//    counted), its ERPM and servo position stay finite inside the configured ranges, and every
//    STATUS it emits decodes (hw/vesc.h) as a status of its controller;
//  - the tracker, ticking with a fresh plan and own state, passes the motor oracle, and its
//    VESC feedback (speed, current, duty) stays finite.
#pragma once

#include <cstdint>
#include <memory>

#include "hw/can_frame.h"
#include "sim/vesc_emulator.h"
#include "tests/fuzz/tracker_rig.h"

namespace mpog::fuzz {

// Car 0's VESC id in the merge2 scenario (both ends').
uint8_t car0_vesc_id();

class VescEnds {
 public:
  VescEnds();
  // One frame at dt_ns after the previous one (both ends' clocks advance; the tracker ticks
  // every 10 ms of it, the emulator steps over it).
  void deliver(const hw::CanFrame& frame, int64_t dt_ns);

 private:
  void step_plant(int64_t now_ns, double dt_s);

  TrackerRig tracker_;
  std::unique_ptr<sim::VescEmulator> plant_;
  int64_t plant_ns_ = 0;
  int64_t next_tick_ns_ = 0;
};

}  // namespace mpog::fuzz
