// The VESC codec (hw/vesc.h): the documentation's worked example, round trips for every packet,
// the servo wrapper, and the decoders' rejection of malformed frames.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "hw/vesc.h"

namespace mpog::hw::vesc {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

std::array<uint8_t, 8> bytes(std::initializer_list<uint8_t> list) {
  std::array<uint8_t, 8> out{};
  std::size_t i = 0;
  for (const uint8_t b : list) out[i++] = b;
  return out;
}

TEST(VescCodec, DocumentedExample51AmpsToController23) {
  // documentation/comm_can.md: 51 A to controller 23 -> id 0x0117, data 00 00 C7 38.
  CanFrame f;
  ASSERT_TRUE(encode_set_current(23, 51.0, &f));
  EXPECT_EQ(f.id, 0x0117U | kCanEffFlag);
  EXPECT_TRUE(f.extended());
  EXPECT_EQ(f.arbitration_id(), 0x0117U);
  ASSERT_EQ(f.dlc, 4);
  EXPECT_EQ(f.data, bytes({0x00, 0x00, 0xC7, 0x38}));
  const auto d = decode_command(f, 23);
  ASSERT_TRUE(d.ok()) << to_string(d.status);
  EXPECT_EQ(d.value.kind, CommandKind::kCurrent);
  EXPECT_DOUBLE_EQ(d.value.value, 51.0);
  EXPECT_EQ(describe(f), "SET_CURRENT id=23 current=51.000 A");
}

TEST(VescCodec, IdLayoutIsControllerOrPacketShifted) {
  EXPECT_EQ(make_id(0, PacketId::kSetDuty), kCanEffFlag);
  EXPECT_EQ(make_id(23, PacketId::kSetRpm), 0x0317U | kCanEffFlag);
  EXPECT_EQ(make_id(254, PacketId::kStatus5), ((27U << 8) | 254U) | kCanEffFlag);
  EXPECT_EQ(make_id(1, PacketId::kProcessShortBuffer), 0x0801U | kCanEffFlag);
}

TEST(VescCodec, KnownVectorsForEachCommand) {
  CanFrame f;
  ASSERT_TRUE(encode_set_duty(5, 0.25, &f));  // 25000 = 0x61A8
  EXPECT_EQ(f.id, make_id(5, PacketId::kSetDuty));
  EXPECT_EQ(f.data, bytes({0x00, 0x00, 0x61, 0xA8}));
  ASSERT_TRUE(encode_set_rpm(5, -4614.0, &f));  // -4614 = 0xFFFFEDFA
  EXPECT_EQ(f.id, make_id(5, PacketId::kSetRpm));
  EXPECT_EQ(f.data, bytes({0xFF, 0xFF, 0xED, 0xFA}));
  ASSERT_TRUE(encode_set_current_brake(5, 10.0, &f));  // 10000 = 0x2710
  EXPECT_EQ(f.id, make_id(5, PacketId::kSetCurrentBrake));
  EXPECT_EQ(f.data, bytes({0x00, 0x00, 0x27, 0x10}));
  ASSERT_TRUE(encode_set_pos(5, 90.0, &f));  // 90e6 = 0x055D4A80
  EXPECT_EQ(f.data, bytes({0x05, 0x5D, 0x4A, 0x80}));
  ASSERT_TRUE(encode_set_current_rel(5, -0.5, &f));  // -50000 = 0xFFFF3CB0
  EXPECT_EQ(f.data, bytes({0xFF, 0xFF, 0x3C, 0xB0}));
}

TEST(VescCodec, CommandRoundTripsForEveryPacket) {
  std::mt19937 rng(20240607);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  struct Case {
    CommandKind kind;
    double range;
    double scale;
    bool (*encode)(uint8_t, double, CanFrame*);
  };
  const Case cases[] = {
      {CommandKind::kDuty, 1.0, kDutyScale, encode_set_duty},
      {CommandKind::kCurrent, 100.0, kCurrentScale, encode_set_current},
      {CommandKind::kCurrentBrake, 100.0, kCurrentScale, encode_set_current_brake},
      {CommandKind::kRpm, 50000.0, kRpmScale, encode_set_rpm},
      {CommandKind::kPos, 360.0, kPosScale, encode_set_pos},
      {CommandKind::kCurrentRel, 1.0, kCurrentRelScale, encode_set_current_rel},
  };
  for (const Case& c : cases) {
    for (int trial = 0; trial < 200; ++trial) {
      const double value = c.range * unit(rng);
      const auto id = static_cast<uint8_t>(trial % 255);
      CanFrame f;
      ASSERT_TRUE(c.encode(id, value, &f));
      EXPECT_EQ(f.dlc, 4);
      const auto d = decode_command(f, id);
      ASSERT_TRUE(d.ok()) << to_string(c.kind) << ": " << to_string(d.status);
      EXPECT_EQ(d.value.kind, c.kind);
      EXPECT_EQ(d.value.target_id, id);
      // Quantisation: half a step of the scale.
      EXPECT_NEAR(d.value.value, value, 0.5 / c.scale + 1e-12) << to_string(c.kind);
    }
  }
}

TEST(VescCodec, CommandEncodersRejectNonFiniteAndSaturate) {
  CanFrame f;
  f.id = 0x123;
  EXPECT_FALSE(encode_set_rpm(1, kNaN, &f));
  EXPECT_FALSE(encode_set_current(1, kInf, &f));
  EXPECT_FALSE(encode_set_duty(1, -kInf, &f));
  EXPECT_FALSE(encode_set_servo_pos(1, kNaN, 0, &f));
  EXPECT_EQ(f.id, 0x123U);  // untouched
  ASSERT_TRUE(encode_set_rpm(1, 1e30, &f));
  EXPECT_EQ(f.data, bytes({0x7F, 0xFF, 0xFF, 0xFF}));
  ASSERT_TRUE(encode_set_rpm(1, -1e30, &f));
  EXPECT_EQ(f.data, bytes({0x80, 0x00, 0x00, 0x00}));
}

TEST(VescCodec, ServoPositionInShortBuffer) {
  CanFrame f;
  ASSERT_TRUE(encode_set_servo_pos(23, 0.5304, 7, &f));
  EXPECT_EQ(f.id, make_id(23, PacketId::kProcessShortBuffer));
  ASSERT_EQ(f.dlc, 5);
  // [sender, 2 = process without reply, COMM_SET_SERVO_POS = 12, 530 = 0x0212]
  EXPECT_EQ(f.data, bytes({7, 2, 12, 0x02, 0x12}));
  const auto d = decode_command(f, 23);
  ASSERT_TRUE(d.ok()) << to_string(d.status);
  EXPECT_EQ(d.value.kind, CommandKind::kServoPos);
  EXPECT_EQ(d.value.sender_id, 7);
  EXPECT_DOUBLE_EQ(d.value.value, 0.530);
  EXPECT_EQ(describe(f), "SET_SERVO_POS id=23 pos=0.530 sender=7");
}

TEST(VescCodec, ServoPositionIsClampedAndRounded) {
  CanFrame f;
  ASSERT_TRUE(encode_set_servo_pos(1, 1.7, 0, &f));
  EXPECT_DOUBLE_EQ(decode_command(f, 1).value.value, 1.0);
  ASSERT_TRUE(encode_set_servo_pos(1, -0.2, 0, &f));
  EXPECT_DOUBLE_EQ(decode_command(f, 1).value.value, 0.0);
  ASSERT_TRUE(encode_set_servo_pos(1, 0.15, 0, &f));  // 150
  EXPECT_EQ(f.data[3], 0x00);
  EXPECT_EQ(f.data[4], 150);
  ASSERT_TRUE(encode_set_servo_pos(1, 0.8495, 0, &f));  // round(849.5) = 850
  EXPECT_DOUBLE_EQ(decode_command(f, 1).value.value, 0.85);
  for (int i = 0; i <= 1000; ++i) {
    ASSERT_TRUE(encode_set_servo_pos(2, i / 1000.0, 0, &f));
    EXPECT_DOUBLE_EQ(decode_command(f, 2).value.value, i / 1000.0);
  }
}

TEST(VescCodec, ServoShortBufferModes) {
  CanFrame f;
  ASSERT_TRUE(encode_set_servo_pos(3, 0.5, 1, &f));
  f.data[1] = kShortBufferProcessAndReply;  // mode 0 also processes the command
  EXPECT_TRUE(decode_command(f, 3).ok());
  f.data[1] = kShortBufferSendToHost;  // mode 1 forwards to the host: not a command for the motor
  EXPECT_EQ(decode_command(f, 3).status, DecodeStatus::kUnsupported);
  f.data[1] = kShortBufferProcessNoReply;
  f.data[2] = 5;  // another COMM command in the buffer
  EXPECT_EQ(decode_command(f, 3).status, DecodeStatus::kUnsupported);
  f.data[2] = kCommSetServoPos;
  f.dlc = 4;
  EXPECT_EQ(decode_command(f, 3).status, DecodeStatus::kWrongLength);
}

TEST(VescCodec, StatusRoundTrips) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  for (int trial = 0; trial < 500; ++trial) {
    const auto id = static_cast<uint8_t>(rng() % 255);
    Status s{std::round(40000.0 * unit(rng)), 300.0 * unit(rng), unit(rng)};
    CanFrame f;
    ASSERT_TRUE(encode_status(id, s, &f));
    EXPECT_EQ(f.id, make_id(id, PacketId::kStatus));
    EXPECT_EQ(f.dlc, 8);
    const auto d = decode_status(f, id);
    ASSERT_TRUE(d.ok());
    EXPECT_DOUBLE_EQ(d.value.erpm, s.erpm);
    EXPECT_NEAR(d.value.current_a, s.current_a, 0.05 + 1e-12);
    EXPECT_NEAR(d.value.duty, s.duty, 0.0005 + 1e-12);

    Status4 s4{100.0 * unit(rng), 150.0 * unit(rng), 300.0 * unit(rng), 600.0 * unit(rng)};
    ASSERT_TRUE(encode_status_4(id, s4, &f));
    const auto d4 = decode_status_4(f, id);
    ASSERT_TRUE(d4.ok());
    EXPECT_NEAR(d4.value.temp_fet_c, s4.temp_fet_c, 0.05 + 1e-12);
    EXPECT_NEAR(d4.value.temp_motor_c, s4.temp_motor_c, 0.05 + 1e-12);
    EXPECT_NEAR(d4.value.current_in_a, s4.current_in_a, 0.05 + 1e-12);
    EXPECT_NEAR(d4.value.pid_pos_deg, s4.pid_pos_deg, 0.01 + 1e-12);

    Status5 s5{static_cast<int32_t>(rng()), 60.0 * (unit(rng) + 1.0)};
    ASSERT_TRUE(encode_status_5(id, s5, &f));
    const auto d5 = decode_status_5(f, id);
    ASSERT_TRUE(d5.ok());
    EXPECT_EQ(d5.value.tachometer, s5.tachometer);
    EXPECT_NEAR(d5.value.input_voltage_v, s5.input_voltage_v, 0.05 + 1e-12);
  }
}

