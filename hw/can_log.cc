#include "hw/can_log.h"

#include <cctype>
#include <cinttypes>
#include <cstdio>
#include <cstdlib>

namespace mpog::hw {

bool is_hex(const std::string& s) {
  if (s.empty()) return false;
  for (const char c : s) {
    if (!std::isxdigit(static_cast<unsigned char>(c))) return false;
  }
  return true;
}

uint32_t hex_value(const std::string& s) {
  return static_cast<uint32_t>(std::strtoul(s.c_str(), nullptr, 16));
}

namespace {

int hex_digit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

}  // namespace

// cansend's ID#DATA.
CanFrame parse_frame_text(const std::string& text) {
  auto bad = [&text](const std::string& why) {
    return CanTextError("malformed frame '" + text + "': " + why +
                        " (expected ID#DATA: 123#11.22, 00000317#0000C738, 123#R)");
  };
  const std::size_t hash = text.find('#');
  if (hash == std::string::npos) throw bad("missing '#'");
  const std::string id_text = text.substr(0, hash);
  std::string rest = text.substr(hash + 1);
  if (!is_hex(id_text)) throw bad("the id '" + id_text + "' is not hex");
  CanFrame frame;
  if (id_text.size() == 3) {
    const uint32_t id = hex_value(id_text);
    if (id > kCanSffMask) throw bad("a standard id is at most 7FF");
    frame.id = id;
  } else if (id_text.size() == 8) {
    const uint32_t id = hex_value(id_text);
    if ((id & kCanErrFlag) != 0) {
      // As cansend: an 8-digit id with the error flag is an error frame.
      if ((id & ~(kCanErrFlag | kCanErrMask)) != 0) {
        throw bad("an error frame id has only the error flag and classes");
      }
      frame.id = id;
    } else {
      if (id > kCanEffMask) throw bad("an extended id is at most 1FFFFFFF");
      frame.id = id | kCanEffFlag;
    }
  } else {
    throw bad("the id must have 3 hex digits (standard) or 8 (extended), got " +
              std::to_string(id_text.size()));
  }
  if (!rest.empty() && rest[0] == '#') throw bad("CAN FD frames (##) are not supported");
  if (!rest.empty() && (rest[0] == 'R' || rest[0] == 'r')) {
    if ((frame.id & kCanErrFlag) != 0) throw bad("an error frame cannot be remote");
    frame.id |= kCanRtrFlag;
    if (rest.size() == 1) return frame;
    if (rest.size() == 2 && rest[1] >= '0' && rest[1] <= '8') {
      frame.dlc = static_cast<uint8_t>(rest[1] - '0');
      return frame;
    }
    throw bad("a remote frame is ID#R or ID#R0..8");
  }
  std::size_t i = 0;
  while (i < rest.size()) {
    if (rest[i] == '.') {
      ++i;
      continue;
    }
    if (i + 1 >= rest.size() || hex_digit(rest[i]) < 0 || hex_digit(rest[i + 1]) < 0) {
      throw bad("data must be pairs of hex digits, optionally dot-separated");
    }
    if (frame.dlc == kCanMaxDlc) throw bad("more than 8 data bytes");
    frame.data[frame.dlc++] =
        static_cast<uint8_t>(hex_digit(rest[i]) * 16 + hex_digit(rest[i + 1]));
    i += 2;
  }
  return frame;
}

std::string format_frame_text(const CanFrame& f) {
  char buf[32];
  std::string out;
  if (f.error()) {
    std::snprintf(buf, sizeof(buf), "%08" PRIX32, f.id & (kCanErrFlag | kCanErrMask));
  } else if (f.extended()) {
    std::snprintf(buf, sizeof(buf), "%08" PRIX32, f.id & kCanEffMask);
  } else {
    std::snprintf(buf, sizeof(buf), "%03" PRIX32, f.id & kCanSffMask);
  }
  out = buf;
  out += '#';
  if (f.remote()) {
    out += 'R';
    if (f.dlc > 0 && f.dlc <= kCanMaxDlc) out += static_cast<char>('0' + f.dlc);
    return out;
  }
  for (uint8_t i = 0; i < f.dlc && i < kCanMaxDlc; ++i) {
    std::snprintf(buf, sizeof(buf), "%02X", static_cast<unsigned>(f.data[i]));
    out += buf;
  }
  return out;
}

std::string format_log_line(int64_t stamp_ns, const std::string& interface, const CanFrame& frame) {
  char buf[48];
  std::snprintf(buf, sizeof(buf), "(%010" PRId64 ".%06" PRId64 ") ", stamp_ns / 1000000000,
                (stamp_ns % 1000000000) / 1000);
  return buf + interface + " " + format_frame_text(frame);
}

CanLogLine parse_log_line(const std::string& line) {
  auto bad = [&line](const std::string& why) {
    return CanTextError("malformed candump log line '" + line + "': " + why +
                        " (expected \"(SECONDS.MICROS) INTERFACE ID#DATA\")");
  };
  // "(" digits "." 6 digits ")" space interface space frame
  if (line.empty() || line[0] != '(') throw bad("no '(' timestamp at the start");
  const std::size_t close = line.find(')');
  if (close == std::string::npos) throw bad("the timestamp has no ')'");
  const std::string stamp = line.substr(1, close - 1);
  const std::size_t dot = stamp.find('.');
  if (dot == std::string::npos || dot == 0 || dot > 12 || stamp.size() - dot - 1 != 6) {
    throw bad("the timestamp '" + stamp + "' is not SECONDS.MICROS (6 digits after the point)");
  }
  for (std::size_t i = 0; i < stamp.size(); ++i) {
    if (i != dot && !std::isdigit(static_cast<unsigned char>(stamp[i]))) {
      throw bad("the timestamp '" + stamp + "' is not a number");
    }
  }
  CanLogLine out;
  out.stamp_ns = std::strtoll(stamp.substr(0, dot).c_str(), nullptr, 10) * 1000000000 +
                 std::strtoll(stamp.substr(dot + 1).c_str(), nullptr, 10) * 1000;
  if (close + 1 >= line.size() || line[close + 1] != ' ') throw bad("no space after the timestamp");
  const std::size_t iface_at = close + 2;
  const std::size_t space = line.find(' ', iface_at);
  if (space == std::string::npos || space == iface_at) throw bad("no interface and frame");
  out.interface = line.substr(iface_at, space - iface_at);
  std::string frame = line.substr(space + 1);
  // candump -L may append " T" / " R" (the frame's direction, with -x); nothing else may follow.
  const std::size_t extra = frame.find(' ');
  if (extra != std::string::npos) {
    const std::string tail = frame.substr(extra + 1);
    if (tail != "T" && tail != "R") throw bad("unexpected text after the frame: '" + tail + "'");
    frame.resize(extra);
  }
  try {
    out.frame = parse_frame_text(frame);
  } catch (const CanTextError& e) {
    throw bad(e.what());
  }
  return out;
}

}  // namespace mpog::hw
