// An emulated VESC motor controller: what the mock plant (mpog-plant) puts on each car's CAN bus.
// Pure logic: frames in (already received), frames out (for the caller to send), time passed in.
// No I/O, no clock of its own, no allocation after construction, never throws after construction.
//
// Model (docs/plant.md):
//  - Motor speed is kept as ERPM. SET_RPM and SET_DUTY set a target (duty x erpm_at_full_duty),
//    clamped to [erpm_min, erpm_max], that the ERPM follows with a first-order lag
//    (speed_time_constant_s). SET_CURRENT accelerates by current_accel_mps2_per_a per amp against
//    the coast drag; SET_CURRENT_BRAKE decelerates towards zero by brake_decel_mps2_per_a per amp.
//    With no motor command (released) the motor coasts: it decelerates by coast_decel_mps2 plus
//    |v| / coast_time_constant_s and stops at zero (never reverses by itself).
//  - The servo position (SET_SERVO_POS in PROCESS_SHORT_BUFFER) is clamped to
//    [servo_min, servo_max] and followed with a first-order lag (servo_time_constant_s).
//  - Command timeout (firmware timeout.c): no motor command (RPM, duty, current, brake) for
//    `timeout` -> released (coast) or, in brake mode, timeout_brake_current_a of braking. Servo
//    commands do not reset the timer and a timeout does not move the servo: steering holds.
//  - STATUS (9), STATUS_4 (16) and STATUS_5 (27) every 1 / status_rate_hz (0: never).
//  - Speed and steering angle use the F1TENTH conversions that hw/vesc_client.h applies, inverted:
//    speed = (erpm - speed_to_erpm_offset) / speed_to_erpm_gain,
//    angle = (servo - steering_angle_to_servo_offset) / steering_angle_to_servo_gain.
#pragma once

#include <chrono>
#include <cstdint>

#include "common/vehicle.h"
#include "hw/can_frame.h"
#include "hw/vesc.h"

namespace mpog::sim {

enum class TimeoutMode : uint8_t { kCoast, kBrake };
const char* to_string(TimeoutMode mode);

struct VescEmulatorConfig {
  uint8_t controller_id = 0;  // 0..254
  // The F1TENTH conversions (f1tenth_system vesc.yaml), as hw::VescClientConfig.
  double speed_to_erpm_gain = vehicle::kSpeedToErpmGain;
  double speed_to_erpm_offset = vehicle::kSpeedToErpmOffset;
  double steering_angle_to_servo_gain = vehicle::kSteeringAngleToServoGain;
  double steering_angle_to_servo_offset = vehicle::kSteeringAngleToServoOffset;
  double erpm_min = -23250.0;
  double erpm_max = 23250.0;
  double servo_min = 0.15;
  double servo_max = 0.85;
  // First-order lags.
  double speed_time_constant_s = 0.15;
  double servo_time_constant_s = 0.05;
  // Command timeout and what happens then.
  std::chrono::nanoseconds timeout{std::chrono::milliseconds(500)};
  TimeoutMode timeout_mode = TimeoutMode::kCoast;
  double timeout_brake_current_a = 10.0;  // used in kBrake mode
  // Longitudinal model of the car behind the motor (in vehicle terms, m/s^2).
  double coast_decel_mps2 = 0.3;          // rolling resistance while released
  double coast_time_constant_s = 4.0;     // plus |v| / this (drag)
  double brake_decel_mps2_per_a = 0.3;    // SET_CURRENT_BRAKE
  double current_accel_mps2_per_a = 0.2;  // SET_CURRENT (and the STATUS current estimate)
  double erpm_at_full_duty = 25000.0;     // SET_DUTY 1.0 -> this ERPM target
  // STATUS frames.
  double status_rate_hz = 50.0;  // 0: none (a real unit sends none until enabled)
  double input_voltage_v = 12.0;
  double temperature_c = 25.0;
};

// Throws std::invalid_argument naming the first bad key and its value.
void validate(const VescEmulatorConfig& config);

// What became of one received frame.
enum class FrameOutcome : uint8_t {
  kApplied,      // a command for this controller (or broadcast), applied
  kIgnored,      // not for this controller: another id, a standard id, an error frame, a STATUS
  kMalformed,    // for this controller but undecodable: wrong length, unknown packet, bad dlc, RTR
  kUnsupported,  // a valid command this emulator does not model (SET_POS, SET_CURRENT_REL, other
                 // short-buffer commands): dropped, and it does not reset the timeout
};
const char* to_string(FrameOutcome outcome);

struct VescEmulatorCounters {
  uint64_t motor_commands = 0;  // RPM, duty, current, brake applied
  uint64_t servo_commands = 0;
  uint64_t ignored_frames = 0;
  uint64_t malformed_frames = 0;
  uint64_t wrong_length = 0;    // part of malformed_frames
  uint64_t unknown_packet = 0;  // part of malformed_frames
  uint64_t unsupported_commands = 0;
  uint64_t status_frames = 0;  // STATUS, STATUS_4, STATUS_5 produced
  uint64_t timeouts = 0;       // times the timeout engaged
};

enum class DriveMode : uint8_t { kReleased, kRpm, kDuty, kCurrent, kBrake };
const char* to_string(DriveMode mode);

class VescEmulator {
 public:
  static constexpr int kMaxStatusFrames = 3;

