#include "common/soft_bellman.h"

#include <algorithm>
#include <cmath>

#include "common/check.h"

namespace mpog {
namespace {

constexpr double kMinDamping = 1e-4;

// p = softmax(-beta q) over n entries; returns ln sum_k exp(-beta q_k) (for V = -(1/beta) ln Z).
double softmax_neg(const double* q, int n, double beta, double* p) {
  double qmin = INFINITY;
  for (int k = 0; k < n; ++k) qmin = std::fmin(qmin, q[k]);
  double total = 0.0;
  for (int k = 0; k < n; ++k) {
    p[k] = std::exp(-beta * (q[k] - qmin));
    total += p[k];
  }
  for (int k = 0; k < n; ++k) p[k] /= total;
  return std::log(total) - beta * qmin;
}

}  // namespace

SoftBellmanGrid::SoftBellmanGrid(const Game<D>* game, const SoftBellmanOptions& options)
    : game_(game), options_(options) {
  MPOG_THROW_UNLESS(game != nullptr, "the soft Bellman solver needs a game");
  const SoftBellmanOptions& o = options;
  MPOG_THROW_UNLESS(std::isfinite(o.beta) && o.beta > 0, "beta must be > 0, got " << o.beta);
  MPOG_THROW_UNLESS(std::isfinite(o.dt) && o.dt > 0, "dt must be > 0, got " << o.dt);
  MPOG_THROW_UNLESS(o.points >= 2, "the grid needs >= 2 points per player, got " << o.points);
  MPOG_THROW_UNLESS(std::isfinite(o.u_half_width) && o.u_half_width > 0,
                    "the grid's half width must be > 0, got " << o.u_half_width);
  MPOG_THROW_UNLESS(
      std::isfinite(o.u_center[0]) && std::isfinite(o.u_center[1]),
      "the grid's centres must be finite, got " << o.u_center[0] << ", " << o.u_center[1]);
  MPOG_THROW_UNLESS(o.damping > 0 && o.damping <= 1,
                    "damping must be in (0, 1], got " << o.damping);
  MPOG_THROW_UNLESS(o.max_iterations >= 1, "max_iterations must be >= 1, got " << o.max_iterations);
  MPOG_THROW_UNLESS(std::isfinite(o.tolerance) && o.tolerance > 0,
                    "tolerance must be > 0, got " << o.tolerance);
  horizon_ = game->horizon();
  MPOG_THROW_UNLESS(horizon_ >= 1, "horizon must be >= 1, got " << horizon_);
  const long last = static_cast<long>(horizon_) * (o.points - 1) + 1;
  MPOG_THROW_UNLESS(last * last <= kMaxStates, "the lattice at T has "
                                                   << last * last << " states, more than "
                                                   << kMaxStates << " (points = " << o.points
                                                   << ", horizon = " << horizon_ << ")");
  const long before = static_cast<long>(horizon_ - 1) * (o.points - 1) + 1;
  MPOG_THROW_UNLESS(before * before * o.points <= kMaxPolicyEntries,
                    "the policies at T - 1 need " << before * before * o.points
                                                  << " entries per player, more than "
                                                  << kMaxPolicyEntries << " (points = " << o.points
                                                  << ", horizon = " << horizon_ << ")");
  h_ = 2.0 * o.u_half_width / (o.points - 1);
}

double SoftBellmanGrid::control(int player, int k) const {
  return options_.u_center[player] - options_.u_half_width + k * h_;
}

SoftBellmanGrid::State SoftBellmanGrid::state(int t, int j1, int j2) const {
  const double w = options_.u_half_width;
  const double dt = options_.dt;
  return State(x0_[0] + dt * (t * (options_.u_center[0] - w) + j1 * h_),
               x0_[1] + dt * (t * (options_.u_center[1] - w) + j2 * h_));
}

double SoftBellmanGrid::value(int player, int t, int j1, int j2) const {
  MPOG_DEMAND(t >= 0 && t <= horizon_ && j1 >= 0 && j2 >= 0 && j1 < lattice_size(t) &&
              j2 < lattice_size(t) && static_cast<int>(values_.size()) == horizon_ + 1);
  return values_[t][player][index(t, j1, j2)];
}

GridDensity1d SoftBellmanGrid::policy(int player, int t, int j1, int j2) const {
  MPOG_DEMAND(t >= 0 && t < horizon_ && j1 >= 0 && j2 >= 0 && j1 < lattice_size(t) &&
              j2 < lattice_size(t) && static_cast<int>(policies_.size()) == horizon_);
  const int n = options_.points;
  GridDensity1d out;
  out.u0 = control(player, 0);
  out.h = h_;
  const auto begin = policies_[t][player].begin() + index(t, j1, j2) * n;
  out.prob.assign(begin, begin + n);
  return out;
}

int SoftBellmanGrid::solve_stage(const std::array<std::vector<double>, 2>& q,
                                 std::array<std::vector<double>, 2>* p, double* residual,
                                 std::array<double, 2>* values, bool symmetric) const {
  const int n = options_.points;
  const double beta = options_.beta;
  std::vector<double> qbar(n);
  std::array<std::vector<double>, 2> next{std::vector<double>(n), std::vector<double>(n)};
  std::array<double, 2> log_z{};
  // Player i's response to the other's current policy (Qbar^1(k1) = sum_k2 p2(k2) Q^1(k1, k2),
  // Qbar^2(k2) = sum_k1 p1(k1) Q^2(k1, k2)) into next[i]; returns max |next[i] - p[i]|.
  auto respond = [&](int i) {
    const std::vector<double>& other = (*p)[1 - i];
    if (i == 0) {
      for (int k1 = 0; k1 < n; ++k1) {
        double s = 0.0;
        for (int k2 = 0; k2 < n; ++k2) s += other[k2] * q[0][k1 * n + k2];
        qbar[k1] = s;
      }
    } else {
      std::fill(qbar.begin(), qbar.end(), 0.0);
      for (int k1 = 0; k1 < n; ++k1) {
        const double w = other[k1];
        for (int k2 = 0; k2 < n; ++k2) qbar[k2] += w * q[1][k1 * n + k2];
      }
    }
    log_z[i] = softmax_neg(qbar.data(), n, beta, next[i].data());
    double r = 0.0;
    for (int k = 0; k < n; ++k) r = std::fmax(r, std::fabs(next[i][k] - (*p)[i][k]));
    return r;
  };
  auto relax = [&](int i, double d) {
    for (int k = 0; k < n; ++k) (*p)[i][k] = (1.0 - d) * (*p)[i][k] + d * next[i][k];
  };
  // Simultaneous (Jacobi) damped responses. In the symmetric subspace the single response of an
  // anti-coordination stage (the merge: one car's speeding up makes the other's slowing down
  // cheaper) has a slope < -1 at large beta and the iteration would cycle: there the damping
  // halves whenever the residual grows and recovers by 1.2x per shrinking step. (Adapting it for
  // two policies, or a Gauss-Seidel order, left states of the merge unconverged.)
  double d = options_.damping;
  double r_prev = INFINITY;
  int it = 0;
  for (; it < options_.max_iterations; ++it) {
    const double r = std::fmax(respond(0), symmetric ? 0.0 : respond(1));
    if (r < options_.tolerance) break;
    relax(0, d);
    if (symmetric) {
      (*p)[1] = (*p)[0];
      d = r > r_prev ? std::fmax(0.5 * d, kMinDamping) : std::fmin(1.2 * d, options_.damping);
      r_prev = r;
    } else {
      relax(1, d);
    }
  }
  // The fixed point's residual and the values, both at the returned policies.
  const double r0 = respond(0);
  *residual = std::fmax(r0, respond(1));
  // V^i = -(1/beta) ln(h sum_k exp(-beta Qbar^i)).
  for (int i = 0; i < 2; ++i) (*values)[i] = -(log_z[i] + std::log(h_)) / beta;
  return it;
}

SoftBellmanReport SoftBellmanGrid::solve(const State& x0) {
  MPOG_THROW_UNLESS(x0.allFinite(), "x0 must be finite, got (" << x0[0] << ", " << x0[1] << ")");
  x0_ = x0;
  const int n = options_.points;
  const int T = horizon_;
  values_.assign(T + 1, {});
  policies_.assign(T, {});
  const bool symmetric = options_.start == StageStart::kSymmetric;
  if (symmetric) {
    MPOG_THROW_UNLESS(x0[0] == x0[1] && options_.u_center[0] == options_.u_center[1],
                      "the symmetric branch needs a symmetric start and grid, got x0 = ("
                          << x0[0] << ", " << x0[1] << "), centres " << options_.u_center[0] << ", "
                          << options_.u_center[1]);
  }
  SoftBellmanReport report;
  {
    const int L = lattice_size(T);
    for (int i = 0; i < 2; ++i) values_[T][i].resize(static_cast<size_t>(L) * L);
    for (int j1 = 0; j1 < L; ++j1) {
      for (int j2 = 0; j2 < L; ++j2) {
        const State x = state(T, j1, j2);
        for (int i = 0; i < 2; ++i)
          values_[T][i][index(T, j1, j2)] = game_->terminal_cost(i, x, nullptr);
      }
    }
  }
  std::array<std::vector<double>, 2> q{std::vector<double>(static_cast<size_t>(n) * n),
                                       std::vector<double>(static_cast<size_t>(n) * n)};
  std::array<std::vector<double>, 2> p{std::vector<double>(n), std::vector<double>(n)};
  const double step_tol = 1e-9;
  for (int t = T - 1; t >= 0; --t) {
    const int L = lattice_size(t);
    const int Ln = lattice_size(t + 1);
    for (int i = 0; i < 2; ++i) {
      values_[t][i].resize(static_cast<size_t>(L) * L);
      policies_[t][i].resize(static_cast<size_t>(L) * L * n);
    }
    for (int j1 = 0; j1 < L; ++j1) {
      for (int j2 = 0; j2 < L; ++j2) {
        const long s = index(t, j1, j2);
        if (symmetric && j1 > j2) {
          // The mirror of (j2, j1), solved already: the players swap.
          const long m = index(t, j2, j1);
          for (int i = 0; i < 2; ++i) {
            values_[t][i][s] = values_[t][1 - i][m];
            std::copy(policies_[t][1 - i].begin() + m * n,
                      policies_[t][1 - i].begin() + (m + 1) * n, policies_[t][i].begin() + s * n);
          }
          continue;
        }
        const State x = state(t, j1, j2);
        for (int k1 = 0; k1 < n; ++k1) {
          for (int k2 = 0; k2 < n; ++k2) {
            const Control u(control(0, k1), control(1, k2));
            State x_next;
            game_->step(t, x, u, &x_next, nullptr);
            const State lattice = state(t + 1, j1 + k1, j2 + k2);
            MPOG_THROW_UNLESS((x_next - lattice).cwiseAbs().maxCoeff() <=
                                  step_tol * (1.0 + lattice.cwiseAbs().maxCoeff()),
                              "the game's step is not x + dt u with dt = "
                                  << options_.dt << ": at t = " << t << " it maps (" << x[0] << ", "
                                  << x[1] << ") with u = (" << u[0] << ", " << u[1] << ") to ("
                                  << x_next[0] << ", " << x_next[1] << ")");
            const long next = static_cast<long>(j1 + k1) * Ln + (j2 + k2);
            for (int i = 0; i < 2; ++i) {
              q[i][k1 * n + k2] =
                  game_->running_cost(i, t, x, u, nullptr) + values_[t + 1][i][next];
            }
          }
        }
        const bool diagonal = symmetric && j1 == j2;
        if (diagonal) {
          for (int k1 = 0; k1 < n; ++k1) {
            for (int k2 = 0; k2 < n; ++k2) {
              const double a = q[0][k1 * n + k2];
              const double b = q[1][k2 * n + k1];
              MPOG_THROW_UNLESS(
                  std::fabs(a - b) <= 1e-9 * (1.0 + std::fabs(a)),
                  "the symmetric branch needs a game symmetric under the swap: at t = "
                      << t << ", p = " << x[0] << ", Q^1(" << control(0, k1) << ", "
                      << control(1, k2) << ") = " << a << " but Q^2 swapped = " << b);
            }
          }
        }
        for (int i = 0; i < 2; ++i) {
          if (options_.start == StageStart::kUniform || symmetric) {
            std::fill(p[i].begin(), p[i].end(), 1.0 / n);
          } else {
            const bool high = (i == 0) == (options_.start == StageStart::kFirstAhead);
            std::fill(p[i].begin(), p[i].end(), 0.0);
            p[i][high ? n - 1 : 0] = 1.0;
          }
        }
        double residual = 0.0;
        std::array<double, 2> v{};
        const int it = solve_stage(q, &p, &residual, &v, diagonal);
        ++report.states;
        report.max_iterations = std::max(report.max_iterations, it);
        report.max_residual = std::fmax(report.max_residual, residual);
        if (!(residual < options_.tolerance)) ++report.unconverged;
        for (int i = 0; i < 2; ++i) {
          values_[t][i][s] = v[i];
          std::copy(p[i].begin(), p[i].end(), policies_[t][i].begin() + s * n);
        }
      }
    }
  }
  report.converged = report.unconverged == 0;
  return report;
}

}  // namespace mpog
