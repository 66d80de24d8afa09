// The oracle for docs MATH.md section 3: the MaxEnt LQ feedback game of lq_game.h against each
// player's exact MaxEnt best response computed by numerical quadrature from the definitions,
//   Q^i(u_i) = E_{u_j ~ pi_j}[cost^i(x, u_i, u_j)]          (Gauss-Hermite over u_j),
//   pi_i ∝ exp(-beta Q^i),  V^i = -(1/beta) ln ∫ exp(-beta Q^i) du_i   (dense trapezoid over u_i),
// on linear-quadratic games (where the LQ game is exact): one step, and two steps with the
// continuation value rebuilt from the oracle's own values at t = 1.
#include "common/lq_game.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <array>
#include <cmath>
#include <functional>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "common/ilq_games.h"

namespace mpog {
namespace {

using D = GameDims<2, 1, 1>;  // two players, one state and one control each
using State = D::State;
using Control = D::Control;
using Mat2 = Eigen::Matrix2d;

constexpr double kOracleTol = 1e-6;  // LQ game vs quadrature (the brief's bar)
constexpr double kExactTol = 1e-10;  // identities that hold to rounding
constexpr double kPi = 3.14159265358979323846;
constexpr int kHermiteNodes = 6;         // exact for polynomials of degree <= 11 (the costs: 2)
constexpr double kScanHalfWidth = 40.0;  // a coarse scan of [-40, 40] finds the peak of pi_i ...
constexpr double kScanStep = 0.05;
constexpr double kGridHalfWidth = 15.0;  // ... then a fine grid +-15 around it (> 10 std) ...
constexpr double kGridStep = 0.01;       // ... resolves std >= 0.1 far beyond 1e-12 (trapezoid)

// Expects `fn` to throw std::invalid_argument whose message contains `needle`.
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

// A quadratic cost 1/2 x'Q x + q'x + 1/2 u'R u + r'u with R diagonal (separable over players).
struct QuadCost {
  Mat2 Q = Mat2::Zero();
  Eigen::Vector2d q = Eigen::Vector2d::Zero();
  Eigen::Vector2d R_diag = Eigen::Vector2d::Zero();
  Eigen::Vector2d r = Eigen::Vector2d::Zero();

  double value(const State& x, const Control& u) const {
    return 0.5 * x.dot(Q * x) + q.dot(x) + 0.5 * u.dot(R_diag.asDiagonal() * u) + r.dot(u);
  }
  void expand(const State& x, const Control& u, CostExpansion<D>* e) const {
    e->set_zero();
    e->value = value(x, u);
    e->q = Q * x + q;
    e->Q = Q;
    e->r = R_diag.asDiagonal() * u + r;
    e->R = R_diag.asDiagonal();
  }
};

// A linear-quadratic game x_{t+1} = A x_t + B u_t + c with coupled costs.
class QuadraticGame final : public Game<D> {
 public:
  int T = 1;
  Mat2 A = Mat2::Identity();
  Mat2 B = Mat2::Identity();
  Eigen::Vector2d c = Eigen::Vector2d::Zero();
  std::array<QuadCost, 2> running;
  std::array<QuadCost, 2> terminal;

  int horizon() const override { return T; }
  void step(int, const State& x, const Control& u, State* x_next,
            Linearization<D>* lin) const override {
    *x_next = A * x + B * u + c;
    if (lin != nullptr) {
      lin->A = A;
      lin->B = B;
    }
  }
  double running_cost(int player, int, const State& x, const Control& u,
                      CostExpansion<D>* e) const override {
    if (e != nullptr) running[player].expand(x, u, e);
    return running[player].value(x, u);
  }
  double terminal_cost(int player, const State& x, CostExpansion<D>* e) const override {
    if (e != nullptr) terminal[player].expand(x, u0(), e);
    return terminal[player].value(x, u0());
  }

