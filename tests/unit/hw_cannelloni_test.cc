// The cannelloni v2 UDP format (hw/cannelloni.h): known bytes, round trips, and every way a
// datagram can be malformed.
#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "hw/cannelloni.h"

namespace mpog::hw::cannelloni {
namespace {

std::vector<CanFrame> parse_all(const std::vector<uint8_t>& bytes, ParseResult* result) {
  std::vector<CanFrame> frames(64);
  *result = parse(bytes.data(), bytes.size(), frames.data(), frames.size());
  frames.resize(result->frames);
  return frames;
}

TEST(Cannelloni, KnownBytesOfOneExtendedFrame) {
  CanFrame f;
  f.id = 0x0117U | kCanEffFlag;
  f.dlc = 4;
  f.data = {0x00, 0x00, 0xC7, 0x38};
  uint8_t out[32];
  const std::size_t n = encode(&f, 1, 0x2A, out, sizeof(out));
  const std::vector<uint8_t> expected = {2,    0,    0x2A, 0x00, 0x01,  // header
                                         0x80, 0x00, 0x01, 0x17, 4,     // can_id BE, len
                                         0x00, 0x00, 0xC7, 0x38};
  ASSERT_EQ(n, expected.size());
  EXPECT_EQ(std::vector<uint8_t>(out, out + n), expected);
  EXPECT_EQ(encoded_size(&f, 1), expected.size());

  ParseResult r;
  const auto frames = parse_all(expected, &r);
  ASSERT_EQ(r.status, ParseStatus::kOk);
  EXPECT_EQ(r.seq_no, 0x2A);
  EXPECT_EQ(r.count, 1);
  ASSERT_EQ(frames.size(), 1U);
  EXPECT_EQ(frames[0], f);
}

TEST(Cannelloni, RoundTripOfRandomFrames) {
  std::mt19937 rng(99);
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<CanFrame> in(1 + rng() % 40);
    for (CanFrame& f : in) {
      const uint32_t kind = rng() % 4;
      f.id = kind == 0 ? (rng() & kCanSffMask) : ((rng() & kCanEffMask) | kCanEffFlag);
      if (kind == 2) f.id |= kCanRtrFlag;
      if (kind == 3 && rng() % 4 == 0) f.id = kCanErrFlag | (rng() & 0x3FF);
      f.dlc = static_cast<uint8_t>(rng() % 9);
      if (!f.remote()) {
        for (uint8_t i = 0; i < f.dlc; ++i) f.data[i] = static_cast<uint8_t>(rng());
      }
    }
    std::vector<uint8_t> bytes(encoded_size(in.data(), in.size()));
    ASSERT_EQ(encode(in.data(), in.size(), static_cast<uint8_t>(trial), bytes.data(), bytes.size()),
              bytes.size());
    ParseResult r;
    const auto out = parse_all(bytes, &r);
    ASSERT_EQ(r.status, ParseStatus::kOk) << to_string(r.status);
    EXPECT_EQ(r.seq_no, static_cast<uint8_t>(trial));
    ASSERT_EQ(out.size(), in.size());
    for (std::size_t i = 0; i < in.size(); ++i) EXPECT_EQ(out[i], in[i]) << i;
  }
}

TEST(Cannelloni, RemoteFramesCarryDlcButNoData) {
  CanFrame f;
  f.id = 0x123 | kCanRtrFlag;
  f.dlc = 4;
  f.data = {1, 2, 3, 4};  // not sent
  uint8_t out[16];
  const std::size_t n = encode(&f, 1, 0, out, sizeof(out));
  EXPECT_EQ(n, kHeaderSize + kFrameHeaderSize);
  ParseResult r;
  const auto frames = parse_all(std::vector<uint8_t>(out, out + n), &r);
  ASSERT_EQ(r.status, ParseStatus::kOk);
  ASSERT_EQ(frames.size(), 1U);
  EXPECT_EQ(frames[0].id, f.id);
  EXPECT_EQ(frames[0].dlc, 4);
  EXPECT_EQ(frames[0].data[0], 0);
}

TEST(Cannelloni, EmptyPacketIsValid) {
  ParseResult r;
  const auto frames = parse_all({2, 0, 7, 0, 0}, &r);
  EXPECT_EQ(r.status, ParseStatus::kOk);
  EXPECT_TRUE(frames.empty());
}

TEST(Cannelloni, CanFdFramesAreSkippedNotDelivered) {
  // One FD frame (len 12 | 0x80, flags) followed by a classic one.
  std::vector<uint8_t> bytes = {2, 0, 0, 0, 2, 0x00, 0x00, 0x01, 0x23, 0x80 | 12, 0x01};
  for (int i = 0; i < 12; ++i) bytes.push_back(static_cast<uint8_t>(i));
  for (const uint8_t b : {0x00, 0x00, 0x04, 0x56, 0x01, 0xAB}) bytes.push_back(b);
  ParseResult r;
  const auto frames = parse_all(bytes, &r);
  ASSERT_EQ(r.status, ParseStatus::kOk) << to_string(r.status);
  EXPECT_EQ(r.fd_frames_skipped, 1U);
  ASSERT_EQ(frames.size(), 1U);
  EXPECT_EQ(frames[0].id, 0x456U);
  EXPECT_EQ(frames[0].dlc, 1);
  EXPECT_EQ(frames[0].data[0], 0xAB);
}

TEST(Cannelloni, MalformedDatagramsAreRejected) {
  ParseResult r;
  parse_all({}, &r);
  EXPECT_EQ(r.status, ParseStatus::kTooShort);
  parse_all({2, 0, 0, 0}, &r);
  EXPECT_EQ(r.status, ParseStatus::kTooShort);
  parse_all({1, 0, 0, 0, 0}, &r);
  EXPECT_EQ(r.status, ParseStatus::kBadVersion);
  parse_all({2, 1, 0, 0, 0}, &r);  // ACK
  EXPECT_EQ(r.status, ParseStatus::kBadOpCode);
  parse_all({2, 0, 0, 0, 1}, &r);  // count 1, no frame
  EXPECT_EQ(r.status, ParseStatus::kTruncated);
  parse_all({2, 0, 0, 0, 1, 0, 0, 1, 0x23}, &r);  // frame header cut
  EXPECT_EQ(r.status, ParseStatus::kTruncated);
  parse_all({2, 0, 0, 0, 1, 0, 0, 1, 0x23, 3, 0xAA, 0xBB}, &r);  // data cut
  EXPECT_EQ(r.status, ParseStatus::kTruncated);
  parse_all({2, 0, 0, 0, 1, 0, 0, 1, 0x23, 9, 1, 2, 3, 4, 5, 6, 7, 8, 9}, &r);  // len 9
  EXPECT_EQ(r.status, ParseStatus::kBadLength);
  parse_all({2, 0, 0, 0, 1, 0, 0, 1, 0x23, 0x80 | 65}, &r);  // FD len 65
  EXPECT_EQ(r.status, ParseStatus::kBadLength);
  parse_all({2, 0, 0, 0, 1, 0, 0, 1, 0x23, 0x80 | 1}, &r);  // FD flags byte missing
  EXPECT_EQ(r.status, ParseStatus::kTruncated);
  parse_all({2, 0, 0, 0, 1, 0, 0, 1, 0x23, 1, 0xAA, 0xFF}, &r);  // one byte too many
  EXPECT_EQ(r.status, ParseStatus::kTrailingBytes);
  EXPECT_EQ(r.frames, 0U);
  parse_all({2, 0, 0, 0xFF, 0xFF}, &r);  // 65535 frames promised
  EXPECT_EQ(r.status, ParseStatus::kTruncated);
}

TEST(Cannelloni, TooManyFramesForTheCallersBuffer) {
  std::vector<CanFrame> in(3);
  for (std::size_t i = 0; i < in.size(); ++i) in[i].id = static_cast<uint32_t>(i);
  std::vector<uint8_t> bytes(encoded_size(in.data(), in.size()));
  ASSERT_GT(encode(in.data(), in.size(), 0, bytes.data(), bytes.size()), 0U);
  CanFrame out[2];
  EXPECT_EQ(parse(bytes.data(), bytes.size(), out, 2).status, ParseStatus::kTooManyFrames);
  EXPECT_EQ(parse(bytes.data(), bytes.size(), nullptr, 0).status, ParseStatus::kTooManyFrames);
}

TEST(Cannelloni, EncodeRefusesASmallBuffer) {
  CanFrame f;
  f.dlc = 8;
  uint8_t out[17];
  EXPECT_EQ(encode(&f, 1, 0, out, sizeof(out)), 0U);  // needs 18
  uint8_t big[18];
  EXPECT_EQ(encode(&f, 1, 0, big, sizeof(big)), 18U);
}

}  // namespace
}  // namespace mpog::hw::cannelloni
