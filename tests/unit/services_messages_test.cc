// The DDS edge (idl/convert.h) without a participant: every core message survives core -> topic
// type -> core unchanged, field for field (each field set to a distinct value, so a field left
// out or swapped fails); a sample longer than the core's capacity is kept as a count that the
// nodes' checks reject; warm conversions allocate nothing.
#include <fastdds/rtps/common/SerializedPayload.h>
#include <gtest/gtest.h>

#include <cstring>
#include <fastdds/dds/topic/TopicDataType.hpp>
#include <memory>
#include <string>
#include <vector>

#include "VehicleStateTopic.h"
#include "common/dds/topic_type.h"
#include "common/merge.h"
#include "idl/convert.h"
#include "nodes/messages.h"
#include "tests/support/alloc_counter.h"

namespace mpog::msg {
namespace {

// Distinct values for every field: 1, 2, 3, ... (as the field's type).
class Counter {
 public:
  template <typename T>
  T next() {
    return static_cast<T>(++n_);
  }

 private:
  int n_ = 0;
};

nodes::VehicleState MakeState(Counter* c) {
  nodes::VehicleState s;
  s.car_id = c->next<uint8_t>();
  s.stamp_ns = c->next<int64_t>();
  s.seq = c->next<uint32_t>();
  s.px_m = c->next<double>();
  s.py_m = c->next<double>();
  s.heading_rad = c->next<double>();
  s.speed_mps = c->next<double>();
  s.steer_rad = c->next<double>();
  s.yaw_rate_radps = c->next<double>();
  s.accel_mps2 = c->next<double>();
  s.lane_id = c->next<uint8_t>();
  s.s_m = c->next<double>();
  s.n_m = c->next<double>();
  s.xi_rad = c->next<double>();
  s.flags = c->next<uint8_t>();
  return s;
}

runtime::LoopReport MakeLoop(Counter* c) {
  runtime::LoopReport l;
  l.period_s = c->next<double>();
  l.rate_hz = c->next<double>();
  l.ticks = c->next<uint64_t>();
  l.deadline_misses = c->next<uint64_t>();
  l.compute_p50_s = c->next<double>();
  l.compute_p99_s = c->next<double>();
  l.compute_max_s = c->next<double>();
  return l;
}

void ExpectLoop(const runtime::LoopReport& a, const runtime::LoopReport& b) {
  EXPECT_EQ(a.period_s, b.period_s);
  EXPECT_EQ(a.rate_hz, b.rate_hz);
  EXPECT_EQ(a.ticks, b.ticks);
  EXPECT_EQ(a.deadline_misses, b.deadline_misses);
  EXPECT_EQ(a.compute_p50_s, b.compute_p50_s);
  EXPECT_EQ(a.compute_p99_s, b.compute_p99_s);
  EXPECT_EQ(a.compute_max_s, b.compute_max_s);
}

TEST(EdgeConvert, VehicleStateRoundTrip) {
  Counter c;
  const nodes::VehicleState a = MakeState(&c);
  VehicleState m;
  to_msg(a, &m);
  EXPECT_EQ(m.xi_rad(), a.xi_rad);
  nodes::VehicleState b;
  from_msg(m, &b);
  EXPECT_EQ(b.car_id, a.car_id);
  EXPECT_EQ(b.stamp_ns, a.stamp_ns);
  EXPECT_EQ(b.seq, a.seq);
  EXPECT_EQ(b.px_m, a.px_m);
  EXPECT_EQ(b.py_m, a.py_m);
  EXPECT_EQ(b.heading_rad, a.heading_rad);
  EXPECT_EQ(b.speed_mps, a.speed_mps);
  EXPECT_EQ(b.steer_rad, a.steer_rad);
  EXPECT_EQ(b.yaw_rate_radps, a.yaw_rate_radps);
  EXPECT_EQ(b.accel_mps2, a.accel_mps2);
  EXPECT_EQ(b.lane_id, a.lane_id);
  EXPECT_EQ(b.s_m, a.s_m);
  EXPECT_EQ(b.n_m, a.n_m);
  EXPECT_EQ(b.xi_rad, a.xi_rad);
  EXPECT_EQ(b.flags, a.flags);
}

nodes::EgoPlan MakePlan(Counter* c, int points) {
  nodes::EgoPlan p;
  p.car_id = c->next<uint8_t>();
  p.stamp_ns = c->next<int64_t>();
  p.seq = c->next<uint32_t>();
  p.start_stamp_ns = c->next<int64_t>();
  p.dt_s = c->next<double>();
  p.strategy = c->next<uint8_t>();
  p.flags = c->next<uint8_t>();
  p.mode_used = c->next<int8_t>();
  p.num_points = points;
  for (int k = 0; k < points; ++k) {
    nodes::PlanPoint& q = p.points[static_cast<std::size_t>(k)];
    q.px_m = c->next<double>();
    q.py_m = c->next<double>();
    q.heading_rad = c->next<double>();
    q.speed_mps = c->next<double>();
    q.steer_rad = c->next<double>();
    q.steer_rate_radps = c->next<double>();
    q.accel_mps2 = c->next<double>();
  }
  p.loop = MakeLoop(c);
  return p;
}

TEST(EdgeConvert, EgoPlanRoundTrip) {
  Counter c;
  const nodes::EgoPlan a = MakePlan(&c, 20);
  EgoPlan m;
  to_msg(a, &m);
  ASSERT_EQ(m.points().size(), 20u);
  nodes::EgoPlan b;
  from_msg(m, &b);
  EXPECT_EQ(b.car_id, a.car_id);
  EXPECT_EQ(b.stamp_ns, a.stamp_ns);
  EXPECT_EQ(b.seq, a.seq);
  EXPECT_EQ(b.start_stamp_ns, a.start_stamp_ns);
  EXPECT_EQ(b.dt_s, a.dt_s);
  EXPECT_EQ(b.strategy, a.strategy);
  EXPECT_EQ(b.flags, a.flags);
  EXPECT_EQ(b.mode_used, a.mode_used);
  ASSERT_EQ(b.num_points, 20);
  for (std::size_t k = 0; k < 20; ++k) {
    EXPECT_EQ(b.points[k].px_m, a.points[k].px_m);
    EXPECT_EQ(b.points[k].py_m, a.points[k].py_m);
    EXPECT_EQ(b.points[k].heading_rad, a.points[k].heading_rad);
    EXPECT_EQ(b.points[k].speed_mps, a.points[k].speed_mps);
    EXPECT_EQ(b.points[k].steer_rad, a.points[k].steer_rad);
    EXPECT_EQ(b.points[k].steer_rate_radps, a.points[k].steer_rate_radps);
    EXPECT_EQ(b.points[k].accel_mps2, a.points[k].accel_mps2);
  }
  ExpectLoop(b.loop, a.loop);
}

TEST(EdgeConvert, APlanLongerThanTheCapacityIsKeptAsACountTheCheckRejects) {
  // A sample from the wire can carry at most the IDL bound (= kMaxPlanPoints, static_assert in
  // convert.cc); a topic type filled in process is not bounded, so this is what a bad writer of
  // the same process could hand over.
  Counter c;
  nodes::EgoPlan a = MakePlan(&c, kMaxPlanPoints);
  a.car_id = 0;
  a.dt_s = 0.05;
  EgoPlan m;
  to_msg(a, &m);
  m.points().push_back(m.points().back());
  nodes::EgoPlan b;
  from_msg(m, &b);
  EXPECT_EQ(b.num_points, kMaxPlanPoints + 1);
  const char* why = "";
  EXPECT_EQ(nodes::check_plan(b, 0, &why), nodes::SampleCheck::kImpossible);
  EXPECT_NE(std::string(why).find("kMaxPlanPoints"), std::string::npos) << why;
}

TEST(EdgeConvert, GameModesRoundTripAndModeCountCheck) {
  MergeProblem problem;
  ThreadPool pool(1);
  MultiModeSolver<MergeDims> solver(&problem.game(), &problem.initializer(), ModeOptions(), &pool);
  solver.solve(problem.symmetric_start(3.0, 2.0), 0);
  Counter c;
  nodes::GameModes a;
  nodes::size_game_modes(2, 2, problem.game().horizon(), &a);
  for (std::size_t z = 0; z < 2; ++z) {
    nodes::ModeSolution* s = &a.modes[z];
    nodes::to_mode_solution(solver.mode(static_cast<int>(z)), c.next<int8_t>(), s);
    ASSERT_TRUE(s->valid);
    // The solve's report as distinct values too (the check reads none of them): a cold solve's
    // statuses and flags are the defaults, which a field left out would also give.
    s->lq_status = c.next<uint8_t>();
    s->solve_status = c.next<uint8_t>();
    s->label = c.next<int8_t>();
    s->warm = true;
    s->recovered = true;
    s->iterations = c.next<uint32_t>();
  }
  a.car_id = 0;
  a.stamp_ns = c.next<int64_t>();
  a.seq = c.next<uint32_t>();
  a.base_stamp_ns = c.next<int64_t>();
  a.solve_duration_ns = c.next<int64_t>();
  a.strategy = c.next<uint8_t>();
  a.dt_s = problem.game().params().bicycle.dt_s;
  a.beta = 1.0;
  a.fixed_agents = 2;
  a.loop = MakeLoop(&c);
  GameModes m;
  to_msg(a, &m);
  ASSERT_EQ(m.modes().size(), 2u);
  nodes::GameModes b;
  from_msg(m, &b);
  EXPECT_EQ(b.stamp_ns, a.stamp_ns);
  EXPECT_EQ(b.seq, a.seq);
  EXPECT_EQ(b.base_stamp_ns, a.base_stamp_ns);
  EXPECT_EQ(b.solve_duration_ns, a.solve_duration_ns);
  EXPECT_EQ(b.strategy, a.strategy);
  EXPECT_EQ(b.num_agents, a.num_agents);
  EXPECT_EQ(b.state_dim, a.state_dim);
  EXPECT_EQ(b.control_dim, a.control_dim);
  EXPECT_EQ(b.horizon_steps, a.horizon_steps);
  EXPECT_EQ(b.dt_s, a.dt_s);
  EXPECT_EQ(b.beta, a.beta);
  EXPECT_EQ(b.fixed_agents, a.fixed_agents);
  ExpectLoop(b.loop, a.loop);
  ASSERT_EQ(b.num_modes, 2);
  for (std::size_t z = 0; z < 2; ++z) {
    const nodes::ModeSolution& x = a.modes[z];
    const nodes::ModeSolution& y = b.modes[z];
    EXPECT_EQ(y.valid, x.valid);
    EXPECT_EQ(y.lq_status, x.lq_status);
    EXPECT_EQ(y.solve_status, x.solve_status);
    EXPECT_EQ(y.order, x.order);
    EXPECT_EQ(y.label, x.label);
    EXPECT_EQ(y.warm, x.warm);
    EXPECT_EQ(y.recovered, x.recovered);
    EXPECT_EQ(y.iterations, x.iterations);
    EXPECT_EQ(y.nominal_x, x.nominal_x);
    EXPECT_EQ(y.nominal_u, x.nominal_u);
  }
  const char* why = "";
  EXPECT_EQ(nodes::check_game_modes(b, problem.game(), 0, &why), nodes::SampleCheck::kOk) << why;
  // More modes than kMaxModes from the wire: kept as a count, rejected.
  const ModeSolution extra = m.modes().back();
  m.modes().resize(mpog::kMaxModes + 1, extra);
  from_msg(m, &b);
  EXPECT_EQ(b.num_modes, mpog::kMaxModes + 1);
  EXPECT_EQ(nodes::check_game_modes(b, problem.game(), 0, &why), nodes::SampleCheck::kImpossible);

  if (!test::kCountAllocations) GTEST_SKIP() << "allocation counting is off under ASan";
  m.modes().resize(2);
  from_msg(m, &b);
  to_msg(b, &m);
  test::CountAllocations count;
  for (int k = 0; k < 3; ++k) {
    from_msg(m, &b);
    to_msg(b, &m);
  }
  EXPECT_EQ(count.count(), 0);
}

TEST(EdgeConvert, BeliefAndTrackerStatusRoundTrip) {
  Counter c;
  nodes::Belief a;
  a.car_id = c.next<uint8_t>();
  a.stamp_ns = c.next<int64_t>();
  a.seq = c.next<uint32_t>();
  a.observation_stamp_ns = c.next<int64_t>();
  a.modes_base_stamp_ns = c.next<int64_t>();
  a.num_modes = c.next<uint8_t>();
  for (double& p : a.probability) p = c.next<double>();
  for (int8_t& o : a.order) o = c.next<int8_t>();
  a.num_agents = c.next<uint8_t>();
  for (double& u : a.estimated_steer_rate_radps) u = c.next<double>();
  for (double& u : a.estimated_accel_mps2) u = c.next<double>();
  a.belief_updates = c.next<uint64_t>();
  a.degenerate_updates = c.next<uint64_t>();
  a.no_evidence_updates = c.next<uint64_t>();
  a.invalid_observations = c.next<uint64_t>();
  a.loop = MakeLoop(&c);
  Belief bm;
  to_msg(a, &bm);
  nodes::Belief b;
  from_msg(bm, &b);
  EXPECT_EQ(b.car_id, a.car_id);
  EXPECT_EQ(b.stamp_ns, a.stamp_ns);
  EXPECT_EQ(b.seq, a.seq);
  EXPECT_EQ(b.observation_stamp_ns, a.observation_stamp_ns);
  EXPECT_EQ(b.modes_base_stamp_ns, a.modes_base_stamp_ns);
  EXPECT_EQ(b.num_modes, a.num_modes);
  EXPECT_EQ(b.probability, a.probability);
  EXPECT_EQ(b.order, a.order);
  EXPECT_EQ(b.num_agents, a.num_agents);
  EXPECT_EQ(b.estimated_steer_rate_radps, a.estimated_steer_rate_radps);
  EXPECT_EQ(b.estimated_accel_mps2, a.estimated_accel_mps2);
  EXPECT_EQ(b.belief_updates, a.belief_updates);
  EXPECT_EQ(b.degenerate_updates, a.degenerate_updates);
  EXPECT_EQ(b.no_evidence_updates, a.no_evidence_updates);
  EXPECT_EQ(b.invalid_observations, a.invalid_observations);
  ExpectLoop(b.loop, a.loop);

  nodes::TrackerStatus s;
  s.car_id = c.next<uint8_t>();
  s.stamp_ns = c.next<int64_t>();
  s.seq = c.next<uint32_t>();
  s.watchdog = c.next<uint8_t>();
  s.plan_age_ns = c.next<int64_t>();
  s.state_age_ns = c.next<int64_t>();
  s.speed_cmd_mps = c.next<double>();
  s.steer_cmd_rad = c.next<double>();
  s.cross_track_error_m = c.next<double>();
  s.speed_error_mps = c.next<double>();
  s.state_to_command_ns = c.next<int64_t>();
  s.commands_sent = c.next<uint64_t>();
  s.command_failures = c.next<uint64_t>();
  s.bad_states = c.next<uint64_t>();
  s.bad_plans = c.next<uint64_t>();
  s.can_rx_frames = c.next<uint64_t>();
  s.can_tx_frames = c.next<uint64_t>();
  s.can_errors = c.next<uint64_t>();
  s.can_bus_state = c.next<uint8_t>();
  s.vesc_status_fresh = true;
  s.vesc_speed_mps = c.next<double>();
  s.watchdog_stops = c.next<uint32_t>();
  s.last_stop_cause = c.next<uint8_t>();
  s.resumes = c.next<uint32_t>();
  s.plan_seq_regressions = c.next<uint64_t>();
  s.skewed_samples = c.next<uint64_t>();
  s.safety_override = true;
  s.safety_overrides = c.next<uint32_t>();
  s.safety_gap_m = c.next<double>();
  s.foreign_plans = c.next<uint64_t>();
  s.loop = MakeLoop(&c);
  TrackerStatus sm;
  to_msg(s, &sm);
  nodes::TrackerStatus t;
  from_msg(sm, &t);
  EXPECT_EQ(t.car_id, s.car_id);
  EXPECT_EQ(t.stamp_ns, s.stamp_ns);
  EXPECT_EQ(t.seq, s.seq);
  EXPECT_EQ(t.watchdog, s.watchdog);
  EXPECT_EQ(t.plan_age_ns, s.plan_age_ns);
  EXPECT_EQ(t.state_age_ns, s.state_age_ns);
  EXPECT_EQ(t.speed_cmd_mps, s.speed_cmd_mps);
  EXPECT_EQ(t.steer_cmd_rad, s.steer_cmd_rad);
  EXPECT_EQ(t.cross_track_error_m, s.cross_track_error_m);
  EXPECT_EQ(t.speed_error_mps, s.speed_error_mps);
  EXPECT_EQ(t.state_to_command_ns, s.state_to_command_ns);
  EXPECT_EQ(t.commands_sent, s.commands_sent);
  EXPECT_EQ(t.command_failures, s.command_failures);
  EXPECT_EQ(t.bad_states, s.bad_states);
  EXPECT_EQ(t.bad_plans, s.bad_plans);
  EXPECT_EQ(t.can_rx_frames, s.can_rx_frames);
  EXPECT_EQ(t.can_tx_frames, s.can_tx_frames);
  EXPECT_EQ(t.can_errors, s.can_errors);
  EXPECT_EQ(t.can_bus_state, s.can_bus_state);
  EXPECT_EQ(t.vesc_status_fresh, s.vesc_status_fresh);
  EXPECT_EQ(t.vesc_speed_mps, s.vesc_speed_mps);
  EXPECT_EQ(t.watchdog_stops, s.watchdog_stops);
  EXPECT_EQ(t.last_stop_cause, s.last_stop_cause);
  EXPECT_EQ(t.resumes, s.resumes);
  EXPECT_EQ(t.plan_seq_regressions, s.plan_seq_regressions);
  EXPECT_EQ(t.skewed_samples, s.skewed_samples);
  EXPECT_EQ(t.safety_override, s.safety_override);
  EXPECT_EQ(t.safety_overrides, s.safety_overrides);
  EXPECT_EQ(t.safety_gap_m, s.safety_gap_m);
  EXPECT_EQ(t.foreign_plans, s.foreign_plans);
  ExpectLoop(t.loop, s.loop);
}

}  // namespace
}  // namespace mpog::msg

