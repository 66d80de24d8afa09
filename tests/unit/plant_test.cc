// The mock plant's library (sim/vesc_emulator.h, sim/plant.h) with time passed in: the VESC
// emulator's lags, limits, timeout (coast / brake, steering holds, servo commands do not reset
// it), STATUS schedule and content, malformed frames; the plant's mapping from the VESC to the
// bicycle, scripted cars, collisions and events, configuration errors; no allocation once warm.
#include "sim/plant.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <random>
#include <stdexcept>
#include <string>

#include "sim/vesc_emulator.h"
#include "tests/support/alloc_counter.h"

namespace mpog::sim {
namespace {

using hw::CanFrame;
namespace vesc = hw::vesc;

constexpr uint8_t kId = 23;
constexpr int64_t kStepNs = 5000000;  // 200 Hz
constexpr double kDt = 0.005;
constexpr int64_t kMs = 1000000;
constexpr double kGain = 4614.0;
constexpr double kOneOverE = 0.36787944117144233;

VescEmulatorConfig test_config() {
  VescEmulatorConfig c;
  c.controller_id = kId;
  return c;
}

CanFrame rpm_frame(double erpm, uint8_t id = kId) {
  CanFrame f;
  EXPECT_TRUE(vesc::encode_set_rpm(id, erpm, &f));
  return f;
}
CanFrame servo_frame(double pos) {
  CanFrame f;
  EXPECT_TRUE(vesc::encode_set_servo_pos(kId, pos, 0, &f));
  return f;
}

// Steps the emulator from t to t + duration at 200 Hz; returns the new time.
int64_t run_for(VescEmulator* e, int64_t t_ns, int64_t duration_ns) {
  const int64_t end = t_ns + duration_ns;
  while (t_ns < end) {
    t_ns += kStepNs;
    e->step(t_ns, kDt);
  }
  return t_ns;
}

// Keeps a speed commanded at 50 Hz for `duration_ns` (as a tracker does).
int64_t command_for(VescEmulator* e, int64_t t_ns, int64_t duration_ns, double erpm) {
  const int64_t end = t_ns + duration_ns;
  while (t_ns < end) {
    if (t_ns % (20 * kMs) == 0) e->handle_frame(rpm_frame(erpm), t_ns);
    t_ns += kStepNs;
    e->step(t_ns, kDt);
  }
  return t_ns;
}

TEST(VescEmulator, SpeedStepResponseReaches63PercentAtTheTimeConstant) {
  VescEmulatorConfig c = test_config();
  c.speed_time_constant_s = 0.15;  // 30 steps of 5 ms
  VescEmulator e(c);
  ASSERT_EQ(e.handle_frame(rpm_frame(kGain), 0).outcome, FrameOutcome::kApplied);
  run_for(&e, 0, 150 * kMs);
  EXPECT_NEAR(e.erpm() / kGain, 1.0 - kOneOverE, 1e-9);
  EXPECT_NEAR(e.speed_mps(), 1.0 - kOneOverE, 1e-9);
  run_for(&e, 150 * kMs, 300 * kMs);  // t = 3 tau
  EXPECT_NEAR(e.erpm() / kGain, 1.0 - kOneOverE * kOneOverE * kOneOverE, 1e-9);
  EXPECT_EQ(e.mode(), DriveMode::kRpm);
  EXPECT_FALSE(e.timed_out());
}

TEST(VescEmulator, ServoStepResponseReaches63PercentAtTheTimeConstant) {
  VescEmulatorConfig c = test_config();
  c.servo_time_constant_s = 0.05;
  VescEmulator e(c);
  const double start = c.steering_angle_to_servo_offset;
  EXPECT_DOUBLE_EQ(e.servo(), start);
  EXPECT_DOUBLE_EQ(e.steering_angle_rad(), 0.0);
  ASSERT_EQ(e.handle_frame(servo_frame(0.7), 0).outcome, FrameOutcome::kApplied);
  run_for(&e, 0, 50 * kMs);
  EXPECT_NEAR(e.servo(), start + (0.7 - start) * (1.0 - kOneOverE), 1e-9);
  run_for(&e, 50 * kMs, 1000 * kMs);
  EXPECT_NEAR(e.servo(), 0.7, 1e-9);
  // The inverse of the client's conversion: servo = -1.2135 angle + 0.5304.
  EXPECT_NEAR(e.steering_angle_rad(), (0.7 - 0.5304) / -1.2135, 1e-9);
}

TEST(VescEmulator, CommandsAreLimited) {
  VescEmulator e(test_config());
  e.handle_frame(rpm_frame(1e6), 0);
  EXPECT_DOUBLE_EQ(e.target_erpm(), 23250.0);
  int64_t t = command_for(&e, 0, 3000 * kMs, 1e6);
  EXPECT_LE(e.erpm(), 23250.0);
  EXPECT_NEAR(e.erpm(), 23250.0, 1.0);
  e.handle_frame(rpm_frame(-1e6), t);
  EXPECT_DOUBLE_EQ(e.target_erpm(), -23250.0);
  CanFrame duty;
  ASSERT_TRUE(vesc::encode_set_duty(kId, 3.0, &duty));
  e.handle_frame(duty, t);
  EXPECT_EQ(e.mode(), DriveMode::kDuty);
  EXPECT_DOUBLE_EQ(e.target_erpm(), 23250.0);  // duty 1 -> 25000 ERPM, then the ERPM limit
  // The servo: a peer may send any position; the emulator holds it to [0.15, 0.85].
  CanFrame f = servo_frame(0.5);
  f.data[3] = 0x03;  // 0x03E7 = 999 -> 0.999
  f.data[4] = 0xE7;
  e.handle_frame(f, t);
  EXPECT_DOUBLE_EQ(e.target_servo(), 0.85);
  e.handle_frame(servo_frame(0.0), t);
  EXPECT_DOUBLE_EQ(e.target_servo(), 0.15);
  t = run_for(&e, t, 1000 * kMs);
  EXPECT_NEAR(e.servo(), 0.15, 1e-9);
}

TEST(VescEmulator, TimeoutCoastsAndSteeringHolds) {
  VescEmulatorConfig c = test_config();
  c.timeout = std::chrono::milliseconds(500);
  c.timeout_mode = TimeoutMode::kCoast;
  VescEmulator e(c);
  e.handle_frame(servo_frame(0.4), 0);
  // The last command goes out at t = 1980 ms.
  int64_t t = command_for(&e, 0, 2000 * kMs, kGain);
  EXPECT_NEAR(e.speed_mps(), 1.0, 1e-3);
  const double servo_before = e.servo();
  EXPECT_NEAR(servo_before, 0.4, 1e-9);
  const int64_t last_command = 1980 * kMs;
  bool engaged = false;
  double previous = e.speed_mps();
  while (t < last_command + 2500 * kMs) {
    t += kStepNs;
    const auto r = e.step(t, kDt);
    if (t - last_command < 500 * kMs) {
      EXPECT_FALSE(r.timeout_engaged) << "at " << (t - last_command) / kMs << " ms";
      EXPECT_EQ(e.mode(), DriveMode::kRpm);
    }
    if (r.timeout_engaged) {
      EXPECT_FALSE(engaged);
      EXPECT_EQ(t - last_command, 500 * kMs);
      engaged = true;
    }
    if (engaged) {
      EXPECT_EQ(e.mode(), DriveMode::kReleased);
      EXPECT_LE(e.speed_mps(), previous);  // coasting: never speeds up
      EXPECT_GE(e.speed_mps(), 0.0);       // and never reverses
    }
    EXPECT_DOUBLE_EQ(e.servo(), servo_before);  // steering holds
    previous = e.speed_mps();
  }
  EXPECT_TRUE(engaged);
  EXPECT_TRUE(e.timed_out());
  EXPECT_EQ(e.counters().timeouts, 1u);
  // Coast model: dv/dt = -(0.3 + v / 4): v(t) = 2.2 exp(-t / 4) - 1.2 from 1 m/s, 0.134 m/s 2 s
  // after the timeout; it stops at 4 ln(2.2 / 1.2) = 2.42 s.
  EXPECT_GT(e.speed_mps(), 0.05);
  EXPECT_LT(e.speed_mps(), 0.25);
  t = run_for(&e, t, 1000 * kMs);
  EXPECT_EQ(e.speed_mps(), 0.0);
}

TEST(VescEmulator, TimeoutBrakesToAStopFasterThanCoasting) {
  VescEmulatorConfig c = test_config();
  c.timeout_mode = TimeoutMode::kBrake;
  c.timeout_brake_current_a = 10.0;  // 3 m/s^2 + rolling resistance + drag
  VescEmulator brake(c);
  c.timeout_mode = TimeoutMode::kCoast;
  VescEmulator coast(c);
  int64_t t = command_for(&brake, 0, 2000 * kMs, kGain);
  command_for(&coast, 0, 2000 * kMs, kGain);
  // 500 ms timeout after the last command (1980 ms), then 350 ms: 1 m/s at >= 3.3 m/s^2 stops in
  // under 0.31 s.
  const int64_t until = 1980 * kMs + 500 * kMs + 350 * kMs;
  const int64_t t0 = t;
  t = run_for(&brake, t0, until - t0);
  run_for(&coast, t0, until - t0);
  EXPECT_TRUE(brake.timed_out());
  EXPECT_EQ(brake.mode(), DriveMode::kBrake);
  EXPECT_EQ(brake.speed_mps(), 0.0);
  EXPECT_GT(coast.speed_mps(), 0.5);
}

TEST(VescEmulator, ServoCommandsDoNotResetTheTimeout) {
  VescEmulator e(test_config());
  e.handle_frame(rpm_frame(kGain), 0);
  int64_t t = 0;
  int64_t engaged_at = -1;
  while (t < 1000 * kMs) {
    if (t % (20 * kMs) == 0) e.handle_frame(servo_frame(0.45), t);  // servo at 50 Hz only
    t += kStepNs;
    if (e.step(t, kDt).timeout_engaged) engaged_at = t;
  }
  EXPECT_EQ(engaged_at, 500 * kMs);
  EXPECT_EQ(e.counters().servo_commands, 50u);
  EXPECT_EQ(e.counters().motor_commands, 1u);
  EXPECT_NEAR(e.servo(), 0.45, 1e-9);  // servo commands still apply while timed out
}

TEST(VescEmulator, AMotorCommandEndsTheTimeout) {
  VescEmulator e(test_config());
  EXPECT_TRUE(e.timed_out());  // nothing commanded yet
  auto r = e.handle_frame(rpm_frame(kGain), 0);
  EXPECT_TRUE(r.timeout_cleared);
  int64_t t = run_for(&e, 0, 600 * kMs);
  EXPECT_TRUE(e.timed_out());
  CanFrame brake;
  ASSERT_TRUE(vesc::encode_set_current_brake(kId, 5.0, &brake));
  r = e.handle_frame(brake, t);
  EXPECT_EQ(r.outcome, FrameOutcome::kApplied);
  EXPECT_TRUE(r.timeout_cleared);
  EXPECT_EQ(e.mode(), DriveMode::kBrake);
  EXPECT_FALSE(e.handle_frame(brake, t).timeout_cleared);  // only the first one clears it
  // A broadcast command reaches every VESC.
  r = e.handle_frame(rpm_frame(2 * kGain, vesc::kBroadcastId), t);
  EXPECT_EQ(r.outcome, FrameOutcome::kApplied);
  EXPECT_EQ(e.mode(), DriveMode::kRpm);
  EXPECT_DOUBLE_EQ(e.target_erpm(), 2 * kGain);
}

TEST(VescEmulator, StatusAt50HzOverASimulatedSecond) {
  for (const int64_t step_ns : {kStepNs, 1 * kMs, 2500000L}) {
    VescEmulator e(test_config());
    int status = 0, status4 = 0, status5 = 0;
    for (int64_t t = 0; t < 1000 * kMs; t += step_ns) {
      if (t > 0) e.step(t, static_cast<double>(step_ns) * 1e-9);
      CanFrame out[VescEmulator::kMaxStatusFrames];
      const int n = e.due_status(t, out);
      for (int k = 0; k < n; ++k) {
        const uint32_t id = out[k].id & hw::kCanEffMask;
        EXPECT_EQ(id & 0xFF, kId);
        status += (id >> 8) == 9;
        status4 += (id >> 8) == 16;
        status5 += (id >> 8) == 27;
      }
    }
    EXPECT_EQ(status, 50) << "step " << step_ns << " ns";
    EXPECT_EQ(status4, 50);
    EXPECT_EQ(status5, 50);
    EXPECT_EQ(e.counters().status_frames, 150u);
  }
}

TEST(VescEmulator, StatusCarriesTheStateTheClientDecodes) {
  VescEmulatorConfig c = test_config();
  c.input_voltage_v = 11.7;
  VescEmulator e(c);
  e.handle_frame(rpm_frame(kGain), 0);
  const int64_t t = command_for(&e, 0, 1000 * kMs, kGain);
  CanFrame out[VescEmulator::kMaxStatusFrames];
  ASSERT_EQ(e.due_status(t, out), 3);
  const auto s = vesc::decode_status(out[0], kId);
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s.value.erpm, std::round(e.erpm()));
  EXPECT_NEAR(s.value.duty, e.erpm() / c.erpm_at_full_duty, 1e-3);
  const auto s5 = vesc::decode_status_5(out[2], kId);
  ASSERT_TRUE(s5.ok());
  EXPECT_NEAR(s5.value.input_voltage_v, 11.7, 1e-9);
  // ~0.9 m/s average over 1 s: about 4150 ERPM -> 415 counts at 6 per electrical revolution.
  EXPECT_GT(s5.value.tachometer, 300);
  EXPECT_LT(s5.value.tachometer, 462);
  EXPECT_TRUE(vesc::decode_status_4(out[1], kId).ok());
  // Periodic STATUS off.
  c.status_rate_hz = 0.0;
  VescEmulator off(c);
  EXPECT_EQ(off.due_status(0, out), 0);
  EXPECT_EQ(off.due_status(5000 * kMs, out), 0);
  EXPECT_TRUE(off.status_now(&out[0]));
}

TEST(VescEmulator, MalformedFramesAreCountedAndIgnored) {
  VescEmulator e(test_config());
  e.handle_frame(rpm_frame(kGain), 0);
  const double target = e.target_erpm();

  CanFrame short_rpm = rpm_frame(9999);
  short_rpm.dlc = 3;
  EXPECT_EQ(e.handle_frame(short_rpm, 1).outcome, FrameOutcome::kMalformed);
  CanFrame unknown = rpm_frame(9999);
  unknown.id = hw::kCanEffFlag | (0x55u << 8) | kId;
  EXPECT_EQ(e.handle_frame(unknown, 1).outcome, FrameOutcome::kMalformed);
  EXPECT_EQ(e.handle_frame(rpm_frame(9999, kId + 1), 1).outcome, FrameOutcome::kIgnored);
  const uint8_t data[4] = {0, 0, 0x27, 0x0F};
  EXPECT_EQ(e.handle_frame(hw::make_standard_frame(kId, data, 4), 1).outcome,
            FrameOutcome::kIgnored);
  CanFrame rtr = rpm_frame(9999);
  rtr.id |= hw::kCanRtrFlag;
  EXPECT_EQ(e.handle_frame(rtr, 1).outcome, FrameOutcome::kMalformed);
  CanFrame long_dlc = rpm_frame(9999);
  long_dlc.dlc = 15;
  EXPECT_EQ(e.handle_frame(long_dlc, 1).outcome, FrameOutcome::kMalformed);
  CanFrame error;
  error.id = hw::kCanErrFlag | hw::kCanErrBusOff;
  error.dlc = 8;
  EXPECT_EQ(e.handle_frame(error, 1).outcome, FrameOutcome::kIgnored);
  CanFrame other_short = servo_frame(0.3);
  other_short.data[2] = 5;  // a short-buffer command other than COMM_SET_SERVO_POS
  EXPECT_EQ(e.handle_frame(other_short, 1).outcome, FrameOutcome::kUnsupported);
  CanFrame pos;
  ASSERT_TRUE(vesc::encode_set_pos(kId, 90.0, &pos));
  EXPECT_EQ(e.handle_frame(pos, 1).outcome, FrameOutcome::kUnsupported);
  CanFrame status;
  ASSERT_TRUE(vesc::encode_status(kId, vesc::Status{}, &status));
  EXPECT_EQ(e.handle_frame(status, 1).outcome, FrameOutcome::kIgnored);

  const auto& n = e.counters();
  EXPECT_EQ(n.malformed_frames, 4u);
  EXPECT_EQ(n.wrong_length, 1u);
  EXPECT_EQ(n.unknown_packet, 1u);
  EXPECT_EQ(n.ignored_frames, 4u);
  EXPECT_EQ(n.unsupported_commands, 2u);
  EXPECT_EQ(n.motor_commands, 1u);
  EXPECT_DOUBLE_EQ(e.target_erpm(), target);  // none of them changed the command
  EXPECT_EQ(e.mode(), DriveMode::kRpm);
  // An unsupported command does not keep the motor alive: the timeout still engages at 500 ms.
  int64_t t = 0;
  int64_t engaged_at = -1;
  while (t < 600 * kMs) {
    e.handle_frame(pos, t);
    t += kStepNs;
    if (e.step(t, kDt).timeout_engaged) engaged_at = t;
  }
  EXPECT_EQ(engaged_at, 500 * kMs);
}

TEST(VescEmulator, SeededRandomFramesNeverBreakIt) {
  VescEmulator e(test_config());
  std::mt19937 rng(20261213);
  std::uniform_int_distribution<uint32_t> word;
  constexpr int kFrames = 20000;
  for (int i = 0; i < kFrames; ++i) {
    CanFrame f;
    const uint32_t r = word(rng);
    // Mostly extended ids aimed at this controller, some anything at all.
    f.id = (r & 3) == 0 ? word(rng)
                        : (hw::kCanEffFlag | ((word(rng) % 40) << 8) |
                           ((r & 4) != 0 ? kId : (word(rng) & 0xFF)));
    f.dlc = static_cast<uint8_t>(word(rng) % 16);
    for (auto& b : f.data) b = static_cast<uint8_t>(word(rng));
    e.handle_frame(f, i * kMs);
    e.step(i * kMs + kMs, 0.001);
    ASSERT_TRUE(std::isfinite(e.erpm()));
    ASSERT_GE(e.erpm(), -23250.0);
    ASSERT_LE(e.erpm(), 23250.0);
    ASSERT_GE(e.servo(), 0.15);
    ASSERT_LE(e.servo(), 0.85);
  }
  const auto& n = e.counters();
  EXPECT_EQ(n.motor_commands + n.servo_commands + n.ignored_frames + n.malformed_frames +
                n.unsupported_commands,
            static_cast<uint64_t>(kFrames));
  EXPECT_GT(n.malformed_frames, 0u);
  EXPECT_GT(n.motor_commands, 0u);
}

TEST(VescEmulator, BadConfigurationNamesTheValue) {
  VescEmulatorConfig c = test_config();
  c.controller_id = 255;
  try {
    VescEmulator e(c);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& ex) {
    EXPECT_NE(std::string(ex.what()).find("controller_id"), std::string::npos) << ex.what();
    EXPECT_NE(std::string(ex.what()).find("255"), std::string::npos) << ex.what();
  }
  c = test_config();
  c.speed_time_constant_s = -0.1;
  EXPECT_THROW(validate(c), std::invalid_argument);
  c = test_config();
  c.timeout = std::chrono::nanoseconds(0);
  EXPECT_THROW(validate(c), std::invalid_argument);
  c = test_config();
  c.servo_min = 0.9;
  EXPECT_THROW(validate(c), std::invalid_argument);
}

// ---- The plant ----

PlantConfig one_vesc_car() {
  PlantConfig c;
  PlantCarConfig car;
  car.car_id = 0;
  car.lane = 0;
  car.start_s_m = 1.5;
  car.vesc = test_config();
  c.cars.push_back(car);
  return c;
}

TEST(Plant, CarSpeedAndSteeringFollowTheVesc) {
  Plant plant(one_vesc_car());
  EXPECT_EQ(plant.step_ns(), kStepNs);
  const double s0 = plant.state(0)[car::kS];
  CanFrame servo;
  ASSERT_TRUE(vesc::encode_set_servo_pos(kId, 0.5304 - 1.2135 * 0.1, 0, &servo));
  double distance = 0.0;
  for (int64_t t = 0; t < 2000 * kMs; t += kStepNs) {
    if (t % (20 * kMs) == 0) {
      plant.handle_frame(0, rpm_frame(kGain), t);
      plant.handle_frame(0, servo, t);
    }
    ASSERT_EQ(plant.advance_to(t + kStepNs), 1);
    // Every step the bicycle's speed and steering are the VESC's.
    ASSERT_DOUBLE_EQ(plant.state(0)[car::kV], plant.vesc(0)->speed_mps());
    ASSERT_DOUBLE_EQ(plant.state(0)[car::kZeta], plant.vesc(0)->steering_angle_rad());
    distance += plant.vesc(0)->speed_mps() * kDt;
  }
  EXPECT_NEAR(plant.state(0)[car::kV], 1.0, 1e-3);
  EXPECT_NEAR(plant.state(0)[car::kZeta], 0.1, 1e-3);
  // Arc length travelled ~ the integral of the speed (the car drifts off the centreline with its
  // steering, so not exactly).
  EXPECT_NEAR(plant.state(0)[car::kS] - s0, distance, 0.1);
  const nodes::VehicleState out = plant.output(0);
  EXPECT_NEAR(out.yaw_rate_radps, std::tan(0.1) / 0.33 * out.speed_mps, 1e-3);
  EXPECT_EQ(plant.steps(), 400u);
}

TEST(Plant, ScriptedCarFollowsItsProfile) {
  PlantConfig c;
  PlantCarConfig car;
  car.has_vesc = false;
  car.start_s_m = 1.0;
  car.script = SpeedProfile::parse("0,0,0; 1,1.0,0\n2,1.0,0.1  # hold after");
  car.follow_lane = false;  // the script's steering alone
  c.cars.push_back(car);
  Plant plant(c);
  plant.advance_to(500 * kMs);
  EXPECT_NEAR(plant.state(0)[car::kV], 0.5, 1e-9);
  EXPECT_NEAR(plant.state(0)[car::kZeta], 0.0, 1e-12);
  plant.advance_to(1000 * kMs);
  EXPECT_NEAR(plant.state(0)[car::kS], 1.0 + 0.5, 1e-3);  // the ramp: 0.5 m on a straight
  plant.advance_to(1500 * kMs);
  EXPECT_NEAR(plant.state(0)[car::kZeta], 0.05, 1e-9);
  plant.advance_to(3000 * kMs);
  EXPECT_NEAR(plant.state(0)[car::kV], 1.0, 1e-12);
  EXPECT_NEAR(plant.state(0)[car::kZeta], 0.1, 1e-12);
  EXPECT_EQ(plant.vesc(0), nullptr);
}

PlantConfig two_scripted_cars(double speed1) {
  PlantConfig c;
  for (int i = 0; i < 2; ++i) {
    PlantCarConfig car;
    car.car_id = static_cast<uint8_t>(i);
    car.lane = i;
    car.has_vesc = false;
    car.start_s_m = 1.5;  // 3 m before the merge point (4.5 m)
    car.script = SpeedProfile({{0.0, i == 0 ? 1.0 : speed1, 0.0}});
    c.cars.push_back(car);
  }
  return c;
}

TEST(Plant, SymmetricCarsCollideAtTheMergeAndEventsSayWhen) {
  Plant plant(two_scripted_cars(1.0));
  PlantEvent events[Plant::kEventCapacity];
  int collisions = 0, passes = 0;
  double first_collision_s = -1.0;
  for (int k = 0; k < 5 * 200; ++k) {
    plant.step();
    const int n = plant.take_events(events, Plant::kEventCapacity);
    for (int i = 0; i < n; ++i) {
      if (events[i].kind == PlantEventKind::kCollision) {
        ++collisions;
        EXPECT_EQ(events[i].car, 0);
        EXPECT_EQ(events[i].other, 1);
        EXPECT_LT(events[i].value, 0.6);
        if (first_collision_s < 0) first_collision_s = events[i].t_ns * 1e-9;
      }
      if (events[i].kind == PlantEventKind::kPassedMerge) {
        ++passes;
        EXPECT_NEAR(events[i].t_ns * 1e-9, 3.0, 0.006);  // 3 m at 1 m/s
      }
    }
  }
  EXPECT_EQ(collisions, 1);  // one contact, reported once
  EXPECT_EQ(passes, 2);
  // Oracle: the lanes are mirror images in y, so the centre distance is 2 |y| of lane 0's
  // centreline (the cars keep to it): contact where y(s) first drops below the radius 0.3 m.
  const Lane& lane = plant.road().lanes[0];
  double s_contact = 1.5;
  while (lane.at(s_contact).y_m >= 0.3) s_contact += 1e-4;
  EXPECT_NEAR(first_collision_s, s_contact - 1.5, 0.02);
  EXPECT_EQ(plant.collisions(), 1u);
}

TEST(Plant, NoCollisionWhenOneCarWaits) {
  Plant plant(two_scripted_cars(0.0));
  PlantEvent events[Plant::kEventCapacity];
  int passes = 0;
  for (int k = 0; k < 10 * 200; ++k) {
    plant.step();
    const int n = plant.take_events(events, Plant::kEventCapacity);
    for (int i = 0; i < n; ++i) {
      EXPECT_NE(events[i].kind, PlantEventKind::kCollision);
      passes += events[i].kind == PlantEventKind::kPassedMerge;
    }
  }
  EXPECT_EQ(passes, 1);
  EXPECT_EQ(plant.collisions(), 0u);
  EXPECT_FALSE(plant.in_collision(0, 1));
}

TEST(Plant, TimeoutEventsReachTheEventList) {
  Plant plant(one_vesc_car());
  plant.handle_frame(0, rpm_frame(kGain), 0);
  plant.advance_to(1000 * kMs);
  PlantEvent events[8];
  const int n = plant.take_events(events, 8);
  ASSERT_EQ(n, 2);
  EXPECT_EQ(events[0].kind, PlantEventKind::kTimeoutCleared);
  EXPECT_EQ(events[0].t_ns, 0);
  EXPECT_EQ(events[1].kind, PlantEventKind::kTimeoutEngaged);
  EXPECT_EQ(events[1].t_ns, 500 * kMs);
  EXPECT_EQ(plant.take_events(events, 8), 0);
}

TEST(Plant, BadConfigurationNamesTheValue) {
  PlantConfig c = one_vesc_car();
  c.rate_hz = 100.0;
  try {
    validate(c);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("rate_hz"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("100"), std::string::npos);
  }
  c = one_vesc_car();
  c.cars.push_back(c.cars[0]);
  c.cars[1].car_id = 1;
  c.cars[1].lane = 1;
  EXPECT_THROW(validate(c), std::invalid_argument);  // both VESCs are id 23
  c.cars[1].vesc.controller_id = 24;
  EXPECT_NO_THROW(validate(c));
  c.cars[1].car_id = 0;
  EXPECT_THROW(validate(c), std::invalid_argument);  // car id twice
  c = one_vesc_car();
  c.cars[0].lane = 2;
  EXPECT_THROW(validate(c), std::invalid_argument);
}

TEST(SpeedProfile, ParseErrorsNameThePoint) {
  auto message = [](const std::string& text) {
    try {
      SpeedProfile::parse(text);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no exception");
  };
  EXPECT_NE(message("0,1").find("'0,1'"), std::string::npos) << message("0,1");
  EXPECT_NE(message("0,x,0").find("'x'"), std::string::npos) << message("0,x,0");
  EXPECT_NE(message("1,1,0;0.5,1,0").find("must increase"), std::string::npos);
  EXPECT_NE(message("0,1,0.9").find("steer"), std::string::npos);
  EXPECT_NE(message("# nothing").find("at least one"), std::string::npos);
  try {
    SpeedProfile::load("/nonexistent/profile.csv");
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/profile.csv"), std::string::npos);
  }
  const SpeedProfile p = SpeedProfile::parse("0,0,0;2,1,0.2");
  EXPECT_DOUBLE_EQ(p.at(1.0).speed_mps, 0.5);
  EXPECT_DOUBLE_EQ(p.at(1.0).steer_rad, 0.1);
  EXPECT_DOUBLE_EQ(p.at(-1.0).speed_mps, 0.0);
  EXPECT_DOUBLE_EQ(p.at(10.0).speed_mps, 1.0);
}

TEST(Plant, StepsFramesAndStatusAllocateNothingOnceWarm) {
  if (!test::kCountAllocations) GTEST_SKIP() << "allocation counting is off under ASan";
  PlantConfig c = one_vesc_car();
  PlantCarConfig second = c.cars[0];
  second.car_id = 1;
  second.lane = 1;
  second.vesc.controller_id = kId + 1;
  c.cars.push_back(second);
  Plant plant(c);
  CanFrame out[VescEmulator::kMaxStatusFrames];
  PlantEvent events[16];
  const CanFrame rpm = rpm_frame(kGain);
  const CanFrame servo = servo_frame(0.45);
  int64_t t = 0;
  auto tick = [&]() {
    if (t % (20 * kMs) == 0) {
      plant.handle_frame(0, rpm, t);
      plant.handle_frame(0, servo, t);
      plant.handle_frame(1, rpm, t);  // another controller's: ignored
    }
    t += kStepNs;
    plant.advance_to(t);
    for (int i = 0; i < 2; ++i) plant.vesc(i)->due_status(t, out);
    plant.take_events(events, 16);
    (void)plant.output(0);
  };
  for (int k = 0; k < 50; ++k) tick();  // warm
  test::CountAllocations counter(test::AllocScope::kAllThreads);
  for (int k = 0; k < 400; ++k) tick();  // includes the car-1 timeout and car 0's motion
  counter.Stop();
  EXPECT_EQ(counter.new_calls(), 0);
}

}  // namespace
}  // namespace mpog::sim
