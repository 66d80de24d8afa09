#include "hw/vesc.h"

#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <limits>

namespace mpog::hw::vesc {

namespace {

// Round to the nearest integer and saturate to [lo, hi]; the caller has checked isfinite.
int64_t round_saturated(double value, int64_t lo, int64_t hi) {
  const double r = std::round(value);
  if (r <= static_cast<double>(lo)) return lo;
  if (r >= static_cast<double>(hi)) return hi;
  return static_cast<int64_t>(r);
}

int32_t to_int32(double value) {
  return static_cast<int32_t>(round_saturated(value, std::numeric_limits<int32_t>::min(),
                                              std::numeric_limits<int32_t>::max()));
}

int16_t to_int16(double value) {
  return static_cast<int16_t>(round_saturated(value, std::numeric_limits<int16_t>::min(),
                                              std::numeric_limits<int16_t>::max()));
}

void put_be32(int32_t value, uint8_t* p) {
  const auto v = static_cast<uint32_t>(value);
  p[0] = static_cast<uint8_t>(v >> 24);
  p[1] = static_cast<uint8_t>(v >> 16);
  p[2] = static_cast<uint8_t>(v >> 8);
  p[3] = static_cast<uint8_t>(v);
}

void put_be16(int16_t value, uint8_t* p) {
  const auto v = static_cast<uint16_t>(value);
  p[0] = static_cast<uint8_t>(v >> 8);
  p[1] = static_cast<uint8_t>(v);
}

int32_t get_be32(const uint8_t* p) {
  const uint32_t v = (static_cast<uint32_t>(p[0]) << 24) | (static_cast<uint32_t>(p[1]) << 16) |
                     (static_cast<uint32_t>(p[2]) << 8) | static_cast<uint32_t>(p[3]);
  return static_cast<int32_t>(v);
}

int16_t get_be16(const uint8_t* p) {
  return static_cast<int16_t>(static_cast<uint16_t>((p[0] << 8) | p[1]));
}

bool encode_int32_command(uint8_t controller_id, PacketId packet, double value, double scale,
                          CanFrame* out) {
  if (!std::isfinite(value)) return false;
  CanFrame frame;
  frame.id = make_id(controller_id, packet);
  frame.dlc = 4;
  put_be32(to_int32(value * scale), frame.data.data());
  *out = frame;
  return true;
}

struct Header {
  DecodeStatus status = DecodeStatus::kOk;
  uint32_t packet = 0;
  uint8_t controller = 0;
};

// The checks every VESC frame passes, in the order the reasons are reported.
Header check_header(const CanFrame& frame) {
  Header h;
  if (frame.error()) {
    h.status = DecodeStatus::kErrorFrame;
  } else if (!frame.extended()) {
    h.status = DecodeStatus::kNotExtended;
  } else if (frame.remote()) {
    h.status = DecodeStatus::kRemoteFrame;
  } else if (frame.dlc > kCanMaxDlc) {
    h.status = DecodeStatus::kBadDlc;
  }
  const uint32_t id = frame.id & kCanEffMask;
  h.packet = id >> 8;
  h.controller = static_cast<uint8_t>(id & 0xFF);
  return h;
}

// For status frames: sent by exactly `controller_id`, this packet, this length.
DecodeStatus check_status_frame(const CanFrame& frame, uint8_t controller_id, PacketId want,
                                uint8_t length) {
  const Header h = check_header(frame);
  if (h.status != DecodeStatus::kOk) return h.status;
  if (h.controller != controller_id) return DecodeStatus::kOtherController;
  if (!is_known_packet(h.packet)) return DecodeStatus::kUnknownPacket;
  if (h.packet != static_cast<uint32_t>(want)) return DecodeStatus::kWrongPacket;
  if (frame.dlc != length) return DecodeStatus::kWrongLength;
  return DecodeStatus::kOk;
}

constexpr uint8_t kStatusLength = 8;
constexpr uint8_t kCommandLength = 4;
constexpr uint8_t kServoLength = 5;

}  // namespace

const char* to_string(PacketId packet) {
  switch (packet) {
    case PacketId::kSetDuty:
      return "SET_DUTY";
    case PacketId::kSetCurrent:
      return "SET_CURRENT";
    case PacketId::kSetCurrentBrake:
      return "SET_CURRENT_BRAKE";
    case PacketId::kSetRpm:
      return "SET_RPM";
    case PacketId::kSetPos:
      return "SET_POS";
    case PacketId::kProcessShortBuffer:
      return "PROCESS_SHORT_BUFFER";
    case PacketId::kStatus:
      return "STATUS";
    case PacketId::kSetCurrentRel:
      return "SET_CURRENT_REL";
    case PacketId::kStatus4:
      return "STATUS_4";
    case PacketId::kStatus5:
      return "STATUS_5";
  }
  return "UNKNOWN";
}

bool is_known_packet(uint32_t value) {
  switch (value) {
    case 0:
    case 1:
    case 2:
    case 3:
    case 4:
    case 8:
    case 9:
    case 10:
    case 16:
    case 27:
      return true;
    default:
      return false;
  }
}

uint32_t make_id(uint8_t controller_id, PacketId packet) {
  return (static_cast<uint32_t>(controller_id) | (static_cast<uint32_t>(packet) << 8)) |
         kCanEffFlag;
}

bool encode_set_duty(uint8_t controller_id, double duty, CanFrame* out) {
  return encode_int32_command(controller_id, PacketId::kSetDuty, duty, kDutyScale, out);
}
bool encode_set_current(uint8_t controller_id, double current_a, CanFrame* out) {
  return encode_int32_command(controller_id, PacketId::kSetCurrent, current_a, kCurrentScale, out);
}
bool encode_set_current_brake(uint8_t controller_id, double current_a, CanFrame* out) {
  return encode_int32_command(controller_id, PacketId::kSetCurrentBrake, current_a, kCurrentScale,
                              out);
}
bool encode_set_rpm(uint8_t controller_id, double erpm, CanFrame* out) {
  return encode_int32_command(controller_id, PacketId::kSetRpm, erpm, kRpmScale, out);
}
bool encode_set_pos(uint8_t controller_id, double position_deg, CanFrame* out) {
  return encode_int32_command(controller_id, PacketId::kSetPos, position_deg, kPosScale, out);
}
bool encode_set_current_rel(uint8_t controller_id, double fraction, CanFrame* out) {
  return encode_int32_command(controller_id, PacketId::kSetCurrentRel, fraction, kCurrentRelScale,
                              out);
}

bool encode_set_servo_pos(uint8_t controller_id, double position, uint8_t sender_id,
                          CanFrame* out) {
  if (!std::isfinite(position)) return false;
  const double clamped = std::fmin(std::fmax(position, 0.0), 1.0);
  CanFrame frame;
  frame.id = make_id(controller_id, PacketId::kProcessShortBuffer);
  frame.dlc = kServoLength;
  frame.data[0] = sender_id;
  frame.data[1] = kShortBufferProcessNoReply;
  frame.data[2] = kCommSetServoPos;
  put_be16(to_int16(clamped * kServoScale), frame.data.data() + 3);
  *out = frame;
  return true;
}

bool encode_status(uint8_t controller_id, const Status& status, CanFrame* out) {
  if (!std::isfinite(status.erpm) || !std::isfinite(status.current_a) ||
      !std::isfinite(status.duty)) {
    return false;
  }
  CanFrame frame;
  frame.id = make_id(controller_id, PacketId::kStatus);
  frame.dlc = kStatusLength;
  put_be32(to_int32(status.erpm), frame.data.data());
  put_be16(to_int16(status.current_a * 10.0), frame.data.data() + 4);
  put_be16(to_int16(status.duty * 1000.0), frame.data.data() + 6);
  *out = frame;
  return true;
}

bool encode_status_4(uint8_t controller_id, const Status4& status, CanFrame* out) {
  if (!std::isfinite(status.temp_fet_c) || !std::isfinite(status.temp_motor_c) ||
      !std::isfinite(status.current_in_a) || !std::isfinite(status.pid_pos_deg)) {
    return false;
  }
  CanFrame frame;
  frame.id = make_id(controller_id, PacketId::kStatus4);
  frame.dlc = kStatusLength;
  put_be16(to_int16(status.temp_fet_c * 10.0), frame.data.data());
  put_be16(to_int16(status.temp_motor_c * 10.0), frame.data.data() + 2);
  put_be16(to_int16(status.current_in_a * 10.0), frame.data.data() + 4);
  put_be16(to_int16(status.pid_pos_deg * 50.0), frame.data.data() + 6);
  *out = frame;
  return true;
}

bool encode_status_5(uint8_t controller_id, const Status5& status, CanFrame* out) {
  if (!std::isfinite(status.input_voltage_v)) return false;
  CanFrame frame;
  frame.id = make_id(controller_id, PacketId::kStatus5);
  frame.dlc = kStatusLength;
  put_be32(status.tachometer, frame.data.data());
  put_be16(to_int16(status.input_voltage_v * 10.0), frame.data.data() + 4);
  // data[6..7] reserved, zero (as the firmware sends them).
  *out = frame;
  return true;
}

const char* to_string(DecodeStatus status) {
  switch (status) {
    case DecodeStatus::kOk:
      return "ok";
    case DecodeStatus::kErrorFrame:
      return "error frame";
    case DecodeStatus::kNotExtended:
      return "standard id";
    case DecodeStatus::kRemoteFrame:
      return "remote frame";
    case DecodeStatus::kBadDlc:
      return "dlc > 8";
    case DecodeStatus::kOtherController:
      return "other controller";
    case DecodeStatus::kUnknownPacket:
      return "unknown packet";
    case DecodeStatus::kWrongPacket:
      return "wrong packet";
    case DecodeStatus::kWrongLength:
      return "wrong length";
    case DecodeStatus::kUnsupported:
      return "unsupported";
  }
  return "unknown";
}

Decoded<Status> decode_status(const CanFrame& frame, uint8_t controller_id) {
  Decoded<Status> d;
  d.status = check_status_frame(frame, controller_id, PacketId::kStatus, kStatusLength);
  if (!d.ok()) return d;
  const uint8_t* p = frame.data.data();
  d.value.erpm = get_be32(p);
  d.value.current_a = get_be16(p + 4) / 10.0;
  d.value.duty = get_be16(p + 6) / 1000.0;
  return d;
}

Decoded<Status4> decode_status_4(const CanFrame& frame, uint8_t controller_id) {
  Decoded<Status4> d;
  d.status = check_status_frame(frame, controller_id, PacketId::kStatus4, kStatusLength);
  if (!d.ok()) return d;
  const uint8_t* p = frame.data.data();
  d.value.temp_fet_c = get_be16(p) / 10.0;
  d.value.temp_motor_c = get_be16(p + 2) / 10.0;
  d.value.current_in_a = get_be16(p + 4) / 10.0;
  d.value.pid_pos_deg = get_be16(p + 6) / 50.0;
  return d;
}

Decoded<Status5> decode_status_5(const CanFrame& frame, uint8_t controller_id) {
  Decoded<Status5> d;
  d.status = check_status_frame(frame, controller_id, PacketId::kStatus5, kStatusLength);
  if (!d.ok()) return d;
  const uint8_t* p = frame.data.data();
  d.value.tachometer = get_be32(p);
  d.value.input_voltage_v = get_be16(p + 4) / 10.0;
  return d;
}

Decoded<Feedback> decode_feedback(const CanFrame& frame, uint8_t controller_id) {
  Decoded<Feedback> d;
  const Header h = check_header(frame);
  if (h.status != DecodeStatus::kOk) {
    d.status = h.status;
    return d;
  }
  switch (h.packet) {
    case static_cast<uint32_t>(PacketId::kStatus): {
      const auto s = decode_status(frame, controller_id);
      d.status = s.status;
      d.value.packet = PacketId::kStatus;
      d.value.status = s.value;
      return d;
    }
    case static_cast<uint32_t>(PacketId::kStatus4): {
      const auto s = decode_status_4(frame, controller_id);
      d.status = s.status;
      d.value.packet = PacketId::kStatus4;
      d.value.status_4 = s.value;
      return d;
    }
    case static_cast<uint32_t>(PacketId::kStatus5): {
      const auto s = decode_status_5(frame, controller_id);
      d.status = s.status;
      d.value.packet = PacketId::kStatus5;
      d.value.status_5 = s.value;
      return d;
    }
    default:
      if (h.controller != controller_id) {
        d.status = DecodeStatus::kOtherController;
      } else {
        d.status =
            is_known_packet(h.packet) ? DecodeStatus::kWrongPacket : DecodeStatus::kUnknownPacket;
      }
      return d;
  }
}

const char* to_string(CommandKind kind) {
  switch (kind) {
    case CommandKind::kDuty:
      return "SET_DUTY";
    case CommandKind::kCurrent:
      return "SET_CURRENT";
    case CommandKind::kCurrentBrake:
      return "SET_CURRENT_BRAKE";
    case CommandKind::kRpm:
      return "SET_RPM";
    case CommandKind::kPos:
      return "SET_POS";
    case CommandKind::kCurrentRel:
      return "SET_CURRENT_REL";
    case CommandKind::kServoPos:
      return "SET_SERVO_POS";
  }
  return "UNKNOWN";
}

Decoded<Command> decode_command(const CanFrame& frame, uint8_t controller_id) {
  Decoded<Command> d;
  const Header h = check_header(frame);
  if (h.status != DecodeStatus::kOk) {
    d.status = h.status;
    return d;
  }
  if (h.controller != controller_id && h.controller != kBroadcastId) {
    d.status = DecodeStatus::kOtherController;
    return d;
  }
  if (!is_known_packet(h.packet)) {
    d.status = DecodeStatus::kUnknownPacket;
    return d;
  }
  d.value.target_id = h.controller;
  const auto packet = static_cast<PacketId>(h.packet);
  double scale = 1.0;
  switch (packet) {
    case PacketId::kSetDuty:
      d.value.kind = CommandKind::kDuty;
      scale = kDutyScale;
      break;
    case PacketId::kSetCurrent:
      d.value.kind = CommandKind::kCurrent;
      scale = kCurrentScale;
      break;
    case PacketId::kSetCurrentBrake:
      d.value.kind = CommandKind::kCurrentBrake;
      scale = kCurrentScale;
      break;
    case PacketId::kSetRpm:
      d.value.kind = CommandKind::kRpm;
      scale = kRpmScale;
      break;
    case PacketId::kSetPos:
      d.value.kind = CommandKind::kPos;
      scale = kPosScale;
      break;
    case PacketId::kSetCurrentRel:
      d.value.kind = CommandKind::kCurrentRel;
      scale = kCurrentRelScale;
      break;
    case PacketId::kProcessShortBuffer: {
      if (frame.dlc != kServoLength) {
        d.status = DecodeStatus::kWrongLength;
        return d;
      }
      const uint8_t mode = frame.data[1];
      if ((mode != kShortBufferProcessAndReply && mode != kShortBufferProcessNoReply) ||
          frame.data[2] != kCommSetServoPos) {
        d.status = DecodeStatus::kUnsupported;
        return d;
      }
      d.value.kind = CommandKind::kServoPos;
      d.value.sender_id = frame.data[0];
      d.value.value = get_be16(frame.data.data() + 3) / kServoScale;
      return d;
    }
    case PacketId::kStatus:
    case PacketId::kStatus4:
    case PacketId::kStatus5:
      d.status = DecodeStatus::kWrongPacket;
      return d;
  }
  if (frame.dlc != kCommandLength) {
    d.status = DecodeStatus::kWrongLength;
    return d;
  }
  d.value.value = get_be32(frame.data.data()) / scale;
  return d;
}

std::string describe(const CanFrame& frame) {
  const Header h = check_header(frame);
  if (h.status == DecodeStatus::kErrorFrame || h.status == DecodeStatus::kNotExtended) return "";
  char buf[160];
  const unsigned id = h.controller;
  if (!is_known_packet(h.packet)) {
    std::snprintf(buf, sizeof(buf), "VESC packet=%u id=%u (unknown)",
                  static_cast<unsigned>(h.packet & 0x1FFFFF), id);
    return buf;
  }
  const auto packet = static_cast<PacketId>(h.packet);
  const char* name = to_string(packet);
  if (h.status != DecodeStatus::kOk) {
    std::snprintf(buf, sizeof(buf), "%s id=%u malformed (%s)", name, id, to_string(h.status));
    return buf;
  }
  switch (packet) {
    case PacketId::kStatus: {
      const auto s = decode_status(frame, h.controller);
      if (!s.ok()) break;
      std::snprintf(buf, sizeof(buf), "STATUS id=%u erpm=%.0f current=%.1f A duty=%.3f", id,
                    s.value.erpm, s.value.current_a, s.value.duty);
      return buf;
    }
    case PacketId::kStatus4: {
      const auto s = decode_status_4(frame, h.controller);
      if (!s.ok()) break;
      std::snprintf(buf, sizeof(buf),
                    "STATUS_4 id=%u temp_fet=%.1f C temp_motor=%.1f C current_in=%.1f A "
                    "pid_pos=%.2f deg",
                    id, s.value.temp_fet_c, s.value.temp_motor_c, s.value.current_in_a,
                    s.value.pid_pos_deg);
      return buf;
    }
    case PacketId::kStatus5: {
      const auto s = decode_status_5(frame, h.controller);
      if (!s.ok()) break;
      std::snprintf(buf, sizeof(buf), "STATUS_5 id=%u tachometer=%" PRId32 " v_in=%.1f V", id,
                    s.value.tachometer, s.value.input_voltage_v);
      return buf;
    }
    default: {
      const auto c = decode_command(frame, h.controller);
      if (!c.ok()) break;
      const Command& cmd = c.value;
      switch (cmd.kind) {
        case CommandKind::kDuty:
          std::snprintf(buf, sizeof(buf), "SET_DUTY id=%u duty=%.5f", id, cmd.value);
          return buf;
        case CommandKind::kCurrent:
        case CommandKind::kCurrentBrake:
          std::snprintf(buf, sizeof(buf), "%s id=%u current=%.3f A", name, id, cmd.value);
          return buf;
        case CommandKind::kRpm:
          std::snprintf(buf, sizeof(buf), "SET_RPM id=%u erpm=%.0f", id, cmd.value);
          return buf;
        case CommandKind::kPos:
          std::snprintf(buf, sizeof(buf), "SET_POS id=%u pos=%.6f deg", id, cmd.value);
          return buf;
        case CommandKind::kCurrentRel:
          std::snprintf(buf, sizeof(buf), "SET_CURRENT_REL id=%u fraction=%.5f", id, cmd.value);
          return buf;
        case CommandKind::kServoPos:
          std::snprintf(buf, sizeof(buf), "SET_SERVO_POS id=%u pos=%.3f sender=%u", id, cmd.value,
                        static_cast<unsigned>(cmd.sender_id));
          return buf;
      }
      break;
    }
  }
  // Known packet, well-formed header, but the payload did not decode.
  DecodeStatus why = DecodeStatus::kWrongLength;
  if (packet == PacketId::kProcessShortBuffer && frame.dlc == kServoLength) {
    why = DecodeStatus::kUnsupported;
  }
  std::snprintf(buf, sizeof(buf), "%s id=%u malformed (%s)", name, id, to_string(why));
  return buf;
}

}  // namespace mpog::hw::vesc
