// The VESC CAN protocol (vedderb/bldc: documentation/comm_can.md, datatypes.h, comm/comm_can.c) as
// pure functions: commands and status packets to and from CanFrame. No I/O, no allocation (except
// describe(), for tools), never throws, safe on arbitrary frames.
//
// Frames are 29-bit extended: id = controller_id | (packet_id << 8). Command payloads are a
// big-endian int32 of value x scale (SET_CURRENT: amps x 1000; 51 A to controller 23 is
// id 0x0117, data 00 00 C7 38). The steering servo has no CAN packet of its own: COMM_SET_SERVO_POS
// (12) goes inside CAN_PACKET_PROCESS_SHORT_BUFFER (8) as [sender_id, 2 = process without reply,
// 12, pos_hi, pos_lo], pos = round(position x 1000), position in 0..1.
#pragma once

#include <cstdint>
#include <string>

#include "hw/can_frame.h"

namespace mpog::hw::vesc {

enum class PacketId : uint8_t {
  kSetDuty = 0,
  kSetCurrent = 1,
  kSetCurrentBrake = 2,
  kSetRpm = 3,
  kSetPos = 4,
  kProcessShortBuffer = 8,
  kStatus = 9,
  kSetCurrentRel = 10,
  kStatus4 = 16,
  kStatus5 = 27,
};
const char* to_string(PacketId packet);
// Whether `value` is one of the packets above.
bool is_known_packet(uint32_t value);

inline constexpr uint8_t kBroadcastId = 255;  // commands to 255 reach every VESC
inline constexpr uint8_t kCommSetServoPos = 12;
// Mode byte of a PROCESS_SHORT_BUFFER frame.
inline constexpr uint8_t kShortBufferProcessAndReply = 0;
inline constexpr uint8_t kShortBufferSendToHost = 1;
inline constexpr uint8_t kShortBufferProcessNoReply = 2;

// Scales of the payloads (value x scale is sent).
inline constexpr double kDutyScale = 1e5;
inline constexpr double kCurrentScale = 1e3;
inline constexpr double kRpmScale = 1.0;
inline constexpr double kPosScale = 1e6;
inline constexpr double kCurrentRelScale = 1e5;
inline constexpr double kServoScale = 1e3;

// The extended id (with kCanEffFlag) of `packet` for `controller_id`.
uint32_t make_id(uint8_t controller_id, PacketId packet);

// Commands. Each returns false, and leaves `out` untouched, for a non-finite value; finite values
// out of the int32 range saturate.
bool encode_set_duty(uint8_t controller_id, double duty, CanFrame* out);
bool encode_set_current(uint8_t controller_id, double current_a, CanFrame* out);
bool encode_set_current_brake(uint8_t controller_id, double current_a, CanFrame* out);
bool encode_set_rpm(uint8_t controller_id, double erpm, CanFrame* out);
bool encode_set_pos(uint8_t controller_id, double position_deg, CanFrame* out);
bool encode_set_current_rel(uint8_t controller_id, double fraction, CanFrame* out);
// The servo position, clamped to 0..1, sent with mode 2 (process, no reply).
bool encode_set_servo_pos(uint8_t controller_id, double position, uint8_t sender_id, CanFrame* out);

// Status packets the VESC sends (and the mock plant emulates).
struct Status {  // STATUS (9): ERPM int32, current int16 /10, duty int16 /1000
  double erpm = 0.0;
  double current_a = 0.0;
  double duty = 0.0;
};
struct Status4 {  // STATUS_4 (16): int16 each: temperatures /10, input current /10, PID pos /50
  double temp_fet_c = 0.0;
  double temp_motor_c = 0.0;
  double current_in_a = 0.0;
  double pid_pos_deg = 0.0;
};
struct Status5 {  // STATUS_5 (27): tachometer int32, input voltage int16 /10, 2 reserved bytes
  int32_t tachometer = 0;
  double input_voltage_v = 0.0;
};
bool encode_status(uint8_t controller_id, const Status& status, CanFrame* out);
bool encode_status_4(uint8_t controller_id, const Status4& status, CanFrame* out);
bool encode_status_5(uint8_t controller_id, const Status5& status, CanFrame* out);

// Why a frame was not decoded. The caller counts these; none is an exception.
enum class DecodeStatus : uint8_t {
  kOk,
  kErrorFrame,       // a CAN error frame
  kNotExtended,      // a standard (11-bit) id: not VESC traffic
  kRemoteFrame,      // RTR
  kBadDlc,           // dlc > 8
  kOtherController,  // addressed to / sent by another controller id
  kUnknownPacket,    // packet id not in PacketId
  kWrongPacket,      // a known packet, but not one this decoder handles
  kWrongLength,      // dlc does not match the packet
  kUnsupported,      // PROCESS_SHORT_BUFFER that is not a servo command we understand
};
const char* to_string(DecodeStatus status);

template <class T>
struct Decoded {
  DecodeStatus status = DecodeStatus::kOk;
  T value{};
  bool ok() const { return status == DecodeStatus::kOk; }
};

// Status decoders: only frames sent by `controller_id`.
Decoded<Status> decode_status(const CanFrame& frame, uint8_t controller_id);
Decoded<Status4> decode_status_4(const CanFrame& frame, uint8_t controller_id);
Decoded<Status5> decode_status_5(const CanFrame& frame, uint8_t controller_id);

// Any of the three status packets.
struct Feedback {
  PacketId packet = PacketId::kStatus;  // which of the members below is set
  Status status;
  Status4 status_4;
  Status5 status_5;
};
Decoded<Feedback> decode_feedback(const CanFrame& frame, uint8_t controller_id);

// Commands as the VESC (and the mock plant) parses them: frames to `controller_id` or to
// kBroadcastId, as the firmware accepts. The servo command is a PROCESS_SHORT_BUFFER in mode 0 or 2
// carrying COMM_SET_SERVO_POS; its value is the position (not clamped: a peer may send anything).
enum class CommandKind : uint8_t {
  kDuty,
  kCurrent,
  kCurrentBrake,
  kRpm,
  kPos,
  kCurrentRel,
  kServoPos,
};
const char* to_string(CommandKind kind);

struct Command {
  CommandKind kind = CommandKind::kDuty;
  double value = 0.0;     // duty, A, A, ERPM, degrees, fraction, or servo position
  uint8_t target_id = 0;  // controller_id or kBroadcastId
  uint8_t sender_id = 0;  // servo only: the sender byte of the short buffer
};
Decoded<Command> decode_command(const CanFrame& frame, uint8_t controller_id);

// One line for a human (mpog-can dump --decode-vesc), e.g. "SET_CURRENT id=23 current=51.000 A";
// "STATUS id=23 malformed (wrong length)"; empty for a frame that is not VESC traffic.
std::string describe(const CanFrame& frame);

}  // namespace mpog::hw::vesc