namespace mpog {
namespace {

// What the DDS layer's reader gets from a topic type for a payload that does not deserialise
// (common/dds/topic_type.h, found by tests/fuzz/topic_*_fuzz.cc): Fast CDR's exception for an
// encapsulation header that is not CDR is caught, and a truncated payload is marked, so
// ReaderCore::take_next drops both instead of the exception ending the service or half a sample
// reaching a node.
TEST(EdgeDeserialize, AMalformedPayloadIsMarkedAndNeverThrows) {
  std::unique_ptr<eprosima::fastdds::dds::TopicDataType> type(
      dds::TopicType<msg::VehicleState>::create());
  msg::VehicleState m;
  auto deserialize = [&](std::vector<uint8_t> bytes) {
    eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<uint32_t>(bytes.size()));
    if (!bytes.empty()) std::memcpy(payload.data, bytes.data(), bytes.size());
    payload.length = static_cast<uint32_t>(bytes.size());
    dds::deserialize_failed() = false;
    bool ok = false;
    EXPECT_NO_THROW(ok = type->deserialize(&payload, &m));
    EXPECT_EQ(ok, !dds::deserialize_failed());
    return ok;
  };
  // A good sample first.
  nodes::VehicleState s;
  s.car_id = 1;
  s.stamp_ns = 5;
  s.px_m = 2.5;
  msg::to_msg(s, &m);
  eprosima::fastrtps::rtps::SerializedPayload_t good(type->getSerializedSizeProvider(&m)());
  ASSERT_TRUE(type->serialize(&m, &good));
  std::vector<uint8_t> bytes(good.data, good.data + good.length);
  EXPECT_TRUE(deserialize(bytes));
  EXPECT_EQ(m.px_m(), 2.5);
  std::vector<uint8_t> not_cdr = bytes;
  not_cdr[0] = 1;  // Fast CDR: "Unexpected non-zero initial byte" (BadParamException)
  EXPECT_FALSE(deserialize(not_cdr));
  std::vector<uint8_t> truncated(bytes.begin(), bytes.begin() + 12);
  EXPECT_FALSE(deserialize(truncated));
  EXPECT_FALSE(deserialize({}));
}

}  // namespace
}  // namespace mpog