TEST(VescCodec, StatusKnownBytes) {
  // STATUS from controller 23: ERPM 4614, 12.3 A, duty 0.456.
  CanFrame f;
  f.id = 0x0917U | kCanEffFlag;
  f.dlc = 8;
  f.data = bytes({0x00, 0x00, 0x12, 0x06, 0x00, 0x7B, 0x01, 0xC8});
  const auto d = decode_status(f, 23);
  ASSERT_TRUE(d.ok());
  EXPECT_DOUBLE_EQ(d.value.erpm, 4614.0);
  EXPECT_DOUBLE_EQ(d.value.current_a, 12.3);
  EXPECT_DOUBLE_EQ(d.value.duty, 0.456);
  // STATUS_5: tachometer -2, 12.6 V, reserved.
  f.id = make_id(23, PacketId::kStatus5);
  f.data = bytes({0xFF, 0xFF, 0xFF, 0xFE, 0x00, 0x7E, 0x00, 0x00});
  const auto d5 = decode_status_5(f, 23);
  ASSERT_TRUE(d5.ok());
  EXPECT_EQ(d5.value.tachometer, -2);
  EXPECT_DOUBLE_EQ(d5.value.input_voltage_v, 12.6);
  // STATUS_4: FET 45.5 C, motor 60.0 C, input -1.5 A, PID position 100 / 50 = 2 deg.
  f.id = make_id(23, PacketId::kStatus4);
  f.data = bytes({0x01, 0xC7, 0x02, 0x58, 0xFF, 0xF1, 0x00, 0x64});
  const auto d4 = decode_status_4(f, 23);
  ASSERT_TRUE(d4.ok());
  EXPECT_DOUBLE_EQ(d4.value.temp_fet_c, 45.5);
  EXPECT_DOUBLE_EQ(d4.value.temp_motor_c, 60.0);
  EXPECT_DOUBLE_EQ(d4.value.current_in_a, -1.5);
  EXPECT_DOUBLE_EQ(d4.value.pid_pos_deg, 2.0);
}

