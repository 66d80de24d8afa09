// The stack's node classes (nodes/) without DDS: the tracker over a mem: CAN bus with the VESC's
// side decoding every frame (tracking, the plan watchdog's stop ramp, bad samples never reaching
// the motor), and the NE farm feeding the planner in-process with injected times (fresh plans, the
// stale-modes tail, then braking), allocation-free once warm.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <type_traits>
#include <vector>

#include "common/car_setup.h"
#include "common/clock.h"
#include "hw/can_bus.h"
#include "hw/vesc.h"
#include "hw/vesc_client.h"
#include "nodes/delay_line.h"
#include "nodes/farm_node.h"
#include "nodes/planner_node.h"
#include "nodes/tracker_node.h"
#include "tests/support/alloc_counter.h"

namespace mpog::nodes {
namespace {

constexpr int64_t kMs = 1'000'000;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

class TrackerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    static int counter = 0;
    const std::string uri =
        "mem:tracker-" + std::to_string(::getpid()) + "-" + std::to_string(counter++);
    car_bus_ = hw::open_can_bus(uri);
    vesc_bus_ = hw::open_can_bus(uri);
    vcfg_.controller_id = kId;
    vesc_ = std::make_unique<hw::VescClient>(car_bus_.get(), vcfg_, &clock_);
    clock_.set_ns(10'000 * kMs);
    node_ = std::make_unique<TrackerNode>(params_, vesc_.get(), &clock_);
  }

  // A straight plan along +x at speed v from the car's position, starting now.
  void MakePlan(double v, double y = 0.0) {
    plan_.car_id = 0;
    plan_.seq = plan_.seq + 1;
    plan_.stamp_ns = clock_.now_ns();
    plan_.start_stamp_ns = clock_.now_ns();
    plan_.dt_s = 0.05;
    plan_.flags = 0;
    plan_.num_points = 20;
    for (int k = 0; k < 20; ++k) {
      PlanPoint& p = plan_.points[k];
      p.px_m = x_ + v * 0.05 * k;
      p.py_m = y;
      p.heading_rad = 0.0;
      p.speed_mps = v;
      p.steer_rad = 0.0;
      p.steer_rate_radps = 0.0;
      p.accel_mps2 = 0.0;
    }
  }
  void SendState(double v) {
    state_.car_id = 0;
    state_.stamp_ns = clock_.now_ns();
    state_.seq = state_.seq + 1;
    state_.px_m = x_;
    state_.py_m = 0.0;
    state_.heading_rad = 0.0;
    state_.speed_mps = v;
    state_.lane_id = kNoLane;
    node_->on_state(state_);
  }
  // 20 ms on, the car at rest: a state, a fresh 1 m/s plan (accepted), one tick.
  void FreshPlanTick() {
    clock_.advance_ns(20 * kMs);
    SendState(0.0);
    MakePlan(1.0);
    ASSERT_TRUE(node_->on_plan(plan_));
    node_->tick();
  }
  // Every command the VESC received since the last call, decoded (the test fails on any frame
  // that does not decode or carries a non-finite value).
  std::vector<hw::vesc::Command> Commands() {
    std::vector<hw::vesc::Command> out;
    hw::CanFrame f;
    while (vesc_bus_->receive(&f, hw::CanBus::kNoWait) == hw::CanStatus::kOk) {
      const auto d = hw::vesc::decode_command(f, kId);
      EXPECT_TRUE(d.ok()) << hw::vesc::to_string(d.status);
      EXPECT_TRUE(std::isfinite(d.value.value));
      out.push_back(d.value);
    }
    return out;
  }
  double LastErpm() {
    double erpm = kNaN;
    for (const auto& c : Commands()) {
      if (c.kind == hw::vesc::CommandKind::kRpm) erpm = c.value;
    }
    return erpm;
  }

