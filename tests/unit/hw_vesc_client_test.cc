// The VESC client (hw/vesc_client.h) against a VESC emulated on the other end of a mem bus: the
// F1TENTH conversions and limits, NaN/Inf rejection, brake, status feedback and health, and the
// configuration checks.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "hw/vesc_client.h"

namespace mpog::hw {
namespace {

using std::chrono::milliseconds;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr uint8_t kId = 23;

class VescClientTest : public ::testing::Test {
 protected:
  void SetUp() override {
    static int counter = 0;
    const std::string uri =
        "mem:vesc-client-" + std::to_string(::getpid()) + "-" + std::to_string(counter++);
    car_ = open_can_bus(uri);
    vesc_ = open_can_bus(uri);
    config_.controller_id = kId;
    client_ = std::make_unique<VescClient>(car_.get(), config_, &clock_);
  }

  // The next command the emulated VESC receives.
  vesc::Command next_command() {
    CanFrame f;
    EXPECT_EQ(vesc_->receive(&f, milliseconds(100)), CanStatus::kOk);
    const auto d = vesc::decode_command(f, kId);
    EXPECT_TRUE(d.ok()) << vesc::to_string(d.status);
    return d.value;
  }

  bool vesc_has_nothing() {
    CanFrame f;
    return vesc_->receive(&f, milliseconds(10)) == CanStatus::kTimeout;
  }

  void vesc_sends(const CanFrame& f) {
    ASSERT_EQ(vesc_->send(f, milliseconds(10)), CanStatus::kOk);
  }

