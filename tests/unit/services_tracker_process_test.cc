// mpog-tracker as a real process over real DDS (loopback) and the udp CAN bus: this test plays the
// plant and the planner (publishes VehicleState and EgoPlan) and the VESC (decodes every frame on
// the bus). Good samples are tracked (SET_RPM of the plan's speed); NaN/Inf and impossible
// VehicleState and EgoPlan samples are counted in TrackerStatus and never reach the motor (every
// command decodes finite and matches the good plan); when the plans stop the watchdog ramps the
// command to 0; SIGTERM ends the process with exit code 0.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <string>
#include <thread>

#include "EgoPlanTopic.h"
#include "TrackerStatusTopic.h"
#include "VehicleStateTopic.h"
#include "common/dds/participant.h"
#include "common/dds/publisher.h"
#include "common/dds/subscriber.h"
#include "common/dds/topics.h"
#include "hw/can_bus.h"
#include "hw/vesc.h"
#include "runtime/runtime.h"
#include "tests/support/test_domain.h"

namespace mpog::services {
using namespace runtime;  // NOLINT(google-build-using-namespace)
namespace {

using namespace std::chrono_literals;

// mpog-tracker for car 0 on `can` and DDS domain `domain`, its stamp clock shifted by offset_ns
// (MPOG_CLOCK_OFFSET_NS). The child's pid, or -1.
pid_t SpawnTracker(int domain, const std::string& can, int64_t offset_ns) {
  const pid_t child = fork();
  if (child == 0) {
    const std::string d = std::to_string(domain);
    const std::string off = std::to_string(offset_ns);
    setenv("MPOG_CLOCK_OFFSET_NS", off.c_str(), 1);
    execl(MPOG_TRACKER, "mpog-tracker", "--car", "0", "--can", can.c_str(), "--dds.domain",
          d.c_str(), "--log.level", "warn", static_cast<char*>(nullptr));
    _exit(127);
  }
  return child;
}

TEST(TrackerProcess, TracksDropsBadSamplesAndStopsOnStalePlans) {
  const int domain = test::TestDomain();
  const std::string can = "udp://239.0.0.1:" + std::to_string(test::TestCanPort(domain));
  auto vesc_bus = hw::open_can_bus(can);
  const pid_t child = SpawnTracker(domain, can, 0);
  ASSERT_GE(child, 0);
  dds::ParticipantConfig pc;
  pc.domain_id = domain;
  pc.name = "tracker-process-test";
  int exit_status = -1;
  {
    dds::Participant participant(pc);
    dds::Publisher<msg::VehicleState> states(participant, dds::kVehicleStateTopic,
                                             dds::kStateProfile);
    dds::Publisher<msg::EgoPlan> plans(participant, dds::ego_plan_topic(0), dds::kPlanProfile);
    dds::Subscriber<msg::TrackerStatus> status(participant, dds::kTrackerStatusTopic,
                                               dds::kTelemetryProfile);
    ASSERT_TRUE(states.wait_for_matched(1, 10s));
    ASSERT_TRUE(plans.wait_for_matched(1, 10s));
    msg::VehicleState s;
    s.car_id(0);
    s.lane_id(msg::kNoLane);
    s.speed_mps(1.0);
    msg::EgoPlan plan;
    plan.car_id(0);
    plan.dt_s(0.05);
    plan.points().resize(20);
    auto make_plan = [&](int64_t now) {
      plan.stamp_ns(now);
      plan.start_stamp_ns(now);
      for (int k = 0; k < 20; ++k) {
        plan.points()[k].px_m(0.05 * k);
        plan.points()[k].speed_mps(1.5);
      }
    };
    int rpm_commands = 0, bad_values = 0;
    double last_erpm = NAN;
    auto drain = [&] {
      hw::CanFrame f;
      while (vesc_bus->receive(&f, hw::CanBus::kNoWait) == hw::CanStatus::kOk) {
        const auto c = hw::vesc::decode_command(f, 0);
        if (!c.ok()) continue;  // STATUS frames of nobody, other ids
        if (!std::isfinite(c.value.value)) ++bad_values;
        if (c.value.kind == hw::vesc::CommandKind::kRpm) {
          ++rpm_commands;
          last_erpm = c.value.value;
        }
      }
    };
    msg::TrackerStatus st;
    uint32_t seq = 0;
    // 1 s: states at 100 Hz, plans at 50 Hz; every 10th state and every 5th plan is bad.
    int bad_states_sent = 0, bad_plans_sent = 0;
    for (int k = 0; k < 100; ++k) {
      const int64_t now = stamp_ns();  // the stack's stamp clock
      s.stamp_ns(now);
      s.seq(++seq);
      s.speed_mps(1.0);
      s.px_m(0.0);
      if (k % 10 == 5) {
        s.speed_mps(k % 20 == 5 ? NAN : 40.0);  // NaN, or impossible
        ++bad_states_sent;
      }
      states.publish(s);
      if (k % 2 == 0) {
        make_plan(now);
        if (k % 10 == 4) {
          plan.points()[3].py_m(INFINITY);
          ++bad_plans_sent;
        }
        plans.publish(plan);
        plan.points()[3].py_m(0.0);
      }
      std::this_thread::sleep_for(10ms);
      drain();
    }
    EXPECT_EQ(bad_values, 0);
    EXPECT_GT(rpm_commands, 50);
    EXPECT_NEAR(last_erpm, 1.5 * 4614.0, 1.0);
    bool got = false;
    for (int i = 0; i < 50 && !got; ++i) {
      status.wait(50ms);
      status.take([&](const msg::TrackerStatus& t) {
        st = t;
        got = true;
      });
    }
    ASSERT_TRUE(got);
    // Every bad sample the tracker received is counted; a keep-last-1 plan can be superseded
    // before the tracker takes it (and a sample can precede the reader's match), so allow a
    // couple fewer, never more.
    EXPECT_LE(st.bad_states(), static_cast<uint64_t>(bad_states_sent));
    EXPECT_GE(st.bad_states() + 2, static_cast<uint64_t>(bad_states_sent));
    EXPECT_LE(st.bad_plans(), static_cast<uint64_t>(bad_plans_sent));
    EXPECT_GE(st.bad_plans() + 3, static_cast<uint64_t>(bad_plans_sent));
    // The planner stops: states go on, the watchdog ramps the speed command down to 0.
    for (int k = 0; k < 150; ++k) {
      s.stamp_ns(stamp_ns());
      s.seq(++seq);
      s.speed_mps(std::isfinite(last_erpm) ? last_erpm / 4614.0 : 0.0);
      states.publish(s);
      std::this_thread::sleep_for(10ms);
      drain();
    }
    EXPECT_EQ(bad_values, 0);
    EXPECT_DOUBLE_EQ(last_erpm, 0.0);
    status.take([&](const msg::TrackerStatus& t) { st = t; });
    EXPECT_EQ(st.watchdog(), msg::kWatchdogStalePlan);
    kill(child, SIGTERM);
    int wstatus = 0;
    waitpid(child, &wstatus, 0);
    exit_status = WIFEXITED(wstatus) ? WEXITSTATUS(wstatus) : -1;
  }
  EXPECT_EQ(exit_status, 0);
}

// The tracker's stamp clock put off the test's (the plant's and the planner's) by
// MPOG_CLOCK_OFFSET_NS: within the declared maximum skew (50 ms) either way it tracks the plans,
// judges their age by their receipt (not shifted by the offset) and reports nothing skewed; 80 ms
// behind (the test's stamps 80 ms in its future) it still tracks but counts every sample as skewed
// (TrackerStatus.skewed_samples) and warns.
struct SkewRun {
  int rpm_commands = 0;
  double last_erpm = NAN;
  double max_erpm = -1e300;
  msg::TrackerStatus status;
  bool got_status = false;
  int64_t min_plan_age_ns = INT64_MAX;  // over every status with a plan
  int exit_status = -1;
};

SkewRun RunWithTrackerOffset(int64_t offset_ns) {
  SkewRun r;
  const dds::DomainClaim claim = test::ClaimTestDomain();  // each run a domain of its own
  const int domain = claim.domain();
  const std::string can = "udp://239.0.0.1:" + std::to_string(test::TestCanPort(domain));
  auto vesc_bus = hw::open_can_bus(can);
  const pid_t child = SpawnTracker(domain, can, offset_ns);
  if (child < 0) return r;
  dds::ParticipantConfig pc;
  pc.domain_id = domain;
  pc.name = "tracker-skew-test";
  {
    dds::Participant participant(pc);
    dds::Publisher<msg::VehicleState> states(participant, dds::kVehicleStateTopic,
                                             dds::kStateProfile);
    dds::Publisher<msg::EgoPlan> plans(participant, dds::ego_plan_topic(0), dds::kPlanProfile);
    dds::Subscriber<msg::TrackerStatus> status(participant, dds::kTrackerStatusTopic,
                                               dds::kTelemetryProfile);
    if (states.wait_for_matched(1, 10s) && plans.wait_for_matched(1, 10s)) {
      msg::VehicleState s;
      s.car_id(0);
      s.lane_id(msg::kNoLane);
      msg::EgoPlan plan;
      plan.car_id(0);
      plan.dt_s(0.05);
      plan.points().resize(20);
      for (int k = 0; k < 20; ++k) {
        plan.points()[k].px_m(0.05 * k);
        plan.points()[k].speed_mps(1.5);
      }
      uint32_t seq = 0;
      for (int k = 0; k < 100; ++k) {  // 1 s: states at 100 Hz, plans at 50 Hz
        const int64_t now = stamp_ns();
        s.stamp_ns(now);
        s.seq(++seq);
        s.speed_mps(1.0);
        states.publish(s);
        if (k % 2 == 0) {
          plan.stamp_ns(now);
          plan.start_stamp_ns(now);
          plan.seq(seq);
          plans.publish(plan);
        }
        std::this_thread::sleep_for(10ms);
        hw::CanFrame f;
        while (vesc_bus->receive(&f, hw::CanBus::kNoWait) == hw::CanStatus::kOk) {
          const auto c = hw::vesc::decode_command(f, 0);
          if (c.ok() && c.value.kind == hw::vesc::CommandKind::kRpm) {
            ++r.rpm_commands;
            r.last_erpm = c.value.value;
            r.max_erpm = std::max(r.max_erpm, c.value.value);
          }
        }
        status.take([&](const msg::TrackerStatus& t) {
          r.status = t;
          r.got_status = true;
          if (t.plan_age_ns() >= 0)
            r.min_plan_age_ns = std::min(r.min_plan_age_ns, t.plan_age_ns());
        });
      }
    }
    kill(child, SIGTERM);
    int wstatus = 0;
    waitpid(child, &wstatus, 0);
    r.exit_status = WIFEXITED(wstatus) ? WEXITSTATUS(wstatus) : -1;
  }
  return r;
}

TEST(TrackerProcess, ClockOffsetWithinTheDeclaredSkewChangesNothing) {
  for (const int64_t offset : {0LL, 50'000'000LL, -50'000'000LL}) {
    const SkewRun r = RunWithTrackerOffset(offset);
    ASSERT_TRUE(r.got_status) << "offset " << offset;
    EXPECT_GT(r.rpm_commands, 50) << "offset " << offset;
    EXPECT_NEAR(r.max_erpm, 1.5 * 4614.0, 1.0) << "offset " << offset;  // the plan's speed
    // The plan's age as the tracker judges it: the time since receipt (plans every 20 ms), not
    // shifted by the offset (a plain now - stamp would read >= 50 ms with the tracker ahead).
    // (The smallest over the run: one status right after a plan, whatever the machine's load.)
    EXPECT_GE(r.min_plan_age_ns, 0) << "offset " << offset;
    EXPECT_LT(r.min_plan_age_ns, 25'000'000) << "offset " << offset;
    EXPECT_EQ(r.status.skewed_samples(), 0u) << "offset " << offset;
    EXPECT_EQ(r.exit_status, 0);
  }
}

TEST(TrackerProcess, ClockOffsetPastTheDeclaredSkewIsCounted) {
  const SkewRun r = RunWithTrackerOffset(-80'000'000LL);  // the tracker 80 ms behind
  ASSERT_TRUE(r.got_status);
  EXPECT_GT(r.rpm_commands, 50);  // still tracked: the offset makes samples look younger
  EXPECT_GT(r.status.skewed_samples(), 50u);
  EXPECT_EQ(r.exit_status, 0);
}

}  // namespace
}  // namespace mpog::services
