// Games of N cars (common/car_problem.h) on the scenario files merge3 (2 + 1 cars), merge4
// (2 + 2) and intersection3 (three approaches crossing one box): the enumeration counts, every
// valid mode realising its order, the unilateral-deviation Nash check of every mode at N = 3, the
// N-player game pass equal to the 2-player one with a third car far away, results bitwise
// independent of the thread count, and warm solves that allocate nothing at N = 3.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <random>
#include <stdexcept>
#include <string>

#include "common/belief.h"
#include "common/car_problem.h"
#include "common/car_setup.h"
#include "common/merge.h"
#include "common/planner.h"
#include "common/thread_pool.h"
#include "tests/support/alloc_counter.h"
#include "tests/support/nash_check.h"

namespace mpog {
namespace {

constexpr double kNashSlackRel = 1e-9;

template <int N>
struct Solved {
  explicit Solved(const std::string& scenario, int threads = 2)
      : setup(load_cars_setup(scenario)), problem(setup.params), pool(threads) {
    solver = std::make_unique<MultiModeSolver<CarDims<N>>>(&problem.game(), &problem.initializer(),
                                                           options(problem), &pool);
  }
  static ModeOptions options(const CarProblem<N>& p) { return p.mode_options(1.0); }
  typename CarDims<N>::State start() const { return problem.start(2.0); }
  // The solved modes as the planner takes them.
  CarModeSet<N> mode_set() const {
    CarModeSet<N> set;
    set.num_modes = solver->num_modes();
    for (int z = 0; z < set.num_modes; ++z) {
      set.modes[static_cast<std::size_t>(z)] = &solver->mode(z).lq;
      set.valid[static_cast<std::size_t>(z)] = solver->mode(z).valid;
    }
    return set;
  }
  CarsSetup setup;
  CarProblem<N> problem;
  ThreadPool pool;
  std::unique_ptr<MultiModeSolver<CarDims<N>>> solver;
};

template <int N>
void PrintModes(const std::string& name, const Solved<N>& s) {
  for (int z = 0; z < s.solver->num_modes(); ++z) {
    const ModeResult<CarDims<N>>& m = s.solver->mode(z);
    std::printf("[ info     ] %s mode %d %-16s %s it %d valid %d label %d dup %d min sep %.3f m\n",
                name.c_str(), z, s.problem.table().key(z).c_str(), to_string(m.report.status),
                m.report.iterations, m.valid ? 1 : 0, m.label, m.duplicate_of,
                OrderInitializer<N>::min_separation(m.lq.nominal));
  }
}

TEST(Cars, TheScenariosEnumerateTheirPassingOrders) {
  EXPECT_EQ(CarProblem<3>(load_cars_setup("merge3").params).num_modes(), 3);
  EXPECT_EQ(CarProblem<4>(load_cars_setup("merge4").params).num_modes(), 6);
  EXPECT_EQ(CarProblem<3>(load_cars_setup("intersection3").params).num_modes(), 6);
  EXPECT_EQ(CarProblem<2>(load_cars_setup("merge2").params).num_modes(), 2);
}

template <int N>
void ExpectEveryValidModeRealisesItsOrder(const std::string& scenario, int min_valid) {
  Solved<N> s(scenario);
  s.solver->solve(s.start(), 0);
  PrintModes(scenario, s);
  int valid = 0;
  for (int z = 0; z < s.solver->num_modes(); ++z) {
    const ModeResult<CarDims<N>>& m = s.solver->mode(z);
    if (!m.valid) continue;
    ++valid;
    EXPECT_EQ(m.report.status, SolveStatus::kConverged) << scenario << " mode " << z;
    EXPECT_EQ(s.problem.initializer().realised_order(m.lq.nominal), z)
        << scenario << " mode " << z << " (" << s.problem.table().key(z) << ")";
    EXPECT_GE(OrderInitializer<N>::min_separation(m.lq.nominal),
              s.problem.params().contact_distance_m);
  }
  EXPECT_GE(valid, min_valid) << scenario;
}

TEST(Cars, EveryValidModeRealisesItsOrderMerge3) {
  ExpectEveryValidModeRealisesItsOrder<3>("merge3", 3);
}
TEST(Cars, EveryValidModeRealisesItsOrderMerge4) {
  ExpectEveryValidModeRealisesItsOrder<4>("merge4", 4);
}
TEST(Cars, EveryValidModeRealisesItsOrderIntersection3) {
  ExpectEveryValidModeRealisesItsOrder<3>("intersection3", 6);
}

// No unilateral deviation of a player's controls (dense, windowed or single-step, at several
// scales, both signs, within the control bounds) lowers that player's own cost J^i, for every
// valid mode of the three-car games.
template <int N>
void ExpectNash(const std::string& scenario) {
  Solved<N> s(scenario);
  s.solver->solve(s.start(), 0);
  double worst_rel = std::numeric_limits<double>::infinity();
  int checks = 0;
  int modes = 0;
  for (int z = 0; z < s.solver->num_modes(); ++z) {
    if (!s.solver->mode(z).valid) continue;
    ++modes;
    const test::NashCheck c = test::ExpectNoUnilateralDeviationLowersOwnCost<CarDims<N>>(
        s.problem.game(), s.solver->mode(z).lq.nominal, 2000 + 10 * z, 12, {1e-3, 1e-2, 1e-1},
        kNashSlackRel, scenario + " mode " + std::to_string(z));
    worst_rel = std::min(worst_rel, c.worst_rel);
    checks += c.checks;
  }
  EXPECT_EQ(modes, s.solver->num_modes()) << scenario << ": every mode valid from the start";
  std::printf("[ info     ] %s: %d modes, worst relative change of J^i under %d deviations: %.3e\n",
              scenario.c_str(), modes, checks, worst_rel);
}

TEST(Cars, NoUnilateralDeviationLowersAPlayersOwnCostMerge3) {
  ExpectNash<3>("merge3");
}
TEST(Cars, NoUnilateralDeviationLowersAPlayersOwnCostIntersection3) {
  ExpectNash<3>("intersection3");
}

// merge2 with a third car on a lane of its own 50 m away: the cars never interact (the collision
// cost is zero beyond the safe distance), so the 3-player MaxEnt game pass around the 2-car
// equilibrium (extended by the third car's own trajectory) gives the 2-player pass's policies
// and values for cars 0 and 1, and nothing couples them to car 2.
// The structured game pass (decoupled dynamics: only the nonzero blocks of A, B and the players'
// R^i are multiplied) computes what the dense pass computes, around every valid mode's nominal,
// also with a fixed car (its B block zero). Relative to each quantity's scale; rounding only.
template <int N>
void ExpectStructuredPassEqualsDense(const std::string& scenario, int fixed_car) {
  Solved<N> s(scenario, 1);
  s.solver->solve(s.start(), 0);
  CarGame<N> game = s.problem.game();  // a copy: fixing a car does not touch the solver's
  if (fixed_car >= 0) game.set_fixed(fixed_car, true);
  MaxEntLqGame<CarDims<N>> structured(&game, 1.0);
  MaxEntLqGame<CarDims<N>> dense(&game, 1.0);
  dense.set_exploit_structure(false);
  ASSERT_TRUE(structured.exploit_structure());
  const int T = game.horizon();
  LqGameSolution<CarDims<N>> a(T), b(T);
  int compared = 0;
  for (int z = 0; z < s.solver->num_modes(); ++z) {
    if (!s.solver->mode(z).valid) continue;
    const Trajectory<CarDims<N>>& nominal = s.solver->mode(z).lq.nominal;
    ASSERT_EQ(structured.solve(nominal, &a), dense.solve(nominal, &b)) << "mode " << z;
    auto rel = [](const auto& x, const auto& y) {
      return (x - y).cwiseAbs().maxCoeff() / (1.0 + y.cwiseAbs().maxCoeff());
    };
    double dp = 0, dalpha = 0, dh = 0, dcov = 0, dz = 0, dzeta = 0, dc = 0;
    for (int t = 0; t < T; ++t) {
      dp = std::max(dp, rel(a.P[t], b.P[t]));
      dalpha = std::max(dalpha, rel(a.alpha[t], b.alpha[t]));
      dh = std::max(dh, rel(a.H[t], b.H[t]));
      dcov = std::max(dcov, rel(a.covariance[t], b.covariance[t]));
    }
    for (int i = 0; i < N; ++i) {
      for (int t = 0; t <= T; ++t) {
        dz = std::max(dz, rel(a.Z[i][t], b.Z[i][t]));
        dzeta = std::max(dzeta, rel(a.zeta[i][t], b.zeta[i][t]));
        dc = std::max(dc, std::abs(a.c[i][t] - b.c[i][t]) / (1.0 + std::abs(b.c[i][t])));
      }
    }
    std::printf(
        "[ info     ] %s fixed %d mode %d: structured vs dense |dP| %.1e |dalpha| %.1e |dH| %.1e "
        "|dcov| %.1e |dZ| %.1e |dzeta| %.1e |dc| %.1e (relative)\n",
        scenario.c_str(), fixed_car, z, dp, dalpha, dh, dcov, dz, dzeta, dc);
    // Measured: ~1e-14 without a fixed car; up to ~6e-10 with one, whose braking dynamics the
    // free cars' nominal was not solved for (a badly conditioned pass amplifies the rounding).
    // A wrong or missing block differs by O(1e-2) or more.
    EXPECT_LT(dp, 1e-8) << "mode " << z;
    EXPECT_LT(dalpha, 1e-8) << "mode " << z;
    EXPECT_LT(dh, 1e-8) << "mode " << z;
    EXPECT_LT(dcov, 1e-8) << "mode " << z;
    EXPECT_LT(dz, 1e-8) << "mode " << z;
    EXPECT_LT(dzeta, 1e-8) << "mode " << z;
    EXPECT_LT(dc, 1e-8) << "mode " << z;
    ++compared;
  }
  EXPECT_GE(compared, 2) << scenario;
}

// The iLQR hands the game pass its Jacobians along the solution: they are what the dynamics give
// at the solution's states and controls, bit for bit, and the pass that takes them equals the pass
// that recomputes them. A solve that failed leaves none.
TEST(Cars, TheIlqrsJacobiansAlongTheSolutionAreTheDynamicsThere) {
  using D = CarDims<3>;
  const CarsSetup setup = load_cars_setup("merge3");
  const CarProblem<3> problem(setup.params);
  const D::State x0 = problem.start(2.0);
  const int T = problem.game().horizon();
  AlignedVector<D::Control> u(static_cast<std::size_t>(T));
  problem.initializer().initialize(0, x0, &u);
  IlqrSolver<D> ilqr(&problem.game().potential(), problem.mode_options(1.0).ilqr);
  ilqr.set_initial_controls(u);
  ASSERT_TRUE(usable(ilqr.solve(x0).status));
  const AlignedVector<Linearization<D>>* lin = ilqr.solution_linearization();
  ASSERT_NE(lin, nullptr);
  const Trajectory<D>& sol = ilqr.solution();
  for (int t = 0; t < T; ++t) {
    D::State next;
    Linearization<D> fresh;
    problem.game().step(t, sol.x[t], sol.u[t], &next, &fresh);
    ASSERT_TRUE(fresh.A == (*lin)[t].A && fresh.B == (*lin)[t].B) << "t " << t;
  }
  const MaxEntLqGame<D> lq(&problem.game(), 1.0);
  LqGameSolution<D> a(T), b(T);
  ASSERT_EQ(lq.solve(sol, &a, false, lin), LqStatus::kOk);
  ASSERT_EQ(lq.solve(sol, &b), LqStatus::kOk);
  for (int t = 0; t < T; ++t) {
    EXPECT_TRUE(a.P[t] == b.P[t] && a.alpha[t] == b.alpha[t]) << "t " << t;
  }
  for (int i = 0; i < 3; ++i) EXPECT_EQ(a.c[i][0], b.c[i][0]);
  // A linearisation of the wrong length is refused.
  const AlignedVector<Linearization<D>> short_lin(static_cast<std::size_t>(T - 1));
  EXPECT_EQ(lq.solve(sol, &a, false, &short_lin), LqStatus::kInvalidInput);
  D::State bad = x0;
  bad[0] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(ilqr.solve(bad).status, SolveStatus::kInvalidInput);
  EXPECT_EQ(ilqr.solution_linearization(), nullptr);
}

TEST(Cars, TheStructuredGamePassEqualsTheDensePass) {
  ExpectStructuredPassEqualsDense<2>("merge2", -1);
  ExpectStructuredPassEqualsDense<3>("merge3", -1);
  ExpectStructuredPassEqualsDense<3>("intersection3", -1);
  ExpectStructuredPassEqualsDense<4>("merge4", -1);
  ExpectStructuredPassEqualsDense<3>("merge3", 2);
}

TEST(Cars, TheGamePassWithAFarDecoupledThirdCarEqualsTheTwoCarPass) {
  const CarsSetup two = load_cars_setup("merge2");
  CarsParams three = two.params;
  three.lanes.push_back(Lane::from_points({{-5.0, 50.0}, {0.0, 50.0}, {30.0, 50.0}}, 0.8, 0.05));
  three.cars.push_back(GameCar{2, 1.0});
  three.costs.push_back(three.costs[0]);
  CarProblem<2> p2(two.params);
  CarProblem<3> p3(three);
  ASSERT_EQ(p3.num_modes(), 2);
  ThreadPool pool(1);
  ModeOptions o;
  MultiModeSolver<CarDims<2>> s2(&p2.game(), &p2.initializer(), o, &pool);
  MultiModeSolver<CarDims<3>> s3(&p3.game(), &p3.initializer(), o, &pool);
  s2.solve(p2.start(2.0), 0);
  s3.solve(p3.start(2.0), 0);
  for (int z = 0; z < 2; ++z) {
    ASSERT_TRUE(s2.mode(z).valid && s3.mode(z).valid) << "mode " << z;
    // The nominal: the 2-car equilibrium, car 2 on its own solved trajectory.
    const Trajectory<CarDims<2>>& n2 = s2.mode(z).lq.nominal;
    Trajectory<CarDims<3>> n3 = s3.mode(z).lq.nominal;
    const int T = n2.horizon();
    for (int t = 0; t <= T; ++t) n3.x[t].head<16>() = n2.x[t];
    for (int t = 0; t < T; ++t) n3.u[t].head<4>() = n2.u[t];
    MaxEntLqGame<CarDims<2>> lq2(&p2.game(), 1.0);
    MaxEntLqGame<CarDims<3>> lq3(&p3.game(), 1.0);
    LqGameSolution<CarDims<2>> a(T);
    LqGameSolution<CarDims<3>> b(T);
    ASSERT_EQ(lq2.solve(n2, &a), LqStatus::kOk);
    ASSERT_EQ(lq3.solve(n3, &b), LqStatus::kOk);
    double dp = 0, dalpha = 0, dcov = 0, dz = 0, dzeta = 0, dc = 0, cross = 0;
    for (int t = 0; t < T; ++t) {
      dp = std::max(dp, (b.P[t].template topLeftCorner<4, 16>() - a.P[t]).cwiseAbs().maxCoeff());
      cross = std::max(cross, b.P[t].template topRightCorner<4, 8>().cwiseAbs().maxCoeff());
      cross = std::max(cross, b.P[t].template bottomLeftCorner<2, 16>().cwiseAbs().maxCoeff());
      dalpha = std::max(dalpha, (b.alpha[t].head<4>() - a.alpha[t]).cwiseAbs().maxCoeff());
      dcov = std::max(
          dcov,
          (b.covariance[t].template topLeftCorner<4, 4>() - a.covariance[t]).cwiseAbs().maxCoeff());
    }
    for (int i = 0; i < 2; ++i) {
      for (int t = 0; t <= T; ++t) {
        const double scale = 1.0 + a.Z[i][t].cwiseAbs().maxCoeff();
        dz = std::max(
            dz,
            (b.Z[i][t].template topLeftCorner<16, 16>() - a.Z[i][t]).cwiseAbs().maxCoeff() / scale);
        cross = std::max(cross, b.Z[i][t].template topRightCorner<16, 8>().cwiseAbs().maxCoeff());
        dzeta = std::max(dzeta, (b.zeta[i][t].head<16>() - a.zeta[i][t]).cwiseAbs().maxCoeff() /
                                    (1.0 + a.zeta[i][t].cwiseAbs().maxCoeff()));
        dc = std::max(dc, std::abs(b.c[i][t] - a.c[i][t]) / (1.0 + std::abs(a.c[i][t])));
      }
    }
    std::printf(
        "[ info     ] mode %d: |dP| %.1e |dalpha| %.1e |dcov| %.1e |dZ|rel %.1e "
        "|dzeta|rel %.1e |dc|rel %.1e coupling to car 2 %.1e\n",
        z, dp, dalpha, dcov, dz, dzeta, dc, cross);
    EXPECT_LT(dp, 1e-9);
    EXPECT_LT(dalpha, 1e-9);
    EXPECT_LT(dcov, 1e-12);
    EXPECT_LT(dz, 1e-10);
    EXPECT_LT(dzeta, 1e-10);
    EXPECT_LT(dc, 1e-10);
    EXPECT_EQ(cross, 0.0);
    // And the 3-car solve's own equilibrium for cars 0, 1 is the 2-car one (solver tolerance).
    double dx = 0.0;
    for (int t = 0; t <= T; ++t) {
      dx = std::max(dx, (s3.mode(z).lq.nominal.x[t].head<16>() - n2.x[t]).cwiseAbs().maxCoeff());
    }
    EXPECT_LT(dx, 1e-3) << "mode " << z;
  }
}

template <int N>
void ExpectBitwiseEqual(const MultiModeSolver<CarDims<N>>& a, const MultiModeSolver<CarDims<N>>& b,
                        const std::string& what, bool same_iterations = true) {
  ASSERT_EQ(a.num_modes(), b.num_modes());
  for (int z = 0; z < a.num_modes(); ++z) {
    const ModeResult<CarDims<N>>& x = a.mode(z);
    const ModeResult<CarDims<N>>& y = b.mode(z);
    EXPECT_EQ(x.valid, y.valid) << what << " mode " << z;
    EXPECT_EQ(x.label, y.label) << what << " mode " << z;
    EXPECT_EQ(x.relabelled, y.relabelled) << what << " mode " << z;
    if (same_iterations) {
      EXPECT_EQ(x.report.iterations, y.report.iterations) << what << " mode " << z;
    }
    int mismatches = 0;
    const int T = x.lq.horizon;
    for (int t = 0; t <= T; ++t) mismatches += x.lq.nominal.x[t] == y.lq.nominal.x[t] ? 0 : 1;
    for (int t = 0; t < T; ++t) {
      mismatches += x.lq.P[t] == y.lq.P[t] ? 0 : 1;
      mismatches += x.lq.alpha[t] == y.lq.alpha[t] ? 0 : 1;
      mismatches += x.lq.covariance[t] == y.lq.covariance[t] ? 0 : 1;
    }
    for (int i = 0; i < N; ++i) {
      for (int t = 0; t <= T; ++t) {
        mismatches += x.lq.Z[i][t] == y.lq.Z[i][t] ? 0 : 1;
        mismatches += x.lq.c[i][t] == y.lq.c[i][t] ? 0 : 1;
      }
    }
    EXPECT_EQ(mismatches, 0) << what << " mode " << z << ": results differ bitwise";
  }
}

TEST(Cars, ResultsAreBitwiseIndependentOfTheThreadCount) {
  Solved<3> one("intersection3", 1);
  Solved<3> two("intersection3", 2);
  one.solver->solve(one.start(), 0);
  two.solver->solve(two.start(), 0);
  ExpectBitwiseEqual<3>(*one.solver, *two.solver, "cold, 1 vs 2 threads");
  for (int k = 0; k < 3; ++k) {
    const CarDims<3>::State x = one.solver->mode(0).lq.nominal.x[2];
    one.solver->solve(x, 2);
    two.solver->solve(x, 2);
    ExpectBitwiseEqual<3>(*one.solver, *two.solver, "warm " + std::to_string(k));
  }
}

TEST(Cars, WarmSolvesOfThreeCarsAllocateNothing) {
#if !MPOG_COUNT_ALLOCATIONS
  GTEST_SKIP() << "allocation counting is disabled under AddressSanitizer";
#else
  for (const char* scenario : {"merge3", "intersection3"}) {
    Solved<3> s(scenario, 2);
    s.solver->solve(s.start(), 0);
    CarDims<3>::State x = s.solver->mode(0).lq.nominal.x[2];
    s.solver->solve(x, 2);
    x = s.solver->mode(0).lq.nominal.x[2];
    test::CountAllocations counter(test::AllocScope::kAllThreads);
    s.solver->solve(x, 2);
    counter.Stop();
    EXPECT_EQ(counter.new_calls(), 0) << scenario << ": operator new during a warm solve";
    EXPECT_EQ(counter.malloc_calls(), 0) << scenario << ": malloc during a warm solve";
    int warm = 0;
    for (int z = 0; z < s.solver->num_modes(); ++z) warm += s.solver->mode(z).warm ? 1 : 0;
    EXPECT_EQ(warm, s.solver->num_modes()) << scenario;
  }
#endif
}

// With the tick budget (ModeOptions::iterations_per_tick) too: its deferred retries run from a
// list sized at construction.
TEST(Cars, BudgetedSolvesWithDeferredRetriesAllocateNothing) {
#if !MPOG_COUNT_ALLOCATIONS
  GTEST_SKIP() << "allocation counting is disabled under AddressSanitizer";
#else
  using D = CarDims<3>;
  const CarsSetup setup = load_cars_setup("intersection3");
  const CarProblem<3> problem(setup.params);
  ThreadPool pool(2);
  ModeOptions o = problem.mode_options(1.0);
  o.iterations_per_tick = 24;
  MultiModeSolver<D> s(&problem.game(), &problem.initializer(), o, &pool);
  s.solve(problem.start(2.0), 0);
  const Trajectory<D> path = s.mode(0).lq.nominal;
  s.solve(path.x[2], 2);
  int pending = 0;
  test::CountAllocations counter(test::AllocScope::kAllThreads);
  for (int k = 2; k <= 10; ++k) {
    s.solve(path.x[2 * k], 2);
    for (int z = 0; z < s.num_modes(); ++z) pending += s.mode(z).retry_pending ? 1 : 0;
  }
  counter.Stop();
  EXPECT_EQ(counter.new_calls(), 0) << "operator new during a budgeted solve";
  EXPECT_EQ(counter.malloc_calls(), 0) << "malloc during a budgeted solve";
  EXPECT_GT(pending, 0) << "retries waited in the solves counted";
#endif
}

// The planner's tick at N = 3 (observe: both other cars' control estimates on the exact path and
// the belief update over the six orders; act: QMDP) allocates nothing once constructed.
TEST(Cars, ThreeCarPlannerTicksAllocateNothing) {
#if !MPOG_COUNT_ALLOCATIONS
  GTEST_SKIP() << "allocation counting is disabled under AddressSanitizer";
#else
  Solved<3> s("intersection3", 1);
  s.solver->solve(s.start(), 0);
  CarPlanner<3> planner(&s.problem.game(), PlannerParams{});
  planner.set_modes(s.mode_set());
  const LqGameSolution<CarDims<3>>& m = s.solver->mode(2).lq;
  const int64_t dt_ns = 50'000'000;
  planner.observe(0, m.nominal.x[0]);
  test::CountAllocations counter(test::AllocScope::kAllThreads);
  PlannerStep step;
  for (int t = 1; t <= 10; ++t) {
    planner.observe(t * dt_ns, m.nominal.x[t]);
    step = planner.act(t * dt_ns);
  }
  counter.Stop();
  EXPECT_TRUE(step.ok);
  EXPECT_EQ(planner.counters().bounded_estimates, 0) << "the exact path was meant";
  EXPECT_EQ(counter.new_calls(), 0) << "operator new in a planner tick";
  EXPECT_EQ(counter.malloc_calls(), 0) << "malloc in a planner tick";
#endif
}

TEST(Cars, BadProblemsNameTheValue) {
  CarsParams p = load_cars_setup("merge3").params;
  EXPECT_THROW(CarProblem<2>{p}, std::invalid_argument);
  try {
    CarProblem<4> four(p);
    ADD_FAILURE() << "4 cars from a 3-car scenario";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("a game of 4 cars got 3 cars"), std::string::npos)
        << e.what();
  }
  p.init_headway_s = -1.0;
  try {
    CarProblem<3> bad(p);
    ADD_FAILURE() << "negative headway";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("init_headway_s must be > 0, got -1"), std::string::npos)
        << e.what();
  }
  const CarsParams q = load_cars_setup("merge3").params;
  EXPECT_THROW((CarProblem<3>{q, {0, 7}}), std::invalid_argument);
  EXPECT_NO_THROW((CarProblem<3>{q, {kNeutralOrder, 2}}));
}

