// The paper's toy game (Section III; docs/math.md section 5, docs/toy.md) as a test of the whole
// chain: the exact derivatives of the cost, the two local NE by the iterative LQ game solver, the
// exact MaxEnt NE (closed form vs quadrature), the LQ MaxEnt NE of each mode, the prior and QMDP.
// The pinned numbers are ours (computed from the definitions); docs/toy.md lists where the paper's
// printed numbers differ and why.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>

#include "common/ilq_games.h"
#include "common/lq_game.h"
#include "common/qmdp.h"
#include "common/toy_game.h"

namespace mpog {
namespace {

constexpr double kPinTol = 1e-6;          // pinned values (printed to 10 digits in docs/toy.md)
constexpr double kExactTol = 1e-10;       // identities that hold to rounding
constexpr double kQuadratureTol = 1e-10;  // quadrature vs closed form
constexpr double kFiniteDiffStep = 1e-5;
constexpr double kFiniteDiffTol = 1e-7;
constexpr double kPi = 3.14159265358979323846;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// Our values at the defaults eps = 0.1, beta = 1 (mpog-toy --json).
constexpr double kNeU2Mode0 = 0.7335397617;
constexpr double kNeU2Mode1 = -0.7294531209;
constexpr double kLqStd2Mode0 = 0.5263676041;
constexpr double kLqStd2Mode1 = 0.5334847458;
constexpr double kV1Mode0 = 0.3915831475;
constexpr double kV2Mode0 = 0.08732464389;
constexpr double kV1Mode1 = 0.4006558042;
constexpr double kV2Mode1 = 0.1714380152;
constexpr double kPriorMode0 = 0.5232796634;
constexpr double kMpogamesMean = 0.0270759767;
constexpr double kExactMean2 = 0.03746878122;
constexpr double kExactStd2 = 0.9006087333;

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

// dJ^2/du2 = u2 + Phi2'(u2).
double dj2(const ToyGame& game, double u) {
  double d1 = 0.0;
  game.phi2(u, &d1);
  return u + d1;
}

// A root of dJ^2 by bisection on [lo, hi] (an oracle independent of the LQ machinery).
double bisect_dj2(const ToyGame& game, double lo, double hi) {
  double flo = dj2(game, lo);
  for (int k = 0; k < 200; ++k) {
    const double mid = 0.5 * (lo + hi);
    const double fm = dj2(game, mid);
    if ((fm > 0) == (flo > 0)) {
      lo = mid;
      flo = fm;
    } else {
      hi = mid;
    }
  }
  return 0.5 * (lo + hi);
}

TEST(Softmin, IsStableAndMatchesTheDefinition) {
  for (double a : {-3.0, 0.0, 0.7, 5.0}) {
    for (double b : {-2.0, 0.1, 0.7, 8.0}) {
      double wa = 0.0;
      EXPECT_NEAR(softmin(a, b, &wa), -std::log(std::exp(-a) + std::exp(-b)), kExactTol);
      EXPECT_NEAR(wa, std::exp(-a) / (std::exp(-a) + std::exp(-b)), kExactTol);
    }
  }
  double wa = 0.0;
  EXPECT_NEAR(softmin(1000.0, 1001.0, &wa), 1000.0 - std::log1p(std::exp(-1.0)), kExactTol);
  EXPECT_NEAR(wa, 1.0 / (1.0 + std::exp(-1.0)), kExactTol);
  EXPECT_EQ(softmin(-800.0, 900.0, &wa), -800.0);
  EXPECT_EQ(wa, 1.0);
}

TEST(ToyGame, RejectsNonFiniteEpsNamingTheValue) {
  ExpectInvalidArgument([] { ToyGame game(kNaN); }, "nan");
  ExpectInvalidArgument([] { ToyGame game(kInf); }, "inf");
  ExpectInvalidArgument([] { study_toy(-kInf, 1.0); }, "-inf");
  ExpectInvalidArgument([] { study_toy(0.1, -1.0); }, "-1");
  ExpectInvalidArgument([] { study_toy(0.1, 0.0); }, "got 0");
  ExpectInvalidArgument([] { study_toy(0.1, kNaN); }, "nan");
}

TEST(ToyGame, Phi2DerivativesMatchFiniteDifferences) {
  for (double eps : {-0.5, 0.0, 0.1, 2.0}) {
    const ToyGame game(eps);
    for (double x : {-2.0, -1.0, -0.4, -0.03, 0.0, 0.3, 0.73, 1.5}) {
      double d1 = 0.0;
      double d2 = 0.0;
      game.phi2(x, &d1, &d2);
      const double h = kFiniteDiffStep;
      EXPECT_NEAR(d1, (game.phi2(x + h) - game.phi2(x - h)) / (2 * h), kFiniteDiffTol);
      double dp = 0.0;
      double dm = 0.0;
      game.phi2(x + h, &dp);
      game.phi2(x - h, &dm);
      EXPECT_NEAR(d2, (dp - dm) / (2 * h), kFiniteDiffTol) << "eps " << eps << " x " << x;
    }
  }
}

TEST(ToyGame, ExpansionsAreExactAndDynamicsSingleIntegrators) {
  const ToyGame game(0.1);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> uni(-1.5, 1.5);
  const double h = kFiniteDiffStep;
  for (int trial = 0; trial < 10; ++trial) {
    const ToyState x(uni(rng), uni(rng));
    const ToyControl u(uni(rng), uni(rng));
    ToyState next;
    Linearization<ToyDims> lin;
    game.step(0, x, u, &next, &lin);
    EXPECT_TRUE(next.isApprox(x + u));
    EXPECT_TRUE(lin.A.isIdentity() && lin.B.isIdentity());
    for (int i = 0; i < 2; ++i) {
      CostExpansion<ToyDims> e;
      EXPECT_EQ(game.terminal_cost(i, x, &e), game.terminal_cost(i, x, nullptr));
      for (int k = 0; k < 2; ++k) {
        ToyState dx = ToyState::Zero();
        dx[k] = h;
        EXPECT_NEAR(
            e.q[k],
            (game.terminal_cost(i, x + dx, nullptr) - game.terminal_cost(i, x - dx, nullptr)) /
                (2 * h),
            kFiniteDiffTol);
        CostExpansion<ToyDims> ep;
        CostExpansion<ToyDims> em;
        game.terminal_cost(i, x + dx, &ep);
        game.terminal_cost(i, x - dx, &em);
        for (int l = 0; l < 2; ++l) {
          EXPECT_NEAR(e.Q(l, k), (ep.q[l] - em.q[l]) / (2 * h), kFiniteDiffTol);
        }
      }
      CostExpansion<ToyDims> r;
      game.running_cost(i, 0, x, u, &r);
      EXPECT_NEAR(r.value, 0.5 * u[i] * u[i], kExactTol);
      EXPECT_NEAR(r.r[i], u[i], kExactTol);
      EXPECT_EQ(r.R(i, i), 1.0);
      EXPECT_EQ(r.r[1 - i], 0.0);
      EXPECT_EQ(r.R(1 - i, 1 - i), 0.0);
    }
  }
}

// Both local minima of J^2, with u1 = 3/4 u2 (P1's exact best response).
TEST(ToyStudy, NashEquilibriaAreBothLocalMinimaOfJ2) {
  const ToyResult r = study_toy(0.1, 1.0);
  const ToyGame game(0.1);
  const double expected[2] = {bisect_dj2(game, 0.5, 1.0), bisect_dj2(game, -1.0, -0.5)};
  for (int z = 0; z < 2; ++z) {
    const ToyMode& m = r.modes[z];
    EXPECT_TRUE(m.ne_report.converged) << "mode " << z;
    EXPECT_EQ(m.ne_report.status, LqStatus::kOk);
    EXPECT_LT(m.ne_report.iterations, 10);
    EXPECT_NEAR(m.u1, 0.75 * m.u2, kExactTol);
    EXPECT_NEAR(m.u2, expected[z], kExactTol);
    EXPECT_NEAR(dj2(game, m.u2), 0.0, kExactTol);
    double d2 = 0.0;
    game.phi2(m.u2, nullptr, &d2);
    EXPECT_GT(1.0 + d2, 0.0) << "a local minimum";
  }
  EXPECT_NEAR(r.modes[0].u2, kNeU2Mode0, kPinTol);
  EXPECT_NEAR(r.modes[1].u2, kNeU2Mode1, kPinTol);
  EXPECT_NEAR(r.modes[0].u1, 0.75 * kNeU2Mode0, kPinTol);
  // The paper's "u2* ~ 0.73" is the right (eps-preferred) one.
  EXPECT_NEAR(r.modes[0].u2, 0.73, 5e-3);
}

// Nash property: no unilateral change of a player's control lowers its own cost.
TEST(ToyStudy, NoUnilateralDeviationLowersOwnCost) {
  const ToyResult r = study_toy(0.1, 1.0);
  const ToyGame game(0.1);
  std::mt19937 rng(2023);
  std::normal_distribution<double> step(0.0, 0.05);
  for (const ToyMode& m : r.modes) {
    for (int k = 0; k < 50; ++k) {
      const double d = step(rng);
      EXPECT_GE(game.j1(m.u1 + d, m.u2), game.j1(m.u1, m.u2));
      EXPECT_GE(game.j2(m.u2 + d), game.j2(m.u2));
    }
  }
}

TEST(ToyIterativeSolver, StartAtTheLocalMaximumIsNotAnEquilibrium) {
  const ToyGame game(0.1);
  IterativeLqGameSolver<ToyDims> solver(&game);
  const IterativeLqGameReport report =
      solver.solve(ToyState::Zero(), AlignedVector<ToyControl>{ToyControl(0.0, 0.0)});
  // Newton converges to the stationary local maximum of J^2 near u2 = -0.03: not a NE.
  EXPECT_FALSE(report.converged);
  EXPECT_EQ(report.status, LqStatus::kIndefinite);
  EXPECT_LT(report.max_alpha, solver.options().tolerance);
  EXPECT_NEAR(dj2(game, solver.trajectory().u[0][1]), 0.0, kExactTol);
}

TEST(ToyIterativeSolver, LeftWellVanishesForLargeEps) {
  // J^2 has its left local minimum only for eps < 1.4293 (docs/toy.md); beyond, the start at -1
  // stalls instead of inventing a NE (and the mirrored game loses the right one).
  for (double eps : {1.0, 1.42}) {
    const ToyResult r = study_toy(eps, 1.0);
    EXPECT_TRUE(r.modes[0].ne_report.converged && r.modes[1].ne_report.converged) << eps;
  }
  for (double eps : {1.44, 3.0}) {
    const ToyResult r = study_toy(eps, 1.0);
    EXPECT_TRUE(r.modes[0].ne_report.converged) << eps;
    EXPECT_FALSE(r.modes[1].ne_report.converged) << eps;
    const ToyResult m = study_toy(-eps, 1.0);
    EXPECT_FALSE(m.modes[0].ne_report.converged) << -eps;
    EXPECT_TRUE(m.modes[1].ne_report.converged) << -eps;
  }
}

TEST(ToyExact, ClosedFormEqualsQuadratureAtBetaOne) {
  for (double eps : {-0.3, 0.0, 0.1, 0.5, 1.0, 3.0}) {
    const ToyGame game(eps);
    double log_z = 0.0;
    const Gaussian1d quad = toy_exact_pi2(game, 1.0, &log_z);
    const Gaussian1d mix = toy_mixture_pi2(eps, 1.0);
    EXPECT_NEAR(quad.mean, mix.mean, kQuadratureTol) << "eps " << eps;
    EXPECT_NEAR(quad.std, mix.std, kQuadratureTol) << "eps " << eps;
    EXPECT_NEAR(mix.mean, 0.75 * std::tanh(0.5 * eps), kExactTol);
    // Z = ∫ e^{-J^2} = sqrt(pi/2) e^{-3/8} (1 + e^{-eps}).
    EXPECT_NEAR(log_z, std::log(std::sqrt(kPi / 2) * std::exp(-0.375) * (1 + std::exp(-eps))),
                kQuadratureTol);
    const ToyResult r = study_toy(eps, 1.0);
    // pi1 = N(3/4 E[u2], 1/4): mean 9/16 tanh(eps/2) (the paper prints 0.25 tanh(eps/2)).
    EXPECT_NEAR(r.exact_pi1.mean, 0.5625 * std::tanh(0.5 * eps), kQuadratureTol);
    EXPECT_NEAR(r.exact_pi1.std, 0.5, kExactTol);
    EXPECT_NEAR(r.exact_pi2_log_partition, log_z, kExactTol);
  }
  const ToyResult r = study_toy(0.1, 1.0);
  EXPECT_NEAR(r.exact_pi2.mean, kExactMean2, kPinTol);
  EXPECT_NEAR(r.exact_pi2.std, kExactStd2, kPinTol);
}

// exp(-beta J^2) = e^{-beta u^2/2} (e^-a + e^-b)^beta is a two-Gaussian mixture only at beta = 1,
// so "E[u2] = 3/4 tanh(beta eps / 2)" is not the paper's game for beta != 1.
TEST(ToyExact, MixtureFormulaIsNotExactAwayFromBetaOne) {
  const ToyGame game(0.1);
  for (double beta : {0.5, 2.0, 3.0}) {
    const Gaussian1d quad = toy_exact_pi2(game, beta);
    const Gaussian1d mix = toy_mixture_pi2(0.1, beta);
    EXPECT_GT(std::fabs(quad.mean - mix.mean), 3e-3) << "beta " << beta;
  }
  // The quadrature itself is normalised and resolves the density at any beta.
  for (double beta : {0.5, 2.0, 3.0}) {
    double log_z = 0.0;
    toy_exact_pi2(game, beta, &log_z);
    ToyResult r;
    r.beta = beta;
    r.exact_pi2_log_partition = log_z;
    double mass = 0.0;
    const double h = 1e-3;
    for (double u = -12.0; u <= 12.0; u += h) mass += toy_exact_pi2_density(game, r, u) * h;
    EXPECT_NEAR(mass, 1.0, 1e-9) << "beta " << beta;
  }
}

// The LQ MaxEnt NE at each mode against the formulas of docs/math.md section 3 written out for the
// toy: H11 = 1 + 3 = 4, H22 = 1 + Phi2''(u2), V1 = J1 + ln(beta H11 / 2 pi)/(2 beta) + 3 Var2 / 2,
// V2 = J2 + ln(beta H22 / 2 pi)/(2 beta) (P2's cost does not see u1).
TEST(ToyLq, PoliciesAndValuesMatchTheFormulasAndArePinned) {
  for (double beta : {0.5, 1.0, 3.0}) {
    const ToyResult r = study_toy(0.1, beta);
    const ToyGame game(0.1);
    for (int z = 0; z < 2; ++z) {
      const ToyMode& m = r.modes[z];
      ASSERT_EQ(m.lq_status, LqStatus::kOk);
      double d2 = 0.0;
      game.phi2(m.u2, nullptr, &d2);
      const double h22 = 1.0 + d2;
      EXPECT_NEAR(m.pi1.mean, m.u1, kExactTol);  // alpha = 0 at the NE
      EXPECT_NEAR(m.pi2.mean, m.u2, kExactTol);
      EXPECT_NEAR(m.pi1.std, 1.0 / std::sqrt(4.0 * beta), kExactTol);
      EXPECT_NEAR(m.pi2.std, 1.0 / std::sqrt(beta * h22), kExactTol);
      const double var2 = m.pi2.std * m.pi2.std;
      EXPECT_NEAR(m.V1,
                  game.j1(m.u1, m.u2) + std::log(4.0 * beta / (2 * kPi)) / (2 * beta) + 1.5 * var2,
                  kExactTol);
      EXPECT_NEAR(m.V2, game.j2(m.u2) + std::log(beta * h22 / (2 * kPi)) / (2 * beta), kExactTol);
    }
  }
  const ToyResult r = study_toy(0.1, 1.0);
  EXPECT_NEAR(r.modes[0].pi2.std, kLqStd2Mode0, kPinTol);
  EXPECT_NEAR(r.modes[1].pi2.std, kLqStd2Mode1, kPinTol);
  EXPECT_NEAR(r.modes[0].V1, kV1Mode0, kPinTol);
  EXPECT_NEAR(r.modes[0].V2, kV2Mode0, kPinTol);
  EXPECT_NEAR(r.modes[1].V1, kV1Mode1, kPinTol);
  EXPECT_NEAR(r.modes[1].V2, kV2Mode1, kPinTol);
  // The paper's N(+-0.55, 0.5), N(+-0.73, 0.53) are (mean, std) at beta = 1.
  EXPECT_NEAR(r.modes[0].pi1.mean, 0.55, 5e-3);
  EXPECT_NEAR(r.modes[1].pi1.mean, -0.55, 5e-3);
  EXPECT_NEAR(r.modes[0].pi2.std, 0.53, 5e-3);
  EXPECT_NEAR(r.modes[1].pi2.std, 0.53, 5e-3);
}

TEST(ToyPrior, SumsToOneAndFavoursTheDeeperWell) {
  for (double eps : {0.05, 0.1, 0.5, 1.0}) {
    for (double beta : {0.5, 1.0, 3.0}) {
      const ToyResult r = study_toy(eps, beta);
      EXPECT_NEAR(r.b0[0] + r.b0[1], 1.0, kExactTol);
      EXPECT_GT(r.b0[0], 0.5) << "eps " << eps << " beta " << beta;
      // b0 ∝ exp(-beta sum_i V^{i,z}).
      const double s0 = r.modes[0].V1 + r.modes[0].V2;
      const double s1 = r.modes[1].V1 + r.modes[1].V2;
      EXPECT_NEAR(r.b0[0], 1.0 / (1.0 + std::exp(-beta * (s1 - s0))), kExactTol);
      // eps < 0 mirrors the game.
      const ToyResult m = study_toy(-eps, beta);
      EXPECT_NEAR(m.b0[1], r.b0[0], 1e-9);
    }
  }
  EXPECT_NEAR(study_toy(0.0, 1.0).b0[0], 0.5, 1e-9);
  EXPECT_NEAR(study_toy(0.1, 1.0).b0[0], kPriorMode0, kPinTol);
}

// Both modes have H = 4 for P1 and alpha = 0 at the NE, so the QMDP mean is the b0-weighted blend
// of the modes' P1 means and its covariance is that of either mode.
TEST(ToyMpogames, QmdpIsTheBeliefWeightedBlendAndHedges) {
  for (double beta : {0.5, 1.0, 3.0}) {
    const ToyResult r = study_toy(0.1, beta);
    ASSERT_TRUE(r.mpogames_ok);
    EXPECT_NEAR(r.mpogames_pi1.mean, r.b0[0] * r.modes[0].pi1.mean + r.b0[1] * r.modes[1].pi1.mean,
                kExactTol);
    EXPECT_NEAR(r.mpogames_pi1.std, 1.0 / std::sqrt(4.0 * beta), kExactTol);
  }
  const ToyResult r = study_toy(0.1, 1.0);
  EXPECT_NEAR(r.mpogames_pi1.mean, kMpogamesMean, kPinTol);
  // Hedging: near the exact MaxEnt mean, far from either LQ mode.
  EXPECT_NEAR(r.mpogames_pi1.mean, r.exact_pi1.mean, 2e-3);
  EXPECT_LT(std::fabs(r.mpogames_pi1.mean), 0.05);
}

// With a one-hot belief QMDP returns exactly that mode's LQ policy for P1, at any state.
TEST(ToyMpogames, OneHotBeliefGivesThatModesPolicy) {
  const ToyGame game(0.1);
  IterativeLqGameSolver<ToyDims> ne(&game);
  const MaxEntLqGame<ToyDims> lq(&game, 1.0);
  LqGameSolution<ToyDims> sols[2] = {LqGameSolution<ToyDims>(1), LqGameSolution<ToyDims>(1)};
  for (int z = 0; z < 2; ++z) {
    ASSERT_TRUE(ne.solve(ToyState::Zero(), {ToyControl(0.0, z == 0 ? 1.0 : -1.0)}).converged);
    ASSERT_EQ(lq.solve(ne.trajectory(), &sols[z]), LqStatus::kOk);
  }
  const LqGameSolution<ToyDims>* modes[2] = {&sols[0], &sols[1]};
  const int tau[2] = {0, 0};
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> uni(-0.5, 0.5);
  for (int trial = 0; trial < 5; ++trial) {
    const ToyState x = trial == 0 ? ToyState::Zero() : ToyState(uni(rng), uni(rng));
    for (int z = 0; z < 2; ++z) {
      const double belief[2] = {z == 0 ? 1.0 : 0.0, z == 1 ? 1.0 : 0.0};
      const EgoPolicy<ToyDims> p = qmdp_policy<ToyDims>(modes, belief, tau, 2, x, 0, 1.0);
      ASSERT_TRUE(p.ok);
      EXPECT_NEAR(p.mean[0], sols[z].policy_mean(0, x)[0], kExactTol) << "mode " << z;
      EXPECT_NEAR(p.covariance(0, 0), sols[z].covariance[0](0, 0), kExactTol);
    }
  }
}

}  // namespace
}  // namespace mpog
