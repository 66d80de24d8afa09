// A VESC motor-controller client over a CanBus: speed (m/s) and steering angle (rad) in, SET_RPM
// and the servo position out, with the F1TENTH conversions (f1tenth_system vesc.yaml); STATUS,
// STATUS_4 and STATUS_5 frames back into speed, duty, current, temperatures and voltage, plus
// health (age of the last status, counters, bus state).
//
// Real-time path: the command methods and poll() return statuses and never throw; non-finite
// commands are rejected (counted, nothing sent); out-of-range ones are clamped (counted).
// Construction throws std::invalid_argument naming the bad configuration key and value.
//
// The client reads every frame the bus delivers in poll(): give it its own CanBus (or filters from
// feedback_filters()). Not thread-safe: use it from one thread.
#pragma once

#include <chrono>
#include <cstdint>
#include <vector>

#include "common/clock.h"
#include "common/vehicle.h"
#include "hw/can_bus.h"
#include "hw/vesc.h"

namespace mpog::hw {

struct VescClientConfig {
  uint8_t controller_id = 0;  // the VESC's CAN id (0..254; 255 is broadcast)
  uint8_t sender_id = 0;      // our id in the servo short buffer (no reply is requested)
  // erpm = speed_to_erpm_gain * speed_mps + speed_to_erpm_offset
  double speed_to_erpm_gain = vehicle::kSpeedToErpmGain;
  double speed_to_erpm_offset = vehicle::kSpeedToErpmOffset;
  // servo = steering_angle_to_servo_gain * angle_rad + steering_angle_to_servo_offset
  double steering_angle_to_servo_gain = vehicle::kSteeringAngleToServoGain;
  double steering_angle_to_servo_offset = vehicle::kSteeringAngleToServoOffset;
  double servo_min = 0.15;
  double servo_max = 0.85;
  double erpm_min = -23250.0;
  double erpm_max = 23250.0;
  double brake_current_max_a = 20.0;
  // Longest a command send() waits for room in the transmit queue.
  std::chrono::nanoseconds send_timeout{std::chrono::milliseconds(1)};
  // A STATUS older than this is stale (5 periods of the VESC's typical 50 Hz).
  std::chrono::nanoseconds status_timeout{std::chrono::milliseconds(100)};
};

// Throws std::invalid_argument naming the first bad key and its value.
void validate(const VescClientConfig& config);

// Filters that pass exactly this controller's STATUS, STATUS_4 and STATUS_5 frames.
std::vector<CanFilter> vesc_feedback_filters(uint8_t controller_id);

enum class CommandStatus : uint8_t {
  kSent,
  kRejected,    // non-finite (or negative brake current): nothing sent
  kBusTimeout,  // the transmit queue stayed full
  kBusError,    // the bus refused the frame / the system call failed
};
const char* to_string(CommandStatus status);

struct VescFeedback {
  bool has_status = false;
  double erpm = 0.0;
  double speed_mps = 0.0;  // from erpm through the inverse speed conversion
  double current_a = 0.0;  // motor current
  double duty = 0.0;
  int64_t status_time_ns = 0;  // clock time poll() received the last STATUS

  bool has_status_4 = false;
  vesc::Status4 status_4;
  int64_t status_4_time_ns = 0;

  bool has_status_5 = false;
  vesc::Status5 status_5;
  int64_t status_5_time_ns = 0;
};

struct VescClientCounters {
  uint64_t commands_sent = 0;
  uint64_t commands_rejected = 0;  // non-finite or invalid: nothing sent
  uint64_t commands_clamped = 0;   // sent, limited to the configured range
  uint64_t send_failures = 0;      // bus timeout or error
  uint64_t status_frames = 0;      // STATUS, STATUS_4, STATUS_5 decoded
  uint64_t malformed_frames = 0;   // ours, a status packet id, but undecodable (length, RTR, dlc)
  uint64_t ignored_frames = 0;     // not our feedback: other controllers, commands, standard ids
  uint64_t receive_errors = 0;     // receive() returned kError
};

struct VescHealth {
  bool status_received = false;
  int64_t status_age_ns = -1;  // -1 until the first STATUS
  bool status_fresh = false;   // a STATUS within config.status_timeout
  BusErrorState bus;
  VescClientCounters counters;
};

class VescClient {
 public:
  // `bus` and `clock` must outlive the client. Throws std::invalid_argument (validate(), null
  // pointers).
  VescClient(CanBus* bus, const VescClientConfig& config, const Clock* clock);

  // SET_RPM from a speed; clamped to [erpm_min, erpm_max].
  CommandStatus set_speed(double speed_mps);
  // The servo position from a steering angle; clamped to [servo_min, servo_max].
  CommandStatus set_steering_angle(double angle_rad);
  // SET_CURRENT_BRAKE, clamped to [0, brake_current_max_a]; negative is rejected.
  CommandStatus brake(double current_a);

  // Reads what the bus has (without waiting, at most `max_frames`), decodes this controller's
  // status frames. Returns the number of status frames applied.
  int poll(int max_frames = 256);

  const VescFeedback& feedback() const { return feedback_; }
  VescHealth health() const;
  const VescClientCounters& counters() const { return counters_; }
  const VescClientConfig& config() const { return config_; }

  // The conversions (clamped as the commands are); *clamped, if given, reports the limiting.
  double speed_to_erpm(double speed_mps, bool* clamped = nullptr) const;
  double steering_angle_to_servo(double angle_rad, bool* clamped = nullptr) const;
  double erpm_to_speed(double erpm) const;

 private:
  CommandStatus send(const CanFrame& frame);

  CanBus* bus_;
  VescClientConfig config_;
  const Clock* clock_;
  VescFeedback feedback_;
  VescClientCounters counters_;
};

}  // namespace mpog::hw