// Car 0's belief over the intersection's six orders from the two other cars' controls: when
// they play mode z*'s policy means along its nominal, the product of their likelihoods (summed
// in log space, others_log_likelihood) makes z* the most likely mode within a few steps and
// holds it there; the joint evidence is the sum of each other car's own.
TEST(Cars, TheBeliefInfersTheJointModeFromEveryOtherCarsControls) {
  using D = CarDims<3>;
  Solved<3> s("intersection3");
  s.solver->solve(s.start(), 0);
  const int Z = s.solver->num_modes();
  for (int truth = 0; truth < Z; ++truth) {
    ASSERT_TRUE(s.solver->mode(truth).valid);
    const LqGameSolution<D>& m = s.solver->mode(truth).lq;
    ModeBelief<kMaxModes> belief;
    belief.reset_uniform(Z);
    int first_right = -1;
    for (int t = 0; t < 20; ++t) {
      const D::State& x = m.nominal.x[t];
      const D::Control u = m.policy_mean(t, x);
      std::array<double, kMaxModes> ll{};
      for (int z = 0; z < Z; ++z) {
        const LqGameSolution<D>& mz = s.solver->mode(z).lq;
        ll[z] = others_log_likelihood(mz, 0, t, x, u);
        const double single =
            policy_log_likelihood(mz, 1, t, x, D::PlayerControl(u.segment<2>(2))) +
            policy_log_likelihood(mz, 2, t, x, D::PlayerControl(u.segment<2>(4)));
        EXPECT_NEAR(ll[z], single, 1e-12);
        // The ego's own control is not evidence.
        D::Control other_ego = u;
        other_ego.segment<2>(0) += D::PlayerControl(1.0, -1.0);
        EXPECT_EQ(others_log_likelihood(mz, 0, t, x, other_ego), ll[z]);
      }
      ASSERT_TRUE(belief.update(ll.data()));
      int best = 0;
      for (int z = 1; z < Z; ++z) {
        if (belief.probability(z) > belief.probability(best)) best = z;
      }
      if (best == truth && first_right < 0) first_right = t;
      if (best != truth) first_right = -1;
    }
    EXPECT_GE(first_right, 0) << "mode " << truth << " not inferred";
    EXPECT_GT(belief.probability(truth), 0.9) << "mode " << truth;
    std::printf("[ info     ] truth %d (%s): argmax from step %d on, final p %.4f\n", truth,
                s.problem.table().key(truth).c_str(), first_right, belief.probability(truth));
  }
}

