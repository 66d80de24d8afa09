// The merge's two modes solved by MultiModeSolver: both converge to distinct local Nash
// equilibria (ego first / other first), checked independently of the solver by unilateral
// perturbations of each player's controls; the modes are mirror images at the symmetric start;
// results are bitwise independent of the thread count and repeatable; warm starts stay in their
// mode; a warm solve and the LQ pass allocate nothing; bad input is rejected.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <memory>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "common/lq_game.h"
#include "common/merge.h"
#include "common/modes.h"
#include "common/potential_game.h"
#include "common/thread_pool.h"
#include "tests/support/alloc_counter.h"
#include "tests/support/nash_check.h"

// ---------------------------------------------------------------------------------------------
// Allocation counting (tests/support/alloc_counter.h): every global operator new / delete variant
// and (on glibc) malloc, calloc and realloc are replaced: Eigen's aligned allocator, which holds
// the solvers' workspaces, allocates with std::malloc, not operator new. The counting is
// process-wide (AllocScope::kAllThreads) because the pool's workers run inside the counted region.
// Under AddressSanitizer the replacements are left out (ASan owns the allocator); the test skips.
namespace mpog {
namespace {

using D = MergeDims;
using Solver = MultiModeSolver<D>;

constexpr double kStartDistanceM = 3.0;
constexpr double kStartSpeedMps = 2.0;
constexpr double kNashSlackRel = 1e-9;    // J^i may not drop by more than this (relative)
constexpr double kMirrorTolRel = 1e-6;    // mode 0's J^0 vs mode 1's J^1 (solver tolerance)
constexpr double kMirrorStateTol = 1e-6;  // mirrored trajectories (m, rad)
constexpr double kModesApartM = 0.5;      // the two modes' trajectories differ by at least this
constexpr int kMaxWarmIterations = 10;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

template <typename Fn>
void ExpectInvalidArgument(Fn&& fn, const std::string& needle) {
  try {
    fn();
    ADD_FAILURE() << "expected std::invalid_argument containing '" << needle << "'";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos)
        << "message '" << e.what() << "' does not contain '" << needle << "'";
  }
}

// The merge problem is built once (it is immutable); solvers are built per test.
class MergeModesTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { problem_ = new MergeProblem(); }
  static void TearDownTestSuite() {
    delete problem_;
    problem_ = nullptr;
  }

  static const MergeProblem& problem() { return *problem_; }
  static const MergeGame& game() { return problem_->game(); }
  static MergeState Start() { return problem_->symmetric_start(kStartDistanceM, kStartSpeedMps); }
  static std::unique_ptr<Solver> MakeSolver(ThreadPool* pool,
                                            const ModeOptions& options = ModeOptions()) {
    return std::make_unique<Solver>(&problem_->game(), &problem_->initializer(), options, pool);
  }

  static MergeProblem* problem_;
};
MergeProblem* MergeModesTest::problem_ = nullptr;

// Everything a mode's result carries, compared bit for bit.
void ExpectBitwiseEqual(const ModeResult<D>& a, const ModeResult<D>& b, const std::string& what) {
  EXPECT_EQ(a.report.status, b.report.status) << what;
  EXPECT_EQ(a.report.iterations, b.report.iterations) << what;
  EXPECT_EQ(a.report.cost, b.report.cost) << what;
  EXPECT_EQ(a.report.initial_cost, b.report.initial_cost) << what;
  EXPECT_EQ(a.report.backward_passes, b.report.backward_passes) << what;
  EXPECT_EQ(a.report.forward_passes, b.report.forward_passes) << what;
  EXPECT_EQ(a.lq_status, b.lq_status) << what;
  EXPECT_EQ(a.label, b.label) << what;
  EXPECT_EQ(a.valid, b.valid) << what;
  EXPECT_EQ(a.warm, b.warm) << what;
  const LqGameSolution<D>& x = a.lq;
  const LqGameSolution<D>& y = b.lq;
  const int T = x.horizon;
  ASSERT_EQ(T, y.horizon);
  int mismatches = 0;
  for (int t = 0; t <= T; ++t) mismatches += x.nominal.x[t] == y.nominal.x[t] ? 0 : 1;
  for (int t = 0; t < T; ++t) {
    mismatches += x.nominal.u[t] == y.nominal.u[t] ? 0 : 1;
    mismatches += x.P[t] == y.P[t] ? 0 : 1;
    mismatches += x.alpha[t] == y.alpha[t] ? 0 : 1;
    mismatches += x.H[t] == y.H[t] ? 0 : 1;
    mismatches += x.covariance[t] == y.covariance[t] ? 0 : 1;
  }
  for (int i = 0; i < D::N; ++i) {
    for (int t = 0; t <= T; ++t) {
      mismatches += x.Z[i][t] == y.Z[i][t] ? 0 : 1;
      mismatches += x.zeta[i][t] == y.zeta[i][t] ? 0 : 1;
      mismatches += x.c[i][t] == y.c[i][t] ? 0 : 1;
    }
  }
  EXPECT_EQ(mismatches, 0) << what << ": results differ bitwise";
}

