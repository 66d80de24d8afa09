#include "hw/vesc_client.h"

#include <cmath>
#include <limits>

#include "common/check.h"

namespace mpog::hw {

namespace {
constexpr double kInt32Max = static_cast<double>(std::numeric_limits<int32_t>::max());

double clamp_to(double value, double lo, double hi, bool* clamped) {
  const double out = std::fmin(std::fmax(value, lo), hi);
  if (clamped != nullptr) *clamped = out != value;
  return out;
}
}  // namespace

void validate(const VescClientConfig& c) {
  MPOG_THROW_UNLESS(
      c.controller_id != vesc::kBroadcastId,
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
  MPOG_THROW_UNLESS(std::isfinite(c.servo_min) && c.servo_min >= 0.0 && c.servo_min <= 1.0,
                    "servo_min must be in [0, 1], got " << c.servo_min);
  MPOG_THROW_UNLESS(std::isfinite(c.servo_max) && c.servo_max >= 0.0 && c.servo_max <= 1.0,
                    "servo_max must be in [0, 1], got " << c.servo_max);
  MPOG_THROW_UNLESS(c.servo_min <= c.servo_max, "servo_min (" << c.servo_min
                                                              << ") must be <= servo_max ("
                                                              << c.servo_max << ")");
  MPOG_THROW_UNLESS(std::isfinite(c.erpm_min) && std::fabs(c.erpm_min) <= kInt32Max,
                    "erpm_min must be a finite int32, got " << c.erpm_min);
  MPOG_THROW_UNLESS(std::isfinite(c.erpm_max) && std::fabs(c.erpm_max) <= kInt32Max,
                    "erpm_max must be a finite int32, got " << c.erpm_max);
  MPOG_THROW_UNLESS(c.erpm_min <= c.erpm_max,
                    "erpm_min (" << c.erpm_min << ") must be <= erpm_max (" << c.erpm_max << ")");
  MPOG_THROW_UNLESS(std::isfinite(c.brake_current_max_a) && c.brake_current_max_a >= 0.0,
                    "brake_current_max_a must be finite and >= 0, got " << c.brake_current_max_a);
  MPOG_THROW_UNLESS(c.send_timeout.count() >= 0,
                    "send_timeout must be >= 0, got " << c.send_timeout.count() << " ns");
  MPOG_THROW_UNLESS(c.status_timeout.count() > 0,
                    "status_timeout must be > 0, got " << c.status_timeout.count() << " ns");
}

std::vector<CanFilter> vesc_feedback_filters(uint8_t controller_id) {
  return {extended_id_filter(vesc::make_id(controller_id, vesc::PacketId::kStatus)),
          extended_id_filter(vesc::make_id(controller_id, vesc::PacketId::kStatus4)),
          extended_id_filter(vesc::make_id(controller_id, vesc::PacketId::kStatus5))};
}

const char* to_string(CommandStatus status) {
  switch (status) {
    case CommandStatus::kSent:
      return "sent";
    case CommandStatus::kRejected:
      return "rejected";
    case CommandStatus::kBusTimeout:
      return "bus timeout";
    case CommandStatus::kBusError:
      return "bus error";
  }
  return "unknown";
}

VescClient::VescClient(CanBus* bus, const VescClientConfig& config, const Clock* clock)
    : bus_(bus), config_(config), clock_(clock) {
  MPOG_THROW_UNLESS(bus != nullptr, "VescClient needs a CAN bus, got null");
  MPOG_THROW_UNLESS(clock != nullptr, "VescClient needs a clock, got null");
  validate(config);
}

double VescClient::speed_to_erpm(double speed_mps, bool* clamped) const {
  return clamp_to(config_.speed_to_erpm_gain * speed_mps + config_.speed_to_erpm_offset,
                  config_.erpm_min, config_.erpm_max, clamped);
}

double VescClient::steering_angle_to_servo(double angle_rad, bool* clamped) const {
  return clamp_to(
      config_.steering_angle_to_servo_gain * angle_rad + config_.steering_angle_to_servo_offset,
      config_.servo_min, config_.servo_max, clamped);
}

double VescClient::erpm_to_speed(double erpm) const {
  return (erpm - config_.speed_to_erpm_offset) / config_.speed_to_erpm_gain;
}

CommandStatus VescClient::send(const CanFrame& frame) {
  switch (bus_->send(frame, config_.send_timeout)) {
    case CanStatus::kOk:
      ++counters_.commands_sent;
      return CommandStatus::kSent;
    case CanStatus::kTimeout:
      ++counters_.send_failures;
      return CommandStatus::kBusTimeout;
    case CanStatus::kError:
      break;
  }
  ++counters_.send_failures;
  return CommandStatus::kBusError;
}

CommandStatus VescClient::set_speed(double speed_mps) {
  bool clamped = false;
  const double erpm = speed_to_erpm(speed_mps, &clamped);
  CanFrame frame;
  if (!std::isfinite(speed_mps) || !vesc::encode_set_rpm(config_.controller_id, erpm, &frame)) {
    ++counters_.commands_rejected;
    return CommandStatus::kRejected;
  }
  if (clamped) ++counters_.commands_clamped;
  return send(frame);
}

CommandStatus VescClient::set_steering_angle(double angle_rad) {
  bool clamped = false;
  const double servo = steering_angle_to_servo(angle_rad, &clamped);
  CanFrame frame;
  if (!std::isfinite(angle_rad) ||
      !vesc::encode_set_servo_pos(config_.controller_id, servo, config_.sender_id, &frame)) {
    ++counters_.commands_rejected;
    return CommandStatus::kRejected;
  }
  if (clamped) ++counters_.commands_clamped;
  return send(frame);
}

CommandStatus VescClient::brake(double current_a) {
  if (!std::isfinite(current_a) || current_a < 0.0) {
    ++counters_.commands_rejected;
    return CommandStatus::kRejected;
  }
  bool clamped = false;
  const double limited = clamp_to(current_a, 0.0, config_.brake_current_max_a, &clamped);
  CanFrame frame;
  if (!vesc::encode_set_current_brake(config_.controller_id, limited, &frame)) {
    ++counters_.commands_rejected;
    return CommandStatus::kRejected;
  }
  if (clamped) ++counters_.commands_clamped;
  return send(frame);
}

int VescClient::poll(int max_frames) {
  int applied = 0;
  for (int i = 0; i < max_frames; ++i) {
    CanFrame frame;
    const CanStatus status = bus_->receive(&frame, CanBus::kNoWait);
    if (status == CanStatus::kTimeout) break;
    if (status == CanStatus::kError) {
      ++counters_.receive_errors;
      break;
    }
    const auto decoded = vesc::decode_feedback(frame, config_.controller_id);
    if (!decoded.ok()) {
      const uint32_t packet = (frame.id & kCanEffMask) >> 8;
      const bool ours = frame.extended() && !frame.error() &&
                        (frame.id & 0xFF) == config_.controller_id &&
                        (packet == static_cast<uint32_t>(vesc::PacketId::kStatus) ||
                         packet == static_cast<uint32_t>(vesc::PacketId::kStatus4) ||
                         packet == static_cast<uint32_t>(vesc::PacketId::kStatus5));
      if (ours) {
        ++counters_.malformed_frames;
      } else {
        ++counters_.ignored_frames;
      }
      continue;
    }
    const int64_t now = clock_->now_ns();
    ++counters_.status_frames;
    ++applied;
    switch (decoded.value.packet) {
      case vesc::PacketId::kStatus:
        feedback_.has_status = true;
        feedback_.erpm = decoded.value.status.erpm;
        feedback_.speed_mps = erpm_to_speed(decoded.value.status.erpm);
        feedback_.current_a = decoded.value.status.current_a;
        feedback_.duty = decoded.value.status.duty;
        feedback_.status_time_ns = now;
        break;
      case vesc::PacketId::kStatus4:
        feedback_.has_status_4 = true;
        feedback_.status_4 = decoded.value.status_4;
        feedback_.status_4_time_ns = now;
        break;
      case vesc::PacketId::kStatus5:
        feedback_.has_status_5 = true;
        feedback_.status_5 = decoded.value.status_5;
        feedback_.status_5_time_ns = now;
        break;
      default:
        break;
    }
  }
  return applied;
}

VescHealth VescClient::health() const {
  VescHealth h;
  h.status_received = feedback_.has_status;
  if (feedback_.has_status) {
    h.status_age_ns = clock_->now_ns() - feedback_.status_time_ns;
    h.status_fresh = h.status_age_ns <= config_.status_timeout.count();
  }
  h.bus = bus_->bus_state();
  h.counters = counters_;
  return h;
}

}  // namespace mpog::hw
