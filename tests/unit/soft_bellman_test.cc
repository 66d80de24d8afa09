// The exact MaxEnt NE by quadrature (common/soft_bellman.h, common/density1d.h) and the studies
// built on it (common/merge1d.h, toy_approximation in common/toy_game.h): the KL formulas against
// each other, the soft Bellman equation at the solver's fixed point, the closed-form LQ answer on
// an LQ game, the players' symmetry, bad input, and the study's qualitative outcome (docs/toy.md,
// "How good the approximations are").
#include "common/soft_bellman.h"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "common/density1d.h"
#include "common/ilq_games.h"
#include "common/lq_game.h"
#include "common/merge1d.h"
#include "common/toy_game.h"

namespace mpog {
namespace {

using State = Merge1dDims::State;
using Control = Merge1dDims::Control;

// A Gaussian sampled on a grid wide and fine enough that its sums are its integrals.
GridDensity1d gridded(const Gaussian1d& g, int n, double half_width) {
  GridDensity1d out;
  out.u0 = g.mean - half_width;
  out.h = 2.0 * half_width / (n - 1);
  double total = 0.0;
  for (int k = 0; k < n; ++k) {
    out.prob.push_back(std::exp(gaussian_log_pdf(g, out.u(k))));
    total += out.prob.back();
  }
  for (double& p : out.prob) p /= total;
  return out;
}

template <class F>
std::string thrown_message(F&& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(nothing thrown)";
}

TEST(Density1d, GridKlEqualsTheClosedFormForGaussians) {
  const Gaussian1d p{0.3, 0.8};
  const Gaussian1d q{-0.2, 1.3};
  EXPECT_NEAR(kl_gaussian(p, p), 0.0, 1e-15);
  const GridDensity1d grid = gridded(p, 801, 12.0);
  EXPECT_NEAR(kl_grid_gaussian(grid, q), kl_gaussian(p, q), 1e-10);
  const Gaussian1d m = grid_moments(grid);
  EXPECT_NEAR(m.mean, p.mean, 1e-12);
  EXPECT_NEAR(m.std, p.std, 1e-12);
  // A mixture of one component (any weight) is that Gaussian; of two equal ones, too.
  const double w1 = 3.0;
  EXPECT_NEAR(kl_grid_mixture(grid, &q, &w1, 1), kl_gaussian(p, q), 1e-10);
  const Gaussian1d twice[2] = {q, q};
  const double w2[2] = {0.3, 0.7};
  EXPECT_NEAR(kl_grid_mixture(grid, twice, w2, 2), kl_gaussian(p, q), 1e-10);
  // Mixture moments: mean sum w mu, variance sum w (s^2 + mu^2) - mean^2.
  const Gaussian1d two[2] = {{-1.0, 0.5}, {2.0, 1.0}};
  const Gaussian1d mm = mixture_moments(two, w2, 2);
  EXPECT_NEAR(mm.mean, 0.3 * -1.0 + 0.7 * 2.0, 1e-15);
  EXPECT_NEAR(mm.std * mm.std, 0.3 * 1.25 + 0.7 * 5.0 - mm.mean * mm.mean, 1e-14);
  const ApproxError e = approx_error(grid, q);
  EXPECT_NEAR(e.mean_error, q.mean - p.mean, 1e-12);
  EXPECT_NEAR(e.std_error, q.std - p.std, 1e-12);
  EXPECT_NE(thrown_message([&] {
              kl_gaussian(p, Gaussian1d{0.0, 0.0});
            }).find("std > 0"),
            std::string::npos);
}

// Re-derives one stage from the solver's own tables: Q^i = c^i_t + V^i_{t+1}, Qbar^i against the
// other's returned policy, and checks pi^i = softmax(-beta Qbar^i) and V^i = -(1/beta) ln Z^i.
void expect_soft_bellman_at(const SoftBellmanGrid& solver, const Game<Merge1dDims>& game, int t,
                            int j1, int j2) {
  const int n = solver.options().points;
  const double beta = solver.options().beta;
  const double h = solver.grid_step();
  const State x = solver.state(t, j1, j2);
  const GridDensity1d pi[2] = {solver.policy(0, t, j1, j2), solver.policy(1, t, j1, j2)};
  for (int i = 0; i < 2; ++i) {
    std::vector<double> qbar(n, 0.0);
    for (int ki = 0; ki < n; ++ki) {
      for (int kj = 0; kj < n; ++kj) {
        const int k1 = i == 0 ? ki : kj;
        const int k2 = i == 0 ? kj : ki;
        const Control u(solver.control(0, k1), solver.control(1, k2));
        const double q =
            game.running_cost(i, t, x, u, nullptr) + solver.value(i, t + 1, j1 + k1, j2 + k2);
        qbar[ki] += pi[1 - i].prob[kj] * q;
      }
    }
    double z = 0.0;
    for (int k = 0; k < n; ++k) z += h * std::exp(-beta * qbar[k]);
    for (int k = 0; k < n; ++k) {
      EXPECT_NEAR(pi[i].prob[k], h * std::exp(-beta * qbar[k]) / z, 1e-10)
          << "player " << i << " t " << t << " k " << k;
    }
    EXPECT_NEAR(solver.value(i, t, j1, j2), -std::log(z) / beta, 1e-9) << "player " << i;
  }
}

TEST(SoftBellman, FixedPointSatisfiesTheSoftBellmanEquation) {
  Merge1dParams params;
  params.horizon = 2;
  params.start = {-1.0, -0.8};
  const Merge1dGame game(params);
  SoftBellmanOptions options;
  options.beta = 2.0;
  options.dt = params.dt;
  options.u_center = {params.v_ref, params.v_ref};
  options.u_half_width = 4.0;
  options.points = 21;
  for (StageStart start : {StageStart::kUniform, StageStart::kFirstAhead}) {
    options.start = start;
    SoftBellmanGrid solver(&game, options);
    const SoftBellmanReport report = solver.solve(State(params.start[0], params.start[1]));
    EXPECT_TRUE(report.converged);
    EXPECT_EQ(report.states, 1 + 21 * 21);
    expect_soft_bellman_at(solver, game, 0, 0, 0);
    expect_soft_bellman_at(solver, game, 1, 5, 12);
    // The terminal values are the terminal costs.
    EXPECT_DOUBLE_EQ(solver.value(1, 2, 7, 30),
                     game.terminal_cost(1, solver.state(2, 7, 30), nullptr));
  }
}

// With w = 0 and a quadratic coupling the game is LQ, so the LQ MaxEnt NE is exact: the grid's
// answer must be the closed form's (the grid's quadrature of Gaussians is exact to rounding).
TEST(SoftBellman, ReducesToTheClosedFormOnAnLqGame) {
  Merge1dParams params;
  params.horizon = 2;
  params.w = 0.0;
  params.k = 1.5;
  params.g = 0.4;
  params.start = {-1.0, -0.7};
  const Merge1dGame game(params);
  const double beta = 1.5;
  const State x0(params.start[0], params.start[1]);
  IterativeLqGameSolver<Merge1dDims> ne(&game);
  const IterativeLqGameReport report =
      ne.solve(x0, AlignedVector<Control>(2, Control(params.v_ref, params.v_ref)));
  ASSERT_TRUE(report.converged);
  const MaxEntLqGame<Merge1dDims> lq(&game, beta);
  LqGameSolution<Merge1dDims> sol(2);
  ASSERT_EQ(lq.solve(ne.trajectory(), &sol), LqStatus::kOk);

  SoftBellmanOptions options;
  options.beta = beta;
  options.dt = params.dt;
  options.u_center = {params.v_ref, params.v_ref};
  options.u_half_width = 7.0;
  options.points = 41;
  SoftBellmanGrid solver(&game, options);
  ASSERT_TRUE(solver.solve(x0).converged);
  const Control mean0 = sol.policy_mean(0, x0);
  for (int i = 0; i < 2; ++i) {
    const Gaussian1d m = grid_moments(solver.policy(i, 0, 0, 0));
    EXPECT_NEAR(m.mean, mean0[i], 1e-7) << "player " << i;
    EXPECT_NEAR(m.std, std::sqrt(sol.covariance[0](i, i)), 1e-7) << "player " << i;
    EXPECT_NEAR(solver.value(i, 0, 0, 0), sol.c[i][0], 1e-7) << "player " << i;
  }
  // And at a state of t = 1 away from the nominal (the LQ answer's feedback and quadratic value).
  const int j = solver.lattice_size(1) / 2;
  const State x1 = solver.state(1, j - 4, j + 3);
  const Control mean1 = sol.policy_mean(1, x1);
  for (int i = 0; i < 2; ++i) {
    const Gaussian1d m = grid_moments(solver.policy(i, 1, j - 4, j + 3));
    EXPECT_NEAR(m.mean, mean1[i], 1e-7) << "player " << i;
    EXPECT_NEAR(m.std, std::sqrt(sol.covariance[1](i, i)), 1e-7) << "player " << i;
    EXPECT_NEAR(solver.value(i, 1, j - 4, j + 3), sol.value(i, 1, x1), 1e-7) << "player " << i;
  }
}

TEST(SoftBellman, IsSymmetricWhereTheGameIs) {
  Merge1dParams params;
  params.horizon = 2;
  const Merge1dGame game(params);
  SoftBellmanOptions options;
  options.beta = 3.0;
  options.dt = params.dt;
  options.u_center = {params.v_ref, params.v_ref};
  options.u_half_width = 4.0;
  options.points = 21;
  // Swapping the starts swaps the players.
  SoftBellmanGrid a(&game, options);
  SoftBellmanGrid b(&game, options);
  ASSERT_TRUE(a.solve(State(-1.0, -0.7)).converged);
  ASSERT_TRUE(b.solve(State(-0.7, -1.0)).converged);
  for (int i = 0; i < 2; ++i) {
    const GridDensity1d pa = a.policy(i, 0, 0, 0);
    const GridDensity1d pb = b.policy(1 - i, 0, 0, 0);
    for (size_t k = 0; k < pa.prob.size(); ++k) EXPECT_NEAR(pa.prob[k], pb.prob[k], 1e-12);
    EXPECT_NEAR(a.value(i, 0, 0, 0), b.value(1 - i, 0, 0, 0), 1e-12);
  }
  // From a symmetric start the symmetric branch gives both cars one policy, and the two
  // asymmetric branches are each other's mirror.
  options.start = StageStart::kSymmetric;
  SoftBellmanGrid s(&game, options);
  ASSERT_TRUE(s.solve(State(-1.0, -1.0)).converged);
  const GridDensity1d s1 = s.policy(0, 0, 0, 0);
  const GridDensity1d s2 = s.policy(1, 0, 0, 0);
  for (size_t k = 0; k < s1.prob.size(); ++k) EXPECT_EQ(s1.prob[k], s2.prob[k]);
  EXPECT_NEAR(s.value(0, 0, 0, 0), s.value(1, 0, 0, 0), 1e-12);
  options.start = StageStart::kFirstAhead;
  SoftBellmanGrid f(&game, options);
  options.start = StageStart::kSecondAhead;
  SoftBellmanGrid r(&game, options);
  ASSERT_TRUE(f.solve(State(-1.0, -1.0)).converged);
  ASSERT_TRUE(r.solve(State(-1.0, -1.0)).converged);
  const GridDensity1d f1 = f.policy(0, 0, 0, 0);
  const GridDensity1d r2 = r.policy(1, 0, 0, 0);
  for (size_t k = 0; k < f1.prob.size(); ++k) EXPECT_NEAR(f1.prob[k], r2.prob[k], 1e-10);
  // At beta = 3 car 1 ahead is a different equilibrium from the symmetric one.
  EXPECT_GT(grid_moments(f1).mean - grid_moments(s1).mean, 0.5);
}

TEST(SoftBellman, BadInputNamesTheValue) {
  Merge1dParams params;
  params.horizon = 2;
  const Merge1dGame game(params);
  SoftBellmanOptions options;
  options.dt = params.dt;
  options.points = 1;
  EXPECT_NE(thrown_message([&] { SoftBellmanGrid(&game, options); }).find("got 1"),
            std::string::npos);
  options.points = 2000;  // 1.6e7 states at T
  EXPECT_NE(thrown_message([&] { SoftBellmanGrid(&game, options); }).find("points = 2000"),
            std::string::npos);
  options.points = 900;  // 3.2e6 states at T (allowed), 8.1e5 at T - 1 with 900 controls each
  EXPECT_NE(thrown_message([&] { SoftBellmanGrid(&game, options); }).find("policies at T - 1"),
            std::string::npos);
  options.points = 11;
  options.beta = 0.0;
  EXPECT_NE(
      thrown_message([&] { SoftBellmanGrid(&game, options); }).find("beta must be > 0, got 0"),
      std::string::npos);
  options.beta = 1.0;
  options.start = StageStart::kSymmetric;
  SoftBellmanGrid s(&game, options);
  EXPECT_NE(thrown_message([&] { s.solve(State(-1.0, -0.5)); }).find("symmetric start"),
            std::string::npos);
  options.start = StageStart::kUniform;
  options.dt = 0.4;  // the game's is 0.5
  SoftBellmanGrid wrong(&game, options);
  EXPECT_NE(thrown_message([&] { wrong.solve(State(-1.0, -1.0)); }).find("not x + dt u"),
            std::string::npos);
  EXPECT_NE(thrown_message([&] { study_merge1d(params, -1.0); }).find("got -1"), std::string::npos);
  Merge1dGrid grid;
  grid.points = 1;
  EXPECT_NE(thrown_message([&] { study_merge1d(params, 1.0, grid); }).find("got 1"),
            std::string::npos);
}

TEST(Merge1d, CostExpansionMatchesFiniteDifferences) {
  Merge1dParams params;
  params.k = 0.7;
  params.g = 0.3;
  const Merge1dGame game(params);
  const double step = 1e-5;
  for (int player = 0; player < 2; ++player) {
    for (const State& x : {State(-0.3, 0.1), State(0.4, 0.2), State(-1.2, -0.4)}) {
      State grad;
      Merge1dDims::StateMatrix hess;
      game.state_cost(player, x, &grad, &hess);
      for (int a = 0; a < 2; ++a) {
        State dx = State::Zero();
        dx[a] = step;
        State gp;
        State gm;
        const double fp = game.state_cost(player, x + dx, &gp, nullptr);
        const double fm = game.state_cost(player, x - dx, &gm, nullptr);
        EXPECT_NEAR(grad[a], (fp - fm) / (2 * step), 1e-7);
        for (int b = 0; b < 2; ++b) EXPECT_NEAR(hess(b, a), (gp[b] - gm[b]) / (2 * step), 1e-7);
      }
    }
  }
}

// The study's outcome: at small beta one exact MaxEnt NE (the modes do not exist in the exact
// game); at large beta the exact game has the two modes' equilibria, each LQ mode is close to its
// own and far from the symmetric one, which no single Gaussian (LQ or QMDP) represents.
TEST(Merge1dStudy, LqModesMatchTheirExactBranchOnlyAtLargeBeta) {
  Merge1dParams params;
  params.horizon = 2;
  Merge1dGrid grid;
  grid.points = 31;
  const Merge1dStudy low = study_merge1d(params, 0.1, grid);
  EXPECT_TRUE(low.exact_unique);
  const Merge1dStudy high = study_merge1d(params, 10.0, grid);
  ASSERT_TRUE(high.modes[0].valid && high.modes[1].valid);
  EXPECT_NEAR(high.b0[0], 0.5, 1e-9);
  EXPECT_FALSE(high.exact_unique);
  for (const Merge1dStudy* s : {&low, &high}) {
    for (const Merge1dExact& e : s->exact) EXPECT_TRUE(e.report.converged);
  }
  for (int z = 0; z < 2; ++z) {
    for (int i = 0; i < 2; ++i) {
      EXPECT_LT(high.lq_vs_branch[z][i].kl, 0.05) << "mode " << z << " player " << i;
      EXPECT_GT(high.lq_vs_uniform[z][i].kl, 5.0) << "mode " << z << " player " << i;
      // At small beta the LQ mode is far from the one exact NE.
      EXPECT_GT(low.lq_vs_uniform[z][i].kl, 0.2) << "mode " << z << " player " << i;
    }
  }
  EXPECT_GT(high.mpogames_vs_uniform[0].kl, 1.0);
  // MPOGames' mixture for the other car is closer to the symmetric NE than either LQ mode.
  EXPECT_LT(high.mpogames_vs_uniform[1].kl, high.lq_vs_uniform[0][1].kl);
  EXPECT_LT(low.mpogames_vs_uniform[1].kl, low.lq_vs_uniform[0][1].kl);
}

TEST(ToyApproximation, ErrorsFollowFromTheDefinitions) {
  const ToyResult r = study_toy(0.1, 1.0);
  const ToyApproxRow row = toy_approximation(0.1, 1.0);
  ASSERT_TRUE(row.ok);
  for (int z = 0; z < 2; ++z) {
    // pi1 is N(., 1/(4 beta)) in every approximation: KL = 2 beta (mean difference)^2.
    const double dm = r.modes[z].pi1.mean - r.exact_pi1.mean;
    EXPECT_NEAR(row.lq_pi1[z].kl, 2.0 * dm * dm, 1e-12);
    EXPECT_NEAR(row.lq_pi1[z].std_error, 0.0, 1e-12);
    EXPECT_NEAR(row.lq_pi2[z].mean_error, r.modes[z].pi2.mean - r.exact_pi2.mean, 1e-10);
  }
  EXPECT_NEAR(row.mpogames_pi2.mean_error,
              row.b0[0] * r.modes[0].pi2.mean + row.b0[1] * r.modes[1].pi2.mean - r.exact_pi2.mean,
              1e-10);
  // MPOGames hedges: far closer to the exact NE than either mode's LQ policy.
  EXPECT_LT(row.mpogames_pi1.kl, 0.01 * row.lq_pi1[0].kl);
  EXPECT_LT(row.mpogames_pi2.kl, 0.1 * row.lq_pi2[0].kl);
  // When one mode dominates (eps = 1, beta = 10: b0 ~ 1) its LQ policy is nearly exact.
  const ToyApproxRow sharp = toy_approximation(1.0, 10.0);
  ASSERT_TRUE(sharp.ok);
  EXPECT_GT(sharp.b0[0], 0.99);
  EXPECT_LT(sharp.lq_pi1[0].kl, 1e-3);
  EXPECT_LT(sharp.lq_pi2[0].kl, 1e-2);
  EXPECT_NE(thrown_message([] { toy_approximation(0.1, 0.0); }).find("got 0"), std::string::npos);
}

}  // namespace
}  // namespace mpog