TEST(VescCodec, DecodersRejectMalformedFrames) {
  CanFrame good;
  ASSERT_TRUE(encode_status(23, Status{1000.0, 1.0, 0.1}, &good));
  ASSERT_TRUE(decode_status(good, 23).ok());

  CanFrame f = good;
  f.dlc = 7;
  EXPECT_EQ(decode_status(f, 23).status, DecodeStatus::kWrongLength);
  f.dlc = 0;
  EXPECT_EQ(decode_status(f, 23).status, DecodeStatus::kWrongLength);
  f.dlc = 200;  // a corrupt frame: never read past data[8]
  EXPECT_EQ(decode_status(f, 23).status, DecodeStatus::kBadDlc);
  EXPECT_EQ(decode_command(f, 23).status, DecodeStatus::kBadDlc);

  EXPECT_EQ(decode_status(good, 24).status, DecodeStatus::kOtherController);
  EXPECT_EQ(decode_status_4(good, 23).status, DecodeStatus::kWrongPacket);
  EXPECT_EQ(decode_status_5(good, 23).status, DecodeStatus::kWrongPacket);
  EXPECT_EQ(decode_command(good, 23).status, DecodeStatus::kWrongPacket);

  f = good;
  f.id = (23U | (14U << 8)) | kCanEffFlag;  // STATUS_2: not one of ours
  EXPECT_EQ(decode_status(f, 23).status, DecodeStatus::kUnknownPacket);
  EXPECT_EQ(decode_feedback(f, 23).status, DecodeStatus::kUnknownPacket);
  EXPECT_EQ(decode_command(f, 23).status, DecodeStatus::kUnknownPacket);
  f.id = (23U | (0x1FFFFU << 8)) | kCanEffFlag;  // a packet id beyond 8 bits
  EXPECT_EQ(decode_feedback(f, 23).status, DecodeStatus::kUnknownPacket);

  f = good;
  f.id = 0x717;  // standard id with the same low bits
  EXPECT_EQ(decode_status(f, 23).status, DecodeStatus::kNotExtended);
  EXPECT_EQ(decode_feedback(f, 23).status, DecodeStatus::kNotExtended);
  EXPECT_EQ(decode_command(f, 23).status, DecodeStatus::kNotExtended);

  f = good;
  f.id |= kCanRtrFlag;
  EXPECT_EQ(decode_status(f, 23).status, DecodeStatus::kRemoteFrame);
  f = good;
  f.id = kCanErrFlag | kCanErrBusOff;
  EXPECT_EQ(decode_feedback(f, 23).status, DecodeStatus::kErrorFrame);
  EXPECT_EQ(decode_command(f, 23).status, DecodeStatus::kErrorFrame);

  CanFrame cmd;
  ASSERT_TRUE(encode_set_rpm(23, 1000.0, &cmd));
  cmd.dlc = 8;
  EXPECT_EQ(decode_command(cmd, 23).status, DecodeStatus::kWrongLength);
  cmd.dlc = 3;
  EXPECT_EQ(decode_command(cmd, 23).status, DecodeStatus::kWrongLength);
  cmd.dlc = 4;
  EXPECT_EQ(decode_command(cmd, 22).status, DecodeStatus::kOtherController);
  EXPECT_EQ(decode_feedback(cmd, 23).status, DecodeStatus::kWrongPacket);
}

