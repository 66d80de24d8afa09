// The monitor's pieces without DDS: the window statistics of hz/delay, the JSON of echo, and the
// services' real-time setup (only the calling thread changes policy).
#include <gtest/gtest.h>
#include <pthread.h>
#include <sched.h>

#include <cmath>
#include <limits>
#include <thread>

#include "runtime/runtime.h"
#include "services/monitor/topic_json.h"
#include "services/monitor/window_stats.h"

namespace mpog::services {
using namespace runtime;  // NOLINT(google-build-using-namespace)
namespace {

TEST(WindowStats, KeepsTheLastValuesOnly) {
  WindowStats w(3);
  EXPECT_EQ(w.summary().count, 0u);
  for (double v : {100.0, 1.0, 2.0, 3.0}) w.add(v);  // 100 falls out of the window
  const WindowSummary s = w.summary();
  EXPECT_EQ(s.count, 3u);
  EXPECT_DOUBLE_EQ(s.mean, 2.0);
  EXPECT_DOUBLE_EQ(s.min, 1.0);
  EXPECT_DOUBLE_EQ(s.max, 3.0);
  EXPECT_NEAR(s.std_dev, std::sqrt(2.0 / 3.0), 1e-12);
  EXPECT_THROW(WindowStats(0), std::invalid_argument);
}

TEST(TopicJson, VehicleStateHasEveryFieldAndNullForNonFinite) {
  msg::VehicleState s;
  s.car_id(1);
  s.stamp_ns(1234567890123LL);
  s.seq(7);
  s.px_m(0.5);
  s.speed_mps(std::numeric_limits<double>::quiet_NaN());
  s.lane_id(255);
  const std::string j = to_json(s);
  EXPECT_EQ(j.front(), '{');
  EXPECT_EQ(j.back(), '}');
  EXPECT_NE(j.find("\"car_id\":1,\"stamp_ns\":1234567890123,\"seq\":7,\"px_m\":0.5,"),
            std::string::npos)
      << j;
  EXPECT_NE(j.find("\"speed_mps\":null"), std::string::npos) << j;
  EXPECT_NE(j.find("\"lane_id\":255"), std::string::npos) << j;
  for (const char* k : {"py_m", "heading_rad", "steer_rad", "yaw_rate_radps", "accel_mps2", "s_m",
                        "n_m", "xi_rad", "flags"}) {
    EXPECT_NE(j.find(std::string("\"") + k + "\":"), std::string::npos) << k;
  }
}

TEST(TopicJson, PlanPointsAndNestedLoopStats) {
  msg::EgoPlan p;
  p.car_id(0);
  p.mode_used(-1);
  p.points().resize(2);
  p.points()[1].speed_mps(2.25);
  p.loop().rate_hz(50.0);
  const std::string j = to_json(p);
  EXPECT_NE(j.find("\"mode_used\":-1"), std::string::npos) << j;
  EXPECT_NE(j.find("\"points\":[{\"px_m\":0,"), std::string::npos) << j;
  EXPECT_NE(j.find("\"speed_mps\":2.25"), std::string::npos) << j;
  EXPECT_NE(j.find("\"loop\":{\"period_s\":0,\"rate_hz\":50,"), std::string::npos) << j;
  EXPECT_EQ(json_string("a\"b\\c\n"), "\"a\\\"b\\\\c\\u000a\"");
}

int policy_of(pthread_t t) {
  int policy = -1;
  sched_param param{};
  pthread_getschedparam(t, &policy, &param);
  return policy;
}

TEST(Realtime, OnlyTheCallingThreadChangesPolicy) {
  const int main_before = policy_of(pthread_self());
  bool raised = false;
  int thread_policy = -1;
  std::thread loop([&] {
    raised = set_thread_realtime(10);
    thread_policy = policy_of(pthread_self());
  });
  loop.join();
  // Permitted (root, or RLIMIT_RTPRIO >= 10) or not (EPERM: a warning, false): either way the
  // result is what the thread has, and the main thread is untouched.
  EXPECT_EQ(thread_policy, raised ? SCHED_FIFO : main_before);
  EXPECT_EQ(policy_of(pthread_self()), main_before);
  EXPECT_TRUE(set_thread_realtime(0));  // 0: off, nothing to do
  EXPECT_EQ(policy_of(pthread_self()), main_before);
}

}  // namespace
}  // namespace mpog::services