  ManualClock clock_;
  VescClientConfig config_;
  std::unique_ptr<CanBus> car_;
  std::unique_ptr<CanBus> vesc_;
  std::unique_ptr<VescClient> client_;
};

TEST_F(VescClientTest, SpeedToErpmWithF1tenthGain) {
  ASSERT_EQ(client_->set_speed(2.0), CommandStatus::kSent);
  const vesc::Command c = next_command();
  EXPECT_EQ(c.kind, vesc::CommandKind::kRpm);
  EXPECT_DOUBLE_EQ(c.value, 9228.0);  // 4614 * 2
  ASSERT_EQ(client_->set_speed(-1.5), CommandStatus::kSent);
  EXPECT_DOUBLE_EQ(next_command().value, -6921.0);
  EXPECT_EQ(client_->counters().commands_sent, 2U);
  EXPECT_EQ(client_->counters().commands_clamped, 0U);
}

TEST_F(VescClientTest, SpeedIsLimitedToTheErpmRange) {
  ASSERT_EQ(client_->set_speed(10.0), CommandStatus::kSent);  // 46140 > 23250
  EXPECT_DOUBLE_EQ(next_command().value, 23250.0);
  ASSERT_EQ(client_->set_speed(-10.0), CommandStatus::kSent);
  EXPECT_DOUBLE_EQ(next_command().value, -23250.0);
  EXPECT_EQ(client_->counters().commands_clamped, 2U);
  bool clamped = false;
  EXPECT_DOUBLE_EQ(client_->speed_to_erpm(23250.0 / 4614.0, &clamped), 23250.0);
  EXPECT_FALSE(clamped);
}

TEST_F(VescClientTest, SteeringToServoWithF1tenthGainAndOffset) {
  ASSERT_EQ(client_->set_steering_angle(0.0), CommandStatus::kSent);
  vesc::Command c = next_command();
  EXPECT_EQ(c.kind, vesc::CommandKind::kServoPos);
  EXPECT_DOUBLE_EQ(c.value, 0.530);  // round(0.5304 * 1000) / 1000
  ASSERT_EQ(client_->set_steering_angle(0.2), CommandStatus::kSent);
  EXPECT_DOUBLE_EQ(next_command().value, 0.288);  // -1.2135 * 0.2 + 0.5304 = 0.2877
  EXPECT_NEAR(client_->steering_angle_to_servo(0.2), 0.2877, 1e-12);
  EXPECT_NEAR(client_->steering_angle_to_servo(-0.1), 0.65175, 1e-12);
}

TEST_F(VescClientTest, SteeringIsLimitedToTheServoRange) {
  ASSERT_EQ(client_->set_steering_angle(1.0), CommandStatus::kSent);  // -0.683 -> 0.15
  EXPECT_DOUBLE_EQ(next_command().value, 0.15);
  ASSERT_EQ(client_->set_steering_angle(-1.0), CommandStatus::kSent);  // 1.7439 -> 0.85
  EXPECT_DOUBLE_EQ(next_command().value, 0.85);
  EXPECT_EQ(client_->counters().commands_clamped, 2U);
}

TEST_F(VescClientTest, NonFiniteCommandsAreRejectedAndNothingIsSent) {
  EXPECT_EQ(client_->set_speed(kNaN), CommandStatus::kRejected);
  EXPECT_EQ(client_->set_speed(kInf), CommandStatus::kRejected);
  EXPECT_EQ(client_->set_steering_angle(kNaN), CommandStatus::kRejected);
  EXPECT_EQ(client_->set_steering_angle(-kInf), CommandStatus::kRejected);
  EXPECT_EQ(client_->brake(kNaN), CommandStatus::kRejected);
  EXPECT_EQ(client_->brake(-1.0), CommandStatus::kRejected);
  EXPECT_TRUE(vesc_has_nothing());
  EXPECT_EQ(client_->counters().commands_rejected, 6U);
  EXPECT_EQ(client_->counters().commands_sent, 0U);
  EXPECT_EQ(car_->stats().tx_frames, 0U);
}

TEST_F(VescClientTest, BrakeCurrentIsSentAndLimited) {
  ASSERT_EQ(client_->brake(5.0), CommandStatus::kSent);
  vesc::Command c = next_command();
  EXPECT_EQ(c.kind, vesc::CommandKind::kCurrentBrake);
  EXPECT_DOUBLE_EQ(c.value, 5.0);
  ASSERT_EQ(client_->brake(1000.0), CommandStatus::kSent);
  EXPECT_DOUBLE_EQ(next_command().value, config_.brake_current_max_a);
}

TEST_F(VescClientTest, StatusFeedbackAndHealth) {
  VescHealth h = client_->health();
  EXPECT_FALSE(h.status_received);
  EXPECT_EQ(h.status_age_ns, -1);
  EXPECT_FALSE(h.status_fresh);

  clock_.set_ns(1000000000);
  CanFrame f;
  ASSERT_TRUE(vesc::encode_status(kId, vesc::Status{9228.0, 3.4, 0.125}, &f));
  vesc_sends(f);
  ASSERT_TRUE(vesc::encode_status_4(kId, vesc::Status4{41.5, 55.0, 1.2, 0.0}, &f));
  vesc_sends(f);
  ASSERT_TRUE(vesc::encode_status_5(kId, vesc::Status5{1234, 16.4}, &f));
  vesc_sends(f);
  EXPECT_EQ(client_->poll(), 3);
  const VescFeedback& fb = client_->feedback();
  ASSERT_TRUE(fb.has_status);
  EXPECT_DOUBLE_EQ(fb.erpm, 9228.0);
  EXPECT_DOUBLE_EQ(fb.speed_mps, 2.0);
  EXPECT_DOUBLE_EQ(fb.current_a, 3.4);
  EXPECT_DOUBLE_EQ(fb.duty, 0.125);
  EXPECT_EQ(fb.status_time_ns, 1000000000);
  ASSERT_TRUE(fb.has_status_4);
  EXPECT_DOUBLE_EQ(fb.status_4.temp_fet_c, 41.5);
  ASSERT_TRUE(fb.has_status_5);
  EXPECT_EQ(fb.status_5.tachometer, 1234);
  EXPECT_DOUBLE_EQ(fb.status_5.input_voltage_v, 16.4);

  clock_.advance_ns(50000000);
  h = client_->health();
  EXPECT_TRUE(h.status_received);
  EXPECT_EQ(h.status_age_ns, 50000000);
  EXPECT_TRUE(h.status_fresh);
  EXPECT_EQ(h.counters.status_frames, 3U);
  EXPECT_EQ(h.bus.state, BusState::kErrorActive);

  clock_.advance_ns(60000000);  // 110 ms > status_timeout 100 ms
  h = client_->health();
  EXPECT_FALSE(h.status_fresh);
  EXPECT_EQ(client_->poll(), 0);
}

TEST_F(VescClientTest, ForeignAndMalformedFramesAreCountedNotApplied) {
  CanFrame f;
  ASSERT_TRUE(vesc::encode_status(kId + 1, vesc::Status{100.0, 1.0, 0.1}, &f));  // other VESC
  vesc_sends(f);
  ASSERT_TRUE(vesc::encode_status(kId, vesc::Status{100.0, 1.0, 0.1}, &f));
  f.dlc = 6;  // ours, truncated
  vesc_sends(f);
  vesc_sends(make_standard_frame(0x123, nullptr, 0));  // not VESC traffic
  ASSERT_TRUE(vesc::encode_set_rpm(kId, 10.0, &f));    // a command (another client)
  vesc_sends(f);
  CanFrame err;
  err.id = kCanErrFlag | kCanErrBusOff;
  err.dlc = 8;
  vesc_sends(err);
  EXPECT_EQ(client_->poll(), 0);
  EXPECT_FALSE(client_->feedback().has_status);
  EXPECT_EQ(client_->counters().malformed_frames, 1U);
  EXPECT_EQ(client_->counters().ignored_frames, 3U);
  // The bus-off error frame is not returned to the client but shows in its health.
  EXPECT_EQ(client_->health().bus.state, BusState::kBusOff);
}

TEST_F(VescClientTest, FeedbackFiltersPassOnlyThisControllersStatus) {
  car_->set_filters(vesc_feedback_filters(kId));
  CanFrame f;
  ASSERT_TRUE(vesc::encode_status(kId + 1, vesc::Status{}, &f));
  vesc_sends(f);
  ASSERT_TRUE(vesc::encode_set_rpm(kId, 10.0, &f));
  vesc_sends(f);
  ASSERT_TRUE(vesc::encode_status_5(kId, vesc::Status5{}, &f));
  vesc_sends(f);
  EXPECT_EQ(client_->poll(), 1);
  EXPECT_EQ(client_->counters().ignored_frames, 0U);
}

TEST(VescClientConfigTest, DefaultsAreF1tenth) {
  const VescClientConfig c;
  EXPECT_DOUBLE_EQ(c.speed_to_erpm_gain, 4614.0);
  EXPECT_DOUBLE_EQ(c.speed_to_erpm_offset, 0.0);
  EXPECT_DOUBLE_EQ(c.steering_angle_to_servo_gain, -1.2135);
  EXPECT_DOUBLE_EQ(c.steering_angle_to_servo_offset, 0.5304);
  EXPECT_DOUBLE_EQ(c.servo_min, 0.15);
  EXPECT_DOUBLE_EQ(c.servo_max, 0.85);
  EXPECT_DOUBLE_EQ(c.erpm_min, -23250.0);
  EXPECT_DOUBLE_EQ(c.erpm_max, 23250.0);
  EXPECT_NO_THROW(validate(c));
}

void expect_invalid(const VescClientConfig& c, const std::string& key, const std::string& value) {
  try {
    validate(c);
    ADD_FAILURE() << key << ": no exception";
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(key), std::string::npos) << what;
    EXPECT_NE(what.find(value), std::string::npos) << what;
  }
}

TEST(VescClientConfigTest, BadValuesNameTheKey) {
  VescClientConfig c;
  c.speed_to_erpm_gain = 0.0;
  expect_invalid(c, "speed_to_erpm_gain", "0");
  c = VescClientConfig{};
  c.steering_angle_to_servo_gain = kNaN;
  expect_invalid(c, "steering_angle_to_servo_gain", "nan");
  c = VescClientConfig{};
  c.servo_min = 0.9;
  expect_invalid(c, "servo_min", "0.9");
  c = VescClientConfig{};
  c.servo_max = 1.5;
  expect_invalid(c, "servo_max", "1.5");
  c = VescClientConfig{};
  c.erpm_min = 100.0;
  c.erpm_max = -100.0;
  expect_invalid(c, "erpm_min", "100");
  c = VescClientConfig{};
  c.erpm_max = 1e12;
  expect_invalid(c, "erpm_max", "1e+12");
  c = VescClientConfig{};
  c.brake_current_max_a = -1.0;
  expect_invalid(c, "brake_current_max_a", "-1");
  c = VescClientConfig{};
  c.controller_id = 255;
  expect_invalid(c, "controller_id", "255");
  c = VescClientConfig{};
  c.status_timeout = std::chrono::nanoseconds::zero();
  expect_invalid(c, "status_timeout", "0");
  c = VescClientConfig{};
  c.speed_to_erpm_offset = kInf;
  expect_invalid(c, "speed_to_erpm_offset", "inf");
}

TEST(VescClientConfigTest, ConstructorValidatesAndNeedsABusAndAClock) {
  ManualClock clock;
  auto bus = open_can_bus("mem:vesc-ctor-" + std::to_string(::getpid()));
  VescClientConfig bad;
  bad.speed_to_erpm_gain = 0.0;
  EXPECT_THROW(VescClient(bus.get(), bad, &clock), std::invalid_argument);
  EXPECT_THROW(VescClient(nullptr, VescClientConfig{}, &clock), std::invalid_argument);
  EXPECT_THROW(VescClient(bus.get(), VescClientConfig{}, nullptr), std::invalid_argument);
}

}  // namespace
}  // namespace mpog::hw