void ExpectBitwiseEqual(const Solver& a, const Solver& b, const std::string& what) {
  ASSERT_EQ(a.num_modes(), b.num_modes());
  for (int z = 0; z < a.num_modes(); ++z) {
    ExpectBitwiseEqual(a.mode(z), b.mode(z), what + " mode " + std::to_string(z));
  }
}

TEST_F(MergeModesTest, BothModesConvergeToDistinctLabelledEquilibria) {
  ThreadPool pool(2);
  auto solver = MakeSolver(&pool);
  ASSERT_EQ(solver->num_modes(), 2);
  solver->solve(Start(), 0);
  for (int z = 0; z < 2; ++z) {
    const ModeResult<D>& m = solver->mode(z);
    EXPECT_EQ(m.report.status, SolveStatus::kConverged)
        << "mode " << z << ": " << to_string(m.report.status);
    EXPECT_TRUE(m.valid) << "mode " << z << ": lq " << to_string(m.lq_status);
    EXPECT_EQ(m.lq_status, LqStatus::kOk);
    EXPECT_EQ(m.label, z);
    EXPECT_FALSE(m.warm);
    EXPECT_LT(m.report.cost, m.report.initial_cost);
    std::printf("[ info     ] mode %d: %d iterations, cost %.9g (initial %.9g)\n", z,
                m.report.iterations, m.report.cost, m.report.initial_cost);
  }
  // The labels are what the trajectories say: the ego ends ahead in mode 0, behind in mode 1.
  const double lead0 =
      merge_lead_m(problem().scenario(), solver->mode(kEgoFirst).lq.nominal.x.back());
  const double lead1 =
      merge_lead_m(problem().scenario(), solver->mode(kOtherFirst).lq.nominal.x.back());
  EXPECT_GT(lead0, 0.3);
  EXPECT_LT(lead1, -0.3);
  // Far apart: the ego's arclength differs by more than kModesApartM somewhere.
  double apart = 0.0;
  for (int t = 0; t <= game().horizon(); ++t) {
    apart = std::max(apart, std::abs(solver->mode(0).lq.nominal.x[t][car::kS] -
                                     solver->mode(1).lq.nominal.x[t][car::kS]));
  }
  EXPECT_GT(apart, kModesApartM);
  // The nominal is the iLQR solution rolled out: consistent with the dynamics.
  for (int z = 0; z < 2; ++z) {
    Trajectory<D> re = solver->mode(z).lq.nominal;
    rollout(game(), &re);
    for (int t = 0; t <= game().horizon(); ++t) {
      EXPECT_EQ(re.x[t], solver->mode(z).lq.nominal.x[t]) << "mode " << z << " t " << t;
    }
    EXPECT_NEAR(solver->mode(z).report.cost, ocp_cost(game().potential(), re),
                1e-12 * std::abs(solver->mode(z).report.cost));
  }
}

// The independent equilibrium check: no unilateral deviation of player i's controls (with the
// other player's controls fixed, both rolled out through the dynamics) lowers J^i.
TEST_F(MergeModesTest, NoUnilateralDeviationLowersAPlayersOwnCost) {
  ThreadPool pool(2);
  auto solver = MakeSolver(&pool);
  solver->solve(Start(), 0);
  double worst_rel = std::numeric_limits<double>::infinity();
  int checks = 0;
  for (int z = 0; z < 2; ++z) {
    ASSERT_TRUE(solver->mode(z).valid);
    const test::NashCheck c = test::ExpectNoUnilateralDeviationLowersOwnCost<D>(
        game(), solver->mode(z).lq.nominal, 1000 + 10 * z, 24, {1e-3, 3e-3, 1e-2, 3e-2, 1e-1},
        kNashSlackRel, "mode " + std::to_string(z));
    worst_rel = std::min(worst_rel, c.worst_rel);
    checks += c.checks;
  }
  EXPECT_EQ(checks, 2 * 2 * 24 * 5 * 2);
  std::printf("[ info     ] worst relative change of J^i under %d unilateral deviations: %.3e\n",
              checks, worst_rel);
  RecordProperty("worst_unilateral_change_rel", std::to_string(worst_rel));
}