// QMDP over the valid modes of a three-car game: with a one-hot belief the ego's control is that
// mode's own policy mean; with a blend it is between them (each coordinate within the modes'
// range, the blended Hessian's weighted mean of the Q-functions' minimisers).
TEST(Cars, QmdpOverThreeCarModesIsEachModesPolicyWhenCertain) {
  using D = CarDims<3>;
  Solved<3> s("merge3");
  s.solver->solve(s.start(), 0);
  const int Z = s.solver->num_modes();
  std::array<const LqGameSolution<D>*, kMaxModes> modes{};
  std::array<int, kMaxModes> tau{};
  for (int z = 0; z < Z; ++z) modes[z] = &s.solver->mode(z).lq;
  const D::State x = s.start();
  for (int ego = 0; ego < 3; ++ego) {
    for (int z = 0; z < Z; ++z) {
      std::array<double, kMaxModes> b{};
      b[z] = 1.0;
      const EgoPolicy<D> p = qmdp_policy<D>(modes.data(), b.data(), tau.data(), Z, x, ego, 1.0);
      ASSERT_TRUE(p.ok);
      const D::PlayerControl expect =
          modes[z]->policy_mean(0, x).segment<2>(D::control_offset(ego));
      EXPECT_LT((p.mean - expect).cwiseAbs().maxCoeff(), 1e-9) << "ego " << ego << " mode " << z;
    }
  }
}