  static constexpr uint8_t kId = 1;
  ManualClock clock_;
  hw::VescClientConfig vcfg_;
  std::unique_ptr<hw::CanBus> car_bus_, vesc_bus_;
  std::unique_ptr<hw::VescClient> vesc_;
  TrackerParams params_;
  std::unique_ptr<TrackerNode> node_;
  EgoPlan plan_;
  VehicleState state_;
  double x_ = 0.0;
};

// Stamps come from other processes' clocks (docs/stack.md, "Time"). With the planner's clock off
// by up to the declared maximum skew (50 ms) either way, a plan 180 ms old is still fresh and one
// 210 ms old is stale (the limit is 200 ms); a plan that arrives more than the limit plus twice
// the skew late (here 350 ms) is stale at once. A
// plain now - stamp would call the first stale with the planner 50 ms behind. Past the declared
// skew the samples are counted.
TEST_F(TrackerTest, StalenessHoldsWithTheClocksOffsetWithinTheDeclaredSkew) {
  ASSERT_DOUBLE_EQ(params_.max_clock_skew_s, 0.05);
  ASSERT_DOUBLE_EQ(params_.plan_timeout_s, 0.2);
  const int64_t latency = 2 * kMs;
  for (const int64_t planner_offset : {-50 * kMs, 50 * kMs, 0 * kMs}) {
    SetUp();  // a fresh tracker
    FreshPlanTick();
    // The planner's plan: stamped on its clock, received `latency` later on ours.
    clock_.advance_ns(20 * kMs);
    SendState(0.0);
    MakePlan(1.0);
    plan_.stamp_ns = clock_.now_ns() + planner_offset - latency;
    plan_.start_stamp_ns = plan_.stamp_ns;
    ASSERT_TRUE(node_->on_plan(plan_));
    for (int k = 0; k < 18; ++k) {  // 180 ms with states but no new plan
      clock_.advance_ns(10 * kMs);
      SendState(0.0);
      node_->tick();
    }
    EXPECT_EQ(node_->watchdog(), kWatchdogOk)
        << "offset " << planner_offset / kMs << " ms: plan age " << node_->status().plan_age_ns;
    for (int k = 0; k < 3; ++k) {  // 210 ms
      clock_.advance_ns(10 * kMs);
      SendState(0.0);
      node_->tick();
    }
    EXPECT_EQ(node_->watchdog(), kWatchdogStalePlan) << "offset " << planner_offset / kMs;
    EXPECT_EQ(node_->skewed_samples(), 0u);

    // A plan delivered 350 ms after it was made is stale as it arrives.
    SetUp();
    FreshPlanTick();
    clock_.advance_ns(20 * kMs);
    SendState(0.0);
    MakePlan(1.0);
    plan_.stamp_ns = clock_.now_ns() + planner_offset - 350 * kMs;
    plan_.start_stamp_ns = plan_.stamp_ns;
    ASSERT_TRUE(node_->on_plan(plan_));
    node_->tick();
    EXPECT_EQ(node_->watchdog(), kWatchdogStalePlan) << "offset " << planner_offset / kMs;
  }
  // The planner's clock 80 ms ahead: beyond the declared skew, counted (and warned about).
  SetUp();
  FreshPlanTick();
  clock_.advance_ns(20 * kMs);
  MakePlan(1.0);
  plan_.stamp_ns = clock_.now_ns() + 80 * kMs;
  ASSERT_TRUE(node_->on_plan(plan_));
  node_->tick();
  EXPECT_EQ(node_->skewed_samples(), 1u);
  EXPECT_EQ(node_->status().skewed_samples, 1u);
}

// The safety layer (SafetyParams), on states alone: car 1 stopped on the shared lane 1.2 m ahead
// (gap 0.6 m between the edges): at 1.5 m/s the braking need is 0.15 + 0.45 + 0.1 = 0.7 m > 0.6,
// so the speed command ramps down although the plan says 1.5 m/s; once car 1 drives off, it
// releases. A car alongside, still approaching the merge, is the game's: no override. Off: none.
class SafetyTest : public TrackerTest {
 protected:
  void SetUp() override {
    params_.num_cars = 2;
    params_.safety.num_lanes = 2;
    params_.safety.conflict_s_m = {4.5, 4.5};
    params_.safety.zone_start_m = {-2.1, -2.1};
    TrackerTest::SetUp();
  }
  // Car 0 (ours) at s on lane 0 moving at v; car 1 at s1 on lane 1 at v1.
  void States(double s0, double v0, double s1, double v1) {
    clock_.advance_ns(10 * kMs);
    VehicleState a;
    a.car_id = 0;
    a.stamp_ns = clock_.now_ns();
    a.seq = ++seq_;
    a.px_m = x_;
    a.speed_mps = v0;
    a.lane_id = 0;
    a.s_m = s0;
    node_->on_state(a);
    VehicleState b = a;
    b.car_id = 1;
    b.lane_id = 1;
    b.s_m = s1;
    b.speed_mps = v1;
    node_->on_state(b);
  }
  double SpeedCommand() {
    MakePlan(1.5);
    node_->on_plan(plan_);
    node_->tick();
    return node_->status().speed_cmd_mps;
  }
  uint32_t seq_ = 0;
};

// The latch's resume condition includes a clear path, and an explicit resume command releases it
// at once when a fresh plan, a fresh state and a clear path are there.
TEST_F(SafetyTest, ALatchedStopResumesOnAClearPathOrACommand) {
  auto latch = [&] {
    States(5.0, 0.0, 20.0, 2.0);
    SpeedCommand();                // commanded once
    clock_.advance_ns(300 * kMs);  // no plan for 0.3 s: a stale-plan stop
    States(5.0, 0.0, 20.0, 2.0);
    node_->tick();
    ASSERT_TRUE(node_->latched());
  };
  latch();
  // A resume command with fresh plans and a clear path: released on the next tick.
  States(5.0, 0.0, 20.0, 2.0);
  node_->request_resume();
  SpeedCommand();
  EXPECT_FALSE(node_->latched());
  EXPECT_EQ(node_->status().resumes, 1u);
  EXPECT_EQ(node_->watchdog(), kWatchdogOk);
  // Latched again, with car 1 stopped just ahead on the shared lane: neither the command nor
  // many fresh plans release it while the path is not clear.
  SetUp();
  latch();
  for (int k = 0; k < 30; ++k) {
    States(5.0, 0.0, 5.65, 0.0);  // 0.05 m between the edges (the margin is 0.1 m)
    if (k == 3) node_->request_resume();
    SpeedCommand();
  }
  EXPECT_TRUE(node_->latched());
  EXPECT_EQ(node_->watchdog(), kWatchdogLatched);
  // Car 1 drives off: the fresh plans release it.
  for (int k = 0; k < 12; ++k) {
    States(5.0, 0.0, 12.0, 2.0);
    SpeedCommand();
  }
  EXPECT_FALSE(node_->latched());
}

TEST_F(SafetyTest, BrakesForAStoppedCarAheadAndReleasesWhenItLeaves) {
  States(5.0, 1.5, 6.2, 0.0);  // both past the merge point (4.5), car 1 stopped 1.2 m ahead
  double v = SpeedCommand();
  EXPECT_TRUE(node_->safety_override());
  EXPECT_EQ(node_->status().safety_overrides, 1u);
  EXPECT_NEAR(node_->status().safety_gap_m, 0.6, 1e-9);
  for (int k = 0; k < 20; ++k) {  // 0.2 s: the command falls at 2.5 m/s^2
    States(5.0, 1.5, 6.2, 0.0);
    const double next = SpeedCommand();
    EXPECT_LE(next, v + 1e-12);
    v = next;
  }
  EXPECT_LT(v, 1.5 - 2.5 * 0.15);
  States(5.0, 1.5, 9.0, 2.0);  // car 1 drives off: 3.4 m of gap
  EXPECT_NEAR(SpeedCommand(), 1.5, 1e-9);
  EXPECT_FALSE(node_->safety_override());
  EXPECT_EQ(node_->status().safety_overrides, 1u);
}

// Crossing lanes (an intersection box): a car past the box on another lane has left this car's
// path once its lane has parted from ours (zone_end_m), even when it is stopped just ahead in
// progress; inside the box it is still an obstacle.
TEST_F(SafetyTest, ACarPastTheBoxOnAnotherLaneIsNoObstacleOnceTheLanesHaveParted) {
  params_.safety.zone_start_m = {-0.35, -0.35};
  params_.safety.zone_end_m = {0.35, 0.35};
  TrackerTest::SetUp();
  States(4.4, 1.5, 4.7, 0.0);  // car 1 stopped inside the box (p = 0.2), car 0 0.1 m before it
  SpeedCommand();
  EXPECT_TRUE(node_->safety_override());
  SetUp();
  params_.safety.zone_start_m = {-0.35, -0.35};
  params_.safety.zone_end_m = {0.35, 0.35};
  TrackerTest::SetUp();
  States(4.4, 1.5, 5.2, 0.0);  // car 1 stopped past the box on its own lane (p = 0.7)
  EXPECT_NEAR(SpeedCommand(), 1.5, 1e-9);
  EXPECT_FALSE(node_->safety_override());
}

// Crossing lanes (SafetyParams: box_start_m, box_end_m): the car that reaches its box later (at
// the present speeds, by more than the tie band) brakes at its braking distance, down to the
// speed at which it arrives as the other leaves, and holds that; the earlier car, a car standing
// before its box, a car past its box and lanes that stay joined (no box) brake no one.
TEST_F(SafetyTest, AtACrossingTheLaterCarYieldsDownToTheSpeedThatArrivesAsTheOtherLeaves) {
  auto crossing = [&](bool boxes) {
    SetUp();
    params_.safety.zone_start_m = {-0.35, -0.35};
    params_.safety.zone_end_m = {0.35, 0.35};
    params_.safety.box_start_m[0][1] = params_.safety.box_start_m[1][0] = boxes ? -0.69 : 0.0;
    params_.safety.box_end_m[0][1] = params_.safety.box_end_m[1][0] = boxes ? 0.69 : 0.0;
    TrackerTest::SetUp();
  };
  // Car 1 0.9 m before the centre at 2 m/s reaches its box (widened by the 0.1 m margin: from
  // -0.79 m) in 0.055 s and leaves it (0.79 m) in 0.845 s; car 0, 1.6 m before it at 1.5 m/s,
  // would arrive in 0.405 s, and is within its braking distance (0.15 + 0.45 + lag 0.225 +
  // margin 0.1 = 0.925 m > 0.81 m): it yields, at no less than 0.81 m / 0.845 s.
  crossing(true);
  const double floor = 0.81 / 0.845;
  double v = 1.5;
  for (int k = 0; k < 40; ++k) {
    States(2.9, 1.5, 3.6, 2.0);
    const double next = SpeedCommand();
    EXPECT_LE(next, v + 1e-12);
    EXPECT_GE(next, floor - 1e-9);
    v = next;
  }
  EXPECT_TRUE(node_->safety_override());
  EXPECT_NEAR(v, floor, 1e-9);
  // Car 0 arrives first: car 1 is the one to yield.
  crossing(true);
  States(3.6, 2.0, 2.9, 1.5);
  EXPECT_NEAR(SpeedCommand(), 1.5, 1e-9);
  EXPECT_FALSE(node_->safety_override());
  // Car 1 standing before its box, or past it: no constraint.
  crossing(true);
  States(2.9, 1.5, 3.6, 0.0);
  EXPECT_NEAR(SpeedCommand(), 1.5, 1e-9);
  States(2.9, 1.5, 5.3, 2.0);
  EXPECT_NEAR(SpeedCommand(), 1.5, 1e-9);
  // No boxes (lanes that stay joined, a merge): two moving cars before the merge are the game's.
  crossing(false);
  States(2.9, 1.5, 3.6, 2.0);
  EXPECT_NEAR(SpeedCommand(), 1.5, 1e-9);
  EXPECT_FALSE(node_->safety_override());
}

TEST_F(SafetyTest, CarsStillApproachingTheMergeAreTheGamesAndOffMeansOff) {
  States(1.0, 2.0, 1.1, 2.0);  // side by side 3.5 m before the merge point, both moving
  EXPECT_NEAR(SpeedCommand(), 1.5, 1e-9);
  EXPECT_FALSE(node_->safety_override());
  States(3.0, 2.0, 3.3, 2.0);  // inside the zone, both moving: still the game's
  EXPECT_NEAR(SpeedCommand(), 1.5, 1e-9);
  // Car 1's tracker says it is stopping it: from then on car 1 is an obstacle.
  TrackerStatus peer;
  peer.car_id = 1;
  peer.watchdog = kWatchdogStalePlan;
  ASSERT_TRUE(node_->on_peer_status(peer));
  States(3.0, 2.0, 3.3, 2.0);
  SpeedCommand();
  EXPECT_TRUE(node_->safety_override());
  // A tracker that says it drives, then falls silent: its car counts as stopping (its tracker is
  // dead or cut off, and its VESC's timeout brakes it) once peer_status_timeout_s has passed.
  SetUp();
  peer.watchdog = kWatchdogOk;
  peer.vesc_status_fresh = true;
  ASSERT_TRUE(node_->on_peer_status(peer));
  for (int k = 0; k < 15; ++k) {  // 0.15 s (10 ms per state)
    States(3.0, 2.0, 3.3, 2.0);
    SpeedCommand();
    EXPECT_FALSE(node_->safety_override()) << k;
  }
  for (int k = 0; k < 6; ++k) {
    States(3.0, 2.0, 3.3, 2.0);
    SpeedCommand();
  }
  EXPECT_TRUE(node_->safety_override());
  // The layer off: a stopped car ahead on the shared lane changes nothing.
  params_.safety.enabled = false;
  SetUp();
  States(5.0, 1.5, 6.2, 0.0);
  EXPECT_NEAR(SpeedCommand(), 1.5, 1e-9);
  EXPECT_FALSE(node_->safety_override());
}

// One plan writer per car (issue "No collision under faults" §4): plans from a second writer
// while the planner writes are counted and dropped (the car never follows them); after the
// planner fell silent for kWriterSwitchS, a new writer (a restarted planner) takes over.
TEST_F(TrackerTest, PlansFromASecondWriterAreDroppedUntilThePlannerFallsSilent) {
  const WriterId planner{1, 2, 3};
  const WriterId stray{9, 9, 9};
  SendState(0.0);
  MakePlan(1.0);
  ASSERT_TRUE(node_->on_plan(plan_, &planner));
  for (int k = 0; k < 10; ++k) {
    clock_.advance_ns(20 * kMs);
    SendState(1.0);
    MakePlan(k % 2 == 0 ? 3.0 : 1.0);  // the stray one asks for 3 m/s
    EXPECT_EQ(node_->on_plan(plan_, k % 2 == 0 ? &stray : &planner), k % 2 != 0);
    node_->tick();
    EXPECT_NEAR(node_->status().speed_cmd_mps, 1.0, 1e-9) << k;  // never the stray plan's
  }
  EXPECT_EQ(node_->status().foreign_plans, 5u);
  // The planner falls silent for 0.6 s: the next writer is followed.
  clock_.advance_ns(600 * kMs);
  SendState(1.0);
  MakePlan(2.0);
  EXPECT_TRUE(node_->on_plan(plan_, &stray));
  clock_.advance_ns(10 * kMs);
  SendState(1.0);
  MakePlan(2.0);
  EXPECT_TRUE(node_->on_plan(plan_, &stray));
  EXPECT_FALSE(node_->on_plan(plan_, &planner));  // now the old one is the stray
  EXPECT_EQ(node_->status().foreign_plans, 5u);   // (reported at the next tick)
}

TEST_F(TrackerTest, NoPlanCommandsNothingThenTracksPlanSpeedAndSteersTowardIt) {
  SendState(0.0);
  node_->tick();
  EXPECT_EQ(node_->watchdog(), kWatchdogNoPlan);
  EXPECT_TRUE(Commands().empty());  // no plan yet: the motor is not commanded at all

  MakePlan(1.5);
  ASSERT_TRUE(node_->on_plan(plan_));
  clock_.advance_ns(10 * kMs);
  SendState(1.5);
  node_->tick();
  EXPECT_EQ(node_->watchdog(), kWatchdogOk);
  const auto cmds = Commands();
  ASSERT_EQ(cmds.size(), 2u);
  EXPECT_EQ(cmds[0].kind, hw::vesc::CommandKind::kRpm);
  EXPECT_NEAR(cmds[0].value, 1.5 * 4614.0, 1.0);
  EXPECT_EQ(cmds[1].kind, hw::vesc::CommandKind::kServoPos);
  EXPECT_NEAR(cmds[1].value, 0.5304, 1e-3);  // straight ahead

  // A plan 0.5 m to the left: pure pursuit steers left (positive angle: servo below centre, the
  // F1TENTH gain is negative).
  MakePlan(1.5, 0.5);
  ASSERT_TRUE(node_->on_plan(plan_));
  node_->tick();
  EXPECT_GT(node_->status().steer_cmd_rad, 0.1);
  const auto c2 = Commands();
  ASSERT_EQ(c2.size(), 2u);
  EXPECT_LT(c2[1].value, 0.5304 - 0.1);
}

TEST_F(TrackerTest, StalePlanRampsTheCarToAStopWithinTheWatchdogLimit) {
  MakePlan(2.0);
  ASSERT_TRUE(node_->on_plan(plan_));
  SendState(2.0);
  node_->tick();
  EXPECT_NEAR(LastErpm(), 2.0 * 4614.0, 1.0);
  // The planner dies: no more plans; states keep coming every 10 ms.
  double last_erpm = 2.0 * 4614.0;
  int64_t stopped_at = -1;
  const int64_t start = clock_.now_ns();
  for (int k = 1; k <= 150; ++k) {
    clock_.advance_ns(10 * kMs);
    x_ += 0.02;
    SendState(std::max(0.0, 2.0 - 2.5 * (k * 0.01)));
    node_->tick();
    const double erpm = LastErpm();
    const double age_s = static_cast<double>(clock_.now_ns() - start) * 1e-9;
    if (age_s <= params_.plan_timeout_s) {
      EXPECT_EQ(node_->watchdog(), kWatchdogOk) << age_s;
    } else {
      EXPECT_EQ(node_->watchdog(), kWatchdogStalePlan) << age_s;
      EXPECT_LE(erpm, last_erpm + 1e-9);  // monotone ramp down
      if (erpm == 0.0 && stopped_at < 0) stopped_at = clock_.now_ns();
    }
    last_erpm = erpm;
  }
  ASSERT_GT(stopped_at, 0);
  // Stopped within the plan timeout + the ramp from the measured speed (+ one tick).
  const double bound_s = params_.plan_timeout_s + 2.0 / params_.brake_decel_mps2 + 0.02;
  EXPECT_LE(static_cast<double>(stopped_at - start) * 1e-9, bound_s);
  EXPECT_EQ(last_erpm, 0.0);
  EXPECT_TRUE(node_->latched());
  EXPECT_EQ(node_->status().watchdog_stops, 1u);
  EXPECT_EQ(node_->status().last_stop_cause, kWatchdogStalePlan);
  // The stop latches: one fresh plan (the planner continued or restarted) does not release it,
  // nor do resume_fresh_plans - 1; the car stays commanded to 0 throughout.
  for (int k = 1; k < params_.resume_fresh_plans; ++k) {
    FreshPlanTick();
    EXPECT_EQ(node_->watchdog(), kWatchdogLatched) << k;
    EXPECT_EQ(LastErpm(), 0.0) << k;
  }
  // A repeated (not newer) plan does not count.
  ASSERT_TRUE(node_->on_plan(plan_));
  node_->tick();
  EXPECT_EQ(node_->watchdog(), kWatchdogLatched);
  // The resume_fresh_plans-th consecutive fresh plan releases it: tracking resumes.
  FreshPlanTick();
  EXPECT_EQ(node_->watchdog(), kWatchdogOk);
  EXPECT_FALSE(node_->latched());
  EXPECT_EQ(node_->status().resumes, 1u);
  EXPECT_NEAR(LastErpm(), 1.0 * 4614.0, 1.0);
}

TEST_F(TrackerTest, AStaleGapWhileLatchedRestartsTheResumeCount) {
  MakePlan(1.0);
  ASSERT_TRUE(node_->on_plan(plan_));
  SendState(1.0);
  node_->tick();
  // Plans stop: a latched stale-plan stop.
  clock_.advance_ns(static_cast<int64_t>(params_.plan_timeout_s * 1e9) + 10 * kMs);
  SendState(1.0);
  node_->tick();
  ASSERT_EQ(node_->watchdog(), kWatchdogStalePlan);
  // resume_fresh_plans - 1 fresh plans, then another gap: the count starts again.
  for (int k = 1; k < params_.resume_fresh_plans; ++k) {
    FreshPlanTick();
  }
  clock_.advance_ns(static_cast<int64_t>(params_.plan_timeout_s * 1e9) + 10 * kMs);
  SendState(0.0);
  node_->tick();
  EXPECT_EQ(node_->watchdog(), kWatchdogStalePlan);
  for (int k = 1; k <= params_.resume_fresh_plans; ++k) {
    FreshPlanTick();
    EXPECT_EQ(node_->watchdog(), k < params_.resume_fresh_plans ? kWatchdogLatched : kWatchdogOk)
        << k;
  }
  EXPECT_EQ(node_->status().watchdog_stops, 1u);  // one stop, latched across the second gap
}

TEST_F(TrackerTest, PlansOutOfSequenceAreCountedAndStillFollowed) {
  MakePlan(1.0);
  ASSERT_TRUE(node_->on_plan(plan_));
  SendState(1.0);
  node_->tick();
  MakePlan(1.0);
  ASSERT_TRUE(node_->on_plan(plan_));
  EXPECT_EQ(node_->plan_seq_regressions(), 0u);
  // A second writer (or a restarted planner) starts its seq again: counted, reported, followed
  // (dropping it would leave a restarted planner unheard for good).
  clock_.advance_ns(10 * kMs);
  MakePlan(1.5);
  plan_.seq = 1;
  ASSERT_TRUE(node_->on_plan(plan_));
  SendState(1.0);
  node_->tick();
  EXPECT_EQ(node_->plan_seq_regressions(), 1u);
  EXPECT_EQ(node_->status().plan_seq_regressions, 1u);
  EXPECT_NEAR(LastErpm(), 1.5 * 4614.0, 1.0);
}

TEST(TrackerParamsTest, ResumeFreshPlansOutOfRangeIsRejected) {
  TrackerParams p;
  p.resume_fresh_plans = 0;
  EXPECT_THROW(validate(p), std::invalid_argument);
  p.resume_fresh_plans = 1001;
  EXPECT_THROW(validate(p), std::invalid_argument);
}

TEST_F(TrackerTest, BadSamplesAreCountedDroppedAndNeverReachTheMotor) {
  MakePlan(1.0);
  ASSERT_TRUE(node_->on_plan(plan_));
  SendState(1.0);
  node_->tick();
  EXPECT_NEAR(LastErpm(), 4614.0, 1.0);

  VehicleState bad = state_;
  bad.stamp_ns = clock_.now_ns() + 1;
  bad.speed_mps = kNaN;
  EXPECT_FALSE(node_->on_state(bad));
  bad.speed_mps = 1.0;
  bad.px_m = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(node_->on_state(bad));
  bad.px_m = 0.0;
  bad.car_id = 9;  // unknown car
  EXPECT_FALSE(node_->on_state(bad));
  bad.car_id = 0;
  bad.speed_mps = -40.0;  // impossible
  EXPECT_FALSE(node_->on_state(bad));
  EXPECT_EQ(node_->bad_states(), 4u);

  EgoPlan bad_plan = plan_;
  bad_plan.points[3].speed_mps = kNaN;
  EXPECT_FALSE(node_->on_plan(bad_plan));
  bad_plan = plan_;
  bad_plan.points[5].py_m = -std::numeric_limits<double>::infinity();
  EXPECT_FALSE(node_->on_plan(bad_plan));
  bad_plan = plan_;
  bad_plan.points[0].speed_mps = 1e9;
  EXPECT_FALSE(node_->on_plan(bad_plan));
  bad_plan = plan_;
  bad_plan.car_id = 1;  // another car's plan
  EXPECT_FALSE(node_->on_plan(bad_plan));
  bad_plan = plan_;
  bad_plan.dt_s = 0.0;
  EXPECT_FALSE(node_->on_plan(bad_plan));
  EXPECT_EQ(node_->bad_plans(), 4u);  // the other car's plan is ignored, not counted as bad

  // The tick after them still tracks the last good plan and state; every frame decodes finite.
  clock_.advance_ns(10 * kMs);
  node_->tick();
  EXPECT_EQ(node_->watchdog(), kWatchdogOk);
  EXPECT_NEAR(LastErpm(), 4614.0, 1.0);
  EXPECT_EQ(node_->status().bad_states, 4u);
  EXPECT_EQ(node_->status().bad_plans, 4u);
}

TEST_F(TrackerTest, PlanBeforeAnyStateCommandsNothing) {
  MakePlan(1.0);
  ASSERT_TRUE(node_->on_plan(plan_));
  node_->tick();
  EXPECT_EQ(node_->watchdog(), kWatchdogNoState);
  EXPECT_TRUE(Commands().empty());  // no speed to ramp from: the motor is left released
  SendState(1.0);
  node_->tick();
  EXPECT_EQ(node_->watchdog(), kWatchdogOk);
  EXPECT_NEAR(LastErpm(), 4614.0, 1.0);
}

TEST_F(TrackerTest, NoFreshStateStopsTheCar) {
  MakePlan(1.0);
  ASSERT_TRUE(node_->on_plan(plan_));
  SendState(1.0);
  node_->tick();
  clock_.advance_ns(static_cast<int64_t>(params_.state_timeout_s * 1e9) + 10 * kMs);
  plan_.stamp_ns = clock_.now_ns();  // the plan stays fresh
  ASSERT_TRUE(node_->on_plan(plan_));
  node_->tick();
  EXPECT_EQ(node_->watchdog(), kWatchdogNoState);
  EXPECT_LT(LastErpm(), 4614.0);
}

// The delay line (processing and actuation latency): an item issued at t comes out at the first
// release at or after t + D, never before, in issue order; a full line drops and counts.
TEST(DelayLine, ReleasesEachItemAtItsTimePlusTheDelayInOrder) {
  DelayLine<int> line(50 * kMs, DelayLine<int>::capacity_for(0.05, 100.0));
  ASSERT_TRUE(line.enabled());
  EXPECT_GE(line.capacity(), 6u);  // 5 items in flight at 100 Hz, and room for a late loop
  int out = -1;
  // Issued every 10 ms from t = 0; released on a 10 ms tick.
  std::vector<std::pair<int64_t, int>> released;
  for (int k = 0; k < 20; ++k) {
    const int64_t t = k * 10 * kMs;
    ASSERT_TRUE(line.push(t, k));
    while (line.pop_due(t, &out)) released.emplace_back(t, out);
  }
  ASSERT_EQ(released.size(), 15u);  // items 0..14 (15..19 are not due by 190 ms)
  for (std::size_t j = 0; j < released.size(); ++j) {
    EXPECT_EQ(released[j].second, static_cast<int>(j));                           // order kept
    EXPECT_EQ(released[j].first, static_cast<int64_t>(j) * 10 * kMs + 50 * kMs);  // at t + D
  }
  // A release between ticks: item 15 (issued at 150 ms) is due at 200 ms, not at 199 ms.
  EXPECT_FALSE(line.pop_due(199 * kMs, &out));
  ASSERT_TRUE(line.pop_due(200 * kMs, &out));
  EXPECT_EQ(out, 15);
  // A late release gets every due item, oldest first.
  std::vector<int> late;
  while (line.pop_due(10'000 * kMs, &out)) late.push_back(out);
  EXPECT_EQ(late, (std::vector<int>{16, 17, 18, 19}));
  // Full: the push is refused and counted, what is in the line stays.
  DelayLine<int> small(10 * kMs, 2);
  EXPECT_TRUE(small.push(0, 1));
  EXPECT_TRUE(small.push(1, 2));
  EXPECT_FALSE(small.push(2, 3));
  EXPECT_EQ(small.overflows(), 1u);
  EXPECT_TRUE(small.pop_due(10 * kMs, &out));
  EXPECT_EQ(out, 1);
  // No delay: no line (the nodes bypass it).
  EXPECT_FALSE(DelayLine<int>(0, 8).enabled());
  EXPECT_EQ(DelayLine<int>(0, 8).capacity(), 0u);
}

TEST(DelayLine, TheRuleNamesTheValue) {
  EXPECT_EQ(delay_error("d", 0.0, 3.0), "");
  EXPECT_EQ(delay_error("d", 3.0, 3.0), "");
  EXPECT_NE(delay_error("d", -0.005, 3.0).find("got -5 ms"), std::string::npos);
  EXPECT_NE(delay_error("d", 3.5, 3.0).find("must be in [0, 3000] ms"), std::string::npos);
  EXPECT_NE(delay_error("d", kNaN, 3.0), "");
}

// The tracker's command delay: the frames a delayed tracker sends at t are, frame for frame, the
// ones an undelayed tracker given the same states and plans sent at t - D; none before D.
TEST_F(TrackerTest, TheCommandDelaySendsEachTicksCommandsDLater) {
  TrackerParams delayed = params_;
  delayed.command_delay_s = 0.05;
  const std::string uri = "mem:tracker-delayed-" + std::to_string(::getpid());
  auto car_bus = hw::open_can_bus(uri);
  auto vesc_bus = hw::open_can_bus(uri);
  hw::VescClient vesc(car_bus.get(), vcfg_, &clock_);
  TrackerNode late(delayed, &vesc, &clock_);
  auto frames = [](hw::CanBus* bus) {
    std::vector<std::vector<uint8_t>> out;
    hw::CanFrame f;
    while (bus->receive(&f, hw::CanBus::kNoWait) == hw::CanStatus::kOk) {
      out.emplace_back(f.data.begin(), f.data.begin() + f.dlc);
      for (int b = 0; b < 4; ++b) out.back().push_back(static_cast<uint8_t>(f.id >> (8 * b)));
    }
    return out;
  };
  std::vector<std::vector<std::vector<uint8_t>>> on_time, delayed_frames;
  for (int k = 0; k < 30; ++k) {
    clock_.advance_ns(10 * kMs);
    // A plan whose speed changes every tick, so that every tick's command differs.
    MakePlan(0.5 + 0.05 * k, 0.02 * k);
    SendState(0.5 + 0.04 * k);
    late.on_state(state_);
    ASSERT_TRUE(node_->on_plan(plan_));
    ASSERT_TRUE(late.on_plan(plan_));
    node_->tick();
    late.tick();
    on_time.push_back(frames(vesc_bus_.get()));
    delayed_frames.push_back(frames(vesc_bus.get()));
  }
  for (int k = 0; k < 30; ++k) {
    if (k < 5) {
      EXPECT_TRUE(delayed_frames[static_cast<std::size_t>(k)].empty()) << "tick " << k;
    } else {
      ASSERT_FALSE(on_time[static_cast<std::size_t>(k - 5)].empty());
      EXPECT_EQ(delayed_frames[static_cast<std::size_t>(k)],
                on_time[static_cast<std::size_t>(k - 5)])
          << "tick " << k;
    }
  }
  // What the tracker decided is reported when it decides it (its status), sent D later.
  EXPECT_EQ(late.status().speed_cmd_mps, node_->status().speed_cmd_mps);
  EXPECT_EQ(late.delay_overflows(), 0u);
  // The state-to-command latency measures the command that reached the bus: D more.
  EXPECT_EQ(late.status().state_to_command_ns, 50 * kMs);
  EXPECT_EQ(node_->status().state_to_command_ns, 0);
}

TEST(TrackerParamsTest, ACommandDelayLongerThanTheHorizonIsRefused) {
  TrackerParams p;
  p.command_delay_s = 3.01;
  p.horizon_s = 3.0;
  EXPECT_THROW(validate(p), std::invalid_argument);
  p.command_delay_s = -0.01;
  EXPECT_THROW(validate(p), std::invalid_argument);
  p.command_delay_s = 3.0;
  EXPECT_NO_THROW(validate(p));
}

TEST_F(TrackerTest, WarmTickDoesNotAllocate) {
  if (!test::kCountAllocations) GTEST_SKIP() << "allocation counting is off under ASan";
  MakePlan(1.0);
  node_->on_plan(plan_);
  SendState(1.0);
  node_->tick();
  Commands();
  test::CountAllocations count;
  for (int k = 0; k < 20; ++k) {
    clock_.advance_ns(10 * kMs);
    SendState(1.0);
    MakePlan(1.0);  // a new plan (next seq) within the reserved capacity, as the planner sends
    node_->on_plan(plan_);
    node_->tick();
  }
  EXPECT_EQ(count.count(), 0);
}

// The same with a command delay: the delay line is sized at construction.
TEST_F(TrackerTest, WarmDelayedTickDoesNotAllocate) {
  if (!test::kCountAllocations) GTEST_SKIP() << "allocation counting is off under ASan";
  params_.command_delay_s = 0.2;
  node_ = std::make_unique<TrackerNode>(params_, vesc_.get(), &clock_);
  MakePlan(1.0);
  node_->on_plan(plan_);
  SendState(1.0);
  node_->tick();
  test::CountAllocations count;
  for (int k = 0; k < 60; ++k) {  // 0.6 s: the line fills to its 20 commands and releases
    clock_.advance_ns(10 * kMs);
    SendState(1.0);
    MakePlan(1.0);
    node_->on_plan(plan_);
    node_->tick();
  }
  EXPECT_EQ(count.count(), 0);
  EXPECT_FALSE(Commands().empty());
  EXPECT_EQ(node_->delay_overflows(), 0u);
}

// The NE farm and the planner of car 0 in one process, times injected, in a game of N cars (the
// scenario's): car 0 drives its plan's first control, every other car holds its speed, from the
// scenario's start at 2 m/s.
template <int N>
const char* ScenarioOf();
template <>
const char* ScenarioOf<2>() {
  return "merge2";
}
template <>
const char* ScenarioOf<3>() {
  return "merge3";
}

// A farm tick whose modes are settled: the farm's first solves (and its cold starts after a
// change of its fixed cars) are spread over ticks (FarmParams::spread_first_solves), so it ticks
// again at t while they are pending; true when the last tick published (the farm publishes
// nothing before every mode's first solution, and modes still re-solving are invalid).
template <int N>
bool TickFarm(FarmNode<N>& farm, int64_t t, const Clock& clock) {
  for (int k = 0; k < 100; ++k) {
    const bool published = farm.tick(t, clock);
    if (!farm.first_solves_pending()) return published;
  }
  return false;
}

template <class NCars>
class FarmPlannerTest : public ::testing::Test {
 protected:
  static constexpr int N = NCars::value;
  using D = CarDims<N>;
  FarmPlannerTest()
      : setup_(load_cars_setup(ScenarioOf<N>())),
        problem_(setup_.params),
        farm_(&problem_, FarmParams{}, &pool_),
        planner_(&problem_, PlannerNodeParams{}) {
    x_ = problem_.start(2.0);
  }
  // Advances the cars by dt and hands both nodes the states stamped t_ns.
  void Step(int64_t t_ns, double dt_s) {
    for (int i = 0; i < N; ++i) {
      const int o = D::state_offset(i);
      if (dt_s > 0) {
        CarControl u = CarControl::Zero();
        if (i == 0 && planner_.plan().num_points > 0 && planner_.plan().flags == 0) {
          u[car::kDzeta] = planner_.plan().points[0].steer_rate_radps;
          u[car::kAccel] = planner_.plan().points[0].accel_mps2;
        }
        CarState xn;
        problem_.game().bicycle(i).integrate(x_.template segment<car::kStateDim>(o), u, dt_s, &xn);
        xn[car::kV] = std::max(0.0, xn[car::kV]);
        x_.template segment<car::kStateDim>(o) = xn;
      }
      to_vehicle_state(x_.template segment<car::kStateDim>(o), i, t_ns, seq_++, &vs_);
      vs_.flags = state_flags_;
      farm_.on_state(vs_, t_ns);
      planner_.on_state(vs_, t_ns);
      for (PlannerNode<N>* p : also_) p->on_state(vs_, t_ns);
    }
  }

  CarsSetup setup_;
  CarProblem<N> problem_;
  ThreadPool pool_{1};
  FarmNode<N> farm_;
  PlannerNode<N> planner_;
  std::vector<PlannerNode<N>*> also_;  // more planners fed the same states
  typename D::State x_;
  VehicleState vs_;
  uint8_t state_flags_ = 0;  // VehicleState.flags of every state Step sends
  uint32_t seq_ = 1;
  ManualClock clock_;
};

using CarCounts = ::testing::Types<std::integral_constant<int, 2>, std::integral_constant<int, 3>>;
TYPED_TEST_SUITE(FarmPlannerTest, CarCounts);

TYPED_TEST(FarmPlannerTest, FreshPlansThenTheStaleTailThenBraking) {
  constexpr int kCars = TestFixture::N;
  auto& farm = this->farm_;
  auto& planner = this->planner_;
  int64_t t = 1'000 * kMs;
  this->Step(t, 0.0);
  EXPECT_FALSE(planner.tick(t));  // no modes yet: nothing to publish
  int64_t last_fresh_start = -1;
  const int num_modes = farm.solver().num_modes();
  EXPECT_EQ(num_modes, this->problem_.table().num_modes());  // mpogames: every passing order
  // 1 s with modes every 100 ms and planner ticks every 20 ms.
  for (int k = 1; k <= 50; ++k) {
    t += 20 * kMs;
    this->Step(t, 0.02);
    if (k % 5 == 1) {
      ASSERT_TRUE(TickFarm(farm, t, this->clock_));
      EXPECT_LT(farm.modes().base_stamp_ns, t);  // from an older state
      EXPECT_EQ(farm.modes().num_agents, kCars);
      ASSERT_TRUE(planner.on_modes(farm.modes(), t));
      EXPECT_EQ(planner.failed_passes(), 0u);
    }
    ASSERT_TRUE(planner.tick(t));
    const EgoPlan& p = planner.plan();
    ASSERT_EQ(p.flags, 0) << "k=" << k;
    EXPECT_EQ(p.start_stamp_ns, t);
    EXPECT_EQ(p.num_points, 20);
    EXPECT_NEAR(p.points[0].px_m, this->x_[car::kPx], 1e-9);
    for (int j = 0; j < p.num_points; ++j) {
      const PlanPoint& q = p.points[static_cast<std::size_t>(j)];
      EXPECT_TRUE(std::isfinite(q.px_m) && std::isfinite(q.speed_mps));
      EXPECT_GE(q.speed_mps, 0.0);
      EXPECT_LE(q.speed_mps, 3.5);
    }
    const Belief& b = planner.belief();
    EXPECT_EQ(b.num_modes, num_modes);
    EXPECT_EQ(b.num_agents, kCars);
    double sum = 0;
    for (int z = 0; z < b.num_modes; ++z) {
      sum += b.probability[static_cast<std::size_t>(z)];
      EXPECT_EQ(b.order[static_cast<std::size_t>(z)], farm.initializer().order(z));
    }
    EXPECT_NEAR(sum, 1.0, 1e-12);
    last_fresh_start = p.start_stamp_ns;
  }
  EXPECT_GT(planner.belief().belief_updates, 40u);
  // The farm stops: the planner follows the last plan's tail (same start), flagged, then brakes.
  bool saw_tail = false, saw_brake = false;
  for (int k = 1; k <= 75; ++k) {
    t += 20 * kMs;
    this->Step(t, 0.02);
    ASSERT_TRUE(planner.tick(t));
    const EgoPlan& p = planner.plan();
    const double since_s = static_cast<double>(t - last_fresh_start) * 1e-9;
    if (p.flags == 0) {
      EXPECT_LE(since_s, 0.5 + 0.15) << "fresh plans from stale modes";
      EXPECT_EQ(p.start_stamp_ns, t);
      last_fresh_start = t;
    } else if (p.flags == kPlanStaleModes) {
      EXPECT_FALSE(saw_brake);
      saw_tail = true;
      EXPECT_EQ(p.start_stamp_ns, last_fresh_start);  // the tail of the last plan
    } else {
      ASSERT_EQ(p.flags, kPlanStaleModes | kPlanBrake);
      EXPECT_GE(since_s, 0.95 - 1e-9);  // only once the 1 s tail has run out
      saw_brake = true;
      for (std::size_t j = 1; j < static_cast<std::size_t>(p.num_points); ++j) {
        EXPECT_LE(p.points[j].speed_mps, p.points[j - 1].speed_mps + 1e-12);
      }
      EXPECT_LT(p.points[static_cast<std::size_t>(p.num_points - 1)].speed_mps,
                p.points[0].speed_mps);
    }
  }
  EXPECT_TRUE(saw_tail);
  EXPECT_TRUE(saw_brake);
}

// A car whose own stack is not driving it by its plan (no plan yet, a stop, the safety layer: its
// TrackerStatus, driven_by_plan) or whose tracker has gone silent is no evidence of the mode: with
// every other car so, the belief stays as it was to the last bit; with its statuses saying it is
// driven again, its motion moves the belief again. A planner hearing no status counts every car.
TYPED_TEST(FarmPlannerTest, ACarItsStackIsNotDrivingByItsPlanIsNoEvidence) {
  constexpr int kCars = TestFixture::N;
  auto& farm = this->farm_;
  auto& hears_none = this->planner_;
  PlannerNode<kCars> hears(&this->problem_, PlannerNodeParams{});
  this->also_.push_back(&hears);
  const int Z = farm.solver().num_modes();
  auto log_belief = [&](const PlannerNode<kCars>& p) {
    std::vector<double> l;
    for (int z = 0; z < Z; ++z) l.push_back(p.planner().belief().log_probability(z));
    return l;
  };
  TrackerStatus st;
  auto statuses = [&](int64_t t, uint8_t watchdog, bool vesc_fresh, bool safety, int only = -1) {
    for (int k = 1; k < kCars; ++k) {
      st.car_id = static_cast<uint8_t>(k);
      const bool this_one = only < 0 || k == only;
      st.watchdog = this_one ? watchdog : kWatchdogOk;
      st.vesc_status_fresh = this_one ? vesc_fresh : true;
      st.safety_override = this_one && safety;
      EXPECT_TRUE(hears.on_status(st, t));
    }
  };
  int64_t t = 1'000 * kMs;
  this->Step(t, 0.0);
  t += 20 * kMs;
  this->Step(t, 0.02);
  ASSERT_TRUE(TickFarm(farm, t, this->clock_));
  ASSERT_TRUE(hears.on_modes(farm.modes(), t));
  ASSERT_TRUE(hears_none.on_modes(farm.modes(), t));
  statuses(t, kWatchdogNoPlan, false, false);
  ASSERT_TRUE(hears.tick(t));
  ASSERT_TRUE(hears_none.tick(t));
  const std::vector<double> prior = log_belief(hears);
  ASSERT_EQ(prior, log_belief(hears_none));
  // The others have no plan yet (their VESCs' timeouts brake them), then a watchdog stop, then
  // driven but braked by the safety layer, then a CAN outage (no VESC status): no evidence.
  const std::array<std::array<int, 3>, 4> not_driven = {{{kWatchdogNoPlan, 0, 0},
                                                         {kWatchdogStalePlan, 1, 0},
                                                         {kWatchdogOk, 1, 1},
                                                         {kWatchdogOk, 0, 0}}};
  for (const auto& nd : not_driven) {
    for (int k = 0; k < 5; ++k) {
      t += 20 * kMs;
      this->Step(t, 0.02);
      statuses(t, static_cast<uint8_t>(nd[0]), nd[1] != 0, nd[2] != 0);
      ASSERT_TRUE(hears.tick(t));
      ASSERT_TRUE(hears_none.tick(t));
    }
  }
  EXPECT_EQ(log_belief(hears), prior);
  EXPECT_EQ(hears.belief().belief_updates, 0u);
  EXPECT_EQ(hears.belief().no_evidence_updates, 20u);
  EXPECT_EQ(hears_none.belief().no_evidence_updates, 0u);
  EXPECT_EQ(hears_none.belief().belief_updates, 20u);
  EXPECT_NE(log_belief(hears_none), prior);
  // Driven by their plans but held at their starts by the plant (kStateHeld: they do not move):
  // no evidence, with statuses or without.
  const std::vector<double> unheld = log_belief(hears);
  const std::vector<double> unheld_none = log_belief(hears_none);
  this->state_flags_ = kStateHeld;
  for (int k = 0; k < 5; ++k) {
    t += 20 * kMs;
    this->Step(t, 0.0);
    statuses(t, kWatchdogOk, true, false);
    ASSERT_TRUE(hears.tick(t));
    ASSERT_TRUE(hears_none.tick(t));
  }
  this->state_flags_ = 0;
  EXPECT_EQ(log_belief(hears), unheld);
  EXPECT_EQ(log_belief(hears_none), unheld_none);
  EXPECT_EQ(hears.belief().no_evidence_updates, 25u);
  EXPECT_EQ(hears_none.belief().no_evidence_updates, 5u);
  EXPECT_EQ(hears.belief().belief_updates, 0u);
  // Driven by their plans: their motion is evidence again.
  for (int k = 0; k < 5; ++k) {
    t += 20 * kMs;
    this->Step(t, 0.02);
    statuses(t, kWatchdogOk, true, false);
    ASSERT_TRUE(hears.tick(t));
  }
  EXPECT_EQ(hears.belief().belief_updates, 5u);
  EXPECT_NE(log_belief(hears), prior);
  // Their trackers fall silent: still evidence within kPeerStatusTimeoutS (0.2 s), none after.
  const std::vector<double> before = log_belief(hears);
  uint64_t updates = hears.belief().belief_updates;
  for (int k = 0; k < 15; ++k) {  // 0.3 s
    t += 20 * kMs;
    this->Step(t, 0.02);
    ASSERT_TRUE(hears.tick(t));
    if (k == 4) {
      EXPECT_EQ(hears.belief().belief_updates, updates + 5);  // 0.1 s: still heard
    }
  }
  updates = hears.belief().belief_updates;
  const uint64_t none = hears.belief().no_evidence_updates;
  EXPECT_GE(none, 25u + 5u);
  for (int k = 0; k < 5; ++k) {
    t += 20 * kMs;
    this->Step(t, 0.02);
    ASSERT_TRUE(hears.tick(t));
  }
  EXPECT_EQ(hears.belief().belief_updates, updates);
  EXPECT_EQ(hears.belief().no_evidence_updates, none + 5);
  if (kCars == 2) return;
  // Three cars: car 1 not driven, car 2 driven: car 2's motion alone is evidence.
  for (int k = 0; k < 5; ++k) {
    t += 20 * kMs;
    this->Step(t, 0.02);
    statuses(t, kWatchdogNoPlan, false, false, /*only=*/1);
    ASSERT_TRUE(hears.tick(t));
  }
  EXPECT_EQ(hears.belief().no_evidence_updates, none + 5);
  EXPECT_EQ(hears.belief().belief_updates, updates + 5);
  EXPECT_NE(log_belief(hears), before);
}

TYPED_TEST(FarmPlannerTest, BadModesAreDroppedAndWarmPlannerTicksDoNotAllocate) {
  auto& farm = this->farm_;
  auto& planner = this->planner_;
  int64_t t = 1'000 * kMs;
  this->Step(t, 0.0);
  t += 20 * kMs;
  this->Step(t, 0.02);
  ASSERT_TRUE(TickFarm(farm, t, this->clock_));
  GameModes bad = farm.modes();
  bad.modes[0].nominal_x[3] = kNaN;
  bad.modes[0].valid = true;
  EXPECT_FALSE(planner.on_modes(bad, t));
  EXPECT_EQ(planner.bad_modes(), 1u);
  // Modes of another strategy (one neutral mode: noinf's) are not this planner's.
  GameModes other = farm.modes();
  other.num_modes = 1;
  other.modes[0].order = static_cast<int8_t>(kNeutralOrder);
  EXPECT_FALSE(planner.on_modes(other, t));
  other = farm.modes();
  std::swap(other.modes[0], other.modes[1]);  // the orders out of place
  EXPECT_FALSE(planner.on_modes(other, t));
  EXPECT_EQ(planner.bad_modes(), 3u);
  ASSERT_TRUE(planner.on_modes(farm.modes(), t));
  ASSERT_TRUE(planner.tick(t));
  if (!test::kCountAllocations) GTEST_SKIP() << "allocation counting is off under ASan";
  // Then a new set of modes (the LQ game pass of each) and a bad one.
  GameModes next = farm.modes();
  next.base_stamp_ns += 20 * kMs;
  const uint64_t received = planner.modes_received();
  test::CountAllocations count;
  for (int k = 0; k < 10; ++k) {
    t += 20 * kMs;
    this->Step(t, 0.02);
    planner.tick(t);
  }
  EXPECT_TRUE(planner.on_modes(next, t));
  planner.on_modes(bad, t);
  planner.tick(t);
  EXPECT_EQ(planner.modes_received(), received + 1);
  EXPECT_EQ(count.count(), 0);
}

// The planner's plan delay: what a delayed planner publishes at tick k is the plan an undelayed
// one given the same states and modes built at tick k - D/period (its points, start and seq),
// stamped with its publication time; nothing before. Warm, a delayed tick allocates nothing.
TYPED_TEST(FarmPlannerTest, ThePlanDelayPublishesEachPlanDLater) {
  constexpr int kN = TestFixture::N;
  PlannerNodeParams dp;
  dp.plan_delay_s = 0.04;  // two ticks at 50 Hz
  PlannerNode<kN> late(&this->problem_, dp);
  this->also_.push_back(&late);
  auto& farm = this->farm_;
  auto& planner = this->planner_;
  int64_t t = 1'000 * kMs;
  this->Step(t, 0.0);
  std::vector<EgoPlan> built;
  int published = 0;
  for (int k = 1; k <= 30; ++k) {
    t += 20 * kMs;
    this->Step(t, 0.02);
    if (k % 5 == 1) {
      ASSERT_TRUE(TickFarm(farm, t, this->clock_));
      ASSERT_TRUE(planner.on_modes(farm.modes(), t));
      ASSERT_TRUE(late.on_modes(farm.modes(), t));
    }
    ASSERT_TRUE(planner.tick(t));
    built.push_back(planner.plan());
    if (k == 20 && test::kCountAllocations) {
      test::CountAllocations count;
      late.tick(t);
      EXPECT_EQ(count.count(), 0);
    } else {
      late.tick(t);
    }
    const EgoPlan& p = late.plan();
    if (k <= 2) {
      EXPECT_EQ(p.seq, 0u) << "published before its delay, tick " << k;
      continue;
    }
    ++published;
    const EgoPlan& q = built[static_cast<std::size_t>(k - 3)];
    EXPECT_EQ(p.stamp_ns, t);
    EXPECT_EQ(p.start_stamp_ns, q.start_stamp_ns);
    EXPECT_EQ(p.start_stamp_ns, t - 40 * kMs);
    EXPECT_EQ(p.seq, q.seq);
    EXPECT_EQ(p.flags, q.flags);
    for (int j = 0; j < p.num_points; ++j) {
      EXPECT_EQ(p.points[static_cast<std::size_t>(j)].px_m,
                q.points[static_cast<std::size_t>(j)].px_m);
      EXPECT_EQ(p.points[static_cast<std::size_t>(j)].speed_mps,
                q.points[static_cast<std::size_t>(j)].speed_mps);
    }
  }
  EXPECT_EQ(published, 28);
  EXPECT_EQ(late.delay_overflows(), 0u);
  PlannerNodeParams too_long;
  too_long.plan_delay_s = 3.5;  // the game's horizon: 60 x 0.05 s
  EXPECT_THROW(PlannerNode<kN>(&this->problem_, too_long), std::invalid_argument);
}

TYPED_TEST(FarmPlannerTest, WarmFarmTickAllocatesNothing) {
  if (!test::kCountAllocations) GTEST_SKIP() << "allocation counting is off under ASan";
  auto& farm = this->farm_;
  int64_t t = 1'000 * kMs;
  for (int k = 0; k < 12; ++k) {  // warm: the (spread) first solves, then warm ones
    t += 20 * kMs;
    this->Step(t, 0.02);
    if (k % 5 == 1) {
      ASSERT_TRUE(TickFarm(farm, t, this->clock_));
    }
  }
  long allocations = 0;
  for (int k = 0; k < 10; ++k) {
    t += 20 * kMs;
    this->Step(t, 0.02);
    if (k % 5 == 1) {
      test::CountAllocations count;
      ASSERT_TRUE(TickFarm(farm, t, this->clock_));
      allocations += count.count();
    }
  }
  EXPECT_EQ(allocations, 0);
}

}  // namespace
constexpr uint8_t kWatchdogNoVescOk = 200;  // the test's own marker (see below)

using TwoCarFarmPlannerTest = FarmPlannerTest<std::integral_constant<int, 2>>;

TEST_F(TwoCarFarmPlannerTest, ACarItsStackStopsIsSolvedAsAFixedObstacleUntilItDrivesAgain) {
  // Car 1 stands in the shared lane 2 m past the merge point; car 0 approaches it.
  const CarsParams& cp = problem_.params();
  const GameConflict& merge = cp.conflicts[0];
  const int lane1 = cp.cars[1].lane;
  const std::size_t at = static_cast<std::size_t>(
      std::find(merge.lanes.begin(), merge.lanes.end(), lane1) - merge.lanes.begin());
  x_.segment<car::kStateDim>(D::state_offset(1)) =
      car_state_on_lane(cp.lanes[static_cast<std::size_t>(lane1)], merge.s_m[at] + 2.0, 0.0, 0.0);
  int64_t t = 1'000 * kMs;
  Step(t, 0.0);
  t += 20 * kMs;
  Step(t, 0.02);
  ASSERT_TRUE(TickFarm(farm_, t, clock_));
  EXPECT_EQ(farm_.modes().fixed_agents, 0);
  TrackerStatus status;
  status.vesc_status_fresh = true;  // its VESC answers (else a driving car counts as stopping)
  status.car_id = 0;                // the farm's own car: not an obstacle to itself
  status.watchdog = kWatchdogStalePlan;
  EXPECT_FALSE(farm_.on_status(status, t));
  status.car_id = 1;
  // No plan yet, and no own state yet before a first command (the start-up: DDS has not matched
  // the state's writer yet): the car is as it was, a player.
  for (const uint8_t wd : {kWatchdogOk, kWatchdogNoPlan, kWatchdogNoState}) {
    status.watchdog = wd;
    ASSERT_TRUE(farm_.on_status(status, t));
    t += 100 * kMs;
    Step(t, 0.1);
    ASSERT_TRUE(TickFarm(farm_, t, clock_));
    EXPECT_EQ(farm_.modes().fixed_agents, 0) << "watchdog " << int(wd);
  }
  status.commands_sent = 10;  // from here on it has driven its car
  for (const uint8_t wd : {kWatchdogStalePlan, kWatchdogNoState, kWatchdogLatched,
                           kWatchdogPlanBrake, kWatchdogOk, kWatchdogNoVescOk, kWatchdogOk}) {
    // kWatchdogNoVescOk: a tracker that drives a plan but hears nothing from its VESC.
    status.watchdog = wd == kWatchdogNoVescOk ? kWatchdogOk : wd;
    status.vesc_status_fresh = wd != kWatchdogNoVescOk;
    ASSERT_TRUE(farm_.on_status(status, t));
    t += 100 * kMs;
    Step(t, 0.1);
    ASSERT_TRUE(TickFarm(farm_, t, clock_));
    const GameModes& m = farm_.modes();
    const bool stopping = wd != kWatchdogOk;  // (kWatchdogNoVescOk included)
    EXPECT_EQ(m.fixed_agents, stopping ? 2 : 0) << "watchdog " << int(wd);
    EXPECT_EQ(farm_.game().fixed(1), stopping);
    if (!stopping) continue;
    // With a fixed car every start reaches the one equilibrium that car leaves (the first mode;
    // the others are its duplicates); in it, car 1 brakes to a standstill and car 0 keeps the
    // safe distance from it (the barrier) over the whole horizon.
    ASSERT_TRUE(planner_.on_modes(m, t));
    const int T = problem_.game().horizon();
    ASSERT_TRUE(m.modes[0].valid) << "watchdog " << int(wd);
    for (int z = 0; z < m.num_modes; ++z) {
      const ModeSolution& ms = m.modes[static_cast<std::size_t>(z)];
      if (!ms.valid) {
        EXPECT_EQ(farm_.solver().mode(z).duplicate_of, 0) << "watchdog " << int(wd);
        continue;
      }
      double v_prev = 1e9, min_d = 1e9;
      for (int k = 0; k <= T; ++k) {
        const double* x = &ms.nominal_x[static_cast<std::size_t>(k * D::NX)];
        const int o1 = D::state_offset(1);
        EXPECT_LE(x[o1 + car::kV], v_prev + 1e-12);
        v_prev = x[o1 + car::kV];
        min_d = std::min(
            min_d, std::hypot(x[car::kPx] - x[o1 + car::kPx], x[car::kPy] - x[o1 + car::kPy]));
      }
      EXPECT_EQ(v_prev, 0.0);
      EXPECT_GE(min_d, 0.99 * problem_.game().params().collision.safe_distance_m) << "mode " << z;
    }
    ASSERT_TRUE(planner_.tick(t));
    EXPECT_EQ(planner_.plan().flags, 0);
  }
  // A tracker that falls silent: its car is solved as stopped once status_timeout_s has passed.
  status.watchdog = kWatchdogOk;
  ASSERT_TRUE(farm_.on_status(status, t));
  t += 150 * kMs;
  Step(t, 0.15);
  ASSERT_TRUE(TickFarm(farm_, t, clock_));
  EXPECT_EQ(farm_.modes().fixed_agents, 0);
  t += 100 * kMs;
  Step(t, 0.1);
  ASSERT_TRUE(TickFarm(farm_, t, clock_));
  EXPECT_EQ(farm_.modes().fixed_agents, 2);
}

// At the intersection's start (six first solves, 324 iterations in all) the farm spreads its
// first solves at its budget per tick: it publishes nothing for a few ticks, the modes take no
// more than the budget together in any tick, and the modes it then publishes are those a farm
// solving them in one tick publishes (same orders and validity; the nominals within 1e-4: a mode
// whose first solve ended early solves warm at the later ticks).
TEST(FarmNode, PublishesItsModesOnlyOnceItsSpreadFirstSolvesEndAndThenTheOneShotOnes) {
  using D = CarDims<3>;
  const CarsSetup setup = load_cars_setup("intersection3");
  const CarProblem<3> problem(setup.params);
  ThreadPool pool(1);
  ManualClock clock;
  FarmParams once;
  once.spread_first_solves = false;
  FarmParams spread_params;
  spread_params.spread_first_solves = true;
  FarmNode<3> spread(&problem, spread_params, &pool);
  FarmNode<3> one_shot(&problem, once, &pool);
  const D::State x = problem.start(2.0);
  VehicleState vs;
  const int64_t t = 1'000 * kMs;
  for (int i = 0; i < 3; ++i) {
    to_vehicle_state(x.segment<car::kStateDim>(D::state_offset(i)), i, t, 1, &vs);
    spread.on_state(vs, t);
    one_shot.on_state(vs, t);
  }
  ASSERT_TRUE(one_shot.tick(t, clock));
  const int budget = spread_params.first_solve_iterations_per_tick;
  ASSERT_GT(budget, 0);
  int ticks = 1;
  while (!spread.tick(t, clock)) {
    ASSERT_TRUE(spread.first_solves_pending()) << "tick " << ticks;
    int sum = 0;
    for (int z = 0; z < spread.solver().num_modes(); ++z) {
      sum += spread.solver().mode(z).report.iterations;
    }
    EXPECT_LE(sum, budget) << "tick " << ticks;
    ASSERT_LT(++ticks, 40);
  }
  EXPECT_GE(ticks, 2) << "spread over more than one tick";
  EXPECT_FALSE(spread.first_solves_pending());
  const GameModes& a = one_shot.modes();
  const GameModes& b = spread.modes();
  ASSERT_EQ(a.num_modes, b.num_modes);
  int valid = 0;
  for (int z = 0; z < a.num_modes; ++z) {
    const ModeSolution& ma = a.modes[static_cast<std::size_t>(z)];
    const ModeSolution& mb = b.modes[static_cast<std::size_t>(z)];
    EXPECT_EQ(ma.order, mb.order) << "mode " << z;
    EXPECT_EQ(ma.valid, mb.valid) << "mode " << z;
    // The modes whose first solves ended early solved warm at the later ticks (the same state):
    // the same equilibria, a little further converged.
    ASSERT_EQ(ma.nominal_x.size(), mb.nominal_x.size());
    double dx = 0.0;
    for (std::size_t k = 0; k < ma.nominal_x.size(); ++k) {
      dx = std::max(dx, std::abs(ma.nominal_x[k] - mb.nominal_x[k]));
    }
    EXPECT_LT(dx, 1e-4) << "mode " << z;
    valid += ma.valid ? 1 : 0;
  }
  EXPECT_GE(valid, 2);
  EXPECT_EQ(a.base_stamp_ns, b.base_stamp_ns);
}

// What livelocked two farms of the sanitizer build: a change of the fixed cars at nearly every
// tick of the start (the peers' trackers, without plans yet, report stops), each resetting the
// solver while its first solves were pending. A spread first solve now goes on across resets, and
// the modes that have never had a solution come first in each tick's budget, so the farm publishes
// within the ticks its first solves need however often its fixed cars change.
TEST(FarmNode, PublishesWithinBoundedTicksWhenItsFixedCarsChangeAtEveryTick) {
  using D = CarDims<3>;
  const CarsSetup setup = load_cars_setup("intersection3");
  const CarProblem<3> problem(setup.params);
  ThreadPool pool(1);
  ManualClock clock;
  FarmParams params;  // the farm's budget per tick
  params.spread_first_solves = true;
  FarmNode<3> farm(&problem, params, &pool);
  const D::State x = problem.start(2.0);
  VehicleState vs;
  int64_t t = 1'000 * kMs;
  TrackerStatus status;
  status.car_id = 1;
  status.commands_sent = 10;
  status.vesc_status_fresh = true;
  const ModeOptions o = problem.mode_options(1.0);
  const int shares = (o.ilqr.max_iterations + o.iterations_per_solve - 1) / o.iterations_per_solve;
  const int bound = farm.solver().num_modes() * shares + 2;
  int ticks = 0;
  int changes = 0;
  bool published = false;
  while (!published && ticks < bound) {
    for (int i = 0; i < 3; ++i) {
      to_vehicle_state(x.segment<car::kStateDim>(D::state_offset(i)), i, t, 1 + ticks, &vs);
      farm.on_state(vs, t);
    }
    status.watchdog = ticks % 2 == 0 ? kWatchdogStalePlan : kWatchdogOk;
    ASSERT_TRUE(farm.on_status(status, t));
    const bool fixed_before = farm.game().fixed(1);
    published = farm.tick(t, clock);
    changes += farm.game().fixed(1) != fixed_before ? 1 : 0;
    ++ticks;
    t += 100 * kMs;
  }
  EXPECT_TRUE(published) << "no GameModes after " << ticks << " ticks";
  EXPECT_GE(changes, ticks - 1) << "the fixed cars changed at every tick";
  EXPECT_GE(ticks, 3);
  std::printf("[ info     ] published after %d ticks (bound %d), %d changes of the fixed cars\n",
              ticks, bound, changes);
  // After the first publication the farm publishes at every tick, a mode re-solving after a
  // change invalid.
  for (int k = 0; k < 3; ++k) {
    for (int i = 0; i < 3; ++i) {
      to_vehicle_state(x.segment<car::kStateDim>(D::state_offset(i)), i, t, 100 + k, &vs);
      farm.on_state(vs, t);
    }
    status.watchdog = k % 2 == 0 ? kWatchdogStalePlan : kWatchdogOk;
    ASSERT_TRUE(farm.on_status(status, t));
    EXPECT_TRUE(farm.tick(t, clock)) << "tick " << k << " after the first publication";
    for (int z = 0; z < farm.modes().num_modes; ++z) {
      if (farm.solver().mode(z).recovering) {
        EXPECT_FALSE(farm.modes().modes[static_cast<std::size_t>(z)].valid) << "mode " << z;
      }
    }
    t += 100 * kMs;
  }
}

TEST_F(TwoCarFarmPlannerTest, WithFixStoppedCarsOffAStoppedCarStaysAPlayer) {
  FarmParams fp;
  fp.fix_stopped_cars = false;
  FarmNode<2> farm(&problem_, fp, &pool_);
  int64_t t = 1'000 * kMs;
  to_vehicle_state(x_.segment<car::kStateDim>(0), 0, t, 1, &vs_);
  farm.on_state(vs_, t);
  to_vehicle_state(x_.segment<car::kStateDim>(D::state_offset(1)), 1, t, 1, &vs_);
  farm.on_state(vs_, t);
  TrackerStatus status;
  status.car_id = 1;
  status.watchdog = kWatchdogLatched;
  ASSERT_TRUE(farm.on_status(status, t));
  ASSERT_TRUE(TickFarm(farm, t + 10 * kMs, clock_));
  EXPECT_EQ(farm.modes().fixed_agents, 0);
  FarmParams bad;
  bad.status_timeout_s = 0.0;
  EXPECT_THROW(validate(bad, 2), std::invalid_argument);
  bad = FarmParams{};
  bad.car = 2;  // a car the game does not have
  EXPECT_THROW(FarmNode<2>(&problem_, bad, &pool_), std::invalid_argument);
  bad = FarmParams{};
  bad.tick_iterations = -1;
  EXPECT_THROW(validate(bad, 2), std::invalid_argument);
  bad.tick_iterations = 1;  // fewer than the car's two modes
  try {
    FarmNode<2> refused(&problem_, bad, &pool_);
    ADD_FAILURE() << "accepted tick_iterations 1";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("tick_iterations must be 0 or at least the car's number "
                                         "of modes (2), got 1"),
              std::string::npos)
        << e.what();
  }
  bad.tick_iterations = 2;
  EXPECT_NO_THROW(FarmNode<2>(&problem_, bad, &pool_));
  PlannerNodeParams pbad;
  pbad.car = 2;
  EXPECT_THROW(PlannerNode<2>(&problem_, pbad), std::invalid_argument);
}

}  // namespace mpog::nodes