TEST_F(MergeModesTest, ModesAreMirrorImagesAtTheSymmetricStart) {
  ThreadPool pool(2);
  auto solver = MakeSolver(&pool);
  solver->solve(Start(), 0);
  const Trajectory<D>& a = solver->mode(kEgoFirst).lq.nominal;
  const Trajectory<D>& b = solver->mode(kOtherFirst).lq.nominal;
  double worst_cost = 0.0;
  for (int i = 0; i < 2; ++i) {
    const double Ja = player_cost(game(), i, a);
    const double Jb = player_cost(game(), 1 - i, b);
    EXPECT_NEAR(Ja, Jb, kMirrorTolRel * std::abs(Ja))
        << "mode 0's J^" << i << " vs mode 1's J^" << 1 - i;
    worst_cost = std::max(worst_cost, std::abs(Ja - Jb) / std::abs(Ja));
  }
  EXPECT_NEAR(solver->mode(0).report.cost, solver->mode(1).report.cost,
              kMirrorTolRel * std::abs(solver->mode(0).report.cost));
  // The trajectories mirror too: car i in mode 0 is car 1 - i in mode 1, reflected in y.
  double worst_state = 0.0;
  for (int t = 0; t <= game().horizon(); ++t) {
    for (int i = 0; i < 2; ++i) {
      const int oa = D::state_offset(i), ob = D::state_offset(1 - i);
      const double sign[car::kStateDim] = {1, -1, 1, -1, -1, 1, -1, -1};  // px py v th ze s n xi
      for (int k = 0; k < car::kStateDim; ++k) {
        const double err = std::abs(a.x[t][oa + k] - sign[k] * b.x[t][ob + k]);
        EXPECT_LE(err, kMirrorStateTol) << "t " << t << " car " << i << " k " << k;
        worst_state = std::max(worst_state, err);
      }
    }
  }
  std::printf("[ info     ] mirror mismatch: costs %.3e (relative), states %.3e\n", worst_cost,
              worst_state);
}

TEST_F(MergeModesTest, ResultsAreBitwiseIndependentOfThreadsAndRepeatable) {
  const MergeState x0 = Start();
  ThreadPool pool1(1), pool2(2);
  auto serial = MakeSolver(&pool1);
  auto parallel = MakeSolver(&pool2);
  serial->solve(x0, 0);
  parallel->solve(x0, 0);
  ExpectBitwiseEqual(*serial, *parallel, "cold, 1 vs 2 threads");
  const ModeResult<D> cold[2] = {serial->mode(0), serial->mode(1)};

  // A fresh solver repeats the cold solve bit for bit.
  auto again = MakeSolver(&pool2);
  again->solve(x0, 0);
  ExpectBitwiseEqual(*serial, *again, "cold, repeated");

  // Warm solves along the receding horizon.
  AlignedVector<MergeState> path;
  for (int k = 0; k < 3; ++k) {
    const MergeState x = serial->mode(kEgoFirst).lq.nominal.x[1];
    path.push_back(x);
    serial->solve(x, 1);
    parallel->solve(x, 1);
    again->solve(x, 1);
    ExpectBitwiseEqual(*serial, *parallel, "warm " + std::to_string(k) + ", 1 vs 2 threads");
    ExpectBitwiseEqual(*serial, *again, "warm " + std::to_string(k) + ", repeated");
  }

  // The same sequence replayed on a new solver gives the same bits again.
  auto replay = MakeSolver(&pool1);
  replay->solve(x0, 0);
  for (int z = 0; z < 2; ++z) {
    ExpectBitwiseEqual(replay->mode(z), cold[z], "replay cold mode " + std::to_string(z));
  }
  for (const MergeState& x : path) replay->solve(x, 1);
  ExpectBitwiseEqual(*serial, *replay, "replay warm");
}

