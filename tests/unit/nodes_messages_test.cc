// nodes/messages.h: the GameModes round trip rebuilds exactly what the
// planner uses (nominal, policies, the ego's value function, the recomputed linearisation and cost
// expansion), so QMDP, the likelihoods and the prior are bit-identical to the in-process ones; the
// checks drop NaN/Inf, wrong sizes and unknown cars; conversions allocate nothing once sized.
#include <gtest/gtest.h>

#include <cmath>

#include "common/belief.h"
#include "common/planner.h"
#include "common/qmdp.h"
#include "nodes/messages.h"
#include "tests/support/alloc_counter.h"

namespace mpog::nodes {
namespace {

struct Solved {
  MergeProblem problem{MergeParams()};
  ThreadPool pool{1};
  MultiModeSolver<MergeDims> solver{&problem.game(), &problem.initializer(), ModeOptions(), &pool};
  MergeState x0 = problem.symmetric_start(3.0, 2.0);
  Solved() { solver.solve(x0, 0); }
};

Solved& solved() {
  static Solved s;
  return s;
}

TEST(GameModesConvert, RoundTripRebuildsWhatThePlannerUses) {
  Solved& s = solved();
  const MergeGame& game = s.problem.game();
  const int T = game.horizon();
  for (int ego : {0, 1}) {
    GameModes m;
    m.car_id = static_cast<uint8_t>(ego);
    m.dt_s = game.params().bicycle.dt_s;
    m.beta = 1.0;
    size_game_modes(2, T, &m);
    for (int z = 0; z < 2; ++z) to_mode_solution(s.solver.mode(z), ego, &m.modes[z]);
    const char* why = nullptr;
    ASSERT_EQ(check_game_modes(m, game, ego, &why), SampleCheck::kOk) << why;

    for (int z = 0; z < 2; ++z) {
      const ModeResult<MergeDims>& r = s.solver.mode(z);
      ASSERT_TRUE(r.valid);
      const LqGameSolution<MergeDims>& a = r.lq;
      LqGameSolution<MergeDims> b(T);
      to_lq_solution(m.modes[z], game, ego, 1.0, &b);
      EXPECT_EQ(m.modes[z].label, r.label);
      for (int t = 0; t <= T; ++t) {
        EXPECT_EQ(b.nominal.x[t], a.nominal.x[t]);
        EXPECT_EQ(b.Z[ego][t], a.Z[ego][t]) << "t=" << t;
        EXPECT_EQ(b.zeta[ego][t], a.zeta[ego][t]);
        EXPECT_EQ(b.c[ego][t], a.c[ego][t]);
      }
      for (int t = 0; t < T; ++t) {
        EXPECT_EQ(b.nominal.u[t], a.nominal.u[t]);
        EXPECT_EQ(b.P[t], a.P[t]);
        EXPECT_EQ(b.alpha[t], a.alpha[t]);
        EXPECT_EQ(b.H[t], a.H[t]);  // block-diagonal: the blocks are all of it
        EXPECT_TRUE(b.covariance[t].isApprox(a.covariance[t], 1e-12));
        EXPECT_EQ(b.lin[t].A, a.lin[t].A);
        EXPECT_EQ(b.lin[t].B, a.lin[t].B);
        EXPECT_EQ(b.cost[ego][t].r, a.cost[ego][t].r);
      }
      // What the planner computes from them: the other's likelihood, the ego's QMDP control, the
      // prior's value sum, at a state off the nominal.
      MergeState x = a.nominal.x[5];
      x[MergeDims::state_offset(1 - ego) + car::kV] += 0.1;
      const CarControl u(0.05, -0.2);
      EXPECT_EQ(policy_log_likelihood(b, 1 - ego, 5, x, u),
                policy_log_likelihood(a, 1 - ego, 5, x, u));
      const LqGameSolution<MergeDims>* pa[1] = {&a};
      const LqGameSolution<MergeDims>* pb[1] = {&b};
      const double w[1] = {1.0};
      const int tau[1] = {5};
      const EgoPolicy<MergeDims> qa = qmdp_policy<MergeDims>(pa, w, tau, 1, x, ego, 1.0);
      const EgoPolicy<MergeDims> qb = qmdp_policy<MergeDims>(pb, w, tau, 1, x, ego, 1.0);
      ASSERT_TRUE(qa.ok && qb.ok);
      EXPECT_EQ(qa.mean, qb.mean);
      EXPECT_DOUBLE_EQ(value_sum(b, 0, b.nominal.x[0]), value_sum(a, 0, a.nominal.x[0]));
    }
  }
}

TEST(GameModesConvert, ChecksDropBadSamples) {
  Solved& s = solved();
  const MergeGame& game = s.problem.game();
  GameModes m;
  m.car_id = 0;
  m.dt_s = game.params().bicycle.dt_s;
  m.beta = 1.0;
  size_game_modes(2, game.horizon(), &m);
  for (int z = 0; z < 2; ++z) to_mode_solution(s.solver.mode(z), 0, &m.modes[z]);
  const char* why = nullptr;
  EXPECT_EQ(check_game_modes(m, game, 1, &why), SampleCheck::kUnknownCar);
  GameModes bad = m;
  bad.modes[1].gain_p[17] = NAN;
  EXPECT_EQ(check_game_modes(bad, game, 0, &why), SampleCheck::kNonFinite);
  bad = m;
  bad.modes[0].ego_z[3] = INFINITY;
  EXPECT_EQ(check_game_modes(bad, game, 0, &why), SampleCheck::kNonFinite);
  bad = m;
  bad.modes[0].alpha.pop_back();
  EXPECT_EQ(check_game_modes(bad, game, 0, &why), SampleCheck::kImpossible);
  bad = m;
  bad.horizon_steps = 10;
  EXPECT_EQ(check_game_modes(bad, game, 0, &why), SampleCheck::kImpossible);
  bad = m;
  bad.beta = -1;
  EXPECT_EQ(check_game_modes(bad, game, 0, &why), SampleCheck::kImpossible);
  // A fixed car must be another car of the game: never the ego, never one it does not have.
  for (const uint8_t fixed : {1, 4, 255}) {
    bad = m;
    bad.fixed_agents = fixed;
    EXPECT_EQ(check_game_modes(bad, game, 0, &why), SampleCheck::kImpossible) << int(fixed);
  }
  bad = m;
  bad.fixed_agents = 2;
  EXPECT_EQ(check_game_modes(bad, game, 0, &why), SampleCheck::kOk) << why;
  bad = m;
  bad.modes[1].valid = false;  // an invalid mode's numbers are not looked at
  bad.modes[1].gain_p[0] = NAN;
  EXPECT_EQ(check_game_modes(bad, game, 0, &why), SampleCheck::kOk);
}

TEST(VehicleStateConvert, RoundTripAndChecks) {
  CarState x;
  x << 1.0, -2.0, 1.5, 0.3, -0.1, 4.0, 0.05, 0.02;
  VehicleState s;
  to_vehicle_state(x, 1, 123, 7, &s);
  EXPECT_EQ(check_vehicle_state(s, 2), SampleCheck::kOk);
  EXPECT_EQ(to_car_state(s), x);
  EXPECT_EQ(check_vehicle_state(s, 1), SampleCheck::kUnknownCar);
  VehicleState bad = s;
  bad.speed_mps = NAN;
  EXPECT_EQ(check_vehicle_state(bad, 2), SampleCheck::kNonFinite);
  bad = s;
  bad.px_m = -INFINITY;
  EXPECT_EQ(check_vehicle_state(bad, 2), SampleCheck::kNonFinite);
  bad = s;
  bad.speed_mps = 50.0;
  EXPECT_EQ(check_vehicle_state(bad, 2), SampleCheck::kImpossible);
  bad = s;
  bad.steer_rad = -2.0;
  EXPECT_EQ(check_vehicle_state(bad, 2), SampleCheck::kImpossible);
}

TEST(MessagesAlloc, WarmConversionsDoNotAllocate) {
  if (!test::kCountAllocations) GTEST_SKIP() << "allocation counting is off under ASan";
  Solved& s = solved();
  const MergeGame& game = s.problem.game();
  GameModes m;
  m.car_id = 0;
  m.dt_s = game.params().bicycle.dt_s;
  m.beta = 1.0;
  size_game_modes(2, game.horizon(), &m);
  LqGameSolution<MergeDims> b(game.horizon());
  VehicleState vs;
  CarState x = CarState::Zero();
  test::CountAllocations count;
  for (int k = 0; k < 3; ++k) {
    size_game_modes(2, game.horizon(), &m);
    for (int z = 0; z < 2; ++z) to_mode_solution(s.solver.mode(z), 0, &m.modes[z]);
    check_game_modes(m, game, 0, nullptr);
    to_lq_solution(m.modes[1], game, 0, 1.0, &b);
    to_vehicle_state(x, 0, 1, 1, &vs);
    x = to_car_state(vs);
  }
  EXPECT_EQ(count.count(), 0);
}

}  // namespace
}  // namespace mpog::nodes