// The planner of a game of three cars (CarPlanner<3>): observing the intersection's cars along
// one order's predicted trajectory (states only, every 0.05 s), car 0's planner estimates both
// other cars' controls from the states, makes that order the most likely of the six, and its
// control is then that mode's QMDP control.
TEST(Cars, TheThreeCarPlannerInfersTheOrderTheOthersDrive) {
  using D = CarDims<3>;
  Solved<3> s("intersection3");
  s.solver->solve(s.start(), 0);
  const double dt = s.problem.game().params().bicycle.dt_s;
  const int64_t dt_ns = static_cast<int64_t>(dt * 1e9);
  for (const int truth : {0, 3, 5}) {
    CarPlanner<3> planner(&s.problem.game(), PlannerParams{});
    const CarModeSet<3> set = s.mode_set();
    planner.set_modes(set);
    const LqGameSolution<D>& m = s.solver->mode(truth).lq;
    PlannerStep step;
    for (int t = 0; t <= 20; ++t) {
      planner.observe(t * dt_ns, m.nominal.x[t]);
      step = planner.act(t * dt_ns);
    }
    ASSERT_TRUE(step.ok);
    int best = 0;
    for (int z = 1; z < set.num_modes; ++z) {
      if (planner.belief().probability(z) > planner.belief().probability(best)) best = z;
    }
    EXPECT_EQ(best, truth) << s.problem.table().key(truth);
    EXPECT_GT(planner.belief().probability(truth), 0.9) << s.problem.table().key(truth);
    for (int k = 1; k < 3; ++k) {
      const CarControl u = m.nominal.u[19].segment<2>(D::control_offset(k));
      EXPECT_LT((planner.estimated_control(k) - u).cwiseAbs().maxCoeff(), 1e-6) << "car " << k;
    }
    EXPECT_EQ(planner.counters().belief_updates, 20);
    std::printf("[ info     ] planner of car 0, cars driving %s: p %.4f after 1 s\n",
                s.problem.table().key(truth).c_str(), planner.belief().probability(truth));
  }
}