TEST_F(MergeModesTest, ColdSolveAfterResetRepeatsAFreshCold) {
  // reset() forgets the warm starts: the next solve must be the same as a fresh solver's.
  const MergeState x0 = Start();
  ThreadPool pool(1);
  auto used = MakeSolver(&pool);
  used->solve(x0, 0);
  used->solve(used->mode(kEgoFirst).lq.nominal.x[1], 1);
  used->reset();
  used->solve(x0, 0);
  auto fresh = MakeSolver(&pool);
  fresh->solve(x0, 0);
  for (int z = 0; z < 2; ++z) EXPECT_FALSE(used->mode(z).warm);
  ExpectBitwiseEqual(*used, *fresh, "cold after reset vs fresh");
}

// After a history of failed retries (their cooldowns and a raised regularisation), reset() makes
// the solver a fresh one: the cold solve and the warm ones after it match a fresh solver's bit
// for bit.
TEST_F(MergeModesTest, ResetForgetsCooldownsAndRegularisation) {
  ThreadPool pool(1);
  auto used = MakeSolver(&pool);
  const MergeScenario& sc = problem().scenario();
  MergeState past;  // the ego clearly past the merge: "other first" fails and backs off
  past.segment<car::kStateDim>(MergeDims::state_offset(kEgo)) =
      car_state_on_lane(sc.lanes[kEgo], sc.merge_s_m + 1.0, 0.0, 2.0);
  past.segment<car::kStateDim>(MergeDims::state_offset(kOther)) =
      car_state_on_lane(sc.lanes[kOther], sc.merge_s_m - 2.0, 0.0, 2.0);
  for (int k = 0; k < 3; ++k) used->solve(past, 0);
  used->reset();
  auto fresh = MakeSolver(&pool);
  MergeState x = Start();
  for (int k = 0; k < 4; ++k) {
    used->solve(x, k == 0 ? 0 : 2);
    fresh->solve(x, k == 0 ? 0 : 2);
    ExpectBitwiseEqual(*used, *fresh, "solve " + std::to_string(k) + " after reset vs fresh");
    x = fresh->mode(kEgoFirst).lq.nominal.x[2];  // off mode 1's: its warm starts collapse
  }
}

TEST_F(MergeModesTest, WarmStartConvergesQuicklyAndStaysInItsMode) {
  ThreadPool pool(2);
  auto solver = MakeSolver(&pool);
  solver->solve(Start(), 0);
  const int cold_iterations = solver->mode(kEgoFirst).report.iterations;
  const MergeState x1 = solver->mode(kEgoFirst).lq.nominal.x[1];
  solver->solve(x1, 1);
  for (int z = 0; z < 2; ++z) {
    const ModeResult<D>& m = solver->mode(z);
    EXPECT_TRUE(m.warm) << "mode " << z;
    EXPECT_FALSE(m.recovered) << "mode " << z;
    EXPECT_EQ(m.report.status, SolveStatus::kConverged) << to_string(m.report.status);
    EXPECT_TRUE(m.valid);
    EXPECT_EQ(m.label, z);
    std::printf("[ info     ] warm mode %d: %d iterations (cold ego-first: %d)\n", z,
                m.report.iterations, cold_iterations);
  }
  EXPECT_LE(solver->mode(kEgoFirst).report.iterations, kMaxWarmIterations);
  EXPECT_LT(solver->mode(kEgoFirst).report.iterations, cold_iterations);
  EXPECT_GT(merge_lead_m(problem().scenario(), solver->mode(kEgoFirst).lq.nominal.x.back()), 0.0);
  // The warm start is the previous nominal shifted by one step: the new nominal stays close.
  EXPECT_EQ(solver->mode(kEgoFirst).lq.nominal.x[0], x1);
}

