// The oracle for docs/math.md section 3: the MaxEnt LQ feedback game of lq_game.h against each
// player's exact MaxEnt best response computed by numerical quadrature from the definitions,
//   Q^i(u_i) = E_{u_j ~ pi_j}[cost^i(x, u_i, u_j)]          (Gauss-Hermite over u_j),
//   pi_i ∝ exp(-beta Q^i),  V^i = -(1/beta) ln ∫ exp(-beta Q^i) du_i   (dense trapezoid over u_i),
// on linear-quadratic games (where the LQ game is exact): one step, and two steps with the
// continuation value rebuilt from the oracle's own values at t = 1. Three players (the N-car
// games): one step against the oracle (a tensor-product Gauss-Hermite rule over the two other
// players), a decoupled third player leaving the two-player game unchanged, and determinism.
#include "common/lq_game.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <array>
#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "common/ilq_games.h"

namespace mpog {
namespace {

using D = GameDims<2, 1, 1>;   // two players, one state and one control each
using D3 = GameDims<3, 1, 1>;  // three players, one state and one control each
using D1 = GameDims<1, 1, 1>;  // one player (the decoupled third player on its own)
using State = D::State;
using Control = D::Control;
using State3 = D3::State;
using Control3 = D3::Control;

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
template <class G>
struct QuadCostT {
  typename G::StateMatrix Q = G::StateMatrix::Zero();
  typename G::State q = G::State::Zero();
  typename G::Control R_diag = G::Control::Zero();
  typename G::Control r = G::Control::Zero();

  double value(const typename G::State& x, const typename G::Control& u) const {
    return 0.5 * x.dot(Q * x) + q.dot(x) + 0.5 * u.dot(R_diag.asDiagonal() * u) + r.dot(u);
  }
  void expand(const typename G::State& x, const typename G::Control& u, CostExpansion<G>* e) const {
    e->set_zero();
    e->value = value(x, u);
    e->q = Q * x + q;
    e->Q = Q;
    e->r = R_diag.asDiagonal() * u + r;
    e->R = R_diag.asDiagonal();
  }
};

// A linear-quadratic game x_{t+1} = A x_t + B u_t + c with coupled costs.
template <class G>
class QuadraticGameT final : public Game<G> {
 public:
  using X = typename G::State;
  using U = typename G::Control;
  int T = 1;
  typename G::StateMatrix A = G::StateMatrix::Identity();
  typename G::InputMatrix B = G::InputMatrix::Identity();
  X c = X::Zero();
  std::array<QuadCostT<G>, G::N> running;
  std::array<QuadCostT<G>, G::N> terminal;