// A warm start closed around the shifted solution (IlqrOptions::feedback_warm_start, the car
// problems' option) from a state off most modes' predictions (0.1 s along mode 0's): every mode
// stays valid, in fewer iterations than the open-loop warm start, at the same equilibria.
TEST(Cars, FeedbackWarmStartsReconvergeFasterToTheSameEquilibria) {
  using D = CarDims<3>;
  const CarsSetup setup = load_cars_setup("merge3");
  const CarProblem<3> problem(setup.params);
  ThreadPool pool(1);
  ModeOptions open = problem.mode_options(1.0);
  open.ilqr.feedback_warm_start = false;
  const ModeOptions closed = problem.mode_options(1.0);
  ASSERT_TRUE(closed.ilqr.feedback_warm_start);
  MultiModeSolver<D> a(&problem.game(), &problem.initializer(), open, &pool);
  MultiModeSolver<D> b(&problem.game(), &problem.initializer(), closed, &pool);
  a.solve(problem.start(2.0), 0);
  b.solve(problem.start(2.0), 0);
  ExpectBitwiseEqual<3>(a, b, "cold: the option only acts on warm starts");
  const D::State x1 = a.mode(0).lq.nominal.x[2];
  a.solve(x1, 2);
  b.solve(x1, 2);
  int it_a = 0, it_b = 0;
  for (int z = 0; z < b.num_modes(); ++z) {
    it_a += a.mode(z).report.iterations;
    it_b += b.mode(z).report.iterations;
    EXPECT_TRUE(b.mode(z).valid) << "mode " << z;
    EXPECT_TRUE(b.mode(z).warm) << "mode " << z;
    EXPECT_FALSE(b.mode(z).recovered) << "mode " << z;
    if (a.mode(z).valid && b.mode(z).valid) {
      EXPECT_TRUE(
          problem.initializer().same_equilibrium(a.mode(z).lq.nominal, b.mode(z).lq.nominal))
          << "mode " << z;
    }
  }
  std::printf("[ info     ] warm tick iterations over the modes: open loop %d, closed %d\n", it_a,
              it_b);
  EXPECT_LT(it_b, it_a);
}

// IlqrOptions::regularization_memory on intersection3's cold solves, whose regularisation
// bounces without it (a backward pass fails at mu / 10 after every accepted step): every mode
// reaches the same equilibrium (same order, costs within 1e-6, same_equilibrium) with fewer
// backward passes in all.
TEST(Cars, TheRegularisationMemoryReachesTheSameColdEquilibriaWithFewerBackwardPasses) {
  using D = CarDims<3>;
  const CarsSetup setup = load_cars_setup("intersection3");
  const CarProblem<3> problem(setup.params);
  ThreadPool pool(1);
  ModeOptions bounce = problem.mode_options(1.0);
  bounce.ilqr.regularization_memory = false;
  const ModeOptions memory = problem.mode_options(1.0);
  ASSERT_TRUE(memory.ilqr.regularization_memory);
  MultiModeSolver<D> a(&problem.game(), &problem.initializer(), bounce, &pool);
  MultiModeSolver<D> b(&problem.game(), &problem.initializer(), memory, &pool);
  a.solve(problem.start(2.0), 0);
  b.solve(problem.start(2.0), 0);
  int passes_a = 0, passes_b = 0, it_a = 0, it_b = 0;
  for (int z = 0; z < a.num_modes(); ++z) {
    const ModeResult<D>& x = a.mode(z);
    const ModeResult<D>& y = b.mode(z);
    passes_a += x.report.backward_passes;
    passes_b += y.report.backward_passes;
    it_a += x.report.iterations;
    it_b += y.report.iterations;
    EXPECT_EQ(y.report.status, SolveStatus::kConverged) << "mode " << z;
    EXPECT_EQ(y.valid, x.valid) << "mode " << z;
    EXPECT_EQ(y.label, x.label) << "mode " << z;
    EXPECT_NEAR(y.report.cost, x.report.cost, 1e-6 * std::abs(x.report.cost)) << "mode " << z;
    EXPECT_TRUE(problem.initializer().same_equilibrium(x.lq.nominal, y.lq.nominal)) << "mode " << z;
  }
  std::printf(
      "[ info     ] cold solves of six modes: %d iterations and %d backward passes "
      "without the memory, %d and %d with it\n",
      it_a, passes_a, it_b, passes_b);
  EXPECT_LT(passes_b, passes_a);
}

