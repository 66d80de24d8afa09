// NLopt backend for the same optimal control problem iLQR solves (the potential of a potential
// game): single shooting over the flattened controls U = (u_0..u_{T-1}) with the Ocp's box bounds,
// and the exact gradient of the objective by an adjoint (backward) pass. It exists to cross-check
// that iLQR reaches the same local Nash equilibrium from the same initialisation, and to benchmark
// iLQR against a general-purpose quasi-Newton method. Not a real-time path: NLopt allocates.
//
// The rollout, Jacobian and cost-expansion storage is sized in the constructor; one objective
// evaluation (cost_and_gradient) allocates nothing.
#pragma once

#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>
#include <nlopt.hpp>
#include <string>
#include <vector>

#include "common/check.h"
#include "common/game.h"

namespace mpog {

struct NloptOptions {
  // Gradient-based, supports bound constraints. Of LD_LBFGS, LD_SLSQP, LD_MMA and
  // LD_TNEWTON_PRECOND_RESTART, the preconditioned truncated Newton reached iLQR's equilibria of
  // the merge most accurately (to ~1e-8 in the controls of a fully converged iLQR) and fastest;
  // L-BFGS stopped with the controls ~5e-6 off, and on one start early (FTOL_REACHED at a 7%
  // higher cost); SLSQP is dense (O(n^3): ~100x slower at n = 240); MMA did not converge within
  // 20000 evaluations.
  nlopt::algorithm algorithm = nlopt::LD_TNEWTON_PRECOND_RESTART;
  double ftol_rel = 1e-12;
  double xtol_rel = 1e-10;
  // NLopt's evaluation budget. Luksan's codes (L-BFGS, truncated Newton) check it once per
  // iteration, so the last iteration may run a few evaluations past it.
  int max_evaluations = 20000;
  double max_time_s = 0.0;  // 0: none
};

struct NloptReport {
  int result = 0;   // nlopt::result code
  bool ok = false;  // result > 0 (a success code, including *_REACHED)
  int evaluations = 0;
  double initial_cost = std::numeric_limits<double>::quiet_NaN();
  double cost = std::numeric_limits<double>::quiet_NaN();
  std::string message;  // nlopt's result name or the exception text
};

// NLopt's name of a result code ("SUCCESS", "FTOL_REACHED", "ROUNDOFF_LIMITED", ...).
const char* nlopt_result_name(int result);
// One line: result, evaluations, initial and final cost, message.
std::string to_string(const NloptReport& report);

template <class D>
class NloptOcpSolver {
 public:
  using State = typename D::State;
  using Control = typename D::Control;

  // Throws std::invalid_argument (naming the value) for a null ocp, a non-positive horizon,
  // inconsistent bounds or bad options.
  NloptOcpSolver(const Ocp<D>* ocp, const NloptOptions& options);
  // The NLopt callback holds `this`.
  NloptOcpSolver(const NloptOcpSolver&) = delete;
  NloptOcpSolver& operator=(const NloptOcpSolver&) = delete;

  int horizon() const { return traj_.horizon(); }
  const Ocp<D>& problem() const { return *ocp_; }
  const NloptOptions& options() const { return options_; }

  // Minimises the Ocp's cost from x0 by single shooting, starting at initial_u clamped into the
  // bounds. The solution is the best point NLopt evaluated (never worse than the start), also
  // when NLopt stops with an error code such as ROUNDOFF_LIMITED. Never throws: a wrong size or
  // a non-finite input gives result INVALID_ARGS and leaves the previous solution in place.
  NloptReport solve(const State& x0, const AlignedVector<Control>& initial_u) noexcept;

  // The trajectory of the last solve (x_0..x_T, u_0..u_{T-1}).
  const Trajectory<D>& solution() const { return solution_; }

  // The objective at U (u_flat: T*NU values, time-major) from x0, and when grad_flat is non-null
  // its exact gradient by the adjoint pass:
  //   lambda_T = dPhi/dx(x_T),
  //   grad_u_t = l_u + B_t' lambda_{t+1},  lambda_t = l_x + A_t' lambda_{t+1}.
  // Evaluates at U exactly as given (no clamping). Allocation-free.
  double cost_and_gradient(const State& x0, const double* u_flat, double* grad_flat);

 private:
  static size_t flat_index(int t, int i) { return static_cast<size_t>(t) * D::NU + i; }