TEST_F(MergeModesTest, WarmSolveAndLqPassAllocateNothing) {
#if !MPOG_COUNT_ALLOCATIONS
  GTEST_SKIP() << "allocation counting is disabled under AddressSanitizer";
#else
  for (const int threads : {1, 2}) {
    ThreadPool pool(threads);
    auto solver = MakeSolver(&pool);
    MaxEntLqGame<D> lq(&game(), 1.0);
    LqGameSolution<D> out(game().horizon());
    // Warm everything up: a cold and a warm solve, and one LQ pass.
    solver->solve(Start(), 0);
    MergeState x = solver->mode(kEgoFirst).lq.nominal.x[1];
    solver->solve(x, 1);
    ASSERT_EQ(lq.solve(solver->mode(kEgoFirst).lq.nominal, &out), LqStatus::kOk);
    x = solver->mode(kEgoFirst).lq.nominal.x[1];
    {
      test::CountAllocations counter(test::AllocScope::kAllThreads);
      solver->solve(x, 1);
      counter.Stop();
      EXPECT_EQ(counter.new_calls(), 0) << threads << " threads: operator new during a warm solve";
      EXPECT_EQ(counter.malloc_calls(), 0) << threads << " threads: malloc during a warm solve";
    }
    for (int z = 0; z < 2; ++z) {
      EXPECT_TRUE(solver->mode(z).warm);
      EXPECT_EQ(solver->mode(z).report.status, SolveStatus::kConverged);
    }
    {
      test::CountAllocations counter(test::AllocScope::kAllThreads);
      const LqStatus s1 = lq.solve(solver->mode(kOtherFirst).lq.nominal, &out);
      const LqStatus s2 = lq.solve(solver->mode(kEgoFirst).lq.nominal, &out, true);
      counter.Stop();
      EXPECT_EQ(s1, LqStatus::kOk);
      EXPECT_EQ(s2, LqStatus::kOk);
      EXPECT_EQ(counter.new_calls(), 0) << "operator new during the LQ pass";
      EXPECT_EQ(counter.malloc_calls(), 0) << "malloc during the LQ pass";
    }
    {
      // A dispatch of the pool on its own.
      std::atomic<int> sum{0};
      test::CountAllocations counter(test::AllocScope::kAllThreads);
      pool.parallel_for(8, [&](int k) { sum.fetch_add(k); });
      counter.Stop();
      EXPECT_EQ(sum.load(), 28);
      EXPECT_EQ(counter.new_calls() + counter.malloc_calls(), 0) << "pool dispatch allocated";
    }
  }
  // The counter itself works (so the zeros above mean something).
  {
    test::CountAllocations counter(test::AllocScope::kAllThreads);
    auto p = std::make_unique<std::vector<double> >(100);
    void* m = std::malloc(64);
    counter.Stop();
    std::free(m);
    EXPECT_GE(counter.new_calls(), 1);
#if defined(__GLIBC__)
    EXPECT_GE(counter.malloc_calls(), 2);
#endif
  }
#endif
}

// Past the merge with the ego clearly ahead, "other first" does not exist: its first (cold) solve
// lands in the other basin, its warm solves collapse and its cold retries fail. The failed first
// solve starts the cooldown as a failed retry does, each consecutive failed retry doubles it (5,
// 10, 20, ...), and the mode is never reported valid.
TEST_F(MergeModesTest, FailedColdRetriesBackOff) {
  ThreadPool pool(1);
  ModeOptions options;
  options.recovery_cooldown = 5;
  options.recovery_cooldown_max = 20;
  auto solver = MakeSolver(&pool, options);
  const MergeScenario& sc = problem().scenario();
  MergeState x;
  x.segment<car::kStateDim>(MergeDims::state_offset(kEgo)) =
      car_state_on_lane(sc.lanes[kEgo], sc.merge_s_m + 1.0, 0.0, 2.0);
  x.segment<car::kStateDim>(MergeDims::state_offset(kOther)) =
      car_state_on_lane(sc.lanes[kOther], sc.merge_s_m - 2.0, 0.0, 2.0);
  std::vector<int> retries;
  for (int k = 0; k < 60; ++k) {
    solver->solve(x, 0);
    const ModeResult<D>& m = solver->mode(kOtherFirst);
    if (m.recovered) retries.push_back(k);
    EXPECT_FALSE(m.valid) << "solve " << k;
    EXPECT_TRUE(solver->mode(kEgoFirst).valid) << "solve " << k;
  }
  // Solve 0 is cold and fails: 5 solves of cooldown (1..5), the first retry at 6, then 10, 20, 20
  // solves of cooldown between retries.
  EXPECT_EQ(retries, (std::vector<int>{6, 17, 38, 59}));
}