TEST(VescCodec, CommandsToBroadcastReachEveryController) {
  CanFrame f;
  ASSERT_TRUE(encode_set_current_brake(kBroadcastId, 5.0, &f));
  const auto d = decode_command(f, 9);
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(d.value.target_id, kBroadcastId);
  EXPECT_DOUBLE_EQ(d.value.value, 5.0);
  // Status frames have no broadcast: 255 is just another controller.
  ASSERT_TRUE(encode_status(kBroadcastId, Status{}, &f));
  EXPECT_EQ(decode_status(f, 9).status, DecodeStatus::kOtherController);
}

TEST(VescCodec, FeedbackDispatch) {
  CanFrame f;
  ASSERT_TRUE(encode_status_4(3, Status4{50.0, 40.0, 2.0, 10.0}, &f));
  const auto d = decode_feedback(f, 3);
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(d.value.packet, PacketId::kStatus4);
  EXPECT_DOUBLE_EQ(d.value.status_4.temp_fet_c, 50.0);
  ASSERT_TRUE(encode_status_5(3, Status5{42, 16.8}, &f));
  const auto d5 = decode_feedback(f, 3);
  ASSERT_TRUE(d5.ok());
  EXPECT_EQ(d5.value.packet, PacketId::kStatus5);
  EXPECT_EQ(d5.value.status_5.tachometer, 42);
}

TEST(VescCodec, DescribeLines) {
  CanFrame f;
  ASSERT_TRUE(encode_set_rpm(23, 4614.0, &f));
  EXPECT_EQ(describe(f), "SET_RPM id=23 erpm=4614");
  ASSERT_TRUE(encode_status(23, Status{-4614.0, 1.5, -0.25}, &f));
  EXPECT_EQ(describe(f), "STATUS id=23 erpm=-4614 current=1.5 A duty=-0.250");
  f.dlc = 6;
  EXPECT_EQ(describe(f), "STATUS id=23 malformed (wrong length)");
  f.id = 0x123;
  EXPECT_EQ(describe(f), "");
  f.id = (23U | (14U << 8)) | kCanEffFlag;
  EXPECT_EQ(describe(f), "VESC packet=14 id=23 (unknown)");
}

}  // namespace
}  // namespace mpog::hw::vesc
