// The merge recorder (nodes/merge_recorder.h, what mpog-monitor runs) without DDS: the outcome
// fields from a scripted VehicleState stream (collision by distance, merge order and time from the
// merge-point crossings, freeze, success), and the stack block from TrackerStatus latencies.
#include <gtest/gtest.h>

#include <string>

#include "nodes/merge_recorder.h"

namespace mpog::nodes {
namespace {

struct Stream {
  MergeProblem problem;
  MergeRecorder monitor{&problem.scenario(), RecorderParams{}};
  VehicleState s;
  // Car k at (px, py) with arc length s_m and speed v at time t_s.
  void state(int k, double t_s, double px, double py, double s_m, double v) {
    s.car_id = static_cast<uint8_t>(k);
    s.stamp_ns = 1'000'000'000 + static_cast<int64_t>(t_s * 1e9);
    s.px_m = px;
    s.py_m = py;
    s.s_m = s_m;
    s.lane_id = static_cast<uint8_t>(k);
    s.speed_mps = v;
    monitor.on_state(s);
  }
};

bool Has(const std::string& json, const std::string& part) {
  return json.find(part) != std::string::npos;
}

TEST(MergeRecorder, SuccessOrderAndTimeFromTheCrossings) {
  Stream st;
  const double m = st.problem.scenario().merge_s_m;
  // Car 0 crosses the merge point at 1.0 s, car 1 at 2.0 s; they are never closer than 1 m.
  for (int i = 0; i <= 30; ++i) {
    const double t = 0.1 * i;
    st.state(0, t, t, 0.0, m - 1.0 + t, 2.0);
    st.state(1, t, t - 1.0, 0.0, m - 2.0 + t, 2.0);
  }
  EXPECT_TRUE(st.monitor.both_merged());
  const std::string j = st.monitor.json();
  EXPECT_TRUE(Has(j, "\"success\":true,\"collision\":false,\"freeze\":false,\"min_dist_m\":1,"))
      << j;
  EXPECT_TRUE(Has(j, "\"merge_order\":\"ego_first\",\"time_to_merge_s\":2,")) << j;
}

TEST(MergeRecorder, CollisionFreezeAndLatencies) {
  Stream st;
  const double m = st.problem.scenario().merge_s_m;
  st.state(0, 0.0, 0.0, 0.0, m - 2.0, 2.0);
  st.state(1, 0.0, 0.0, 0.5, m - 2.0, 0.05);  // 0.5 m apart (< 0.6) and almost stopped
  TrackerStatus ts;
  for (int k = 1; k <= 100; ++k) {
    ts.car_id = 0;
    ts.state_to_command_ns = k * 10'000;  // 0.01 .. 1 ms
    st.monitor.on_tracker_status(ts);
  }
  const std::string j = st.monitor.json();
  EXPECT_TRUE(Has(j, "\"success\":false,\"collision\":true,\"freeze\":true,\"min_dist_m\":0.5,"))
      << j;
  EXPECT_TRUE(Has(j, "\"merge_order\":null")) << j;
  EXPECT_TRUE(Has(j, "\"state_to_command\":{\"samples\":100,\"p50_ms\":0.5")) << j;
  // A bad sample is counted, not used.
  VehicleState bad = st.s;
  bad.stamp_ns = bad.stamp_ns + 1;
  bad.px_m = NAN;
  st.monitor.on_state(bad);
  EXPECT_TRUE(Has(st.monitor.json(), "\"bad_states\":1")) << st.monitor.json();
}

TEST(MergeRecorder, AnEarlyEndAndWatchdogStopsAreReportedAndNeverASuccess) {
  Stream st;
  const double m = st.problem.scenario().merge_s_m;
  for (int i = 0; i <= 30; ++i) {  // the merge of the first test: a success on its own
    const double t = 0.1 * i;
    st.state(0, t, t, 0.0, m - 1.0 + t, 2.0);
    st.state(1, t, t - 1.0, 0.0, m - 2.0 + t, 2.0);
  }
  TrackerStatus ts;
  ts.car_id = 1;
  ts.stamp_ns = st.s.stamp_ns;
  ts.watchdog = kWatchdogLatched;
  ts.watchdog_stops = 2;
  ts.last_stop_cause = kWatchdogNoState;
  ts.resumes = 1;
  ts.plan_seq_regressions = 3;
  st.monitor.on_tracker_status(ts);
  std::string j = st.monitor.json();
  EXPECT_TRUE(Has(j, "\"success\":true")) << j;
  EXPECT_TRUE(Has(j, "\"ended\":null")) << j;
  EXPECT_TRUE(Has(j,
                  "\"last_watchdog\":5,\"watchdog_stops\":2,\"last_stop_cause\":4,"
                  "\"resumes\":1,\"plan_seq_regressions\":3,\"skewed_samples\":0,\"safety_"
                  "overrides\":0,\"foreign_plans\":0,"
                  "\"last_tracker_status_s\":3"))
      << j;
  st.monitor.set_end_reason("state_silence");
  j = st.monitor.json();
  EXPECT_TRUE(Has(j, "\"success\":false")) << j;
  EXPECT_TRUE(Has(j, "\"ended\":\"state_silence\"")) << j;
}

}  // namespace
}  // namespace mpog::nodes
