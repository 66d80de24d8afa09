// The cannelloni v2 UDP format (mguentner/cannelloni, doc/udp_format.md), as pure functions: the
// user-space CAN bus (udp://GROUP:PORT) speaks it so that a real cannelloni bridge can join.
//
//   header  [version = 2][op_code = DATA (0)][seq_no][count, big-endian u16]
//   frame   [can_id, big-endian u32 incl. EFF/RTR/ERR flags][len][flags: CAN FD only][data]
//
// `len` has bit 0x80 set for a CAN FD frame (then one flags byte follows). A remote (RTR) frame
// carries its dlc in `len` but no data bytes. No allocation; safe on arbitrary input.
#pragma once

#include <cstddef>
#include <cstdint>

#include "hw/can_frame.h"

namespace mpog::hw::cannelloni {

inline constexpr uint8_t kVersion = 2;
inline constexpr uint8_t kOpData = 0;
inline constexpr std::size_t kHeaderSize = 5;
inline constexpr std::size_t kFrameHeaderSize = 5;  // can_id + len
inline constexpr uint8_t kFdFlag = 0x80;            // in len
inline constexpr std::size_t kMaxFdLength = 64;
// The largest UDP payload, and the most classic frames a datagram of that size can carry.
inline constexpr std::size_t kMaxDatagramSize = 65507;
inline constexpr std::size_t kMaxFramesPerDatagram =
    (kMaxDatagramSize - kHeaderSize) / kFrameHeaderSize;

enum class ParseStatus : uint8_t {
  kOk,
  kTooShort,       // shorter than the header
  kBadVersion,     // version != 2
  kBadOpCode,      // not DATA
  kTruncated,      // count promises more frames (or data) than the datagram holds
  kBadLength,      // a classic frame with len > 8, or an FD frame with len > 64
  kTrailingBytes,  // bytes left after `count` frames
  kTooManyFrames,  // more classic frames than the caller's buffer holds
};
const char* to_string(ParseStatus status);

struct ParseResult {
  ParseStatus status = ParseStatus::kOk;
  uint8_t seq_no = 0;
  uint16_t count = 0;                 // frames announced in the header
  std::size_t frames = 0;             // classic frames written to `out` (0 unless kOk)
  std::size_t fd_frames_skipped = 0;  // CAN FD frames: well-formed, but this bus is classic CAN
};

// Parses one datagram. On kOk, `out[0 .. frames)` holds the classic frames in order; on any error
// nothing is meant to be used (the whole datagram is malformed). `out` may be null when
// `out_capacity` is 0 (validation only, then kTooManyFrames for a datagram that has frames).
ParseResult parse(const uint8_t* datagram, std::size_t size, CanFrame* out,
                  std::size_t out_capacity);

// Bytes encode() needs for these frames (RTR frames carry no data).
std::size_t encoded_size(const CanFrame* frames, std::size_t count);

// Writes one DATA datagram with `count` classic frames (dlc clamped to 8). Returns the bytes
// written, or 0 when `capacity` is too small or count > 65535.
std::size_t encode(const CanFrame* frames, std::size_t count, uint8_t seq_no, uint8_t* out,
                   std::size_t capacity);

}  // namespace mpog::hw::cannelloni