// ModeOptions::iterations_per_solve on intersection3, one farm tick after the cold start along
// mode 0's prediction, where a warm start collapses into another order's basin and is re-solved
// cold (60 iterations at once). With the cap, no mode takes more than the cap's iterations in any
// solve; the re-solve goes on over the following solves (at the same state), its mode invalid and
// flagged meanwhile, and ends where the one-shot re-solve ends: the same status, order and
// equilibrium.
TEST(Cars, ACappedColdReSolveGoesOnOverSolvesToTheOneShotsEquilibrium) {
  using D = CarDims<3>;
  const CarsSetup setup = load_cars_setup("intersection3");
  const CarProblem<3> problem(setup.params);
  ThreadPool pool(1);
  ModeOptions once = problem.mode_options(1.0);
  once.iterations_per_solve = 0;
  const ModeOptions capped = problem.mode_options(1.0);
  const int cap = capped.iterations_per_solve;
  ASSERT_GT(cap, 0);
  MultiModeSolver<D> a(&problem.game(), &problem.initializer(), once, &pool);
  MultiModeSolver<D> b(&problem.game(), &problem.initializer(), capped, &pool);
  a.solve(problem.start(2.0), 0);
  b.solve(problem.start(2.0), 0);
  ExpectBitwiseEqual<3>(a, b, "cold: the cap acts only after a mode's first solve");
  const D::State x1 = a.mode(0).lq.nominal.x[2];
  a.solve(x1, 2);
  int recovered = 0;
  for (int z = 0; z < a.num_modes(); ++z) recovered += a.mode(z).recovered ? 1 : 0;
  ASSERT_GE(recovered, 1) << "the tick this test is about has a cold re-solve";
  const int max_solves = (once.ilqr.max_iterations + cap - 1) / cap + 1;
  std::array<int, kMaxModes> ended_at{};
  ended_at.fill(-1);
  for (int k = 0; k < max_solves; ++k) {
    b.solve(x1, k == 0 ? 2 : 0);
    for (int z = 0; z < b.num_modes(); ++z) {
      const ModeResult<D>& m = b.mode(z);
      EXPECT_LE(m.report.iterations, cap) << "solve " << k << " mode " << z;
      if (m.recovering) {
        EXPECT_FALSE(m.valid) << "solve " << k << " mode " << z;
        EXPECT_EQ(m.label, -1) << "solve " << k << " mode " << z;
      } else if (m.recovered && ended_at[static_cast<std::size_t>(z)] < 0) {
        ended_at[static_cast<std::size_t>(z)] = k;
      }
    }
  }
  for (int z = 0; z < a.num_modes(); ++z) {
    if (!a.mode(z).recovered) continue;
    const ModeResult<D>& m = b.mode(z);
    ASSERT_GE(ended_at[static_cast<std::size_t>(z)], 1) << "mode " << z << ": spread, and ended";
    EXPECT_FALSE(m.recovering) << "mode " << z;
    EXPECT_EQ(m.report.status, a.mode(z).report.status) << "mode " << z;
    EXPECT_EQ(m.label, a.mode(z).label) << "mode " << z;
    EXPECT_EQ(m.valid, a.mode(z).valid) << "mode " << z;
    EXPECT_TRUE(problem.initializer().same_equilibrium(a.mode(z).lq.nominal, m.lq.nominal))
        << "mode " << z;
    std::printf(
        "[ info     ] mode %d: one-shot re-solve %d iterations; capped at %d, ended at "
        "solve %d\n",
        z, a.mode(z).report.iterations, cap, ended_at[static_cast<std::size_t>(z)]);
  }
}

// The spread first solve (ModeOptions::spread_first_solves, what the NE farm runs): from the
// intersection's start no solve gives a mode more than the cap, every mode is invalid and
// recovering until its first solve ends, and at the same state the spread solves end with the
// one-shot first solves bit for bit, in as many iterations in all.
TEST(Cars, ASpreadFirstSolveNeverExceedsTheCapAndEndsAsTheOneShotFirstSolve) {
  using D = CarDims<3>;
  const CarsSetup setup = load_cars_setup("intersection3");
  const CarProblem<3> problem(setup.params);
  ThreadPool pool(1);
  const ModeOptions once = problem.mode_options(1.0);
  ModeOptions spread = once;
  spread.spread_first_solves = true;
  const int cap = spread.iterations_per_solve;
  ASSERT_GT(cap, 0);
  MultiModeSolver<D> a(&problem.game(), &problem.initializer(), once, &pool);
  MultiModeSolver<D> b(&problem.game(), &problem.initializer(), spread, &pool);
  const D::State x0 = problem.start(2.0);
  a.solve(x0, 0);
  int longest = 0;
  for (int z = 0; z < a.num_modes(); ++z) {
    longest = std::max(longest, a.mode(z).report.iterations);
  }
  ASSERT_GT(longest, cap) << "the start this test is about has first solves longer than the cap";
  const int max_solves = (once.ilqr.max_iterations + cap - 1) / cap + 1;
  std::array<int, kMaxModes> total{};
  int solves = 0;
  for (; solves < max_solves; ++solves) {
    b.solve(x0, 0);
    const bool pending = b.first_solves_pending();
    int unfinished = 0;
    for (int z = 0; z < b.num_modes(); ++z) {
      const ModeResult<D>& m = b.mode(z);
      EXPECT_LE(m.report.iterations, cap) << "solve " << solves << " mode " << z;
      if (m.recovering) {
        ++unfinished;
        EXPECT_FALSE(m.valid) << "solve " << solves << " mode " << z;
        EXPECT_EQ(m.label, -1) << "solve " << solves << " mode " << z;
      }
      EXPECT_FALSE(m.recovered) << "a first solve is not a re-solve";
      total[static_cast<std::size_t>(z)] += m.report.iterations;
    }
    EXPECT_EQ(pending, unfinished > 0) << "solve " << solves;
    if (!pending) break;
  }
  ASSERT_LT(solves, max_solves) << "every first solve ends";
  EXPECT_GE(solves, 1) << "the longest first solve was spread over more than one solve";
  // Each share goes on where the last stopped (IlqrSolver::solve's resume): the same iterates.
  ExpectBitwiseEqual<3>(a, b, "spread first solves at one state: the one-shot's solutions", false);
  for (int z = 0; z < a.num_modes(); ++z) {
    const ModeResult<D>& m = b.mode(z);
    EXPECT_EQ(total[static_cast<std::size_t>(z)], a.mode(z).report.iterations) << "mode " << z;
    EXPECT_EQ(m.report.status, a.mode(z).report.status) << "mode " << z;
    EXPECT_EQ(m.label, a.mode(z).label) << "mode " << z;
    EXPECT_EQ(m.valid, a.mode(z).valid) << "mode " << z;
    EXPECT_EQ(m.duplicate_of, a.mode(z).duplicate_of) << "mode " << z;
    if (a.mode(z).valid) {
      EXPECT_TRUE(problem.initializer().same_equilibrium(a.mode(z).lq.nominal, m.lq.nominal))
          << "mode " << z;
    }
  }
  std::printf(
      "[ info     ] the longest one-shot first solve %d iterations; spread over %d solves\n",
      longest, solves + 1);
  // reset() starts the spread again.
  b.reset();
  b.solve(x0, 0);
  EXPECT_TRUE(b.first_solves_pending());
}

