#include "hw/cannelloni.h"

#include <algorithm>
#include <cstring>

namespace mpog::hw::cannelloni {

namespace {
uint32_t load_be32(const uint8_t* p) {
  return (static_cast<uint32_t>(p[0]) << 24) | (static_cast<uint32_t>(p[1]) << 16) |
         (static_cast<uint32_t>(p[2]) << 8) | static_cast<uint32_t>(p[3]);
}
void store_be32(uint32_t v, uint8_t* p) {
  p[0] = static_cast<uint8_t>(v >> 24);
  p[1] = static_cast<uint8_t>(v >> 16);
  p[2] = static_cast<uint8_t>(v >> 8);
  p[3] = static_cast<uint8_t>(v);
}
}  // namespace

const char* to_string(ParseStatus status) {
  switch (status) {
    case ParseStatus::kOk:
      return "ok";
    case ParseStatus::kTooShort:
      return "shorter than the header";
    case ParseStatus::kBadVersion:
      return "wrong version";
    case ParseStatus::kBadOpCode:
      return "not a DATA packet";
    case ParseStatus::kTruncated:
      return "truncated";
    case ParseStatus::kBadLength:
      return "frame length out of range";
    case ParseStatus::kTrailingBytes:
      return "trailing bytes";
    case ParseStatus::kTooManyFrames:
      return "too many frames";
  }
  return "unknown";
}

ParseResult parse(const uint8_t* datagram, std::size_t size, CanFrame* out,
                  std::size_t out_capacity) {
  ParseResult result;
  auto fail = [&result](ParseStatus status) {
    result.status = status;
    result.frames = 0;
    result.fd_frames_skipped = 0;
    return result;
  };
  if (datagram == nullptr || size < kHeaderSize) return fail(ParseStatus::kTooShort);
  if (datagram[0] != kVersion) return fail(ParseStatus::kBadVersion);
  if (datagram[1] != kOpData) return fail(ParseStatus::kBadOpCode);
  result.seq_no = datagram[2];
  result.count = static_cast<uint16_t>((datagram[3] << 8) | datagram[4]);

  std::size_t pos = kHeaderSize;
  for (uint32_t i = 0; i < result.count; ++i) {
    if (size - pos < kFrameHeaderSize) return fail(ParseStatus::kTruncated);
    const uint32_t can_id = load_be32(datagram + pos);
    const uint8_t len_byte = datagram[pos + 4];
    pos += kFrameHeaderSize;
    const bool fd = (len_byte & kFdFlag) != 0;
    const std::size_t len = len_byte & static_cast<uint8_t>(~kFdFlag);
    if (fd) {
      if (len > kMaxFdLength) return fail(ParseStatus::kBadLength);
      if (size - pos < 1) return fail(ParseStatus::kTruncated);
      pos += 1;  // FD flags
    } else if (len > kCanMaxDlc) {
      return fail(ParseStatus::kBadLength);
    }
    const bool remote = (can_id & kCanRtrFlag) != 0;
    const std::size_t data_bytes = remote ? 0 : len;
    if (size - pos < data_bytes) return fail(ParseStatus::kTruncated);
    if (fd) {
      ++result.fd_frames_skipped;
    } else {
      if (result.frames >= out_capacity) return fail(ParseStatus::kTooManyFrames);
      CanFrame& frame = out[result.frames++];
      frame.id = can_id;
      frame.dlc = static_cast<uint8_t>(len);
      frame.data.fill(0);
      if (data_bytes > 0) std::memcpy(frame.data.data(), datagram + pos, data_bytes);
    }
    pos += data_bytes;
  }
  if (pos != size) return fail(ParseStatus::kTrailingBytes);
  return result;
}

std::size_t encoded_size(const CanFrame* frames, std::size_t count) {
  std::size_t size = kHeaderSize;
  for (std::size_t i = 0; i < count; ++i) {
    size += kFrameHeaderSize;
    if (!frames[i].remote()) size += std::min(frames[i].dlc, kCanMaxDlc);
  }
  return size;
}

std::size_t encode(const CanFrame* frames, std::size_t count, uint8_t seq_no, uint8_t* out,
                   std::size_t capacity) {
  if (count > 0xFFFF || out == nullptr) return 0;
  if (encoded_size(frames, count) > capacity) return 0;
  out[0] = kVersion;
  out[1] = kOpData;
  out[2] = seq_no;
  out[3] = static_cast<uint8_t>(count >> 8);
  out[4] = static_cast<uint8_t>(count);
  std::size_t pos = kHeaderSize;
  for (std::size_t i = 0; i < count; ++i) {
    const CanFrame& frame = frames[i];
    const uint8_t dlc = std::min(frame.dlc, kCanMaxDlc);
    store_be32(frame.id, out + pos);
    out[pos + 4] = dlc;
    pos += kFrameHeaderSize;
    if (!frame.remote()) {
      std::memcpy(out + pos, frame.data.data(), dlc);
      pos += dlc;
    }
  }
  return pos;
}

}  // namespace mpog::hw::cannelloni