  static double objective(unsigned n, const double* x, double* grad, void* data) {
    auto* self = static_cast<NloptOcpSolver*>(data);
    (void)n;
    ++self->evaluations_;
    const double J = self->cost_and_gradient(self->x0_, x, grad);
    if (std::isfinite(J) && J < self->best_cost_) {
      self->best_cost_ = J;
      std::copy(x, x + self->best_u_.size(), self->best_u_.begin());
    }
    // A non-finite value would poison the quasi-Newton update: report it as +inf.
    return std::isfinite(J) ? J : std::numeric_limits<double>::infinity();
  }

  void solve_impl(const State& x0, const AlignedVector<Control>& initial_u, NloptReport* report) {
    const int T = horizon();
    if (static_cast<int>(initial_u.size()) != T) {
      report->result = static_cast<int>(nlopt::INVALID_ARGS);
      report->message = "initial controls: expected " + std::to_string(T) + " steps, got " +
                        std::to_string(initial_u.size());
      return;
    }
    bool finite = x0.allFinite();
    for (int t = 0; t < T && finite; ++t) finite = initial_u[t].allFinite();
    if (!finite) {
      report->result = static_cast<int>(nlopt::INVALID_ARGS);
      report->message = "non-finite initial state or controls";
      return;
    }
    x0_ = x0;
    for (int t = 0; t < T; ++t) {
      const Control u =
          initial_u[t].cwiseMax(ocp_->control_lower()).cwiseMin(ocp_->control_upper());
      Eigen::Map<Control>(u_.data() + flat_index(t, 0)) = u;
    }
    best_u_ = u_;
    report->initial_cost = cost_and_gradient(x0_, u_.data(), nullptr);
    best_cost_ = std::isfinite(report->initial_cost) ? report->initial_cost
                                                     : std::numeric_limits<double>::infinity();
    evaluations_ = 0;

    nlopt::opt opt(options_.algorithm, static_cast<unsigned>(u_.size()));
    opt.set_lower_bounds(lower_);
    opt.set_upper_bounds(upper_);
    opt.set_min_objective(&NloptOcpSolver::objective, this);
    opt.set_ftol_rel(options_.ftol_rel);
    opt.set_xtol_rel(options_.xtol_rel);
    opt.set_maxeval(options_.max_evaluations);
    if (options_.max_time_s > 0) opt.set_maxtime(options_.max_time_s);
    double f = 0.0;
    try {
      report->result = static_cast<int>(opt.optimize(u_, f));
      report->message = nlopt_result_name(report->result);
    } catch (const std::exception& e) {
      // nlopt::opt::optimize throws for negative result codes (roundoff_limited, failure, ...);
      // the code itself is still recorded.
      report->result = static_cast<int>(opt.last_optimize_result());
      report->message = std::string(nlopt_result_name(report->result)) + ": " + e.what();
    }
    report->ok = report->result > 0;
    report->evaluations = evaluations_;

    // The best point evaluated (inside the bounds: clamp against round-off).
    solution_.x[0] = x0_;
    for (int t = 0; t < T; ++t) {
      solution_.u[t] = Eigen::Map<const Control>(best_u_.data() + flat_index(t, 0))
                           .cwiseMax(ocp_->control_lower())
                           .cwiseMin(ocp_->control_upper());
    }
    report->cost = 0.0;
    for (int t = 0; t < T; ++t) {
      report->cost += ocp_->running_cost(t, solution_.x[t], solution_.u[t], nullptr);
      ocp_->step(t, solution_.x[t], solution_.u[t], &solution_.x[t + 1], nullptr);
    }
    report->cost += ocp_->terminal_cost(solution_.x[T], nullptr);
  }