// A budget over all modes' spread first solves (ModeOptions::first_solve_iterations_per_solve):
// no solve gives the unfinished first solves more than the budget together (the finished modes
// solve warm, as any), the shares go in mode order (a later mode waits, invalid and recovering),
// and at one state each first solve still ends as the one-shot one, bit for bit, in as many
// iterations.
TEST(Cars, ABudgetOverTheModesBoundsEverySolveOfTheSpreadFirstSolves) {
  using D = CarDims<3>;
  const CarsSetup setup = load_cars_setup("intersection3");
  const CarProblem<3> problem(setup.params);
  ThreadPool pool(2);
  const ModeOptions once = problem.mode_options(1.0);
  ModeOptions spread = once;
  spread.spread_first_solves = true;
  spread.first_solve_iterations_per_solve = 2 * spread.iterations_per_solve;
  const int budget = spread.first_solve_iterations_per_solve;
  MultiModeSolver<D> a(&problem.game(), &problem.initializer(), once, &pool);
  MultiModeSolver<D> b(&problem.game(), &problem.initializer(), spread, &pool);
  const D::State x0 = problem.start(2.0);
  a.solve(x0, 0);
  int one_shot_total = 0;
  for (int z = 0; z < a.num_modes(); ++z) one_shot_total += a.mode(z).report.iterations;
  ASSERT_GT(one_shot_total, 2 * budget) << "the start this test is about needs several solves";
  const int max_solves = a.num_modes() * once.ilqr.max_iterations / budget + a.num_modes() + 1;
  std::array<int, kMaxModes> total{};
  std::array<bool, kMaxModes> ended{};
  int solves = 0;
  bool waited = false;
  for (; solves < max_solves; ++solves) {
    EXPECT_FALSE(b.every_mode_solved_once()) << "solve " << solves;
    b.solve(x0, 0);
    int sum = 0;
    bool later_waits = false;
    for (int z = 0; z < b.num_modes(); ++z) {
      const ModeResult<D>& m = b.mode(z);
      if (ended[static_cast<std::size_t>(z)]) continue;  // a warm solve, outside the budget
      sum += m.report.iterations;
      total[static_cast<std::size_t>(z)] += m.report.iterations;
      if (m.recovering) {
        EXPECT_FALSE(m.valid) << "solve " << solves << " mode " << z;
        EXPECT_EQ(m.label, -1) << "solve " << solves << " mode " << z;
      } else {
        // Its first solve ended here: the one-shot's, bit for bit.
        ended[static_cast<std::size_t>(z)] = true;
        const ModeResult<D>& o = a.mode(z);
        EXPECT_EQ(total[static_cast<std::size_t>(z)], o.report.iterations) << "mode " << z;
        EXPECT_EQ(m.report.status, o.report.status) << "mode " << z;
        EXPECT_EQ(m.label, o.label) << "mode " << z;
        EXPECT_EQ(m.lq_status, o.lq_status) << "mode " << z;
        int mismatches = 0;
        for (int t = 0; t <= o.lq.horizon; ++t) {
          mismatches += m.lq.nominal.x[t] == o.lq.nominal.x[t] ? 0 : 1;
        }
        for (int t = 0; t < o.lq.horizon; ++t) mismatches += m.lq.P[t] == o.lq.P[t] ? 0 : 1;
        EXPECT_EQ(mismatches, 0) << "mode " << z << ": its first solve differs from the one-shot";
      }
      // In mode order: once a mode waits without a share, every later unfinished one does too.
      if (m.recovering && m.report.iterations == 0) {
        later_waits = true;
        waited = true;
      } else if (later_waits) {
        EXPECT_FALSE(m.recovering && m.report.iterations > 0)
            << "solve " << solves << " mode " << z;
      }
    }
    EXPECT_LE(sum, budget) << "solve " << solves;
    if (!b.first_solves_pending()) break;
  }
  ASSERT_LT(solves, max_solves) << "every first solve ends";
  EXPECT_TRUE(waited) << "some mode waited for a share";
  EXPECT_TRUE(b.every_mode_solved_once());
  for (int z = 0; z < a.num_modes(); ++z) {
    EXPECT_TRUE(ended[static_cast<std::size_t>(z)]) << "mode " << z;
    EXPECT_EQ(b.mode(z).valid, a.mode(z).valid) << "mode " << z;
  }
  std::printf("[ info     ] one-shot first solves %d iterations in all; budget %d: %d solves\n",
              one_shot_total, budget, solves + 1);
}