TEST_F(MergeModesTest, NonFiniteStartIsRejectedAndKeepsThePreviousSolutions) {
  ThreadPool pool(2);
  auto solver = MakeSolver(&pool);
  const MergeState x0 = Start();
  solver->solve(x0, 0);
  AlignedVector<MergeState> kept_x[2];
  AlignedVector<MergeControl> kept_u[2];
  for (int z = 0; z < 2; ++z) {
    ASSERT_TRUE(solver->mode(z).valid);
    kept_x[z] = solver->mode(z).lq.nominal.x;
    kept_u[z] = solver->mode(z).lq.nominal.u;
  }
  MergeState bad = solver->mode(kEgoFirst).lq.nominal.x[1];
  bad[D::state_offset(1) + car::kN] = kNaN;
  solver->solve(bad, 1);
  for (int z = 0; z < 2; ++z) {
    const ModeResult<D>& m = solver->mode(z);
    EXPECT_EQ(m.report.status, SolveStatus::kInvalidInput) << "mode " << z;
    EXPECT_EQ(m.report.bad_index, D::state_offset(1) + car::kN);
    EXPECT_FALSE(m.valid);
    EXPECT_EQ(m.label, -1);
    for (int t = 0; t <= game().horizon(); ++t) {
      EXPECT_EQ(m.lq.nominal.x[t], kept_x[z][t]) << "mode " << z << " t " << t;
    }
    for (int t = 0; t < game().horizon(); ++t) {
      EXPECT_EQ(m.lq.nominal.u[t], kept_u[z][t]) << "mode " << z << " t " << t;
    }
  }
  // The next good state is solved normally, in the right modes.
  solver->solve(solver->mode(kEgoFirst).lq.nominal.x[1], 1);
  for (int z = 0; z < 2; ++z) {
    EXPECT_EQ(solver->mode(z).report.status, SolveStatus::kConverged) << "mode " << z;
    EXPECT_TRUE(solver->mode(z).valid);
    EXPECT_EQ(solver->mode(z).label, z);
  }
}

TEST_F(MergeModesTest, RejectsBadOptionsAndParameters) {
  ThreadPool pool(1);
  auto with = [&](auto edit) {
    ModeOptions o;
    edit(&o);
    return [&pool, o] { MakeSolver(&pool, o); };
  };
  ExpectInvalidArgument(with([](ModeOptions* o) { o->beta = 0.0; }), "beta must be > 0, got 0");
  ExpectInvalidArgument(with([](ModeOptions* o) { o->beta = -2.5; }), "beta must be > 0, got -2.5");
  ExpectInvalidArgument(with([](ModeOptions* o) { o->beta = kNaN; }), "beta must be > 0, got nan");
  ExpectInvalidArgument(with([](ModeOptions* o) { o->num_modes = 0; }),
                        "num_modes must be >= 1, got 0");
  ExpectInvalidArgument(with([](ModeOptions* o) { o->num_modes = -1; }),
                        "num_modes must be >= 1, got -1");
  ExpectInvalidArgument(with([](ModeOptions* o) { o->ilqr.max_iterations = 0; }),
                        "max_iterations must be > 0, got 0");
  ExpectInvalidArgument([&] { Solver s(&game(), nullptr, ModeOptions(), &pool); }, "initializer");
  ExpectInvalidArgument(
      [&] { Solver s(&game(), &problem().initializer(), ModeOptions(), nullptr); }, "thread pool");
  ExpectInvalidArgument([] { ThreadPool p(0); }, "thread count must be >= 1, got 0");

  auto merge_with = [](auto edit) {
    MergeParams p;
    edit(&p);
    return [p] { MergeProblem m(p); };
  };
  ExpectInvalidArgument(merge_with([](MergeParams* p) { p->game.horizon = 0; }),
                        "horizon must be > 0, got 0");
  ExpectInvalidArgument(merge_with([](MergeParams* p) { p->game.horizon = -60; }),
                        "horizon must be > 0, got -60");
  ExpectInvalidArgument(merge_with([](MergeParams* p) { p->game.bicycle.dt_s = 0.0; }),
                        "dt_s must be > 0, got 0");
  ExpectInvalidArgument(merge_with([](MergeParams* p) { p->game.bicycle.dt_s = -0.05; }),
                        "dt_s must be > 0, got -0.05");
  ExpectInvalidArgument(merge_with([](MergeParams* p) { p->game.bicycle.dt_s = kNaN; }),
                        "dt_s must be > 0, got nan");
  ExpectInvalidArgument(merge_with([](MergeParams* p) { p->init_fraction = 0.0; }),
                        "init_fraction must be in (0, 1], got 0");
  ExpectInvalidArgument(merge_with([](MergeParams* p) { p->init_accel_mps2 = -1.0; }),
                        "init_accel_mps2 must be >= 0, got -1");
  EXPECT_NO_THROW(merge_with([](MergeParams*) {})());
}

}  // namespace
}  // namespace mpog