  const Ocp<D>* ocp_;
  NloptOptions options_;
  Trajectory<D> traj_, solution_;
  AlignedVector<Linearization<D>> lin_;
  AlignedVector<CostExpansion<D>> cost_;
  std::vector<double> lower_, upper_, u_, best_u_;
  State x0_ = State::Zero();
  double best_cost_ = std::numeric_limits<double>::infinity();
  int evaluations_ = 0;
};

template <class D>
NloptOcpSolver<D>::NloptOcpSolver(const Ocp<D>* ocp, const NloptOptions& options)
    : ocp_(ocp), options_(options) {
  MPOG_THROW_UNLESS(ocp != nullptr, "the NLopt backend needs a problem");
  const int T = ocp->horizon();
  MPOG_THROW_UNLESS(T > 0, "horizon must be > 0, got " << T);
  const int algorithm = static_cast<int>(options.algorithm);
  MPOG_THROW_UNLESS(algorithm >= 0 && algorithm < static_cast<int>(nlopt::NUM_ALGORITHMS),
                    "unknown NLopt algorithm " << algorithm);
  MPOG_THROW_UNLESS(options.max_evaluations > 0,
                    "max_evaluations must be > 0, got " << options.max_evaluations);
  MPOG_THROW_UNLESS(std::isfinite(options.ftol_rel) && options.ftol_rel >= 0,
                    "ftol_rel must be finite and >= 0, got " << options.ftol_rel);
  MPOG_THROW_UNLESS(std::isfinite(options.xtol_rel) && options.xtol_rel >= 0,
                    "xtol_rel must be finite and >= 0, got " << options.xtol_rel);
  MPOG_THROW_UNLESS(std::isfinite(options.max_time_s) && options.max_time_s >= 0,
                    "max_time_s must be finite and >= 0, got " << options.max_time_s);
  const Control& lo = ocp->control_lower();
  const Control& hi = ocp->control_upper();
  for (int i = 0; i < D::NU; ++i) {
    MPOG_THROW_UNLESS(lo[i] <= hi[i],
                      "control bound " << i << ": lower " << lo[i] << " exceeds upper " << hi[i]);
  }
  const size_t n = static_cast<size_t>(T) * D::NU;
  traj_ = Trajectory<D>(T);
  solution_ = Trajectory<D>(T);
  lin_.resize(static_cast<size_t>(T));
  cost_.resize(static_cast<size_t>(T) + 1);
  lower_.resize(n);
  upper_.resize(n);
  for (int t = 0; t < T; ++t) {
    for (int i = 0; i < D::NU; ++i) {
      lower_[flat_index(t, i)] = lo[i];
      upper_[flat_index(t, i)] = hi[i];
    }
  }
  u_.resize(n);
  best_u_.resize(n);
}

template <class D>
NloptReport NloptOcpSolver<D>::solve(const State& x0,
                                     const AlignedVector<Control>& initial_u) noexcept {
  NloptReport report;
  try {
    solve_impl(x0, initial_u, &report);
  } catch (const std::exception& e) {  // e.g. std::bad_alloc from NLopt
    report.result = static_cast<int>(nlopt::FAILURE);
    report.ok = false;
    report.message = e.what();
  }
  return report;
}

template <class D>
double NloptOcpSolver<D>::cost_and_gradient(const State& x0, const double* u_flat,
                                            double* grad_flat) {
  const int T = horizon();
  traj_.x[0] = x0;
  for (int t = 0; t < T; ++t) {
    traj_.u[t] = Eigen::Map<const Control>(u_flat + flat_index(t, 0));
  }
  double J = 0.0;
  if (grad_flat == nullptr) {
    for (int t = 0; t < T; ++t) {
      J += ocp_->running_cost(t, traj_.x[t], traj_.u[t], nullptr);
      ocp_->step(t, traj_.x[t], traj_.u[t], &traj_.x[t + 1], nullptr);
    }
    return J + ocp_->terminal_cost(traj_.x[T], nullptr);
  }
  for (int t = 0; t < T; ++t) {
    J += ocp_->running_cost(t, traj_.x[t], traj_.u[t], &cost_[t]);
    ocp_->step(t, traj_.x[t], traj_.u[t], &traj_.x[t + 1], &lin_[t]);
  }
  J += ocp_->terminal_cost(traj_.x[T], &cost_[T]);
  // General (not block-diagonal) products: the backend makes no structural assumption. Written as
  // lambda' B and lambda' A: dot products with the (column-major) columns.
  State lambda = cost_[T].q;
  for (int t = T - 1; t >= 0; --t) {
    Eigen::Map<Control> g(grad_flat + flat_index(t, 0));
    g = cost_[t].r;
    g.noalias() += (lambda.transpose().lazyProduct(lin_[t].B)).transpose();
    const State next = lambda;
    lambda = cost_[t].q;
    lambda.noalias() += (next.transpose().lazyProduct(lin_[t].A)).transpose();
  }
  return J;
}

}  // namespace mpog
