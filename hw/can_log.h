// The text forms of CAN frames that can-utils uses, written and parsed in one place:
//   - cansend's ID#DATA (mpog-can send): 123#DEADBEEF (standard id: 3 hex digits),
//   00000317#0000C738
//     (extended: 8), 123#11.22.33 (dot-separated bytes), 123#R / 123#R4 (remote), 20000004#...
//     (an 8-digit id with the error flag: an error frame);
//   - candump -L's log line (mpog-can dump --log, mpog-can play):
//     "(1700000000.123456) can0 123#DEADBEEF", the receive time in seconds since the epoch with
//     microseconds, the interface, the frame as above (data without dots, uppercase).
// No I/O: the CAN tool (hw/can_tool_main.cc) reads and writes the files.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>

#include "hw/can_frame.h"

namespace mpog::hw {

// "malformed frame '...': <why> (expected ...)".
struct CanTextError : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

// Whether s is a non-empty run of hex digits, and its value (s as is_hex accepts, at most 8
// digits): the ids and masks of the frames' text and of the CAN tool's filters.
bool is_hex(const std::string& s);
uint32_t hex_value(const std::string& s);

// cansend's ID#DATA; throws CanTextError naming the text and what is wrong.
CanFrame parse_frame_text(const std::string& text);
// candump -L's frame field (no dots, uppercase hex); parse_frame_text reads it back exactly.
std::string format_frame_text(const CanFrame& frame);

struct CanLogLine {
  int64_t stamp_ns = 0;  // microsecond resolution
  std::string interface;
  CanFrame frame;
};

// "(SECONDS.MICROS) INTERFACE ID#DATA".
std::string format_log_line(int64_t stamp_ns, const std::string& interface, const CanFrame& frame);
// Parses one line of a candump -L log (no trailing newline). Throws CanTextError saying what is
// wrong with it (the caller adds the file and line number).
CanLogLine parse_log_line(const std::string& line);

}  // namespace mpog::hw
