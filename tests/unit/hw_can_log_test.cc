// hw/can_log.h: cansend / candump -L text. Every valid frame formats to text that parses back to
// it (seeded random frames of every kind); the log line carries the stamp at microseconds; bad
// text is refused with the reason.
#include <gtest/gtest.h>

#include <random>
#include <string>

#include "hw/can_log.h"

namespace {

using mpog::hw::CanFrame;
using mpog::hw::CanTextError;

CanFrame random_frame(std::mt19937& rng) {
  CanFrame f;
  switch (rng() % 4) {
    case 0:
      f.id = rng() & mpog::hw::kCanSffMask;
      break;
    case 1:
      f.id = (rng() & mpog::hw::kCanEffMask) | mpog::hw::kCanEffFlag;
      break;
    case 2:
      f.id = (rng() & mpog::hw::kCanSffMask) | mpog::hw::kCanRtrFlag;
      break;
    default:
      f.id = mpog::hw::kCanErrFlag | (rng() & mpog::hw::kCanErrMask);
      break;
  }
  f.dlc = static_cast<uint8_t>(rng() % 9);
  if (!f.remote()) {
    for (uint8_t i = 0; i < f.dlc; ++i) f.data[i] = static_cast<uint8_t>(rng());
  }
  return f;
}

TEST(CanLog, FramesRoundTripThroughTheirText) {
  std::mt19937 rng(3);
  for (int i = 0; i < 5000; ++i) {
    const CanFrame f = random_frame(rng);
    const std::string text = mpog::hw::format_frame_text(f);
    const CanFrame back = mpog::hw::parse_frame_text(text);
    EXPECT_EQ(back.id, f.id) << text;
    EXPECT_EQ(back.dlc, f.dlc) << text;
    EXPECT_TRUE(back == f) << text;
  }
}

TEST(CanLog, TextIsCandumps) {
  CanFrame f;
  f.id = 0x123;
  f.dlc = 4;
  f.data = {0xDE, 0xAD, 0xBE, 0xEF};
  EXPECT_EQ(mpog::hw::format_log_line(1700000000123456789LL, "can0", f),
            "(1700000000.123456) can0 123#DEADBEEF");
  f.id = 0x117 | mpog::hw::kCanEffFlag;
  EXPECT_EQ(mpog::hw::format_frame_text(f), "00000117#DEADBEEF");
  f.id = 0x7FF | mpog::hw::kCanRtrFlag;
  EXPECT_EQ(mpog::hw::format_frame_text(f), "7FF#R4");
  f.dlc = 0;
  EXPECT_EQ(mpog::hw::format_frame_text(f), "7FF#R");
}

TEST(CanLog, LogLinesRoundTrip) {
  std::mt19937 rng(9);
  for (int i = 0; i < 2000; ++i) {
    const CanFrame f = random_frame(rng);
    const int64_t stamp = 1600000000000000000LL + static_cast<int64_t>(rng()) * 1000000LL +
                          static_cast<int64_t>(rng() % 1000000) * 1000;
    const std::string line = mpog::hw::format_log_line(stamp, "udp://239.0.0.1:20000", f);
    const mpog::hw::CanLogLine back = mpog::hw::parse_log_line(line);
    EXPECT_EQ(back.stamp_ns, stamp) << line;
    EXPECT_EQ(back.interface, "udp://239.0.0.1:20000");
    EXPECT_TRUE(back.frame == f) << line;
  }
  // candump -x's direction marker after the frame.
  EXPECT_EQ(mpog::hw::parse_log_line("(1.000001) can0 123#11 R").frame.dlc, 1);
}

TEST(CanLog, BadLinesSayWhy) {
  auto why = [](const std::string& line) -> std::string {
    try {
      mpog::hw::parse_log_line(line);
    } catch (const CanTextError& e) {
      return e.what();
    }
    return "accepted";
  };
  EXPECT_NE(why("1700000000.000000 can0 123#11").find("no '(' timestamp"), std::string::npos);
  EXPECT_NE(why("(1700000000.000000 can0 123#11").find("no ')'"), std::string::npos);
  EXPECT_NE(why("(1700000000.00 can0) 123#11").find("is not SECONDS.MICROS"), std::string::npos);
  EXPECT_NE(why("(17000x0000.000000) can0 123#11").find("not a number"), std::string::npos);
  EXPECT_NE(why("(1700000000.000000) can0").find("no interface and frame"), std::string::npos);
  EXPECT_NE(why("(1700000000.000000) can0 123#11 extra").find("unexpected text"),
            std::string::npos);
  EXPECT_NE(why("(1700000000.000000) can0 800#11").find("at most 7FF"), std::string::npos);
  EXPECT_NE(why("(1700000000.000000) can0 123#001122334455667788").find("more than 8"),
            std::string::npos);
  EXPECT_NE(why("(1700000000.000000) can0 123#1").find("pairs of hex digits"), std::string::npos);
}

}  // namespace