// The tick budget (ModeOptions::iterations_per_tick, the NE farm's tick_iterations). Along the
// intersection's mode-0 prediction (the cars commit to one order, so other modes collapse and are
// retried), a solver with and one without the budget, and the budgeted one on two threads:
// - the budget binds (the solver without it spends more in some solve) and no solve after the
//   first spends more than the budget;
// - some collapsed mode's retry waits for a later solve, invalid and recovering meanwhile;
// - the budgeted solves are bitwise the same on one and two threads;
// - the mode followed stays valid at every solve;
// - a budget that never binds (each mode's share the per-solve cap, every retry its full share)
//   gives the unbudgeted solver's results bit for bit.
TEST(Cars, ATickBudgetBoundsEverySolveAndDefersTheRetriesDeterministically) {
  using D = CarDims<3>;
  const CarsSetup setup = load_cars_setup("intersection3");
  const CarProblem<3> problem(setup.params);
  ThreadPool one(1), two(2);
  const ModeOptions free_options = problem.mode_options(1.0);
  ModeOptions tight = free_options;
  tight.iterations_per_tick = 24;
  ModeOptions loose = free_options;
  loose.iterations_per_tick = 100000;
  MultiModeSolver<D> free_solver(&problem.game(), &problem.initializer(), free_options, &one);
  MultiModeSolver<D> tight1(&problem.game(), &problem.initializer(), tight, &one);
  MultiModeSolver<D> tight2(&problem.game(), &problem.initializer(), tight, &two);
  MultiModeSolver<D> loose2(&problem.game(), &problem.initializer(), loose, &two);
  const D::State x0 = problem.start(2.0);
  for (MultiModeSolver<D>* s : {&free_solver, &tight1, &tight2, &loose2}) s->solve(x0, 0);
  int followed = -1;
  for (int z = 0; z < free_solver.num_modes() && followed < 0; ++z) {
    if (free_solver.mode(z).valid) followed = z;
  }
  ASSERT_GE(followed, 0);
  const Trajectory<D> path = free_solver.mode(followed).lq.nominal;
  ExpectBitwiseEqual<3>(free_solver, tight1, "first solves (outside the budget)");
  int free_max = 0, tight_max = 0, waits = 0;
  const int kShift = 2;
  for (int k = 1; kShift * k <= path.horizon() / 2; ++k) {
    const D::State x = path.x[kShift * k];
    for (MultiModeSolver<D>* s : {&free_solver, &tight1, &tight2, &loose2}) s->solve(x, kShift);
    const std::string what = "solve " + std::to_string(k);
    free_max = std::max(free_max, free_solver.last_iterations());
    tight_max = std::max(tight_max, tight1.last_iterations());
    EXPECT_LE(tight1.last_iterations(), tight.iterations_per_tick) << what;
    ExpectBitwiseEqual<3>(tight1, tight2, what + ", budgeted, 1 vs 2 threads");
    ExpectBitwiseEqual<3>(free_solver, loose2, what + ", a budget that never binds");
    EXPECT_TRUE(tight1.mode(followed).valid) << what << ": the mode the cars drive";
    for (int z = 0; z < tight1.num_modes(); ++z) {
      const ModeResult<D>& m = tight1.mode(z);
      EXPECT_EQ(m.retry_pending, tight2.mode(z).retry_pending) << what << " mode " << z;
      EXPECT_FALSE(loose2.mode(z).retry_pending) << what << " mode " << z;
      if (!m.retry_pending) continue;
      ++waits;
      EXPECT_TRUE(m.recovering) << what << " mode " << z;
      EXPECT_FALSE(m.valid) << what << " mode " << z;
    }
  }
  EXPECT_GT(free_max, tight.iterations_per_tick) << "the budget binds along this path";
  EXPECT_GT(waits, 0) << "some retry waited for a share";
  std::printf(
      "[ info     ] most iterations in one solve: %d without a budget, %d with %d; %d waits\n",
      free_max, tight_max, tight.iterations_per_tick, waits);
}

TEST(Cars, ATickBudgetBelowTheNumberOfModesIsRefused) {
  using D = CarDims<3>;
  const CarsSetup setup = load_cars_setup("intersection3");
  const CarProblem<3> problem(setup.params);
  ThreadPool pool(1);
  ModeOptions o = problem.mode_options(1.0);
  o.iterations_per_tick = o.num_modes - 1;
  try {
    MultiModeSolver<D> s(&problem.game(), &problem.initializer(), o, &pool);
    FAIL() << "accepted iterations_per_tick " << o.iterations_per_tick;
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("iterations_per_tick must be 0 or at least"),
              std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("got " + std::to_string(o.iterations_per_tick)),
              std::string::npos)
        << e.what();
  }
}

// A spread first solve survives reset() (the farm resets on every change of its fixed cars): with
// a reset after every solve, every mode still ends a first solve within ilqr.max_iterations /
// iterations_per_solve solves (where starting the unfinished ones again at each reset never
// ended), each ending judged (valid, or invalid and not recovering). A reset after that starts
// new spread first solves while every_mode_solved_once() stays true.
TEST(Cars, ASpreadFirstSolveGoesOnAcrossResetsAndEnds) {
  using D = CarDims<3>;
  const CarsSetup setup = load_cars_setup("intersection3");
  const CarProblem<3> problem(setup.params);
  ThreadPool pool(1);
  ModeOptions spread = problem.mode_options(1.0);
  spread.spread_first_solves = true;
  const int cap = spread.iterations_per_solve;
  MultiModeSolver<D> b(&problem.game(), &problem.initializer(), spread, &pool);
  const D::State x0 = problem.start(2.0);
  const int max_solves = (spread.ilqr.max_iterations + cap - 1) / cap + 1;
  std::array<bool, kMaxModes> ended{};
  int valid = 0;
  int solves = 0;
  for (; solves < max_solves && !b.every_mode_solved_once(); ++solves) {
    b.solve(x0, 0);
    for (int z = 0; z < b.num_modes(); ++z) {
      const ModeResult<D>& m = b.mode(z);
      if (m.recovering || ended[static_cast<std::size_t>(z)]) continue;
      ended[static_cast<std::size_t>(z)] = true;
      valid += m.valid ? 1 : 0;
    }
    b.reset();
  }
  ASSERT_TRUE(b.every_mode_solved_once())
      << "the first solves end although the solver resets every solve";
  EXPECT_GE(solves, 2);
  for (int z = 0; z < b.num_modes(); ++z) EXPECT_TRUE(ended[static_cast<std::size_t>(z)]);
  EXPECT_GE(valid, 2) << "valid modes among the first solves' ends";
  b.solve(x0, 0);
  EXPECT_TRUE(b.first_solves_pending()) << "a reset after the first solves starts them again";
  EXPECT_TRUE(b.every_mode_solved_once());
}

// What a planner could rebuild from a mode's nominal alone: the game pass around a solved mode's
// nominal, run again on a copy of the game (as a planner holds), gives the farm's policies and
// values bit for bit (the same deterministic code on the same inputs). The wire for N cars can
// then carry the nominals only (docs/design.md, "Games of N cars").
TEST(Cars, TheGamePassAroundAModesNominalRepeatsBitForBitOnACopyOfTheGame) {
  using D = CarDims<3>;
  Solved<3> s("intersection3");
  s.solver->solve(s.start(), 0);
  const CarGame<3> copy = s.problem.game();
  const MaxEntLqGame<D> lq(&copy, 1.0);
  for (int z = 0; z < s.solver->num_modes(); ++z) {
    const LqGameSolution<D>& farm = s.solver->mode(z).lq;
    LqGameSolution<D> again(farm.horizon);
    ASSERT_EQ(lq.solve(farm.nominal, &again), LqStatus::kOk);
    int mismatches = 0;
    for (int t = 0; t < farm.horizon; ++t) {
      mismatches += farm.P[t] == again.P[t] ? 0 : 1;
      mismatches += farm.alpha[t] == again.alpha[t] ? 0 : 1;
      mismatches += farm.H[t] == again.H[t] ? 0 : 1;
      mismatches += farm.lin[t].A == again.lin[t].A ? 0 : 1;
    }
    for (int i = 0; i < 3; ++i) {
      for (int t = 0; t <= farm.horizon; ++t) {
        mismatches += farm.Z[i][t] == again.Z[i][t] ? 0 : 1;
        mismatches += farm.zeta[i][t] == again.zeta[i][t] ? 0 : 1;
        mismatches += farm.c[i][t] == again.c[i][t] ? 0 : 1;
      }
    }
    EXPECT_EQ(mismatches, 0) << "mode " << z;
  }
}

}  // namespace
}  // namespace mpog