 private:
  static Control u0() { return Control::Zero(); }
};

// Nontrivial dynamics and costs in which each player's cost depends on both states (and on the
// other player's control), with linear terms everywhere.
QuadraticGame make_game(int T) {
  QuadraticGame g;
  g.T = T;
  g.A << 1.0, 0.2, -0.1, 0.9;
  g.B << 1.0, 0.3, 0.2, 0.8;
  g.c << 0.05, -0.02;
  g.running[0].Q << 0.4, -0.1, -0.1, 0.3;
  g.running[0].q << 0.1, -0.2;
  g.running[0].R_diag << 1.0, 0.3;
  g.running[0].r << 0.2, -0.1;
  g.running[1].Q << 0.2, 0.05, 0.05, 0.5;
  g.running[1].q << -0.3, 0.1;
  g.running[1].R_diag << 0.2, 1.5;
  g.running[1].r << 0.05, 0.3;
  g.terminal[0].Q << 2.0, -1.0, -1.0, 1.5;
  g.terminal[0].q << -0.5, 0.4;
  g.terminal[1].Q << 1.0, 0.6, 0.6, 2.5;
  g.terminal[1].q << 0.3, -0.8;
  return g;
}

// Gauss-Hermite nodes and weights (Golub-Welsch) for ∫ e^{-s^2} f(s) ds.
struct Hermite {
  std::vector<double> nodes;
  std::vector<double> weights;
};
Hermite gauss_hermite(int n) {
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(n, n);
  for (int k = 1; k < n; ++k) J(k, k - 1) = J(k - 1, k) = std::sqrt(0.5 * k);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(J);
  Hermite h;
  for (int k = 0; k < n; ++k) {
    h.nodes.push_back(es.eigenvalues()(k));
    h.weights.push_back(std::sqrt(kPi) * es.eigenvectors()(0, k) * es.eigenvectors()(0, k));
  }
  return h;
}

struct BestResponse {
  double mean = 0.0;
  double var = 0.0;
  double value = 0.0;  // -(1/beta) ln ∫ exp(-beta Q) du
};

// Player i's exact MaxEnt best response to the other player's N(mean_j, var_j), for the stage
// cost `cost(u)` (running cost plus continuation value of the next state), by quadrature.
BestResponse best_response(int i, double mean_j, double var_j, double beta,
                           const std::function<double(const Control&)>& cost) {
  static const Hermite gh = gauss_hermite(kHermiteNodes);
  const int j = 1 - i;
  auto q_of = [&](double ui) {
    double q = 0.0;
    for (int k = 0; k < kHermiteNodes; ++k) {
      Control u;
      u[i] = ui;
      u[j] = mean_j + std::sqrt(2.0 * var_j) * gh.nodes[k];
      q += gh.weights[k] / std::sqrt(kPi) * cost(u);
    }
    return q;
  };
  double center = 0.0;
  double best = std::numeric_limits<double>::infinity();
  for (double ui = -kScanHalfWidth; ui <= kScanHalfWidth; ui += kScanStep) {
    const double qi = q_of(ui);
    if (qi < best) {
      best = qi;
      center = ui;
    }
  }
  const int n = static_cast<int>(2.0 * kGridHalfWidth / kGridStep);
  std::vector<double> u(n + 1);
  std::vector<double> q(n + 1);
  double q_min = std::numeric_limits<double>::infinity();
  for (int k = 0; k <= n; ++k) {
    u[k] = center - kGridHalfWidth + k * kGridStep;
    q[k] = q_of(u[k]);
    q_min = std::fmin(q_min, q[k]);
  }
  double z = 0.0;
  double m1 = 0.0;
  for (int k = 0; k <= n; ++k) {
    const double w = std::exp(-beta * (q[k] - q_min));
    z += w;
    m1 += w * u[k];
  }
  BestResponse br;
  br.mean = m1 / z;
  double m2 = 0.0;
  for (int k = 0; k <= n; ++k) {
    m2 += std::exp(-beta * (q[k] - q_min)) * (u[k] - br.mean) * (u[k] - br.mean);
  }
  br.var = m2 / z;
  br.value = q_min - std::log(z * kGridStep) / beta;
  return br;
}

// The nominal the LQ game is solved around: NOT an equilibrium, so alpha != 0.
Trajectory<D> off_equilibrium_nominal(const QuadraticGame& game) {
  Trajectory<D> nominal(game.T);
  nominal.x[0] << 0.5, -0.2;
  for (int t = 0; t < game.T; ++t) nominal.u[t] << 0.3 - 0.4 * t, -0.7 + 0.5 * t;
  rollout(game, &nominal);
  return nominal;
}

class LqGameOracle : public ::testing::TestWithParam<double> {};

TEST_P(LqGameOracle, OneStepMatchesQuadratureBestResponses) {
  const double beta = GetParam();
  const QuadraticGame game = make_game(1);
  const Trajectory<D> nominal = off_equilibrium_nominal(game);
  const MaxEntLqGame<D> lq(&game, beta);
  LqGameSolution<D> sol(1);
  ASSERT_EQ(lq.solve(nominal, &sol), LqStatus::kOk);
  ASSERT_GT(sol.alpha[0].cwiseAbs().maxCoeff(), 0.1) << "the nominal must not be the NE";

  const State& x0 = nominal.x[0];
  const Control mean = sol.policy_mean(0, x0);
  for (int i = 0; i < 2; ++i) {
    const int j = 1 - i;
    auto cost = [&](const Control& u) {
      State x1;
      game.step(0, x0, u, &x1, nullptr);
      return game.running_cost(i, 0, x0, u, nullptr) + game.terminal_cost(i, x1, nullptr);
    };
    const BestResponse br = best_response(i, mean[j], sol.covariance[0](j, j), beta, cost);
    EXPECT_NEAR(br.mean, mean[i], kOracleTol) << "player " << i << " beta " << beta;
    EXPECT_NEAR(br.var, sol.covariance[0](i, i), kOracleTol) << "player " << i;
    EXPECT_NEAR(br.value, sol.c[i][0], kOracleTol) << "player " << i;
    EXPECT_NEAR(br.value, sol.value(i, 0, x0), kOracleTol) << "player " << i;
  }
  // Covariance is block-diagonal and equals (beta H^ii)^-1.
  EXPECT_EQ(sol.covariance[0](0, 1), 0.0);
  for (int i = 0; i < 2; ++i) {
    EXPECT_NEAR(sol.covariance[0](i, i) * beta * sol.H[0](i, i), 1.0, kExactTol);
  }
}

// Two steps: at t = 1 the oracle's best responses at several states x1 (the other player at the
// library's feedback policy there) check P_1, alpha_1, the covariance and V_1(x1); a quadratic
// fitted to the oracle's own V_1 values then serves as the continuation of the t = 0 oracle.
TEST_P(LqGameOracle, TwoStepMatchesNestedQuadrature) {
  const double beta = GetParam();
  const QuadraticGame game = make_game(2);
  const Trajectory<D> nominal = off_equilibrium_nominal(game);
  const MaxEntLqGame<D> lq(&game, beta);
  LqGameSolution<D> sol(2);
  ASSERT_EQ(lq.solve(nominal, &sol), LqStatus::kOk);

  // t = 1 at 7 states around the nominal (6 to fit a quadratic in x1, 1 to check it).
  std::mt19937 rng(20230529);
  std::uniform_real_distribution<double> offset(-1.0, 1.0);
  std::vector<State> points;
  for (int k = 0; k < 7; ++k) {
    points.push_back(nominal.x[1] + State(offset(rng), offset(rng)));
  }
  std::array<std::vector<double>, 2> v1;
  for (const State& x1 : points) {
    const Control mean = sol.policy_mean(1, x1);
    for (int i = 0; i < 2; ++i) {
      const int j = 1 - i;
      auto cost = [&](const Control& u) {
        State x2;
        game.step(1, x1, u, &x2, nullptr);
        return game.running_cost(i, 1, x1, u, nullptr) + game.terminal_cost(i, x2, nullptr);
      };
      const BestResponse br = best_response(i, mean[j], sol.covariance[1](j, j), beta, cost);
      EXPECT_NEAR(br.mean, mean[i], kOracleTol) << "t=1 player " << i;
      EXPECT_NEAR(br.var, sol.covariance[1](i, i), kOracleTol) << "t=1 player " << i;
      EXPECT_NEAR(br.value, sol.value(i, 1, x1), kOracleTol) << "t=1 player " << i;
      v1[i].push_back(br.value);
    }
  }
  // Fit V^i_1(x) = w'[1, x0, x1, x0^2, x0 x1, x1^2] through the first 6 oracle values.
  auto features = [](const State& x) {
    Eigen::Matrix<double, 6, 1> f;
    f << 1.0, x[0], x[1], x[0] * x[0], x[0] * x[1], x[1] * x[1];
    return f;
  };
  Eigen::Matrix<double, 6, 6> F;
  for (int k = 0; k < 6; ++k) F.row(k) = features(points[k]).transpose();
  const Eigen::FullPivLU<Eigen::Matrix<double, 6, 6>> lu(F);
  std::array<Eigen::Matrix<double, 6, 1>, 2> w;
  for (int i = 0; i < 2; ++i) {
    w[i] = lu.solve(Eigen::Map<const Eigen::Matrix<double, 6, 1>>(v1[i].data()));
    EXPECT_NEAR(features(points[6]).dot(w[i]), v1[i][6], kOracleTol) << "V_1 is not quadratic";
  }

  // t = 0 with the fitted continuation.
  const State& x0 = nominal.x[0];
  const Control mean = sol.policy_mean(0, x0);
  for (int i = 0; i < 2; ++i) {
    const int j = 1 - i;
    auto cost = [&](const Control& u) {
      State x1;
      game.step(0, x0, u, &x1, nullptr);
      return game.running_cost(i, 0, x0, u, nullptr) + features(x1).dot(w[i]);
    };
    const BestResponse br = best_response(i, mean[j], sol.covariance[0](j, j), beta, cost);
    EXPECT_NEAR(br.mean, mean[i], kOracleTol) << "t=0 player " << i;
    EXPECT_NEAR(br.var, sol.covariance[0](i, i), kOracleTol) << "t=0 player " << i;
    EXPECT_NEAR(br.value, sol.c[i][0], kOracleTol) << "t=0 player " << i;
  }
}

INSTANTIATE_TEST_SUITE_P(Betas, LqGameOracle, ::testing::Values(0.5, 1.0, 3.0));

// Certainty equivalence: the MaxEnt terms change only the constants c, and the deterministic
// constant is the cost of the deterministic feedback NE.
TEST(LqGame, DeterministicSharesGainsAndValuesItsCostIsTheNashCost) {
  const QuadraticGame game = make_game(2);
  const Trajectory<D> nominal = off_equilibrium_nominal(game);
  const MaxEntLqGame<D> lq(&game, 1.0);
  LqGameSolution<D> maxent(2);
  LqGameSolution<D> det(2);
  ASSERT_EQ(lq.solve(nominal, &maxent), LqStatus::kOk);
  ASSERT_EQ(lq.solve(nominal, &det, /*deterministic=*/true), LqStatus::kOk);
  for (int t = 0; t < 2; ++t) {
    EXPECT_TRUE(maxent.P[t].isApprox(det.P[t], kExactTol));
    EXPECT_TRUE(maxent.alpha[t].isApprox(det.alpha[t], kExactTol));
    for (int i = 0; i < 2; ++i) {
      EXPECT_TRUE(maxent.Z[i][t].isApprox(det.Z[i][t], kExactTol));
      EXPECT_TRUE(maxent.zeta[i][t].isApprox(det.zeta[i][t], kExactTol));
    }
  }
  Trajectory<D> ne(2);
  ne.x[0] = nominal.x[0];
  for (int t = 0; t < 2; ++t) {
    ne.u[t] = det.policy_mean(t, ne.x[t]);
    game.step(t, ne.x[t], ne.u[t], &ne.x[t + 1], nullptr);
  }
  for (int i = 0; i < 2; ++i) {
    double J = game.terminal_cost(i, ne.x[2], nullptr);
    for (int t = 0; t < 2; ++t) J += game.running_cost(i, t, ne.x[t], ne.u[t], nullptr);
    EXPECT_NEAR(det.c[i][0], J, kExactTol) << "player " << i;
  }
}

TEST(LqGame, RejectsNonPositiveBetaNamingTheValue) {
  const QuadraticGame game = make_game(1);
  ExpectInvalidArgument([&] { MaxEntLqGame<D>(&game, -0.5); }, "-0.5");
  ExpectInvalidArgument([&] { MaxEntLqGame<D>(&game, 0.0); }, "got 0");
  ExpectInvalidArgument([&] { MaxEntLqGame<D>(&game, std::numeric_limits<double>::quiet_NaN()); },
                        "nan");
  ExpectInvalidArgument([&] { MaxEntLqGame<D>(nullptr, 1.0); }, "needs a game");
}

TEST(LqGame, MismatchedHorizonIsInvalidInput) {
  const QuadraticGame game = make_game(1);
  const MaxEntLqGame<D> lq(&game, 1.0);
  LqGameSolution<D> sol(1);
  EXPECT_EQ(lq.solve(Trajectory<D>(2), &sol), LqStatus::kInvalidInput);
  LqGameSolution<D> wrong(3);
  EXPECT_EQ(lq.solve(Trajectory<D>(1), &wrong), LqStatus::kInvalidInput);
}

TEST(LqGame, IndefiniteOwnHessianIsReported) {
  QuadraticGame game = make_game(1);
  game.running[1].R_diag[1] = -10.0;  // H^22 = -10 + B^2' Z^2 B^2 < 0
  const MaxEntLqGame<D> lq(&game, 1.0);
  LqGameSolution<D> sol(1);
  EXPECT_EQ(lq.solve(off_equilibrium_nominal(game), &sol), LqStatus::kIndefinite);
  EXPECT_LT(sol.H[0](1, 1), 0.0);
}

// The iterative LQ game solver on an LQ game: one full step reaches the feedback NE exactly.
TEST(IterativeLqGameSolver, LqGameConvergesInOneStepToTheFeedbackNash) {
  const QuadraticGame game = make_game(2);
  const Trajectory<D> nominal = off_equilibrium_nominal(game);
  IterativeLqGameSolver<D> solver(&game);
  const IterativeLqGameReport report = solver.solve(nominal.x[0], nominal.u);
  EXPECT_TRUE(report.converged);
  EXPECT_EQ(report.iterations, 1);
  EXPECT_EQ(report.status, LqStatus::kOk);
  EXPECT_LT(report.max_alpha, solver.options().tolerance);

  const MaxEntLqGame<D> lq(&game, 1.0);
  LqGameSolution<D> det(2);
  ASSERT_EQ(lq.solve(nominal, &det, /*deterministic=*/true), LqStatus::kOk);
  State x = nominal.x[0];
  for (int t = 0; t < 2; ++t) {
    const Control u = det.policy_mean(t, x);
    EXPECT_TRUE(solver.trajectory().u[t].isApprox(u, 1e-9)) << "t=" << t;
    game.step(t, x, u, &x, nullptr);
  }
}

TEST(IterativeLqGameSolver, RejectsBadOptionsAndInputs) {
  const QuadraticGame game = make_game(1);
  IterativeLqGameOptions bad;
  bad.step_shrink = 1.5;
  ExpectInvalidArgument([&] { IterativeLqGameSolver<D>(&game, bad); }, "1.5");
  bad = IterativeLqGameOptions();
  bad.tolerance = -1e-3;
  ExpectInvalidArgument([&] { IterativeLqGameSolver<D>(&game, bad); }, "-0.001");
  ExpectInvalidArgument([&] { IterativeLqGameSolver<D>(nullptr); }, "needs a game");

  IterativeLqGameSolver<D> solver(&game);
  const AlignedVector<Control> two(2, Control::Zero());
  EXPECT_EQ(solver.solve(State::Zero(), two).status, LqStatus::kInvalidInput);
  const AlignedVector<Control> nan(1, Control::Constant(std::numeric_limits<double>::quiet_NaN()));
  const IterativeLqGameReport r = solver.solve(State::Zero(), nan);
  EXPECT_EQ(r.status, LqStatus::kInvalidInput);
  EXPECT_FALSE(r.converged);
}

}  // namespace
}  // namespace mpog
