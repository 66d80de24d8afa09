#include "common/merge1d.h"

#include <cmath>
#include <type_traits>

#include "common/check.h"
#include "common/qmdp.h"
#include "common/toy_game.h"

namespace mpog {

// The solvers for these dims are compiled once, in toy_game.cc (Merge1dDims is ToyDims).
static_assert(std::is_same_v<Merge1dDims, ToyDims>);

Merge1dGame::Merge1dGame(const Merge1dParams& p) : params_(p) {
  MPOG_THROW_UNLESS(p.horizon >= 1, "merge1d: horizon must be >= 1, got " << p.horizon);
  MPOG_THROW_UNLESS(std::isfinite(p.dt) && p.dt > 0, "merge1d: dt must be > 0, got " << p.dt);
  MPOG_THROW_UNLESS(std::isfinite(p.v_ref), "merge1d: v_ref must be finite, got " << p.v_ref);
  MPOG_THROW_UNLESS(std::isfinite(p.r) && p.r > 0, "merge1d: r must be > 0, got " << p.r);
  MPOG_THROW_UNLESS(std::isfinite(p.w) && p.w >= 0, "merge1d: w must be >= 0, got " << p.w);
  MPOG_THROW_UNLESS(std::isfinite(p.sigma) && p.sigma > 0,
                    "merge1d: sigma must be > 0, got " << p.sigma);
  MPOG_THROW_UNLESS(!std::isnan(p.zone) && p.zone > 0, "merge1d: zone must be > 0, got " << p.zone);
  MPOG_THROW_UNLESS(std::isfinite(p.k) && p.k >= 0, "merge1d: k must be >= 0, got " << p.k);
  MPOG_THROW_UNLESS(std::isfinite(p.g), "merge1d: g must be finite, got " << p.g);
  MPOG_THROW_UNLESS(std::isfinite(p.start[0]) && std::isfinite(p.start[1]),
                    "merge1d: the start must be finite, got " << p.start[0] << ", " << p.start[1]);
}

double Merge1dGame::state_cost(int player, const Merge1dDims::State& x, Merge1dDims::State* grad,
                               Merge1dDims::StateMatrix* hess) const {
  MPOG_DEMAND(player == 0 || player == 1);
  const Merge1dParams& p = params_;
  const double d = x[0] - x[1];
  const double s = 0.5 * (x[0] + x[1]);
  const double is2 = 1.0 / (p.sigma * p.sigma);
  const double il2 = std::isinf(p.zone) ? 0.0 : 1.0 / (p.zone * p.zone);
  const double phi = p.w * std::exp(-0.5 * d * d * is2 - 0.5 * s * s * il2);
  // In (d, s): phi_d = -phi d/sigma^2, phi_s = -phi s/l^2, and the Hessian.
  const double phi_d = -phi * d * is2;
  const double phi_s = -phi * s * il2;
  const double phi_dd = phi * (d * d * is2 * is2 - is2);
  const double phi_ss = phi * (s * s * il2 * il2 - il2);
  const double phi_ds = phi * d * s * is2 * il2;
  // The coupling 1/2 k (sgn d - g)^2, sgn = +1 for player 0, -1 for player 1.
  const double sgn = player == 0 ? 1.0 : -1.0;
  const double e = sgn * d - p.g;
  const double value = phi + 0.5 * p.k * e * e;
  const double c_d = phi_d + p.k * e * sgn;
  const double c_dd = phi_dd + p.k;
  // d = p1 - p2, s = (p1 + p2)/2: J = [[1, -1], [1/2, 1/2]] maps (p1, p2) to (d, s).
  if (grad != nullptr) {
    (*grad)[0] = c_d + 0.5 * phi_s;
    (*grad)[1] = -c_d + 0.5 * phi_s;
  }
  if (hess != nullptr) {
    // J' [[c_dd, phi_ds], [phi_ds, phi_ss]] J.
    const double a = c_dd;
    const double b = phi_ds;
    const double c = phi_ss;
    (*hess)(0, 0) = a + b + 0.25 * c;
    (*hess)(1, 1) = a - b + 0.25 * c;
    (*hess)(0, 1) = -a + 0.25 * c;
    (*hess)(1, 0) = (*hess)(0, 1);
  }
  return value;
}

void Merge1dGame::step(int /*t*/, const Merge1dDims::State& x, const Merge1dDims::Control& u,
                       Merge1dDims::State* x_next, Linearization<Merge1dDims>* lin) const {
  *x_next = x + params_.dt * u;
  if (lin != nullptr) {
    lin->A.setIdentity();
    lin->B = params_.dt * Merge1dDims::InputMatrix::Identity();
  }
}

double Merge1dGame::running_cost(int player, int t, const Merge1dDims::State& x,
                                 const Merge1dDims::Control& u,
                                 CostExpansion<Merge1dDims>* expansion) const {
  MPOG_DEMAND(player == 0 || player == 1);
  const double du = u[player] - params_.v_ref;
  double value = 0.5 * params_.r * du * du;
  if (expansion != nullptr) {
    expansion->set_zero();
    expansion->r[player] = params_.r * du;
    expansion->R(player, player) = params_.r;
  }
  if (t >= 1) {
    Merge1dDims::State grad;
    Merge1dDims::StateMatrix hess;
    value += state_cost(player, x, expansion ? &grad : nullptr, expansion ? &hess : nullptr);
    if (expansion != nullptr) {
      expansion->q = grad;
      expansion->Q = hess;
    }
  }
  if (expansion != nullptr) expansion->value = value;
  return value;
}

double Merge1dGame::terminal_cost(int player, const Merge1dDims::State& x,
                                  CostExpansion<Merge1dDims>* expansion) const {
  if (expansion == nullptr) return state_cost(player, x, nullptr, nullptr);
  expansion->set_zero();
  expansion->value = state_cost(player, x, &expansion->q, &expansion->Q);
  return expansion->value;
}

Merge1dStudy study_merge1d(const Merge1dParams& params, double beta, const Merge1dGrid& grid) {
  MPOG_THROW_UNLESS(std::isfinite(beta) && beta > 0, "beta must be > 0, got " << beta);
  MPOG_THROW_UNLESS(grid.points >= 2, "the grid needs >= 2 points per player, got " << grid.points);
  MPOG_THROW_UNLESS(std::isfinite(grid.half_width) && grid.half_width >= 0,
                    "the grid's half width must be >= 0 (0: automatic), got " << grid.half_width);
  const Merge1dGame game(params);
  const int T = params.horizon;
  Merge1dStudy out;
  out.params = params;
  out.beta = beta;
  const Merge1dDims::State x0(params.start[0], params.start[1]);

  // The local NE and the MaxEnt LQ game at each.
  IterativeLqGameSolver<Merge1dDims> ne_solver(&game);
  const MaxEntLqGame<Merge1dDims> lq(&game, beta);
  std::array<LqGameSolution<Merge1dDims>, 2> solutions{LqGameSolution<Merge1dDims>(T),
                                                       LqGameSolution<Merge1dDims>(T)};
  for (int z = 0; z < 2; ++z) {
    Merge1dMode& mode = out.modes[z];
    const double a = z == 0 ? 0.5 : -0.5;
    const AlignedVector<Merge1dDims::Control> start(
        T, Merge1dDims::Control(params.v_ref + a, params.v_ref - a));
    mode.ne_report = ne_solver.solve(x0, start);
    const Trajectory<Merge1dDims> ne = ne_solver.trajectory();
    mode.lead = ne.x[T][0] - ne.x[T][1];
    LqGameSolution<Merge1dDims>& sol = solutions[z];
    mode.lq_status = lq.solve(ne, &sol);
    mode.valid = mode.ne_report.converged && mode.lq_status == LqStatus::kOk &&
                 (z == 0 ? mode.lead > 0 : mode.lead < 0);
    if (mode.lq_status != LqStatus::kOk) continue;
    const Merge1dDims::Control mean = sol.policy_mean(0, x0);
    for (int i = 0; i < 2; ++i) {
      mode.pi[i] = {mean[i], std::sqrt(sol.covariance[0](i, i))};
      mode.V[i] = sol.c[i][0];
    }
  }

  // MPOGames over the valid modes: the prior and car 1's QMDP policy.
  const LqGameSolution<Merge1dDims>* valid[2] = {nullptr, nullptr};
  int index[2] = {0, 0};
  double sums[2] = {0.0, 0.0};
  int count = 0;
  for (int z = 0; z < 2; ++z) {
    if (!out.modes[z].valid) continue;
    valid[count] = &solutions[z];
    index[count] = z;
    sums[count] = value_sum(solutions[z], 0, x0);
    ++count;
  }
  if (count > 0) {
    double prior[2] = {0.0, 0.0};
    prior_from_values(sums, count, beta, prior);
    for (int c = 0; c < count; ++c) out.b0[index[c]] = prior[c];
    const int tau[2] = {0, 0};
    const EgoPolicy<Merge1dDims> ego =
        qmdp_policy<Merge1dDims>(valid, prior, tau, count, x0, /*ego=*/0, beta);
    out.mpogames_ok = ego.ok;
    out.mpogames_pi1 = {ego.mean[0], std::sqrt(ego.covariance(0, 0))};
  }

  // The exact MaxEnt NE, one solve per branch.
  SoftBellmanOptions options;
  options.beta = beta;
  options.dt = params.dt;
  options.u_center = {params.v_ref, params.v_ref};
  options.u_half_width =
      grid.half_width > 0 ? grid.half_width : 1.5 + 6.0 / std::sqrt(beta * params.r);
  options.points = grid.points;
  const bool symmetric_start = params.start[0] == params.start[1];
  const StageStart starts[3] = {symmetric_start ? StageStart::kSymmetric : StageStart::kUniform,
                                StageStart::kFirstAhead, StageStart::kSecondAhead};
  for (int b = 0; b < 3; ++b) {
    options.start = starts[b];
    SoftBellmanGrid exact(&game, options);
    Merge1dExact& e = out.exact[b];
    e.start = starts[b];
    e.report = exact.solve(x0);
    out.grid_step = exact.grid_step();
    for (int i = 0; i < 2; ++i) {
      e.pi[i] = exact.policy(i, 0, 0, 0);
      e.moments[i] = grid_moments(e.pi[i]);
      e.V[i] = exact.value(i, 0, 0, 0);
    }
  }
  double spread = 0.0;
  for (int b = 1; b < 3; ++b) {
    for (int i = 0; i < 2; ++i) {
      for (size_t k = 0; k < out.exact[0].pi[i].prob.size(); ++k) {
        spread =
            std::fmax(spread, std::fabs(out.exact[b].pi[i].prob[k] - out.exact[0].pi[i].prob[k]));
      }
    }
  }
  out.exact_unique = spread <= Merge1dStudy::kSameBranch;

  for (int z = 0; z < 2; ++z) {
    const Merge1dMode& mode = out.modes[z];
    if (!mode.valid) continue;
    for (int i = 0; i < 2; ++i) {
      out.lq_vs_uniform[z][i] = approx_error(out.exact[0].pi[i], mode.pi[i]);
      out.lq_vs_branch[z][i] = approx_error(out.exact[z + 1].pi[i], mode.pi[i]);
    }
  }
  if (out.mpogames_ok) {
    out.mpogames_vs_uniform[0] = approx_error(out.exact[0].pi[0], out.mpogames_pi1);
    Gaussian1d other[2];
    double weights[2];
    for (int c = 0; c < count; ++c) {
      other[c] = out.modes[index[c]].pi[1];
      weights[c] = out.b0[index[c]];
    }
    out.mpogames_vs_uniform[1] = approx_error(out.exact[0].pi[1], other, weights, count);
  }
  return out;
}

}  // namespace mpog