  int horizon() const override { return T; }
  void step(int, const X& x, const U& u, X* x_next, Linearization<G>* lin) const override {
    *x_next = A * x + B * u + c;
    if (lin != nullptr) {
      lin->A = A;
      lin->B = B;
    }
  }
  double running_cost(int player, int, const X& x, const U& u, CostExpansion<G>* e) const override {
    if (e != nullptr) running[player].expand(x, u, e);
    return running[player].value(x, u);
  }
  double terminal_cost(int player, const X& x, CostExpansion<G>* e) const override {
    if (e != nullptr) terminal[player].expand(x, U::Zero(), e);
    return terminal[player].value(x, U::Zero());
  }
};
using QuadraticGame = QuadraticGameT<D>;
using QuadraticGame3 = QuadraticGameT<D3>;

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

// Player i's exact MaxEnt best response to the other players' independent N(mean_j, var_j), for
// the stage cost `cost(u)` (running cost plus continuation value of the next state), by
// quadrature: a tensor-product Gauss-Hermite rule over the N - 1 other controls (6 nodes each:
// exact for the quadratic costs), a dense trapezoid over u_i.
template <class G>
BestResponse best_response(int i, const typename G::Control& mean, const typename G::Control& var,
                           double beta,
                           const std::function<double(const typename G::Control&)>& cost) {
  static_assert(G::NUA == 1, "the oracle integrates one control per player");
  static const Hermite gh = gauss_hermite(kHermiteNodes);
  // The tensor-product rule: node k enumerates the other players' node indices in base 6.
  int nodes = 1;
  for (int j = 0; j < G::N - 1; ++j) nodes *= kHermiteNodes;
  AlignedVector<typename G::Control> u_nodes(static_cast<size_t>(nodes), mean);
  std::vector<double> w_nodes(static_cast<size_t>(nodes), 1.0);
  for (int k = 0; k < nodes; ++k) {
    int rest = k;
    for (int j = 0; j < G::N; ++j) {
      if (j == i) continue;
      const int m = rest % kHermiteNodes;
      rest /= kHermiteNodes;
      u_nodes[k][j] = mean[j] + std::sqrt(2.0 * var[j]) * gh.nodes[m];
      w_nodes[k] *= gh.weights[m] / std::sqrt(kPi);
    }
  }
  auto q_of = [&](double ui) {
    double q = 0.0;
    for (int k = 0; k < nodes; ++k) {
      typename G::Control u = u_nodes[k];
      u[i] = ui;
      q += w_nodes[k] * cost(u);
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
    auto cost = [&](const Control& u) {
      State x1;
      game.step(0, x0, u, &x1, nullptr);
      return game.running_cost(i, 0, x0, u, nullptr) + game.terminal_cost(i, x1, nullptr);
    };
    const BestResponse br = best_response<D>(i, mean, sol.covariance[0].diagonal(), beta, cost);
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
      auto cost = [&](const Control& u) {
        State x2;
        game.step(1, x1, u, &x2, nullptr);
        return game.running_cost(i, 1, x1, u, nullptr) + game.terminal_cost(i, x2, nullptr);
      };
      const BestResponse br = best_response<D>(i, mean, sol.covariance[1].diagonal(), beta, cost);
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
    auto cost = [&](const Control& u) {
      State x1;
      game.step(0, x0, u, &x1, nullptr);
      return game.running_cost(i, 0, x0, u, nullptr) + features(x1).dot(w[i]);
    };
    const BestResponse br = best_response<D>(i, mean, sol.covariance[0].diagonal(), beta, cost);
    EXPECT_NEAR(br.mean, mean[i], kOracleTol) << "t=0 player " << i;
    EXPECT_NEAR(br.var, sol.covariance[0](i, i), kOracleTol) << "t=0 player " << i;
    EXPECT_NEAR(br.value, sol.c[i][0], kOracleTol) << "t=0 player " << i;
  }
}

INSTANTIATE_TEST_SUITE_P(Betas, LqGameOracle, ::testing::Values(0.5, 1.0, 3.0));

// ---- Three players (the N-car games) ----

// Dynamics coupling all three players (A, B full) with an offset, and costs in which each player's
// Q couples all three states and R weighs every control (diagonal: separable over players), with
// linear terms everywhere.
QuadraticGame3 make_game3(int T) {
  QuadraticGame3 g;
  g.T = T;
  g.A << 1.0, 0.2, -0.1, -0.15, 0.9, 0.25, 0.1, -0.2, 0.95;
  g.B << 1.0, 0.3, -0.2, 0.2, 0.8, 0.1, -0.25, 0.15, 0.9;
  g.c << 0.05, -0.02, 0.03;
  g.running[0].Q << 0.4, -0.1, 0.05, -0.1, 0.3, -0.08, 0.05, -0.08, 0.25;
  g.running[0].q << 0.1, -0.2, 0.15;
  g.running[0].R_diag << 1.0, 0.3, 0.2;
  g.running[0].r << 0.2, -0.1, 0.05;
  g.running[1].Q << 0.2, 0.05, -0.04, 0.05, 0.5, 0.1, -0.04, 0.1, 0.3;
  g.running[1].q << -0.3, 0.1, -0.05;
  g.running[1].R_diag << 0.2, 1.5, 0.25;
  g.running[1].r << 0.05, 0.3, -0.15;
  g.running[2].Q << 0.35, 0.02, 0.12, 0.02, 0.25, -0.06, 0.12, -0.06, 0.45;
  g.running[2].q << 0.07, 0.12, -0.25;
  g.running[2].R_diag << 0.15, 0.1, 1.2;
  g.running[2].r << -0.08, 0.04, 0.25;
  g.terminal[0].Q << 2.0, -1.0, 0.3, -1.0, 1.5, -0.2, 0.3, -0.2, 0.8;
  g.terminal[0].q << -0.5, 0.4, 0.1;
  g.terminal[1].Q << 1.0, 0.6, -0.3, 0.6, 2.5, 0.4, -0.3, 0.4, 1.2;
  g.terminal[1].q << 0.3, -0.8, 0.2;
  g.terminal[2].Q << 0.9, -0.2, 0.5, -0.2, 0.7, 0.1, 0.5, 0.1, 2.2;
  g.terminal[2].q << -0.2, 0.15, -0.6;
  return g;
}

Trajectory<D3> off_equilibrium_nominal3(const QuadraticGame3& game) {
  Trajectory<D3> nominal(game.T);
  nominal.x[0] << 0.5, -0.2, 0.3;
  for (int t = 0; t < game.T; ++t) nominal.u[t] << 0.3 - 0.4 * t, -0.7 + 0.5 * t, 0.4 - 0.3 * t;
  rollout(game, &nominal);
  return nominal;
}

// max |a - b| over the coefficients.
template <class A, class B>
double max_abs_diff(const Eigen::MatrixBase<A>& a, const Eigen::MatrixBase<B>& b) {
  return (a - b).cwiseAbs().maxCoeff();
}

class LqGameThreePlayerOracle : public ::testing::TestWithParam<double> {};

// One step: at the nominal x0 (checking alpha, the covariance and c) and at two states off it
// (checking P and the value's Z, zeta), each player's exact MaxEnt best response to the other two
// players' library policies equals the library's policy and value.
TEST_P(LqGameThreePlayerOracle, OneStepMatchesQuadratureBestResponses) {
  const double beta = GetParam();
  const QuadraticGame3 game = make_game3(1);
  const Trajectory<D3> nominal = off_equilibrium_nominal3(game);
  const MaxEntLqGame<D3> lq(&game, beta);
  LqGameSolution<D3> sol(1);
  ASSERT_EQ(lq.solve(nominal, &sol), LqStatus::kOk);
  ASSERT_GT(sol.alpha[0].cwiseAbs().maxCoeff(), 0.1) << "the nominal must not be the NE";
  ASSERT_GT(sol.P[0].cwiseAbs().minCoeff(), 1e-3) << "every gain must couple every state";

  const State3& x0 = nominal.x[0];
  const std::array<State3, 3> points = {x0, x0 + State3(0.6, -0.4, 0.3),
                                        x0 + State3(-0.5, 0.2, 0.7)};
  for (size_t p = 0; p < points.size(); ++p) {
    const State3& x = points[p];
    const Control3 mean = sol.policy_mean(0, x);
    for (int i = 0; i < 3; ++i) {
      auto cost = [&](const Control3& u) {
        State3 x1;
        game.step(0, x, u, &x1, nullptr);
        return game.running_cost(i, 0, x, u, nullptr) + game.terminal_cost(i, x1, nullptr);
      };
      const BestResponse br = best_response<D3>(i, mean, sol.covariance[0].diagonal(), beta, cost);
      EXPECT_NEAR(br.mean, mean[i], kOracleTol) << "point " << p << " player " << i;
      EXPECT_NEAR(br.var, sol.covariance[0](i, i), kOracleTol) << "point " << p << " player " << i;
      EXPECT_NEAR(br.value, sol.value(i, 0, x), kOracleTol) << "point " << p << " player " << i;
      if (p == 0) {
        EXPECT_NEAR(br.value, sol.c[i][0], kOracleTol) << "player " << i;
      }
    }
  }
  // Covariance is diagonal and equals (beta H^ii)^-1.
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      if (j != i) {
        EXPECT_EQ(sol.covariance[0](i, j), 0.0) << i << "," << j;
      }
    }
    EXPECT_NEAR(sol.covariance[0](i, i) * beta * sol.H[0](i, i), 1.0, kExactTol) << "player " << i;
  }
}

INSTANTIATE_TEST_SUITE_P(Betas, LqGameThreePlayerOracle, ::testing::Values(0.5, 1.0, 3.0));

// A third player decoupled from the first two: its state and control enter neither their dynamics
// nor their costs, and theirs enter neither its dynamics nor its cost. The 3-player solution then
// equals the 2-player game of players 0, 1 (make_game) and the 1-player game of player 2.
//
// Exactness of the constants: player i's MaxEnt constant carries 1/2 tr(H^ij Sigma^j) for every
// other player j, with H^i2 = R^i2 + B^2' Z^i B^2. B^2 = (0, 0, b) and Z^i has no row/column on
// state 2 (the decoupled dynamics keep it so from the terminal Q^i backwards), so B^2' Z^i B^2 = 0,
// and players 0, 1 put no weight on u^2 (R^i2 = 0, and no linear term r^i2), so H^i2 = 0 and the
// 3-player constant has no term the 2-player game lacks. With R^i2 > 0 the restriction of Z^i and
// zeta^i to states 0, 1 would still agree, but Z^i, zeta^i would gain state-2 parts
// (P^2' R^i2 P^2, P^2' R^i2 alpha^2) and the constant c^i the cost of player 2's mean control and
// 1/2 H^i2 Sigma^2 (the expected cost of its noise). Symmetrically player 2's cost has R^2j = 0 and
// no weight on states 0, 1.
TEST(LqGameThreePlayer, DecoupledThirdPlayerLeavesTheTwoPlayerGameUnchanged) {
  constexpr int T = 3;
  const QuadraticGame g2 = make_game(T);
  QuadraticGameT<D1> g1;
  g1.T = T;
  g1.A << 0.95;
  g1.B << 0.7;
  g1.c << 0.03;
  g1.running[0].Q << 0.6;
  g1.running[0].q << -0.2;
  g1.running[0].R_diag << 1.1;
  g1.running[0].r << 0.15;
  g1.terminal[0].Q << 1.8;
  g1.terminal[0].q << 0.4;

  QuadraticGame3 g3;  // block-diagonal embedding of g2 (players 0, 1) and g1 (player 2)
  g3.T = T;
  g3.A.setZero();
  g3.B.setZero();
  g3.A.topLeftCorner<2, 2>() = g2.A;
  g3.B.topLeftCorner<2, 2>() = g2.B;
  g3.c.head<2>() = g2.c;
  g3.A(2, 2) = g1.A(0, 0);
  g3.B(2, 2) = g1.B(0, 0);
  g3.c[2] = g1.c[0];
  for (int i = 0; i < 2; ++i) {
    for (auto [c3, c2] :
         {std::pair{&g3.running[i], &g2.running[i]}, std::pair{&g3.terminal[i], &g2.terminal[i]}}) {
      c3->Q.topLeftCorner<2, 2>() = c2->Q;
      c3->q.head<2>() = c2->q;
      c3->R_diag.head<2>() = c2->R_diag;  // R_diag[2] = 0: no weight on u^2 (see above)
      c3->r.head<2>() = c2->r;
    }
  }
  for (auto [c3, c1] :
       {std::pair{&g3.running[2], &g1.running[0]}, std::pair{&g3.terminal[2], &g1.terminal[0]}}) {
    c3->Q(2, 2) = c1->Q(0, 0);
    c3->q[2] = c1->q[0];
    c3->R_diag[2] = c1->R_diag[0];
    c3->r[2] = c1->r[0];
  }

  // An off-equilibrium nominal of the 3-player game; its restrictions are the subgames' nominals.
  Trajectory<D3> n3(T);
  n3.x[0] << 0.5, -0.2, 0.3;
  for (int t = 0; t < T; ++t) n3.u[t] << 0.3 - 0.4 * t, -0.7 + 0.5 * t, 0.4 - 0.3 * t;
  rollout(g3, &n3);
  Trajectory<D> n2(T);
  Trajectory<D1> n1(T);
  for (int t = 0; t <= T; ++t) {
    n2.x[t] = n3.x[t].head<2>();
    n1.x[t] = n3.x[t].tail<1>();
  }
  for (int t = 0; t < T; ++t) {
    n2.u[t] = n3.u[t].head<2>();
    n1.u[t] = n3.u[t].tail<1>();
  }

  const double beta = 1.0;
  LqGameSolution<D3> s3(T);
  LqGameSolution<D> s2(T);
  LqGameSolution<D1> s1(T);
  ASSERT_EQ(MaxEntLqGame<D3>(&g3, beta).solve(n3, &s3), LqStatus::kOk);
  ASSERT_EQ(MaxEntLqGame<D>(&g2, beta).solve(n2, &s2), LqStatus::kOk);
  ASSERT_EQ(MaxEntLqGame<D1>(&g1, beta).solve(n1, &s1), LqStatus::kOk);
  ASSERT_GT(s3.alpha[0].cwiseAbs().maxCoeff(), 0.1) << "the nominal must not be the NE";

  for (int t = 0; t < T; ++t) {
    SCOPED_TRACE("t=" + std::to_string(t));
    EXPECT_LE((max_abs_diff(s3.P[t].topLeftCorner<2, 2>(), s2.P[t])), kExactTol);
    EXPECT_LE((s3.P[t].topRightCorner<2, 1>().cwiseAbs().maxCoeff()), kExactTol);
    EXPECT_LE((s3.P[t].bottomLeftCorner<1, 2>().cwiseAbs().maxCoeff()), kExactTol);
    EXPECT_NEAR(s3.P[t](2, 2), s1.P[t](0, 0), kExactTol);
    EXPECT_LE(max_abs_diff(s3.alpha[t].head<2>(), s2.alpha[t]), kExactTol);
    EXPECT_NEAR(s3.alpha[t][2], s1.alpha[t][0], kExactTol);
    EXPECT_LE((max_abs_diff(s3.covariance[t].topLeftCorner<2, 2>(), s2.covariance[t])), kExactTol);
    EXPECT_NEAR(s3.covariance[t](2, 2), s1.covariance[t](0, 0), kExactTol);
    EXPECT_LE((s3.covariance[t].topRightCorner<2, 1>().cwiseAbs().maxCoeff()), kExactTol);
    EXPECT_LE((s3.covariance[t].bottomLeftCorner<1, 2>().cwiseAbs().maxCoeff()), kExactTol);
  }
  for (int t = 0; t <= T; ++t) {
    SCOPED_TRACE("t=" + std::to_string(t));
    for (int i = 0; i < 2; ++i) {
      EXPECT_LE((max_abs_diff(s3.Z[i][t].topLeftCorner<2, 2>(), s2.Z[i][t])), kExactTol) << i;
      EXPECT_LE(s3.Z[i][t].col(2).cwiseAbs().maxCoeff(), kExactTol) << "player " << i;
      EXPECT_LE(s3.Z[i][t].row(2).cwiseAbs().maxCoeff(), kExactTol) << "player " << i;
      EXPECT_LE(max_abs_diff(s3.zeta[i][t].head<2>(), s2.zeta[i][t]), kExactTol) << i;
      EXPECT_NEAR(s3.zeta[i][t][2], 0.0, kExactTol) << "player " << i;
      EXPECT_NEAR(s3.c[i][t], s2.c[i][t], kExactTol) << "player " << i;
    }
    EXPECT_NEAR(s3.Z[2][t](2, 2), s1.Z[0][t](0, 0), kExactTol);
    EXPECT_NEAR(s3.zeta[2][t][2], s1.zeta[0][t][0], kExactTol);
    EXPECT_NEAR(s3.c[2][t], s1.c[0][t], kExactTol);
  }
}

// Bitwise equality of fixed-size Eigen objects (and of the doubles of the constants).
template <class M>
bool bitwise_equal(const M& a, const M& b) {
  return std::memcmp(a.data(), b.data(), sizeof(double) * static_cast<size_t>(a.size())) == 0;
}

// Two solves of the same 3-player game (into fresh solutions, and again into a used one) give
// bitwise identical outputs.
TEST(LqGameThreePlayer, SolveIsBitwiseDeterministic) {
  constexpr int T = 3;
  const QuadraticGame3 game = make_game3(T);
  const Trajectory<D3> nominal = off_equilibrium_nominal3(game);
  const MaxEntLqGame<D3> lq(&game, 1.0);
  LqGameSolution<D3> a(T);
  LqGameSolution<D3> b(T);
  ASSERT_EQ(lq.solve(nominal, &a), LqStatus::kOk);
  ASSERT_EQ(lq.solve(nominal, &b), LqStatus::kOk);
  LqGameSolution<D3> again = b;
  ASSERT_EQ(lq.solve(nominal, &again), LqStatus::kOk);
  for (const LqGameSolution<D3>* s : {&b, &again}) {
    EXPECT_EQ(std::memcmp(&a.beta, &s->beta, sizeof(double)), 0);
    for (int t = 0; t < T; ++t) {
      SCOPED_TRACE("t=" + std::to_string(t));
      EXPECT_TRUE(bitwise_equal(a.nominal.u[t], s->nominal.u[t]));
      EXPECT_TRUE(bitwise_equal(a.lin[t].A, s->lin[t].A));
      EXPECT_TRUE(bitwise_equal(a.lin[t].B, s->lin[t].B));
      EXPECT_TRUE(bitwise_equal(a.P[t], s->P[t]));
      EXPECT_TRUE(bitwise_equal(a.alpha[t], s->alpha[t]));
      EXPECT_TRUE(bitwise_equal(a.H[t], s->H[t]));
      EXPECT_TRUE(bitwise_equal(a.covariance[t], s->covariance[t]));
    }
    for (int i = 0; i < 3; ++i) {
      for (int t = 0; t <= T; ++t) {
        SCOPED_TRACE("player " + std::to_string(i) + " t=" + std::to_string(t));
        EXPECT_TRUE(bitwise_equal(a.nominal.x[t], s->nominal.x[t]));
        EXPECT_TRUE(bitwise_equal(a.Z[i][t], s->Z[i][t]));
        EXPECT_TRUE(bitwise_equal(a.zeta[i][t], s->zeta[i][t]));
        EXPECT_EQ(std::memcmp(&a.c[i][t], &s->c[i][t], sizeof(double)), 0);
        const CostExpansion<D3>& ea = a.cost[i][t];
        const CostExpansion<D3>& es = s->cost[i][t];
        EXPECT_EQ(std::memcmp(&ea.value, &es.value, sizeof(double)), 0);
        EXPECT_TRUE(bitwise_equal(ea.q, es.q) && bitwise_equal(ea.Q, es.Q) &&
                    bitwise_equal(ea.r, es.r) && bitwise_equal(ea.R, es.R));
      }
    }
  }
}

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
