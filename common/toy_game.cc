#include "common/toy_game.h"

#include <algorithm>
#include <cmath>

#include "common/check.h"
#include "common/qmdp.h"

namespace mpog {

template struct LqGameSolution<ToyDims>;
template class MaxEntLqGame<ToyDims>;
template class IterativeLqGameSolver<ToyDims>;
template EgoPolicy<ToyDims> qmdp_policy<ToyDims>(const LqGameSolution<ToyDims>* const*,
                                                 const double*, const int*, int, const ToyState&,
                                                 int, double);
template double value_sum<ToyDims>(const LqGameSolution<ToyDims>&, int, const ToyState&);

double softmin(double a, double b, double* weight_a) {
  // -ln(e^-a + e^-b) = min(a, b) - ln(1 + e^-|a - b|); the smaller argument has weight 1/(1 + e).
  const double e = std::exp(-std::fabs(a - b));
  if (weight_a != nullptr) *weight_a = a <= b ? 1.0 / (1.0 + e) : e / (1.0 + e);
  return std::fmin(a, b) - std::log1p(e);
}

ToyGame::ToyGame(double eps) : eps_(eps) {
  MPOG_THROW_UNLESS(std::isfinite(eps), "toy game: eps must be finite, got " << eps);
}

double ToyGame::phi2(double x, double* d1, double* d2) const {
  const double a = 1.5 * (x - 1.0) * (x - 1.0);
  const double b = 1.5 * (x + 1.0) * (x + 1.0) + eps_;
  const double da = 3.0 * (x - 1.0);
  const double db = 3.0 * (x + 1.0);
  double wa = 0.0;
  const double value = softmin(a, b, &wa);
  const double wb = 1.0 - wa;
  // (softmin)' = w_a a' + w_b b';  (softmin)'' = w_a a'' + w_b b'' - w_a w_b (a' - b')^2.
  if (d1 != nullptr) *d1 = wa * da + wb * db;
  if (d2 != nullptr) *d2 = 3.0 - wa * wb * (da - db) * (da - db);
  return value;
}

double ToyGame::j1(double u1, double u2) const {
  return 0.5 * u1 * u1 + 1.5 * (u1 - u2) * (u1 - u2);
}

double ToyGame::j2(double u2) const {
  return 0.5 * u2 * u2 + phi2(u2);
}

void ToyGame::step(int /*t*/, const ToyState& x, const ToyControl& u, ToyState* x_next,
                   Linearization<ToyDims>* lin) const {
  *x_next = x + u;
  if (lin != nullptr) {
    lin->A.setIdentity();
    lin->B.setIdentity();
  }
}

double ToyGame::running_cost(int player, int /*t*/, const ToyState& /*x*/, const ToyControl& u,
                             CostExpansion<ToyDims>* expansion) const {
  MPOG_DEMAND(player == 0 || player == 1);
  const double value = 0.5 * u[player] * u[player];
  if (expansion != nullptr) {
    expansion->set_zero();
    expansion->value = value;
    expansion->r[player] = u[player];
    expansion->R(player, player) = 1.0;
  }
  return value;
}

double ToyGame::terminal_cost(int player, const ToyState& x,
                              CostExpansion<ToyDims>* expansion) const {
  MPOG_DEMAND(player == 0 || player == 1);
  if (expansion != nullptr) expansion->set_zero();
  if (player == 0) {
    const double d = x[0] - x[1];
    const double value = 1.5 * d * d;
    if (expansion != nullptr) {
      expansion->value = value;
      expansion->q << 3.0 * d, -3.0 * d;
      expansion->Q << 3.0, -3.0, -3.0, 3.0;
    }
    return value;
  }
  double d1 = 0.0;
  double d2 = 0.0;
  const double value = phi2(x[1], &d1, &d2);
  if (expansion != nullptr) {
    expansion->value = value;
    expansion->q[1] = d1;
    expansion->Q(1, 1) = d2;
  }
  return value;
}

GridDensity1d toy_exact_pi2_grid(const ToyGame& game, double beta, double* log_partition) {
  MPOG_THROW_UNLESS(std::isfinite(beta) && beta > 0, "beta must be > 0, got " << beta);
  // beta J^2 >= 2 beta (|u| - 3/4)^2 - const far out: the range leaves e^-100 of the mass out
  // (the wells sit at |u| < 1 + |eps|/6). The step resolves both the policy's width
  // (>= 1/(2 sqrt(beta))) and the softmin's transition (width ~1/6 in u).
  const double center = 0.75 + std::fabs(game.eps()) / 6.0;
  const double half_width = center + 1.0 + std::sqrt(100.0 / beta);
  const double h = std::min(0.005, 0.025 / std::sqrt(beta));
  const int n = static_cast<int>(std::ceil(2.0 * half_width / h));
  GridDensity1d out;
  out.u0 = -half_width;
  out.h = 2.0 * half_width / n;
  out.prob.resize(n + 1);
  double j_min = INFINITY;
  for (int k = 0; k <= n; ++k) j_min = std::fmin(j_min, game.j2(out.u(k)));
  // Trapezoid (the end weights are negligible): spectrally accurate for this smooth integrand.
  double z = 0.0;
  for (int k = 0; k <= n; ++k) {
    out.prob[k] = std::exp(-beta * (game.j2(out.u(k)) - j_min));
    z += out.prob[k];
  }
  for (double& p : out.prob) p /= z;
  if (log_partition != nullptr) *log_partition = std::log(z * out.h) - beta * j_min;
  return out;
}

Gaussian1d toy_exact_pi2(const ToyGame& game, double beta, double* log_partition) {
  return grid_moments(toy_exact_pi2_grid(game, beta, log_partition));
}

Gaussian1d toy_mixture_pi2(double eps, double beta) {
  MPOG_THROW_UNLESS(std::isfinite(beta) && beta > 0, "beta must be > 0, got " << beta);
  // exp(-beta(1/2 u^2 + 3/2 (u -+ 1)^2)) = exp(-beta (2 (u -+ 3/4)^2 + 3/8)): two N(+-3/4, 1/(4
  // beta)) with weights 1 : e^{-beta eps}.
  const double th = std::tanh(0.5 * beta * eps);
  const double var = 0.25 / beta + 0.5625 * (1.0 - th * th);
  return {0.75 * th, std::sqrt(var)};
}

double toy_exact_pi2_density(const ToyGame& game, const ToyResult& result, double u) {
  return std::exp(-result.beta * game.j2(u) - result.exact_pi2_log_partition);
}

ToyResult study_toy(double eps, double beta) {
  MPOG_THROW_UNLESS(std::isfinite(beta) && beta > 0, "beta must be > 0, got " << beta);
  const ToyGame game(eps);  // validates eps
  ToyResult result;
  result.eps = eps;
  result.beta = beta;
  const ToyState x0 = ToyState::Zero();

  // The local NE of each mode, then the MaxEnt LQ game around it.
  IterativeLqGameSolver<ToyDims> ne_solver(&game);
  const MaxEntLqGame<ToyDims> lq(&game, beta);
  std::array<LqGameSolution<ToyDims>, 2> solutions{LqGameSolution<ToyDims>(1),
                                                   LqGameSolution<ToyDims>(1)};
  for (int z = 0; z < 2; ++z) {
    ToyMode& mode = result.modes[z];
    const AlignedVector<ToyControl> start{ToyControl(0.0, z == 0 ? 1.0 : -1.0)};
    mode.ne_report = ne_solver.solve(x0, start);
    const Trajectory<ToyDims> ne = ne_solver.trajectory();
    mode.u1 = ne.u[0][0];
    mode.u2 = ne.u[0][1];
    LqGameSolution<ToyDims>& sol = solutions[z];
    mode.lq_status = lq.solve(ne, &sol);
    const ToyControl mean = sol.policy_mean(0, x0);
    mode.pi1 = {mean[0], std::sqrt(sol.covariance[0](0, 0))};
    mode.pi2 = {mean[1], std::sqrt(sol.covariance[0](1, 1))};
    mode.V1 = sol.c[0][0];
    mode.V2 = sol.c[1][0];
  }

  // The exact MaxEnt NE: J^2 does not depend on u1, so pi2 ∝ exp(-beta J^2); then
  // Q^1(u1) = E[J^1] = 2 u1^2 - 3 u1 E[u2] + const, so pi1 = N(3/4 E[u2], 1/(4 beta)).
  const double std1 = 0.5 / std::sqrt(beta);
  result.exact_pi2 = toy_exact_pi2(game, beta, &result.exact_pi2_log_partition);
  result.exact_pi1 = {0.75 * result.exact_pi2.mean, std1};
  result.mixture_pi2 = toy_mixture_pi2(eps, beta);
  result.mixture_pi1 = {0.75 * result.mixture_pi2.mean, std1};

  // MPOGames: the prior over the two modes and P1's QMDP policy at x_0.
  const double value_sums[2] = {value_sum(solutions[0], 0, x0), value_sum(solutions[1], 0, x0)};
  prior_from_values(value_sums, 2, beta, result.b0.data());
  const LqGameSolution<ToyDims>* modes[2] = {&solutions[0], &solutions[1]};
  const int tau[2] = {0, 0};
  const EgoPolicy<ToyDims> ego =
      qmdp_policy<ToyDims>(modes, result.b0.data(), tau, 2, x0, /*ego=*/0, beta);
  result.mpogames_ok = ego.ok;
  result.mpogames_pi1 = {ego.mean[0], std::sqrt(ego.covariance(0, 0))};
  return result;
}

ToyApproxRow toy_approximation(double eps, double beta) {
  const ToyResult r = study_toy(eps, beta);  // validates eps and beta
  ToyApproxRow row;
  row.eps = eps;
  row.beta = beta;
  row.b0 = r.b0;
  row.ok = r.mpogames_ok;
  for (const ToyMode& m : r.modes) {
    row.ok = row.ok && m.ne_report.converged && m.lq_status == LqStatus::kOk;
  }
  if (!row.ok) return row;
  const ToyGame game(eps);
  const GridDensity1d pi2 = toy_exact_pi2_grid(game, beta);
  for (int z = 0; z < 2; ++z) {
    row.lq_pi1[z] = approx_error(r.exact_pi1, r.modes[z].pi1);
    row.lq_pi2[z] = approx_error(pi2, r.modes[z].pi2);
  }
  row.mpogames_pi1 = approx_error(r.exact_pi1, r.mpogames_pi1);
  const Gaussian1d modes_pi2[2] = {r.modes[0].pi2, r.modes[1].pi2};
  row.mpogames_pi2 = approx_error(pi2, modes_pi2, r.b0.data(), 2);
  return row;
}

}  // namespace mpog
