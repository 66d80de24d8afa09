// nodes/messages.h: a GameModes carries each mode's passing order, statuses and nominal, and the
// planner's LQ game pass around that nominal (to_lq_solution, on a copy of the game) rebuilds
// every agent's policy and value function bit for bit as the farm's solver left them, for two and
// three cars and with a fixed car; so QMDP, the likelihoods and the prior are the in-process
// ones. The checks drop NaN/Inf, wrong sizes, unknown cars; conversions allocate nothing once
// sized.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <string>

#include "common/belief.h"
#include "common/car_setup.h"
#include "common/planner.h"
#include "common/qmdp.h"
#include "nodes/messages.h"
#include "tests/support/alloc_counter.h"

namespace mpog::nodes {
namespace {

template <int N>
struct Solved {
  explicit Solved(const std::string& scenario, int fixed = -1)
      : setup(load_cars_setup(scenario)), problem(setup.params), game(problem.game()) {
    if (fixed >= 0) game.set_fixed(fixed, true);
    init = std::make_unique<OrderInitializer<N>>(&problem.table(), &game, &problem.params(),
                                                 all_orders(problem.table()));
    solver = std::make_unique<MultiModeSolver<CarDims<N>>>(&game, init.get(),
                                                           problem.mode_options(1.0), &pool);
    solver->solve(problem.start(2.0), 0);
  }
  // The solved modes as the farm publishes them for `ego`.
  GameModes modes(int ego) const {
    GameModes m;
    m.car_id = static_cast<uint8_t>(ego);
    m.dt_s = game.params().bicycle.dt_s;
    m.beta = 1.0;
    m.fixed_agents = static_cast<uint8_t>(game.fixed_mask());
    size_game_modes(solver->num_modes(), N, game.horizon(), &m);
    for (int z = 0; z < solver->num_modes(); ++z) {
      to_mode_solution<N>(solver->mode(z), init->order(z), &m.modes[static_cast<std::size_t>(z)]);
    }
    return m;
  }
  CarsSetup setup;
  CarProblem<N> problem;
  CarGame<N> game;  // the farm's copy (with its fixed car)
  ThreadPool pool{1};
  std::unique_ptr<OrderInitializer<N>> init;
  std::unique_ptr<MultiModeSolver<CarDims<N>>> solver;
};

// Every field the planner reads, compared exactly.
template <int N>
int Mismatches(const LqGameSolution<CarDims<N>>& a, const LqGameSolution<CarDims<N>>& b) {
  int n = 0;
  const int T = a.horizon;
  for (int t = 0; t <= T; ++t) {
    n += a.nominal.x[t] == b.nominal.x[t] ? 0 : 1;
    for (int i = 0; i < N; ++i) {
      n += a.Z[i][t] == b.Z[i][t] ? 0 : 1;
      n += a.zeta[i][t] == b.zeta[i][t] ? 0 : 1;
      n += a.c[i][t] == b.c[i][t] ? 0 : 1;
    }
  }
  for (int t = 0; t < T; ++t) {
    n += a.nominal.u[t] == b.nominal.u[t] ? 0 : 1;
    n += a.P[t] == b.P[t] ? 0 : 1;
    n += a.alpha[t] == b.alpha[t] ? 0 : 1;
    n += a.H[t] == b.H[t] ? 0 : 1;
    n += a.covariance[t] == b.covariance[t] ? 0 : 1;
    n += a.lin[t].A == b.lin[t].A ? 0 : 1;
    n += a.lin[t].B == b.lin[t].B ? 0 : 1;
    for (int i = 0; i < N; ++i) {
      n += a.cost[i][t].Q == b.cost[i][t].Q ? 0 : 1;
      n += a.cost[i][t].r == b.cost[i][t].r ? 0 : 1;
    }
  }
  return n;
}

template <int N>
void ExpectRoundTripRebuildsTheFarmsSolution(const Solved<N>& s) {
  using D = CarDims<N>;
  const int T = s.game.horizon();
  int valid = 0;
  for (int ego = 0; ego < N; ++ego) {
    if (s.game.fixed(ego)) continue;  // a fixed car's own farm does not fix it
    const GameModes m = s.modes(ego);
    const char* why = nullptr;
    ASSERT_EQ(check_game_modes<N>(m, s.problem.game(), ego, &why), SampleCheck::kOk) << why;
    // The planner's game: the problem's, with the message's fixed cars.
    CarGame<N> game = s.problem.game();
    for (int k = 0; k < N; ++k) game.set_fixed(k, (m.fixed_agents >> k) & 1u);
    for (int z = 0; z < m.num_modes; ++z) {
      const ModeResult<D>& r = s.solver->mode(z);
      const ModeSolution& ms = m.modes[static_cast<std::size_t>(z)];
      EXPECT_EQ(ms.order, s.init->order(z));
      EXPECT_EQ(ms.label, r.label);
      EXPECT_EQ(ms.valid, r.valid);
      if (!r.valid) continue;
      ++valid;
      LqGameSolution<D> b(T);
      ASSERT_EQ(to_lq_solution<N>(ms, game, m.beta, &b), LqStatus::kOk);
      EXPECT_EQ(Mismatches<N>(r.lq, b), 0) << "ego " << ego << " mode " << z;
      // What the planner computes from them, at a state off the nominal: another car's
      // likelihood, the ego's QMDP control, the prior's value sum.
      const int other = (ego + 1) % N;
      typename D::State x = r.lq.nominal.x[5];
      x[D::state_offset(other) + car::kV] += 0.1;
      const CarControl u(0.05, -0.2);
      EXPECT_EQ(policy_log_likelihood(b, other, 5, x, u),
                policy_log_likelihood(r.lq, other, 5, x, u));
      const LqGameSolution<D>* pa[1] = {&r.lq};
      const LqGameSolution<D>* pb[1] = {&b};
      const double w[1] = {1.0};
      const int tau[1] = {5};
      const EgoPolicy<D> qa = qmdp_policy<D>(pa, w, tau, 1, x, ego, 1.0);
      const EgoPolicy<D> qb = qmdp_policy<D>(pb, w, tau, 1, x, ego, 1.0);
      ASSERT_TRUE(qa.ok && qb.ok);
      EXPECT_EQ(qa.mean, qb.mean);
      EXPECT_EQ(value_sum(b, 0, b.nominal.x[0]), value_sum(r.lq, 0, r.lq.nominal.x[0]));
    }
  }
  EXPECT_GT(valid, 0);
}

TEST(GameModesConvert, ThePlannersPassRebuildsTheFarmsPoliciesAndValuesBitForBitTwoCars) {
  ExpectRoundTripRebuildsTheFarmsSolution(Solved<2>("merge2"));
}

TEST(GameModesConvert, ThePlannersPassRebuildsTheFarmsPoliciesAndValuesBitForBitThreeCars) {
  ExpectRoundTripRebuildsTheFarmsSolution(Solved<3>("merge3"));
}

TEST(GameModesConvert, ThePlannersPassRebuildsTheFarmsSolutionWithAFixedCar) {
  // Car 1 is stopped by its own stack: the farm solved it as a fixed non-player; the planner's
  // game fixes it too from the message's fixed_agents.
  const Solved<3> s("merge3", 1);
  EXPECT_EQ(s.modes(0).fixed_agents, 2);
  ExpectRoundTripRebuildsTheFarmsSolution(s);
}

TEST(GameModesConvert, WithoutTheFixedCarThePassDiffers) {
  // The fixed set is part of the game: a planner that ignored it would not rebuild the farm's
  // policies (the oracle above is not vacuous).
  const Solved<2> s("merge2", 1);
  const GameModes m = s.modes(0);
  const int T = s.game.horizon();
  LqGameSolution<CarDims<2>> b(T);
  ASSERT_TRUE(m.modes[0].valid);
  ASSERT_EQ(to_lq_solution<2>(m.modes[0], s.problem.game(), m.beta, &b), LqStatus::kOk);
  EXPECT_GT(Mismatches<2>(s.solver->mode(0).lq, b), 0);
}

TEST(GameModesConvert, ChecksDropBadSamples) {
  const Solved<2> s("merge2");
  const CarGame<2>& game = s.problem.game();
  const GameModes m = s.modes(0);
  const char* why = nullptr;
  ASSERT_EQ(check_game_modes<2>(m, game, 0, &why), SampleCheck::kOk) << why;
  EXPECT_EQ(check_game_modes<2>(m, game, 1, &why), SampleCheck::kUnknownCar);
  GameModes bad = m;
  bad.modes[1].nominal_u[17] = NAN;
  EXPECT_EQ(check_game_modes<2>(bad, game, 0, &why), SampleCheck::kNonFinite);
  bad = m;
  bad.modes[0].nominal_x[3] = INFINITY;
  EXPECT_EQ(check_game_modes<2>(bad, game, 0, &why), SampleCheck::kNonFinite);
  bad = m;
  bad.modes[0].nominal_u.pop_back();
  EXPECT_EQ(check_game_modes<2>(bad, game, 0, &why), SampleCheck::kImpossible);
  bad = m;
  bad.horizon_steps = 10;
  EXPECT_EQ(check_game_modes<2>(bad, game, 0, &why), SampleCheck::kImpossible);
  bad = m;
  bad.beta = -1;
  EXPECT_EQ(check_game_modes<2>(bad, game, 0, &why), SampleCheck::kImpossible);
  bad = m;
  bad.num_modes = kMaxModes + 1;
  EXPECT_EQ(check_game_modes<2>(bad, game, 0, &why), SampleCheck::kImpossible);
  // Another game's modes: three cars' samples at a two-car planner, and back.
  const Solved<3> s3("merge3");
  EXPECT_EQ(check_game_modes<2>(s3.modes(0), game, 0, &why), SampleCheck::kImpossible);
  EXPECT_EQ(check_game_modes<3>(m, s3.problem.game(), 0, &why), SampleCheck::kImpossible);
  // A fixed car must be another car of the game: never the ego, never one it does not have.
  for (const uint8_t fixed : {1, 4, 255}) {
    bad = m;
    bad.fixed_agents = fixed;
    EXPECT_EQ(check_game_modes<2>(bad, game, 0, &why), SampleCheck::kImpossible) << int(fixed);
  }
  bad = m;
  bad.fixed_agents = 2;
  EXPECT_EQ(check_game_modes<2>(bad, game, 0, &why), SampleCheck::kOk) << why;
  bad = m;
  bad.modes[1].valid = false;  // an invalid mode's numbers are not looked at
  bad.modes[1].nominal_x[0] = NAN;
  EXPECT_EQ(check_game_modes<2>(bad, game, 0, &why), SampleCheck::kOk);
  EXPECT_THROW(size_game_modes(kMaxModes + 1, 2, game.horizon(), &bad), std::invalid_argument);
  EXPECT_THROW(size_game_modes(2, kMaxPlayers + 1, game.horizon(), &bad), std::invalid_argument);
  EXPECT_THROW(size_game_modes(2, 2, kMaxHorizonSteps + 1, &bad), std::invalid_argument);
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

TEST(MessagesAlloc, WarmConversionsAndThePlannersPassDoNotAllocate) {
  if (!test::kCountAllocations) GTEST_SKIP() << "allocation counting is off under ASan";
  const Solved<3> s("merge3");
  const CarGame<3>& game = s.problem.game();
  GameModes m = s.modes(0);
  LqGameSolution<CarDims<3>> b(game.horizon());
  VehicleState vs;
  CarState x = CarState::Zero();
  test::CountAllocations count;
  for (int k = 0; k < 3; ++k) {
    size_game_modes(s.solver->num_modes(), 3, game.horizon(), &m);
    for (int z = 0; z < s.solver->num_modes(); ++z) {
      to_mode_solution<3>(s.solver->mode(z), s.init->order(z), &m.modes[z]);
    }
    check_game_modes<3>(m, game, 0, nullptr);
    to_lq_solution<3>(m.modes[0], game, 1.0, &b);
    to_vehicle_state(x, 0, 1, 1, &vs);
    x = to_car_state(vs);
  }
  EXPECT_EQ(count.count(), 0);
}

}  // namespace
}  // namespace mpog::nodes
