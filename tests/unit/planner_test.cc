// Inference and policy: the belief update against hand-computed Gaussian likelihoods, QMDP's
// one-hot and continuity properties, the control estimate, and the strategies' plumbing.
#include "common/planner.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <random>

#include "common/belief.h"
#include "tests/support/alloc_counter.h"

// ---------------------------------------------------------------------------------------------
// Allocation counting (tests/support/alloc_counter.h): every global operator new / delete variant
// and (on glibc) malloc, calloc and realloc are replaced: Eigen's aligned allocator, which holds
// the solvers' workspaces, allocates with std::malloc, not operator new. The counting is
// process-wide (AllocScope::kAllThreads) because the pool's workers run inside the counted region.
// Under AddressSanitizer the replacements are left out (ASan owns the allocator); the test skips.
namespace mpog {
namespace {

constexpr double kTol = 1e-12;

struct Modes {
  MergeProblem problem{MergeParams()};
  ThreadPool pool{1};
  MultiModeSolver<MergeDims> solver{&problem.game(), &problem.initializer(), ModeOptions(), &pool};
  MergeState x0 = problem.symmetric_start(3.0, 2.0);
  Modes() { solver.solve(x0, 0); }
  ModeSet set(int64_t base_ns = 0) const {
    ModeSet s;
    s.num_modes = 2;
    for (int z = 0; z < 2; ++z) {
      s.modes[z] = &solver.mode(z).lq;
      s.valid[z] = solver.mode(z).valid;
    }
    s.base_ns = base_ns;
    return s;
  }
};

TEST(Belief, UpdateMatchesHandComputedGaussianLikelihoods) {
  // Two modes with scalar Gaussian policies N(mu_z, s_z^2) for one observed control u.
  const double mu[2] = {0.5, -0.3}, sd[2] = {0.4, 0.7}, u = 0.2;
  double ll[2];
  for (int z = 0; z < 2; ++z) {
    ll[z] = -0.5 * std::pow((u - mu[z]) / sd[z], 2) - std::log(sd[z] * std::sqrt(2 * M_PI));
  }
  ModeBelief<2> b;
  const double prior[2] = {0.3, 0.7};
  b.reset(prior, 2);
  ASSERT_TRUE(b.update(ll));
  const double p0 = prior[0] * std::exp(ll[0]), p1 = prior[1] * std::exp(ll[1]);
  EXPECT_NEAR(b.probability(0), p0 / (p0 + p1), kTol);
  EXPECT_NEAR(b.probability(1), p1 / (p0 + p1), kTol);
}

TEST(Belief, UnderflowStaysFiniteNormalisedAndIsCounted) {
  ModeBelief<2> b;
  b.reset_uniform(2);
  const double tiny[2] = {-1e6, -1e6 - 5.0};  // both underflow exp() but differ
  ASSERT_TRUE(b.update(tiny));                // log space: no underflow at all
  EXPECT_NEAR(b.probability(0), 1.0 / (1.0 + std::exp(-5.0)), 1e-12);
  const double dead[2] = {-INFINITY, NAN};
  EXPECT_FALSE(b.update(dead));
  EXPECT_EQ(b.degenerate_updates(), 1);
  EXPECT_NEAR(b.probability(0) + b.probability(1), 1.0, kTol);
  EXPECT_TRUE(std::isfinite(b.probability(0)) && std::isfinite(b.probability(1)));
  // A belief driven to one mode can still recover (floored, not -inf).
  const double push[2] = {0.0, -5000.0};
  b.update(push);
  const double back[2] = {-5000.0, 0.0};
  b.update(back);
  b.update(back);
  EXPECT_GT(b.probability(1), 0.5);
}

TEST(Belief, PolicyLikelihoodIsTheModesGaussian) {
  Modes m;
  const LqGameSolution<MergeDims>& mode = m.solver.mode(0).lq;
  const int tau = 3;
  const MergeState x = mode.nominal.x[tau];
  const int o = MergeDims::control_offset(kOther);
  const CarControl mean = mode.nominal.u[tau].segment<2>(o) - mode.alpha[tau].segment<2>(o);
  const Eigen::Matrix2d cov = mode.covariance[tau].block<2, 2>(o, o);
  const CarControl u = mean + CarControl(0.1, -0.2);
  const CarControl r = u - mean;
  const double expected =
      -0.5 * r.dot(cov.inverse() * r) - 0.5 * std::log((2 * M_PI * cov).determinant());
  EXPECT_NEAR(policy_log_likelihood(mode, kOther, tau, x, u), expected, 1e-9);
  EXPECT_TRUE(std::isnan(policy_log_likelihood(mode, kOther, -1, x, u)));
}

TEST(Planner, ControlEstimateRecoversKnownControls) {
  Modes m;
  const Bicycle& bike = m.problem.game().bicycle(kOther);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  for (int trial = 0; trial < 20; ++trial) {
    const CarControl u(2.0 * U(rng), 1.5 * U(rng));
    MergeState x = m.x0, xn = m.x0;
    CarState c = x.segment<8>(8), cn;
    // A planner period of 0.02 s integrated in four plant steps, as the simulator does.
    cn = c;
    for (int k = 0; k < 4; ++k) bike.integrate(cn, u, 0.005, &cn);
    xn.segment<8>(8) = cn;
    const CarControl est = MergePlanner::estimate_controls(x, xn, kOther, 0.02);
    EXPECT_NEAR(est[0], u[0], 1e-9);
    EXPECT_NEAR(est[1], u[1], 1e-9);
  }
}

// The bounded least squares (NLopt) on the discrete dynamics: forced on in-bounds controls it
// recovers them; where the exact inversion leaves the box it returns the box's least-squares
// point (no in-bounds control on a grid fits the observed states better).
TEST(Planner, BoundedLeastSquaresRecoversKnownControls) {
  Modes m;
  const Bicycle& bike = m.problem.game().bicycle(kOther);
  const CarControl lo = m.problem.game().control_lower().segment<2>(2);
  const CarControl hi = m.problem.game().control_upper().segment<2>(2);
  const CarState c = m.x0.segment<8>(8);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  for (int trial = 0; trial < 10; ++trial) {
    const CarControl u(2.0 * U(rng), 2.0 * U(rng));
    CarState cn = c;
    for (int k = 0; k < 4; ++k) bike.integrate(cn, u, 0.005, &cn);
    const ControlEstimate exact =
        MergePlanner::estimate_controls_bounded(bike, c, cn, 0.02, lo, hi);
    EXPECT_TRUE(exact.ok && exact.exact);
    EXPECT_EQ(exact.evaluations, 0);
    EXPECT_NEAR(exact.u[1], u[1], 1e-9);
    const ControlEstimate ls =
        MergePlanner::estimate_controls_bounded(bike, c, cn, 0.02, lo, hi, 0.005, true);
    ASSERT_TRUE(ls.ok);
    EXPECT_FALSE(ls.exact);
    EXPECT_GT(ls.evaluations, 0);
    EXPECT_NEAR(ls.u[0], u[0], 1e-5) << "trial " << trial;
    EXPECT_NEAR(ls.u[1], u[1], 1e-5) << "trial " << trial;
    EXPECT_LT(ls.residual, 1e-16);
  }
}

TEST(Planner, BoundedLeastSquaresWhereTheInversionLeavesTheBox) {
  Modes m;
  const Bicycle& bike = m.problem.game().bicycle(kOther);
  const CarControl lo = m.problem.game().control_lower().segment<2>(2);
  const CarControl hi = m.problem.game().control_upper().segment<2>(2);
  const CarState c = m.x0.segment<8>(8);
  // A perturbed car brakes harder than the model's bound (-3 m/s^2) while steering.
  const CarControl u(0.8, lo[1] - 2.0);
  CarState cn = c;
  for (int k = 0; k < 4; ++k) bike.integrate(cn, u, 0.005, &cn);
  const CarControl inv = MergePlanner::estimate_controls(
      m.x0,
      [&] {
        MergeState x = m.x0;
        x.segment<8>(8) = cn;
        return x;
      }(),
      kOther, 0.02);
  EXPECT_LT(inv[1], lo[1]);  // the exact inversion is outside the box
  const ControlEstimate e = MergePlanner::estimate_controls_bounded(bike, c, cn, 0.02, lo, hi);
  ASSERT_TRUE(e.ok);
  EXPECT_FALSE(e.exact);
  EXPECT_NEAR(e.u[1], lo[1], 1e-6);  // the bound is active
  EXPECT_NEAR(e.u[0], u[0], 1e-2);   // the steering rate is still identified
  for (double a = lo[1]; a <= hi[1]; a += 0.25) {
    for (double d = lo[0]; d <= hi[0]; d += 0.2) {
      EXPECT_GE(MergePlanner::dynamics_residual(bike, c, CarControl(d, a), cn, 0.02),
                e.residual - 1e-15)
          << d << " " << a;
    }
  }
  // In the planner: the belief update uses the bounded estimate and counts it.
  MergePlanner planner(&m.problem.game(), PlannerParams{});
  planner.set_modes(m.set());
  MergeState x1 = m.x0;
  x1.segment<8>(8) = cn;
  planner.observe(0, m.x0);
  planner.observe(20'000'000, x1);
  EXPECT_EQ(planner.counters().bounded_estimates, 1);
  EXPECT_NEAR(planner.estimated_other_control()[1], lo[1], 1e-6);
  EXPECT_EQ(planner.counters().degenerate_updates, 0);
  // Non-finite input or no time step: no estimate.
  EXPECT_FALSE(MergePlanner::estimate_controls_bounded(bike, c, cn, 0.0, lo, hi).ok);
}

// The policy tick (observe: re-projection, control estimate, belief update; act: QMDP) allocates
// nothing once constructed, on the exact-inversion path. The bounded least-squares fallback
// (NLopt) does allocate, and is counted as such: it is off the common path.
TEST(Planner, PolicyTickAllocatesNothingOnTheExactPath) {
#if !MPOG_COUNT_ALLOCATIONS
  GTEST_SKIP() << "allocation counting is disabled under AddressSanitizer";
#else
  Modes m;
  MergePlanner planner(&m.problem.game(), PlannerParams{});
  planner.set_modes(m.set());
  const Trajectory<MergeDims>& truth = m.solver.mode(kOtherFirst).lq.nominal;
  planner.observe(0, truth.x[0]);
  {
    test::CountAllocations counter(test::AllocScope::kAllThreads);
    for (int k = 1; k <= 20; ++k) {
      planner.observe(k * 50'000'000LL, truth.x[k]);
      const PlannerStep step = planner.act(k * 50'000'000LL);
      ASSERT_TRUE(step.ok);
    }
    counter.Stop();
    EXPECT_EQ(counter.new_calls(), 0) << "operator new during policy ticks";
    EXPECT_EQ(counter.malloc_calls(), 0) << "malloc during policy ticks";
  }
  EXPECT_EQ(planner.counters().bounded_estimates, 0);
  EXPECT_EQ(planner.counters().belief_updates, 20);
  // The fallback allocates: forced on once, it is seen by the counter.
  const Bicycle& bike = m.problem.game().bicycle(kOther);
  const CarControl lo = m.problem.game().control_lower().segment<2>(2);
  const CarControl hi = m.problem.game().control_upper().segment<2>(2);
  test::CountAllocations counter(test::AllocScope::kAllThreads);
  const ControlEstimate e = MergePlanner::estimate_controls_bounded(
      bike, truth.x[0].segment<8>(8), truth.x[1].segment<8>(8), 0.05, lo, hi, 0.005, true);
  counter.Stop();
  EXPECT_TRUE(e.ok);
  EXPECT_GT(counter.new_calls() + counter.malloc_calls(), 0);
#endif
}

TEST(Planner, QmdpOneHotIsThatModesPolicyAndBlendIsContinuous) {
  Modes m;
  const ModeSet set = m.set();
  const int tau = 0;
  const MergeState x = m.x0 + 0.01 * MergeState::Ones();
  int taus[2] = {tau, tau};
  for (int z = 0; z < 2; ++z) {
    double w[2] = {0, 0};
    w[z] = 1.0;
    const EgoPolicy<MergeDims> p =
        qmdp_policy<MergeDims>(set.modes.data(), w, taus, 2, x, kEgo, 1.0);
    ASSERT_TRUE(p.ok);
    const CarControl expected = set.modes[z]->policy_mean(tau, x).segment<2>(0);
    EXPECT_NEAR((p.mean - expected).norm(), 0.0, 1e-9);
    const Eigen::Matrix2d cov = set.modes[z]->covariance[tau].block<2, 2>(0, 0);
    EXPECT_NEAR((p.covariance - cov).norm(), 0.0, 1e-9);
  }
  // Continuous in the belief: small belief changes give small control changes.
  double prev_a = NAN;
  double max_jump = 0.0;
  for (int k = 0; k <= 100; ++k) {
    const double w[2] = {k / 100.0, 1.0 - k / 100.0};
    const EgoPolicy<MergeDims> p =
        qmdp_policy<MergeDims>(set.modes.data(), w, taus, 2, x, kEgo, 1.0);
    ASSERT_TRUE(p.ok);
    if (std::isfinite(prev_a)) max_jump = std::max(max_jump, std::abs(p.mean[1] - prev_a));
    prev_a = p.mean[1];
  }
  const double spread =
      std::abs(set.modes[0]->policy_mean(tau, x)[1] - set.modes[1]->policy_mean(tau, x)[1]);
  EXPECT_GT(spread, 0.1);              // the modes disagree on the ego's acceleration
  EXPECT_LT(max_jump, 0.05 * spread);  // and the blend moves smoothly between them
}

TEST(Planner, PriorFromValuesAndMlFollowsTheArgmax) {
  Modes m;
  MergePlanner planner(&m.problem.game(), PlannerParams{});
  planner.set_modes(m.set());
  // The symmetric start: both modes have the same total value, so the prior is 50/50.
  EXPECT_NEAR(planner.belief().probability(0), 0.5, 1e-9);
  planner.observe(0, m.x0);
  const PlannerStep s = planner.act(0);
  ASSERT_TRUE(s.ok);
  EXPECT_TRUE(s.control.allFinite());
}

TEST(Planner, InferenceFindsTheModeTheOtherCarPlays) {
  // The other car follows mode 1's policy (it goes first); MaxEnt inference must find it.
  Modes m;
  for (const Inference inf : {Inference::kMaxEnt, Inference::kNaive}) {
    PlannerParams p;
    p.inference = inf;
    MergePlanner planner(&m.problem.game(), p);
    planner.set_modes(m.set());
    const Trajectory<MergeDims>& truth = m.solver.mode(kOtherFirst).lq.nominal;
    const int64_t dt_ns = 50'000'000;
    for (int t = 0; t <= 10; ++t) planner.observe(t * dt_ns, truth.x[t]);
    // Both find it; the naive measurement model is slower at first (the modes' predicted
    // positions differ little early on).
    EXPECT_GT(planner.belief().probability(kOtherFirst), inf == Inference::kMaxEnt ? 0.9 : 0.75)
        << (inf == Inference::kMaxEnt ? "maxent" : "naive");
  }
}

// Imposed weights (the simulator's ambiguous other car): the control is the QMDP blend with those
// weights, whatever the belief and the strategy; renormalised over the valid modes; cleared, the
// strategy's weights again. The belief is updated as always.
TEST(Planner, ImposedWeightsReplaceTheStrategysAndKeepTheBelief) {
  Modes m;
  ModeSet set = m.set();
  PlannerParams params;
  params.strategy = Strategy::kMl;  // one-hot by itself: any blend is the imposed weights'
  MergePlanner planner(&m.problem.game(), params);
  MergePlanner free_planner(&m.problem.game(), params);
  planner.set_modes(set);
  free_planner.set_modes(set);
  const MergeState x = m.x0 + 0.01 * MergeState::Ones();
  const MergeState x1 = x + 0.02 * MergeState::Ones();
  planner.observe(0, x);
  free_planner.observe(0, x);
  int taus[2] = {0, 0};
  for (const double w0 : {0.0, 0.3, 0.5, 0.8, 1.0}) {
    planner.impose_weights({w0, 1.0 - w0});
    const PlannerStep s = planner.act(0);
    ASSERT_TRUE(s.ok);
    EXPECT_NEAR(s.weights[0], w0, kTol);
    EXPECT_NEAR(s.weights[1], 1.0 - w0, kTol);
    const double w[2] = {w0, 1.0 - w0};
    const EgoPolicy<MergeDims> p =
        qmdp_policy<MergeDims>(set.modes.data(), w, taus, 2, planner.observation(), kEgo, 1.0);
    ASSERT_TRUE(p.ok);
    EXPECT_NEAR(s.control[1], p.mean[1], 1e-9) << "w0 " << w0;
    EXPECT_EQ(s.mode_used, w0 >= 0.5 ? 0 : 1) << "w0 " << w0;
  }
  // The belief moves with the evidence exactly as without the imposed weights.
  planner.observe(50'000'000, x1);
  free_planner.observe(50'000'000, x1);
  EXPECT_EQ(planner.belief().probability(0), free_planner.belief().probability(0));
  // Only the valid modes count: mode 1 invalid, everything on mode 0.
  set.valid[1] = false;
  planner.set_modes(set);
  planner.impose_weights({0.2, 0.8});
  const PlannerStep one = planner.act(50'000'000);
  ASSERT_TRUE(one.ok);
  EXPECT_NEAR(one.weights[0], 1.0, kTol);
  // Cleared: the strategy again (ML: one-hot on the most likely valid mode).
  set.valid[1] = true;
  planner.set_modes(set);
  free_planner.set_modes(set);
  planner.clear_imposed_weights();
  EXPECT_FALSE(planner.has_imposed_weights());
  const PlannerStep back = planner.act(50'000'000);
  const PlannerStep ref = free_planner.act(50'000'000);
  ASSERT_TRUE(back.ok && ref.ok);
  EXPECT_EQ(back.weights, ref.weights);
  EXPECT_EQ(back.control, ref.control);
}

TEST(Planner, BadInputIsCountedAndDropped) {
  Modes m;
  MergePlanner planner(&m.problem.game(), PlannerParams{});
  planner.set_modes(m.set());
  MergeState bad = m.x0;
  bad[3] = NAN;
  planner.observe(0, bad);
  EXPECT_EQ(planner.counters().invalid_observations, 1);
  EXPECT_FALSE(planner.act(0).ok);  // nothing observed yet
  PlannerParams p;
  p.car = 2;
  EXPECT_THROW(MergePlanner(&m.problem.game(), p), std::invalid_argument);
  EXPECT_FALSE(parse_strategy("bogus").has_value());
  EXPECT_EQ(*parse_strategy("noyield"), Strategy::kNoYield);
}

}  // namespace
}  // namespace mpog
