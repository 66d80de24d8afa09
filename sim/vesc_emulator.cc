#include "sim/vesc_emulator.h"

#include <cmath>
#include <limits>

#include "common/check.h"

namespace mpog::sim {

namespace {

constexpr double kInt32Max = static_cast<double>(std::numeric_limits<int32_t>::max());
// VESC tachometer: 6 counts per electrical revolution (3 phases, both edges).
constexpr double kTachometerCountsPerErev = 6.0;

double clamp(double value, double lo, double hi) {
  return std::fmin(std::fmax(value, lo), hi);
}

// Moves `value` towards zero by `amount` >= 0 without crossing it.
double towards_zero(double value, double amount) {
  if (std::fabs(value) <= amount) return 0.0;
  return value > 0.0 ? value - amount : value + amount;
}

bool finite_positive(double v) {
  return std::isfinite(v) && v > 0.0;
}
bool finite_non_negative(double v) {
  return std::isfinite(v) && v >= 0.0;
}

}  // namespace

const char* to_string(TimeoutMode mode) {
  return mode == TimeoutMode::kBrake ? "brake" : "coast";
}

const char* to_string(FrameOutcome outcome) {
  switch (outcome) {
    case FrameOutcome::kApplied:
      return "applied";
    case FrameOutcome::kIgnored:
      return "ignored";
    case FrameOutcome::kMalformed:
      return "malformed";
    case FrameOutcome::kUnsupported:
      return "unsupported";
  }
  return "unknown";
}

const char* to_string(DriveMode mode) {
  switch (mode) {
    case DriveMode::kReleased:
      return "released";
    case DriveMode::kRpm:
      return "rpm";
    case DriveMode::kDuty:
      return "duty";
    case DriveMode::kCurrent:
      return "current";
    case DriveMode::kBrake:
      return "brake";
  }
  return "unknown";
}

void validate(const VescEmulatorConfig& c) {
  MPOG_THROW_UNLESS(
      c.controller_id != hw::vesc::kBroadcastId,
      "controller_id must be 0..254 (255 is broadcast), got " << static_cast<int>(c.controller_id));
  MPOG_THROW_UNLESS(std::isfinite(c.speed_to_erpm_gain) && c.speed_to_erpm_gain != 0.0,
                    "speed_to_erpm_gain must be finite and non-zero, got " << c.speed_to_erpm_gain);
  MPOG_THROW_UNLESS(std::isfinite(c.speed_to_erpm_offset),
                    "speed_to_erpm_offset must be finite, got " << c.speed_to_erpm_offset);
  MPOG_THROW_UNLESS(
      std::isfinite(c.steering_angle_to_servo_gain) && c.steering_angle_to_servo_gain != 0.0,
      "steering_angle_to_servo_gain must be finite and non-zero, got "
          << c.steering_angle_to_servo_gain);
  MPOG_THROW_UNLESS(
      std::isfinite(c.steering_angle_to_servo_offset),
      "steering_angle_to_servo_offset must be finite, got " << c.steering_angle_to_servo_offset);
  MPOG_THROW_UNLESS(std::isfinite(c.erpm_min) && std::fabs(c.erpm_min) <= kInt32Max,
                    "erpm_min must be a finite int32, got " << c.erpm_min);
  MPOG_THROW_UNLESS(std::isfinite(c.erpm_max) && std::fabs(c.erpm_max) <= kInt32Max,
                    "erpm_max must be a finite int32, got " << c.erpm_max);
  MPOG_THROW_UNLESS(c.erpm_min <= c.erpm_max,
                    "erpm_min (" << c.erpm_min << ") must be <= erpm_max (" << c.erpm_max << ")");
  MPOG_THROW_UNLESS(std::isfinite(c.servo_min) && c.servo_min >= 0.0 && c.servo_min <= 1.0,
                    "servo_min must be in [0, 1], got " << c.servo_min);
  MPOG_THROW_UNLESS(std::isfinite(c.servo_max) && c.servo_max >= 0.0 && c.servo_max <= 1.0,
                    "servo_max must be in [0, 1], got " << c.servo_max);
  MPOG_THROW_UNLESS(c.servo_min <= c.servo_max, "servo_min (" << c.servo_min
                                                              << ") must be <= servo_max ("
                                                              << c.servo_max << ")");
  MPOG_THROW_UNLESS(finite_positive(c.speed_time_constant_s),
                    "speed_time_constant_s must be > 0, got " << c.speed_time_constant_s);
  MPOG_THROW_UNLESS(finite_positive(c.servo_time_constant_s),
                    "servo_time_constant_s must be > 0, got " << c.servo_time_constant_s);
  MPOG_THROW_UNLESS(c.timeout.count() > 0,
                    "timeout must be > 0, got " << c.timeout.count() / 1000000.0 << " ms");
  MPOG_THROW_UNLESS(finite_non_negative(c.timeout_brake_current_a),
                    "timeout_brake_current_a must be >= 0, got " << c.timeout_brake_current_a);
  MPOG_THROW_UNLESS(finite_non_negative(c.coast_decel_mps2),
                    "coast_decel_mps2 must be >= 0, got " << c.coast_decel_mps2);
  MPOG_THROW_UNLESS(finite_positive(c.coast_time_constant_s),
                    "coast_time_constant_s must be > 0, got " << c.coast_time_constant_s);
  MPOG_THROW_UNLESS(finite_non_negative(c.brake_decel_mps2_per_a),
                    "brake_decel_mps2_per_a must be >= 0, got " << c.brake_decel_mps2_per_a);
  MPOG_THROW_UNLESS(finite_positive(c.current_accel_mps2_per_a),
                    "current_accel_mps2_per_a must be > 0, got " << c.current_accel_mps2_per_a);
  MPOG_THROW_UNLESS(finite_positive(c.erpm_at_full_duty),
                    "erpm_at_full_duty must be > 0, got " << c.erpm_at_full_duty);
  MPOG_THROW_UNLESS(finite_non_negative(c.status_rate_hz) && c.status_rate_hz <= 1000.0,
                    "status_rate_hz must be in [0, 1000] (0: off), got " << c.status_rate_hz);
  MPOG_THROW_UNLESS(std::isfinite(c.input_voltage_v),
                    "input_voltage_v must be finite, got " << c.input_voltage_v);
  MPOG_THROW_UNLESS(std::isfinite(c.temperature_c),
                    "temperature_c must be finite, got " << c.temperature_c);
}

VescEmulator::VescEmulator(const VescEmulatorConfig& config, double initial_speed_mps,
                           int64_t now_ns)
    : config_(config) {
  validate(config);
  MPOG_THROW_UNLESS(std::isfinite(initial_speed_mps),
                    "initial speed must be finite, got " << initial_speed_mps);
  erpm_per_mps_ = std::fabs(config.speed_to_erpm_gain);
  erpm_ = clamp(speed_to_erpm(initial_speed_mps), config.erpm_min, config.erpm_max);
  servo_ = clamp(config.steering_angle_to_servo_offset, config.servo_min, config.servo_max);
  target_servo_ = servo_;
  target_erpm_ = erpm_;
  // No command yet: what a timeout leaves, except that a rolling start (the simulation's cars
  // start moving) rolls released: the timeout's brake applies once a motor command has armed it.
  mode_ = config.timeout_mode == TimeoutMode::kBrake && config.timeout_brake_current_a > 0.0 &&
                  !(initial_speed_mps > 0.0)
              ? DriveMode::kBrake
              : DriveMode::kReleased;
  command_current_a_ = mode_ == DriveMode::kBrake ? config.timeout_brake_current_a : 0.0;
  last_motor_command_ns_ = now_ns;
  status_period_ns_ = config.status_rate_hz > 0.0
                          ? static_cast<int64_t>(std::llround(1e9 / config.status_rate_hz))
                          : 0;
  next_status_ns_ = now_ns;
}

double VescEmulator::speed_to_erpm(double speed_mps) const {
  return config_.speed_to_erpm_gain * speed_mps + config_.speed_to_erpm_offset;
}

double VescEmulator::speed_mps() const {
  return (erpm_ - config_.speed_to_erpm_offset) / config_.speed_to_erpm_gain;
}

double VescEmulator::servo_to_angle(double servo) const {
  return (servo - config_.steering_angle_to_servo_offset) / config_.steering_angle_to_servo_gain;
}

double VescEmulator::steering_angle_rad() const {
  return servo_to_angle(servo_);
}

void VescEmulator::apply_motor_command(DriveMode mode, double value, int64_t now_ns,
                                       FrameResult* result) {
  switch (mode) {
    case DriveMode::kRpm:
      target_erpm_ = clamp(value, config_.erpm_min, config_.erpm_max);
      break;
    case DriveMode::kDuty:
      target_erpm_ = clamp(clamp(value, -1.0, 1.0) * config_.erpm_at_full_duty, config_.erpm_min,
                           config_.erpm_max);
      break;
    case DriveMode::kCurrent:
      command_current_a_ = value;
      break;
    case DriveMode::kBrake:
      command_current_a_ = std::fabs(value);
      break;
    case DriveMode::kReleased:
      break;
  }
  mode_ = mode;
  last_motor_command_ns_ = now_ns;
  ++counters_.motor_commands;
  if (timed_out_) {
    timed_out_ = false;
    result->timeout_cleared = true;
  }
}

VescEmulator::FrameResult VescEmulator::handle_frame(const hw::CanFrame& frame, int64_t now_ns) {
  using hw::vesc::DecodeStatus;
  FrameResult r;
  const auto d = hw::vesc::decode_command(frame, config_.controller_id);
  switch (d.status) {
    case DecodeStatus::kOk:
      break;
    case DecodeStatus::kErrorFrame:
    case DecodeStatus::kNotExtended:
    case DecodeStatus::kOtherController:
    case DecodeStatus::kWrongPacket:  // a STATUS: another VESC's traffic
      r.outcome = FrameOutcome::kIgnored;
      ++counters_.ignored_frames;
      return r;
    case DecodeStatus::kRemoteFrame:
    case DecodeStatus::kBadDlc: {
      // The header check runs before the id check: only count frames that name us.
      const auto target = static_cast<uint8_t>(frame.id & 0xFF);
      if (target != config_.controller_id && target != hw::vesc::kBroadcastId) {
        r.outcome = FrameOutcome::kIgnored;
        ++counters_.ignored_frames;
      } else {
        r.outcome = FrameOutcome::kMalformed;
        ++counters_.malformed_frames;
      }
      return r;
    }
    case DecodeStatus::kWrongLength:
      r.outcome = FrameOutcome::kMalformed;
      ++counters_.malformed_frames;
      ++counters_.wrong_length;
      return r;
    case DecodeStatus::kUnknownPacket:
      r.outcome = FrameOutcome::kMalformed;
      ++counters_.malformed_frames;
      ++counters_.unknown_packet;
      return r;
    case DecodeStatus::kUnsupported:
      r.outcome = FrameOutcome::kUnsupported;
      ++counters_.unsupported_commands;
      return r;
  }
  const double value = d.value.value;
  r.outcome = FrameOutcome::kApplied;
  switch (d.value.kind) {
    case hw::vesc::CommandKind::kRpm:
      apply_motor_command(DriveMode::kRpm, value, now_ns, &r);
      break;
    case hw::vesc::CommandKind::kDuty:
      apply_motor_command(DriveMode::kDuty, value, now_ns, &r);
      break;
    case hw::vesc::CommandKind::kCurrent:
      apply_motor_command(DriveMode::kCurrent, value, now_ns, &r);
      break;
    case hw::vesc::CommandKind::kCurrentBrake:
      apply_motor_command(DriveMode::kBrake, value, now_ns, &r);
      break;
    case hw::vesc::CommandKind::kServoPos:
      target_servo_ = clamp(value, config_.servo_min, config_.servo_max);
      ++counters_.servo_commands;
      break;
    case hw::vesc::CommandKind::kPos:
    case hw::vesc::CommandKind::kCurrentRel:
      r.outcome = FrameOutcome::kUnsupported;
      ++counters_.unsupported_commands;
      break;
  }
  return r;
}

VescEmulator::StepResult VescEmulator::step(int64_t now_ns, double dt_s) {
  StepResult r;
  if (!timed_out_ && now_ns - last_motor_command_ns_ >= config_.timeout.count()) {
    timed_out_ = true;
    r.timeout_engaged = true;
    ++counters_.timeouts;
    if (config_.timeout_mode == TimeoutMode::kBrake && config_.timeout_brake_current_a > 0.0) {
      mode_ = DriveMode::kBrake;
      command_current_a_ = config_.timeout_brake_current_a;
    } else {
      mode_ = DriveMode::kReleased;
      command_current_a_ = 0.0;
    }
  }
  if (!(dt_s > 0.0) || !std::isfinite(dt_s)) return r;

  const double before = erpm_;
  const double coast_decay = std::exp(-dt_s / config_.coast_time_constant_s);
  const double coast_step = config_.coast_decel_mps2 * erpm_per_mps_ * dt_s;
  switch (mode_) {
    case DriveMode::kRpm:
    case DriveMode::kDuty:
      erpm_ += (target_erpm_ - erpm_) * (1.0 - std::exp(-dt_s / config_.speed_time_constant_s));
      break;
    case DriveMode::kCurrent: {
      // Torque against the coast drag; the sign of the current is the direction of the torque.
      erpm_ = towards_zero(erpm_ * coast_decay, coast_step);
      erpm_ += command_current_a_ * config_.current_accel_mps2_per_a * erpm_per_mps_ *
               (config_.speed_to_erpm_gain > 0.0 ? 1.0 : -1.0) * dt_s;
      break;
    }
    case DriveMode::kBrake:
      erpm_ = towards_zero(
          erpm_ * coast_decay,
          coast_step + command_current_a_ * config_.brake_decel_mps2_per_a * erpm_per_mps_ * dt_s);
      break;
    case DriveMode::kReleased:
      erpm_ = towards_zero(erpm_ * coast_decay, coast_step);
      break;
  }
  erpm_ = clamp(erpm_, config_.erpm_min, config_.erpm_max);
  servo_ += (target_servo_ - servo_) * (1.0 - std::exp(-dt_s / config_.servo_time_constant_s));

  // Motor current estimate for STATUS: what the speed change needed (negative while braking).
  const double accel_mps2 = (erpm_ - before) / (erpm_per_mps_ * dt_s);
  const double moving_sign = erpm_ > 0.0 ? 1.0 : (erpm_ < 0.0 ? -1.0 : 0.0);
  if (mode_ == DriveMode::kReleased) {
    current_a_ = 0.0;
  } else if (mode_ == DriveMode::kBrake) {
    current_a_ = moving_sign == 0.0 && before == 0.0 ? 0.0 : -command_current_a_;
  } else {
    current_a_ =
        accel_mps2 / config_.current_accel_mps2_per_a * (moving_sign == 0.0 ? 1.0 : moving_sign);
  }
  tachometer_ += 0.5 * (before + erpm_) / 60.0 * kTachometerCountsPerErev * dt_s;
  return r;
}

bool VescEmulator::status_now(hw::CanFrame* out) {
  hw::vesc::Status s;
  s.erpm = erpm_;
  s.current_a = current_a_;
  s.duty = clamp(erpm_ / config_.erpm_at_full_duty, -1.0, 1.0);
  if (!hw::vesc::encode_status(config_.controller_id, s, out)) return false;
  ++counters_.status_frames;
  return true;
}

int VescEmulator::due_status(int64_t now_ns, hw::CanFrame out[kMaxStatusFrames]) {
  if (status_period_ns_ == 0 || now_ns < next_status_ns_) return 0;
  next_status_ns_ += status_period_ns_;
  // After a stall of more than a period: one set now, the next a full period later (no burst).
  if (now_ns >= next_status_ns_) next_status_ns_ = now_ns + status_period_ns_;
  int n = 0;
  if (status_now(&out[n])) ++n;
  hw::vesc::Status4 s4;
  s4.temp_fet_c = config_.temperature_c;
  s4.temp_motor_c = config_.temperature_c;
  s4.current_in_a = current_a_ * std::fabs(clamp(erpm_ / config_.erpm_at_full_duty, -1.0, 1.0));
  s4.pid_pos_deg = 0.0;
  if (hw::vesc::encode_status_4(config_.controller_id, s4, &out[n])) {
    ++n;
    ++counters_.status_frames;
  }
  hw::vesc::Status5 s5;
  const double tach = std::fmod(tachometer_, 4294967296.0);
  s5.tachometer = static_cast<int32_t>(static_cast<int64_t>(tach));
  s5.input_voltage_v = config_.input_voltage_v;
  if (hw::vesc::encode_status_5(config_.controller_id, s5, &out[n])) {
    ++n;
    ++counters_.status_frames;
  }
  return n;
}

}  // namespace mpog::sim
