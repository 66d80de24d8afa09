// The merge recorder (nodes/merge_recorder.h, what mpog-monitor runs) without DDS: the outcome
// fields from a scripted VehicleState stream (collision by distance, merge order and time from the
// merge-point crossings, freeze, success), and the stack block from TrackerStatus latencies; for
// two cars and for three (merge3's layout: cars 0 and 2 on the first lane, car 1 on the second).
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "nodes/merge_recorder.h"

namespace mpog::nodes {
namespace {

RecorderParams Cars(int num_cars) {
  RecorderParams p;
  p.num_cars = num_cars;
  return p;
}

// The recorder reads the merge point alone (merge_s_m, the same on both lanes): the two-car
// problem's road serves every number of cars.
struct Stream {
  explicit Stream(int num_cars = 2) : monitor(&problem.scenario(), Cars(num_cars)) {}
  MergeProblem problem;
  MergeRecorder monitor;
  VehicleState s;
  // Car k at (px, py) with arc length s_m and speed v at time t_s, on lane 0 (cars 0 and 2) or 1
  // (cars 1 and 3).
  void state(int k, double t_s, double px, double py, double s_m, double v) {
    s.car_id = static_cast<uint8_t>(k);
    s.stamp_ns = 1'000'000'000 + std::llround(t_s * 1e9);
    s.px_m = px;
    s.py_m = py;
    s.s_m = s_m;
    s.lane_id = static_cast<uint8_t>(k % 2);
    s.speed_mps = v;
    monitor.on_state(s);
  }
  double merge_s() const { return problem.scenario().merge_s_m; }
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
  EXPECT_TRUE(st.monitor.all_merged());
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

TEST(MergeRecorder, ThreeCarsPassOrderAndTheLastCarsTime) {
  Stream st(3);
  const double m = st.merge_s();
  // Car 0 crosses at 1.1 s, car 2 (behind car 0 on its lane) at 1.6 s, car 1 at 2.1 s; the
  // closest pair is cars 1 and 2, 1.2 m apart.
  for (int i = 0; i <= 30; ++i) {
    const double t = 0.1 * i;
    st.state(0, t, t, 0.0, m - 1.05 + t, 2.0);
    st.state(1, t, t - 1.5, 0.0, m - 2.05 + t, 2.0);
    st.state(2, t, t - 2.7, 0.0, m - 1.55 + t, 2.0);
    if (i == 15) {  // car 0 has crossed, the others not: no time to merge yet
      EXPECT_EQ(st.monitor.outcome().pass_order, std::vector<int>{0});
      EXPECT_EQ(st.monitor.outcome().time_to_merge_s, -1.0);
    }
  }
  const MergeOutcome r = st.monitor.outcome();
  EXPECT_TRUE(r.success);
  EXPECT_EQ(r.num_cars, 3);
  EXPECT_EQ(r.pass_order, (std::vector<int>{0, 2, 1}));
  EXPECT_EQ(r.merge_order, 1);
  EXPECT_NEAR(r.time_to_merge_s, 2.1, 1e-9);
  EXPECT_NEAR(r.min_dist_m, 1.2, 1e-9);
  const std::string j = st.monitor.json();
  EXPECT_TRUE(Has(j, "\"merge_order\":\"ego_first\",\"time_to_merge_s\":2.1,")) << j;
  EXPECT_TRUE(Has(
      j, "\"num_cars\":3,\"pass_order\":[0,2,1],\"num_modes\":0,\"mode_orders\":[],\"cars\":[{"))
      << j;
  EXPECT_TRUE(Has(j, "\"passed_merge_s\":1.6,")) << j;
  EXPECT_TRUE(Has(j, "\"lane_id\":0,\"accel_tv\":0,")) << j;
  EXPECT_TRUE(Has(j, "\"ne_farm\":[null,null,null],\"planner\":[null,null,null]")) << j;
}

TEST(MergeRecorder, CarsPastTheMergePointAtTheJointStartCrossThenFurthestFirst) {
  Stream st(3);
  const double m = st.merge_s();
  // Car 1 is 0.6 m and car 2 0.3 m past the merge point when the last car's first state (car 2's)
  // arrives: both cross then (car 1 too, whose next state comes later), car 1 first; car 0
  // crosses at 0.6 s.
  for (int i = 0; i <= 10; ++i) {
    const double t = 0.1 * i;
    st.state(0, t, t - 3.0, 1.0, m - 0.55 + t, 1.0);
    st.state(1, t, t + 2.0, 0.0, m + 0.6 + t, 1.0);
    st.state(2, t, t, 0.0, m + 0.3 + t, 1.0);
  }
  const MergeOutcome r = st.monitor.outcome();
  EXPECT_EQ(r.pass_order, (std::vector<int>{1, 2, 0}));
  EXPECT_EQ(r.merge_order, -1);
  EXPECT_NEAR(r.time_to_merge_s, 0.6, 1e-9);
  const std::string j = st.monitor.json();
  EXPECT_TRUE(Has(j, "\"merge_order\":\"other_first\"")) << j;
  EXPECT_TRUE(Has(j, "\"pass_order\":[1,2,0]")) << j;
  EXPECT_TRUE(Has(j, "\"final_speed_mps\":1,\"max_speed_mps\":1,\"passed_merge_s\":0,")) << j;
}

TEST(MergeRecorder, ACollisionOfCars1And2IsACollisionAndTheirDistanceTheMinimum) {
  Stream st(3);
  Stream two;  // a two-car recorder of the same stream ignores car 2
  const double m = st.merge_s();
  for (Stream* x : {&st, &two}) {
    x->state(0, 0.0, 0.0, 3.0, m - 2.0, 2.0);
    x->state(1, 0.0, 0.0, 0.0, m - 2.0, 2.0);   // 3 m from car 0
    x->state(2, 0.0, -0.4, 0.0, m - 2.4, 2.0);  // 0.4 m behind car 1 (< 0.6)
  }
  MergeOutcome r = st.monitor.outcome();
  EXPECT_TRUE(r.collision);
  EXPECT_FALSE(r.freeze);
  EXPECT_FALSE(r.success);
  EXPECT_NEAR(r.min_dist_m, 0.4, 1e-12);
  EXPECT_TRUE(Has(st.monitor.json(), "\"collision\":true,\"freeze\":false,\"min_dist_m\":0.4,"))
      << st.monitor.json();
  r = two.monitor.outcome();
  EXPECT_FALSE(r.collision);
  EXPECT_NEAR(r.min_dist_m, 3.0, 1e-12);
  const std::string j = two.monitor.json();
  EXPECT_TRUE(Has(j, "\"num_cars\":2,")) << j;
  EXPECT_FALSE(Has(j, "\"bad_states\":1")) << j;  // not a bad state: a car it does not record
}

TEST(MergeRecorder, ThreeCarsSucceedOnlyWhenAllThreeMerged) {
  Stream st(3);
  const double m = st.merge_s();
  // Cars 0 and 1 end 1 m past the merge point, car 2 0.3 m (short of merged_margin_m = 0.5).
  for (int i = 0; i <= 20; ++i) {
    const double t = 0.1 * i;
    st.state(0, t, t + 2.0, 0.0, m - 1.0 + t, 1.0);
    st.state(1, t, t, 0.0, m - 1.0 + t, 1.0);
    st.state(2, t, t, 2.0, m - 1.7 + t, 1.0);
  }
  EXPECT_FALSE(st.monitor.all_merged());
  MergeOutcome r = st.monitor.outcome();
  EXPECT_FALSE(r.success);
  EXPECT_FALSE(r.collision);
  EXPECT_FALSE(r.freeze);
  EXPECT_EQ(r.pass_order, (std::vector<int>{0, 1, 2}));  // every car crossed, the last at 1.7 s
  EXPECT_NEAR(r.time_to_merge_s, 1.7, 1e-9);
  EXPECT_TRUE(Has(st.monitor.json(), "\"success\":false,")) << st.monitor.json();
  st.state(2, 2.1, 2.1, 2.0, m + 0.6, 1.0);  // now 0.6 m past it
  EXPECT_TRUE(st.monitor.all_merged());
  r = st.monitor.outcome();
  EXPECT_TRUE(r.success);
  EXPECT_TRUE(Has(st.monitor.json(), "\"success\":true,")) << st.monitor.json();
}

TEST(MergeRecorder, ThreeCarsStartOnlyWithAStateOfEveryCar) {
  Stream st(3);
  const double m = st.merge_s();
  st.state(0, 0.0, 0.0, 0.0, m - 2.0, 0.0);  // stopped, but nothing is recorded before the start
  st.state(1, 0.0, 0.0, 0.3, m - 2.0, 2.0);  // 0.3 m from car 0
  EXPECT_FALSE(st.monitor.started());
  MergeOutcome r = st.monitor.outcome();
  EXPECT_TRUE(std::isnan(r.min_dist_m));
  EXPECT_FALSE(r.collision);
  EXPECT_FALSE(r.freeze);
  st.state(2, 0.1, 3.0, 0.0, m - 3.0, 2.0);
  EXPECT_TRUE(st.monitor.started());
  r = st.monitor.outcome();
  EXPECT_TRUE(r.collision);
  EXPECT_NEAR(r.min_dist_m, 0.3, 1e-12);
}

// The ego's acceleration oscillation, as mpog-sim's study and the monitor report it: car 0's
// accel sampled at 50 Hz from the joint start over 5 s. States at 100 Hz (every other one at a
// sample time) carrying 0.5 + 0.3 sin(2 pi 1.4 t) + 0.1 sin(2 pi 3 t), one 0.3 s gap in the
// stream (the samples in it hold the value before it): the dominant component is the 1.4 Hz
// sine's, the band above 2 Hz the 3 Hz one's, from 250 samples.
TEST(MergeRecorder, TheEgosOscillationIsTheDominantComponentOfItsSampledAcceleration) {
  const MergeProblem problem;
  RecorderParams p = Cars(2);
  p.oscillation_rate_hz = 50.0;
  p.oscillation_window_s = 5.0;
  p.oscillation_min_hz = 2.0;
  auto accel = [](double t) {
    return 0.5 + 0.3 * std::sin(2 * M_PI * 1.4 * t) + 0.1 * std::sin(2 * M_PI * 3.0 * t);
  };
  // Both cars' states for 7 s; with `gap`, car 0's from 2.0 to 2.3 s lost.
  auto feed = [&](MergeRecorder* r, bool gap) {
    VehicleState s;
    s.s_m = 0.0;
    s.speed_mps = 1.0;
    for (int i = 0; i <= 700; ++i) {
      for (int k = 0; k < 2; ++k) {
        s.car_id = static_cast<uint8_t>(k);
        s.stamp_ns = 1'000'000'000 + 10'000'000LL * i;
        s.px_m = k == 0 ? 0.0 : -3.0;
        s.lane_id = static_cast<uint8_t>(k);
        s.accel_mps2 = k == 0 ? accel(0.01 * i) : 9.0;  // car 1's acceleration is not the ego's
        if (gap && k == 0 && i >= 200 && i < 230) continue;
        r->on_state(s);
      }
    }
  };
  MergeRecorder monitor(&problem.scenario(), p);
  feed(&monitor, true);
  const MergeOutcome o = monitor.outcome();
  EXPECT_EQ(o.oscillation_samples, 250);
  EXPECT_NEAR(o.ego_dominant.frequency_hz, 1.4, 1e-9);
  EXPECT_NEAR(o.ego_dominant.amplitude, 0.3, 0.02);  // the gap's held samples cost a little
  EXPECT_NEAR(o.ego_oscillation.frequency_hz, 3.0, 1e-9);
  EXPECT_NEAR(o.ego_oscillation.amplitude, 0.1, 0.02);
  const std::string j = monitor.json();
  EXPECT_TRUE(Has(j, "\"ego_dominant_frequency_hz\":1.4,")) << j;
  EXPECT_TRUE(Has(j, "\"oscillation_samples\":250,")) << j;

  // Without the gap, exactly the sines' amplitudes (each on a bin of 0.2 Hz).
  MergeRecorder whole(&problem.scenario(), p);
  feed(&whole, false);
  EXPECT_NEAR(whole.outcome().ego_dominant.amplitude, 0.3, 1e-9);
  EXPECT_NEAR(whole.outcome().ego_oscillation.amplitude, 0.1, 1e-9);

  // A rate of 0 samples nothing; bad oscillation parameters are refused, naming the value.
  MergeRecorder none(&problem.scenario(), Cars(2));
  EXPECT_EQ(none.outcome().oscillation_samples, 0);
  const std::pair<void (*)(RecorderParams*), const char*> bad[] = {
      {[](RecorderParams* q) { q->oscillation_rate_hz = -1.0; }, "oscillation_rate_hz"},
      {[](RecorderParams* q) { q->oscillation_window_s = 0.0; }, "oscillation_window_s"},
      {[](RecorderParams* q) { q->oscillation_min_hz = -0.5; }, "oscillation_min_hz"},
  };
  for (const auto& [set, name] : bad) {
    RecorderParams q = Cars(2);
    set(&q);
    try {
      MergeRecorder r(&problem.scenario(), q);
      ADD_FAILURE() << name << " accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_TRUE(Has(e.what(), name)) << e.what();
    }
  }
}

TEST(MergeRecorder, NumCarsOutOfRangeThrows) {
  const MergeProblem problem;
  for (int n : {-1, 0, 1, kMaxPlayers + 1}) {
    try {
      MergeRecorder r(&problem.scenario(), Cars(n));
      ADD_FAILURE() << "num_cars " << n << " accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_TRUE(Has(e.what(), "num_cars")) << e.what();
      EXPECT_TRUE(Has(e.what(), "got " + std::to_string(n))) << e.what();
    }
  }
  for (int n = 2; n <= kMaxPlayers; ++n) {
    EXPECT_NO_THROW(MergeRecorder(&problem.scenario(), Cars(n))) << n;
  }
}

TEST(MergeRecorder, TheFinalBeliefIsCar0sNewestOverItsModes) {
  Stream st(3);
  EXPECT_TRUE(Has(st.monitor.json(), "\"belief_final\":[],")) << st.monitor.json();
  Belief b;
  b.car_id = 0;
  b.stamp_ns = 2'000;
  b.num_modes = 3;
  b.probability[0] = 0.25;
  b.probability[1] = 0.5;
  b.probability[2] = 0.25;
  st.monitor.on_belief(b);
  Belief older = b;  // an older sample of car 0 and car 1's newer one are not car 0's newest
  older.stamp_ns = 1'000;
  older.num_modes = 2;
  st.monitor.on_belief(older);
  Belief other = b;
  other.car_id = 1;
  other.stamp_ns = 3'000;
  other.probability[0] = 1.0;
  st.monitor.on_belief(other);
  const MergeOutcome r = st.monitor.outcome();
  EXPECT_EQ(r.belief_modes, 3);
  EXPECT_EQ(r.belief_final[1], 0.5);
  EXPECT_TRUE(std::isnan(r.belief_final[3]));
  EXPECT_TRUE(Has(st.monitor.json(), "\"belief_final\":[0.25,0.5,0.25],")) << st.monitor.json();
}

TEST(MergeRecorder, TheJsonNamesCar0sModesByTheirPassingOrders) {
  MergeProblem problem;
  RecorderParams p = Cars(3);
  p.order_keys = {"merge:0<2<1", "merge:0<1<2", "merge:1<0<2"};
  MergeRecorder monitor(&problem.scenario(), p);
  Belief b;
  b.car_id = 0;
  b.stamp_ns = 1'000'000'000;
  b.num_modes = 3;
  b.probability[0] = 0.25;
  b.probability[1] = 0.75;
  b.order[0] = 2;
  b.order[1] = -1;  // a neutral start
  b.order[2] = 7;   // an entry the keys do not have: its number
  monitor.on_belief(b);
  const std::string j = monitor.json();
  EXPECT_TRUE(Has(j, "\"num_modes\":3,\"mode_orders\":[\"merge:1<0<2\",\"neutral\",\"7\"]")) << j;
  b.car_id = 1;  // another car's belief does not change car 0's
  b.order[0] = 0;
  b.stamp_ns += 1;
  monitor.on_belief(b);
  EXPECT_TRUE(Has(monitor.json(), "\"mode_orders\":[\"merge:1<0<2\",")) << monitor.json();
}

}  // namespace
}  // namespace mpog::nodes