  // Throws std::invalid_argument (validate()). Starts timed out (no command yet: timeout_mode
  // applies; a rolling start, initial_speed_mps > 0, rolls released until a first motor command
  // arms the timeout) with the servo centred (angle 0), at `initial_speed_mps`.
  explicit VescEmulator(const VescEmulatorConfig& config, double initial_speed_mps = 0.0,
                        int64_t now_ns = 0);

  struct FrameResult {
    FrameOutcome outcome = FrameOutcome::kIgnored;
    bool timeout_cleared = false;  // a motor command ended a timeout
  };
  // Applies one received frame at time now_ns (never throws, any frame is safe).
  FrameResult handle_frame(const hw::CanFrame& frame, int64_t now_ns);

  struct StepResult {
    bool timeout_engaged = false;  // the timeout engaged during this step
  };
  // Advances the lags and the motor model by dt_s, ending at now_ns (the timeout is checked at
  // now_ns first).
  StepResult step(int64_t now_ns, double dt_s);

  // The STATUS, STATUS_4 and STATUS_5 frames due at now_ns (0 or 3; the schedule advances by one
  // period per call, and resynchronises after a gap of more than one period).
  int due_status(int64_t now_ns, hw::CanFrame out[kMaxStatusFrames]);
  // One STATUS frame with the present state (outside the schedule).
  bool status_now(hw::CanFrame* out);

  double erpm() const { return erpm_; }
  double servo() const { return servo_; }
  double speed_mps() const;
  double steering_angle_rad() const;
  double target_erpm() const { return target_erpm_; }
  double target_servo() const { return target_servo_; }
  double current_a() const { return current_a_; }
  DriveMode mode() const { return mode_; }
  bool timed_out() const { return timed_out_; }
  const VescEmulatorCounters& counters() const { return counters_; }
  const VescEmulatorConfig& config() const { return config_; }

  double speed_to_erpm(double speed_mps) const;
  double servo_to_angle(double servo) const;

 private:
  void apply_motor_command(DriveMode mode, double value, int64_t now_ns, FrameResult* result);

  VescEmulatorConfig config_;
  double erpm_per_mps_ = 0.0;  // |speed_to_erpm_gain|
  double erpm_ = 0.0;
  double servo_ = 0.0;
  double target_erpm_ = 0.0;  // kRpm, kDuty
  double target_servo_ = 0.0;
  double command_current_a_ = 0.0;  // kCurrent, kBrake
  double current_a_ = 0.0;          // estimated motor current (STATUS)
  double tachometer_ = 0.0;
  DriveMode mode_ = DriveMode::kReleased;
  bool timed_out_ = true;
  int64_t last_motor_command_ns_ = 0;
  int64_t status_period_ns_ = 0;
  int64_t next_status_ns_ = 0;
  VescEmulatorCounters counters_;
};

}  // namespace mpog::sim
