// iLQR / box-DDP for one optimal control problem (the potential of a potential game): control
// bounds by a box QP per step, Levenberg-Marquardt regularisation, Armijo line search on the true
// cost, warm start from the previous solution, and an iteration and time budget. Every workspace
// is sized in the constructor: a solve allocates nothing.
#pragma once

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#include "common/block_ops.h"
#include "common/box_qp.h"
#include "common/check.h"
#include "common/clock.h"
#include "common/game.h"

namespace mpog {

enum class SolveStatus {
  kConverged,      // cost and step tolerances met
  kMaxIterations,  // iteration budget used up; the solution improved on the start
  kTimeBudget,     // time budget used up; the solution improved on the start
  kStalled,        // no descent step found even at maximum regularisation
  kDiverged,       // non-finite cost or dynamics: the previous good solution is kept
  kInvalidInput,   // non-finite initial state or initial controls: nothing was solved
};

const char* to_string(SolveStatus status);

// True when the solution is usable (it is the converged or improved trajectory).
inline bool usable(SolveStatus s) {
  return s == SolveStatus::kConverged || s == SolveStatus::kMaxIterations ||
         s == SolveStatus::kTimeBudget || s == SolveStatus::kStalled;
}

struct IlqrOptions {
  int max_iterations = 100;
  double cost_tolerance = 1e-9;       // stop when the relative decrease falls below this
  double step_tolerance = 1e-7;       // ... or the largest feedforward step falls below this
  double regularization_init = 1e-6;  // added to Q_uu
  double regularization_min = 1e-9;
  double regularization_max = 1e8;
  double regularization_factor = 10.0;    // increase on a failed pass or line search
  double regularization_decrease = 10.0;  // decrease after an accepted step
  // After a backward pass fails at mu, the accepted steps that follow lower mu no further than a
  // floor that starts at regularization_factor * mu and falls by sqrt(regularization_decrease)
  // per accepted step. Off, a plateau where Q_uu is indefinite below some mu bounces: each
  // accepted step divides mu by regularization_decrease, the next backward pass fails and
  // multiplies it back (two backward passes per iteration).
  bool regularization_memory = false;
  int max_line_search_steps = 12;
  double line_search_shrink = 0.5;
  double armijo = 1e-4;
  int64_t time_budget_ns = 0;  // 0: no time budget (needs a clock when set)
  // A warm start (warm_start_from_solution) closes the loop around the shifted solution: from a
  // state off its prediction the first rollout applies u_t = u_bar_t + K_t (x_t - x_bar_t), K the
  // last backward pass's feedback gains, instead of the shifted controls open loop.
  bool feedback_warm_start = false;
};

struct SolveReport {
  SolveStatus status = SolveStatus::kInvalidInput;
  int iterations = 0;
  double initial_cost = std::numeric_limits<double>::quiet_NaN();
  double cost = std::numeric_limits<double>::quiet_NaN();
  double max_step = std::numeric_limits<double>::quiet_NaN();  // largest |k| of the last pass
  double regularization = 0.0;
  int bad_index = -1;  // kInvalidInput: the first non-finite state coordinate (or -1)
  int backward_passes = 0;
  int forward_passes = 0;  // line-search trials
};

template <class D>
class IlqrSolver {
 public:
  using State = typename D::State;
  using Control = typename D::Control;

  // Throws std::invalid_argument for a null problem or inconsistent options.
  IlqrSolver(const Ocp<D>* ocp, const IlqrOptions& options);

  int horizon() const { return working_.horizon(); }
  const Ocp<D>& problem() const { return *ocp_; }

  // Sets the controls the next solve starts from (a cold start). Throws if the size is wrong.
  void set_initial_controls(const AlignedVector<Control>& u) {
    MPOG_THROW_UNLESS(static_cast<int>(u.size()) == horizon(),
                      "initial controls: expected " << horizon() << " steps, got " << u.size());
    for (int t = 0; t < horizon(); ++t) {
      working_.u[t] = u[t];
      k_[t].setZero();  // the box QPs' starting points: nothing carries over from earlier solves
    }
    has_start_ = true;
    feedback_start_ = false;
  }
  // Warm start: the last good solution shifted `steps` forward (receding horizon); with
  // IlqrOptions::feedback_warm_start also its states and feedback gains, for the first rollout.
  void warm_start_from_solution(int steps) {
    if (!has_solution_) return;
    for (int t = 0; t < horizon(); ++t) working_.u[t] = solution_.u[t];
    shift_trajectory(steps, &working_);
    has_start_ = true;
    if (!options_.feedback_warm_start) return;
    const int T = horizon();
    const int n = std::clamp(steps, 0, T);
    for (int t = 0; t <= T; ++t) warm_x_[t] = solution_.x[std::min(t + n, T)];
    for (int t = 0; t < T; ++t) warm_K_[t] = K_[std::min(t + n, T - 1)];
    feedback_start_ = true;
  }
  bool has_start() const { return has_start_; }
  // The next solve's regularisation starts from regularization_init, as a fresh solver's does
  // (otherwise it starts from the last solve's).
  void forget_regularization() {
    regularization_ = 0.0;
    regularization_floor_ = 0.0;
  }

  // Solves from x0, starting at the current start controls (zeros if none were set), for at most
  // max_iterations iterations when that is in 1..options.max_iterations (else the options' limit).
  // `resume`: the solve goes on where the last one stopped at its iteration limit (after
  // warm_start_from_solution(0) from the same x0: the same iterates as one longer solve), its
  // regularisation and regularization_memory's floor as that solve left them; otherwise the
  // regularisation starts a factor below the last solve's and the floor at none.
  // Never throws; allocation-free.
  SolveReport solve(const State& x0, const Clock* clock = nullptr, int max_iterations = 0,
                    bool resume = false);

  // The last good solution (valid once has_solution()).
  const Trajectory<D>& solution() const { return solution_; }
  bool has_solution() const { return has_solution_; }
  // Feedback gains of the last backward pass (u = u_bar + k + K dx).
  const AlignedVector<typename D::GainMatrix>& feedback_gains() const { return K_; }
  // The dynamics Jacobians along the last good solution when the solve that found it ended with
  // them current (nearly always: the accepted full step's rollout computes them), else null. They
  // are what Dynamics::step returns at the solution's states and controls, so the game pass can
  // take them instead of recomputing them.
  const AlignedVector<Linearization<D>>* solution_linearization() const {
    return lin_matches_solution_ ? &lin_ : nullptr;
  }

 private:
  SolveReport finish(const SolveReport& report, bool good, bool lin_current = false) {
    lin_matches_solution_ = good && lin_current;
    if (good) {
      for (int t = 0; t <= horizon(); ++t) solution_.x[t] = working_.x[t];
      for (int t = 0; t < horizon(); ++t) solution_.u[t] = working_.u[t];
      has_solution_ = true;
    } else if (has_solution_) {
      // Keep the last good solution; restart the next solve from it.
      for (int t = 0; t < horizon(); ++t) working_.u[t] = solution_.u[t];
    }
    return report;
  }

  // Rolls out traj->u from traj->x[0] and returns the cost, linearising along the way (lin_,
  // cost_): the same values as a rollout followed by linearize(traj).
  double rollout_cost(Trajectory<D>* traj) {
    double J = 0.0;
    for (int t = 0; t < horizon(); ++t) {
      J += ocp_->running_cost(t, traj->x[t], traj->u[t], &cost_[t]);
      ocp_->step(t, traj->x[t], traj->u[t], &traj->x[t + 1], &lin_[t]);
    }
    return J + ocp_->terminal_cost(traj->x[horizon()], &cost_[horizon()]);
  }

  void linearize(const Trajectory<D>& traj) {
    State scratch;
    for (int t = 0; t < horizon(); ++t) {
      ocp_->step(t, traj.x[t], traj.u[t], &scratch, &lin_[t]);
      ocp_->running_cost(t, traj.x[t], traj.u[t], &cost_[t]);
    }
    ocp_->terminal_cost(traj.x[horizon()], &cost_[horizon()]);
  }

  bool backward_pass(double mu, double* dV1, double* dV2) {
    using SM = typename D::StateMatrix;
    using GM = typename D::GainMatrix;
    using CM = typename D::ControlMatrix;
    using XXBlock = Eigen::Matrix<double, D::NXA, D::NXA>;
    const Control& lo = ocp_->control_lower();
    const Control& hi = ocp_->control_upper();
    State Vx = cost_[horizon()].q;
    SM Vxx = cost_[horizon()].Q;
    *dV1 = 0.0;
    *dV2 = 0.0;
    GM BtV, Qux;
    Eigen::Matrix<double, D::NX, D::NU> Wt;
    CM Quu, Quu_reg;
    State Qx;
    Control Qu;
    for (int t = horizon() - 1; t >= 0; --t) {
      const SM& A = lin_[t].A;
      const typename D::InputMatrix& B = lin_[t].B;
      const CostExpansion<D>& l = cost_[t];
      // The dynamics are decoupled per player: multiply by the Jacobians' diagonal blocks. Vxx is
      // symmetric, so B'Vxx gives both Qux = (B'Vxx) A and Quu = (B'Vxx) B + R, and A'Vxx A is
      // needed on the blocks on and above the diagonal only (below).
      blockdiag::mul_Bt<D>(B, Vxx, BtV);
      blockdiag::mul_A<D>(BtV, A, Qux);
      blockdiag::mul_B<D>(BtV, B, Quu);
      Quu += l.R;
      blockdiag::mul_At<D>(A, Vx, Qx);
      Qx += l.q;
      blockdiag::mul_Bt<D>(B, Vx, Qu);
      Qu += l.r;
      Quu_reg = Quu;
      Quu_reg.diagonal().array() += mu;

      const Control du_lo = lo - working_.u[t];
      const Control du_hi = hi - working_.u[t];
      const BoxQpResult<D::NU> qp = solve_box_qp<D::NU>(Quu_reg, Qu, du_lo, du_hi, k_[t]);
      if (!qp.ok) return false;
      k_[t] = qp.x;
      // Feedback on the free coordinates only: K_f = -Quu_ff^-1 Qux_f, zero on clamped rows.
      GM& K = K_[t];
      if (!free_feedback(Quu_reg, Qux, qp.free, &K, qp.factored ? &qp.llt : nullptr)) return false;
      const Control& k = k_[t];
      const Control Quu_k = Quu * k;
      *dV1 += k.dot(Qu);
      *dV2 += 0.5 * k.dot(Quu_k);
      // Value update with the unregularised Q (Tassa et al. 2012, eq. 11):
      //   Vx  = Qx + K'(Quu k + Qu) + Qux' k,
      //   Vxx = Qxx + K'Quu K + K'Qux + Qux'K.
      // K is zero on the clamped rows and solves (Quu + mu I)_ff K_f = -Qux_f on the free ones,
      // so K'(Quu K + Qux) = -mu K'K and Vxx = A'Vxx A + Q + (Qux - mu K)'K: one product with
      // NU inner terms instead of 2 NU. Vxx is symmetric: the blocks on and above the diagonal
      // (A^II' Vxx_IJ A^JJ + Q_IJ + W_I' K_J with W = Qux - mu K), then the mirror. Row block I
      // reads only blocks (I, J >= I) of the old Vxx, which no earlier row block overwrote.
      Vx = Qx;
      Vx.noalias() += K.transpose() * (Quu_k + Qu);
      Vx.noalias() += Qux.transpose() * k;
      Wt = (Qux - mu * K).transpose();  // column-major left operand: contiguous columns
      for (int i = 0; i < D::N; ++i) {
        const int oi = D::state_offset(i);
        const XXBlock Ait = A.template block<D::NXA, D::NXA>(oi, oi).transpose();
        for (int j = i; j < D::N; ++j) {
          const int oj = D::state_offset(j);
          auto Vij = Vxx.template block<D::NXA, D::NXA>(oi, oj);
          const XXBlock VA = Vij.lazyProduct(A.template block<D::NXA, D::NXA>(oj, oj));
          Vij.noalias() = Ait.lazyProduct(VA);
          Vij += l.Q.template block<D::NXA, D::NXA>(oi, oj);
          Vij.noalias() +=
              Wt.template middleRows<D::NXA>(oi).lazyProduct(K.template middleCols<D::NXA>(oj));
        }
      }
      blockdiag::mirror_upper_blocks<D>(Vxx);
    }
    return true;
  }

// GCC 12 reports -Warray-bounds for the NU = 1 instantiation on loop bodies that never run (as
// in box_qp.h).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Warray-bounds"
#endif
  // K = -Quu_ff^-1 Qux_f on the free rows (`free`), zero on the clamped ones, by a Cholesky
  // factorisation of the free block of H = Quu_reg (false when it is not positive definite, as
  // Eigen::LLT decides: a pivot <= 0). Fixed sizes and row-major right-hand sides: no GEMM, no
  // dynamic blocking.
  // `factor`, when every row is free: H's Cholesky factor in its lower triangle (the box QP's),
  // taken instead of factorising H again.
  static bool free_feedback(const typename D::ControlMatrix& H, const typename D::GainMatrix& Qux,
                            const Eigen::Matrix<bool, D::NU, 1>& free, typename D::GainMatrix* K,
                            const typename D::ControlMatrix* factor = nullptr) {
    using Rows = Eigen::Matrix<double, D::NU, D::NX, Eigen::RowMajor>;
    int idx[D::NU];
    int nf = 0;
    for (int i = 0; i < D::NU; ++i) {
      if (free[i]) idx[nf++] = i;
    }
    K->setZero();
    if (nf == 0) return true;
    double L[D::NU][D::NU];
    const bool factored = factor != nullptr && nf == D::NU;
    for (int a = 0; factored && a < nf; ++a) {
      for (int b = 0; b <= a; ++b) L[a][b] = (*factor)(a, b);
    }
    for (int a = 0; !factored && a < nf; ++a) {
      for (int b = 0; b <= a; ++b) {
        double x = H(idx[a], idx[b]);
        for (int c = 0; c < b; ++c) x -= L[a][c] * L[b][c];
        if (b < a) {
          L[a][b] = x / L[b][b];
        } else {
          if (x <= 0.0) return false;
          L[a][a] = std::sqrt(x);
        }
      }
    }
    // A row of NX divisions is several times a row of multiplications: divide once per pivot.
    double inv[D::NU];
    for (int a = 0; a < nf; ++a) inv[a] = 1.0 / L[a][a];
    Rows Y;
    for (int a = 0; a < nf; ++a) Y.row(a) = Qux.row(idx[a]);
    for (int a = 0; a < nf; ++a) {  // L y = rhs
      for (int c = 0; c < a; ++c) Y.row(a) -= L[a][c] * Y.row(c);
      Y.row(a) *= inv[a];
    }
    for (int a = nf - 1; a >= 0; --a) {  // L' k = y
      for (int c = a + 1; c < nf; ++c) Y.row(a) -= L[c][a] * Y.row(c);
      Y.row(a) *= inv[a];
    }
    for (int a = 0; a < nf; ++a) K->row(idx[a]) = -Y.row(a);
    return true;
  }
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif

  double max_step() const {
    double m = 0.0;
    for (int t = 0; t < horizon(); ++t) m = std::max(m, k_[t].template lpNorm<Eigen::Infinity>());
    return m;
  }

  // Rolls out u = u_bar + alpha k + K dx into candidate_ and returns its cost; with `expand`
  // also the Jacobians and cost expansions along it (lin_candidate_, cost_candidate_).
  double forward_pass(double alpha, bool expand) {
    const Control& lo = ocp_->control_lower();
    const Control& hi = ocp_->control_upper();
    candidate_.x[0] = working_.x[0];
    double J = 0.0;
    for (int t = 0; t < horizon(); ++t) {
      Control u = working_.u[t] + alpha * k_[t];
      u.noalias() += K_[t] * (candidate_.x[t] - working_.x[t]);
      candidate_.u[t] = u.cwiseMax(lo).cwiseMin(hi);
      J += ocp_->running_cost(t, candidate_.x[t], candidate_.u[t],
                              expand ? &cost_candidate_[t] : nullptr);
      ocp_->step(t, candidate_.x[t], candidate_.u[t], &candidate_.x[t + 1],
                 expand ? &lin_candidate_[t] : nullptr);
      if (!candidate_.x[t + 1].allFinite()) return std::numeric_limits<double>::infinity();
    }
    return J + ocp_->terminal_cost(candidate_.x[horizon()],
                                   expand ? &cost_candidate_[horizon()] : nullptr);
  }

  const Ocp<D>* ocp_;
  IlqrOptions options_;
  Trajectory<D> working_, candidate_, solution_;
  AlignedVector<Linearization<D>> lin_, lin_candidate_;  // along working_ / candidate_
  AlignedVector<CostExpansion<D>> cost_, cost_candidate_;
  AlignedVector<typename D::GainMatrix> K_;
  AlignedVector<Control> k_;
  // A feedback warm start (IlqrOptions::feedback_warm_start): the shifted solution's states and
  // gains, used by the next solve's first rollout.
  AlignedVector<State> warm_x_;
  AlignedVector<typename D::GainMatrix> warm_K_;
  bool feedback_start_ = false;
  bool lin_matches_solution_ = false;  // lin_ is along solution_ (solution_linearization)
  double regularization_ = 0.0;
  double regularization_floor_ = 0.0;  // regularization_memory's floor when the last solve ended
  bool has_solution_ = false;
  bool has_start_ = false;
};

template <class D>
IlqrSolver<D>::IlqrSolver(const Ocp<D>* ocp, const IlqrOptions& options)
    : ocp_(ocp), options_(options) {
  MPOG_THROW_UNLESS(ocp != nullptr, "iLQR needs a problem");
  const int T = ocp->horizon();
  MPOG_THROW_UNLESS(T > 0, "horizon must be > 0, got " << T);
  MPOG_THROW_UNLESS(options.max_iterations > 0,
                    "max_iterations must be > 0, got " << options.max_iterations);
  MPOG_THROW_UNLESS(options.regularization_min > 0 &&
                        options.regularization_init >= options.regularization_min &&
                        options.regularization_max > options.regularization_init,
                    "regularization must satisfy 0 < min <= init < max, got min="
                        << options.regularization_min << " init=" << options.regularization_init
                        << " max=" << options.regularization_max);
  MPOG_THROW_UNLESS(std::isfinite(options.regularization_max),
                    "regularization_max must be finite, got " << options.regularization_max);
  MPOG_THROW_UNLESS(options.regularization_factor > 1,
                    "regularization_factor must be > 1, got " << options.regularization_factor);
  MPOG_THROW_UNLESS(
      std::isfinite(options.regularization_decrease) && options.regularization_decrease > 1,
      "regularization_decrease must be > 1, got " << options.regularization_decrease);
  MPOG_THROW_UNLESS(std::isfinite(options.cost_tolerance) && options.cost_tolerance >= 0,
                    "cost_tolerance must be >= 0, got " << options.cost_tolerance);
  MPOG_THROW_UNLESS(std::isfinite(options.step_tolerance) && options.step_tolerance >= 0,
                    "step_tolerance must be >= 0, got " << options.step_tolerance);
  MPOG_THROW_UNLESS(options.max_line_search_steps >= 1,
                    "max_line_search_steps must be >= 1, got " << options.max_line_search_steps);
  MPOG_THROW_UNLESS(options.armijo >= 0 && options.armijo < 1,
                    "armijo must be in [0, 1), got " << options.armijo);
  MPOG_THROW_UNLESS(options.line_search_shrink > 0 && options.line_search_shrink < 1,
                    "line_search_shrink must be in (0, 1), got " << options.line_search_shrink);
  MPOG_THROW_UNLESS(options.time_budget_ns >= 0,
                    "time_budget_ns must be >= 0, got " << options.time_budget_ns);
  const Control& lo = ocp->control_lower();
  const Control& hi = ocp->control_upper();
  for (int i = 0; i < D::NU; ++i) {
    MPOG_THROW_UNLESS(lo[i] <= hi[i],
                      "control bound " << i << ": lower " << lo[i] << " exceeds upper " << hi[i]);
  }
  working_ = Trajectory<D>(T);
  candidate_ = Trajectory<D>(T);
  solution_ = Trajectory<D>(T);
  lin_.resize(T);
  lin_candidate_.resize(T);
  cost_.resize(T + 1);
  cost_candidate_.resize(T + 1);
  K_.resize(T, D::GainMatrix::Zero());
  k_.resize(T, Control::Zero());
  warm_x_.resize(T + 1, State::Zero());
  warm_K_.resize(T, D::GainMatrix::Zero());
}

template <class D>
SolveReport IlqrSolver<D>::solve(const State& x0, const Clock* clock, int max_iterations,
                                 bool resume) {
  SolveReport report;
  for (int i = 0; i < D::NX; ++i) {
    if (!std::isfinite(x0[i])) {
      report.status = SolveStatus::kInvalidInput;
      report.bad_index = i;
      return finish(report, false);
    }
  }
  for (int t = 0; t < horizon(); ++t) {
    if (!working_.u[t].allFinite()) {
      report.status = SolveStatus::kInvalidInput;
      return finish(report, false);
    }
  }
  const int64_t start_ns = clock != nullptr ? clock->now_ns() : 0;
  const Control& lo = ocp_->control_lower();
  const Control& hi = ocp_->control_upper();
  for (int t = 0; t < horizon(); ++t) working_.u[t] = working_.u[t].cwiseMax(lo).cwiseMin(hi);
  working_.x[0] = x0;
  if (feedback_start_) {
    // The shifted solution's controls with its feedback around its states (see the option).
    for (int t = 0; t < horizon(); ++t) {
      Control u = working_.u[t];
      u.noalias() += warm_K_[t] * (working_.x[t] - warm_x_[t]);
      working_.u[t] = u.cwiseMax(lo).cwiseMin(hi);
      ocp_->step(t, working_.x[t], working_.u[t], &working_.x[t + 1], nullptr);
    }
    feedback_start_ = false;
  }
  // The start's rollout also linearises along it (the first backward pass needs it there).
  double J = rollout_cost(&working_);
  report.initial_cost = J;
  if (!std::isfinite(J)) {
    report.status = SolveStatus::kDiverged;
    return finish(report, false);
  }
  double mu =
      std::max(options_.regularization_min, regularization_ / options_.regularization_factor);
  mu = std::max(mu, options_.regularization_init);
  double mu_floor = 0.0;  // regularization_memory's floor (0: none)
  if (resume && regularization_ > 0.0) {
    mu = regularization_;
    mu_floor = regularization_floor_;
  }
  report.status = SolveStatus::kMaxIterations;
  bool need_linearize = false;
  const double floor_decrease = std::sqrt(options_.regularization_decrease);
  const int iteration_limit = max_iterations > 0 && max_iterations < options_.max_iterations
                                  ? max_iterations
                                  : options_.max_iterations;
  for (int it = 0; it < iteration_limit; ++it) {
    if (clock != nullptr && options_.time_budget_ns > 0 &&
        clock->now_ns() - start_ns >= options_.time_budget_ns) {
      report.status = SolveStatus::kTimeBudget;
      break;
    }
    report.iterations = it + 1;
    if (need_linearize) linearize(working_);
    need_linearize = false;
    double dV1 = 0.0, dV2 = 0.0;
    ++report.backward_passes;
    mu = std::max(mu, mu_floor);
    while (!backward_pass(mu, &dV1, &dV2)) {
      ++report.backward_passes;
      mu *= options_.regularization_factor;
      if (options_.regularization_memory) mu_floor = mu;
      if (mu > options_.regularization_max) break;
    }
    if (mu > options_.regularization_max) {
      report.status = SolveStatus::kStalled;
      break;
    }
    report.max_step = max_step();
    if (report.max_step < options_.step_tolerance) {
      report.status = SolveStatus::kConverged;
      break;
    }
    // Line search on the true cost.
    bool accepted = false;
    double alpha = 1.0;
    double J_new = J;
    // The full step (alpha = 1, nearly always the one accepted) rolls out with the dynamics
    // Jacobians and cost expansions into the candidate buffers: accepted, they are exactly what
    // linearize() would recompute at the new trajectory, so the next pass takes them as they are.
    bool expanded = false;
    for (int ls = 0; ls < options_.max_line_search_steps; ++ls) {
      expanded = ls == 0;
      J_new = forward_pass(alpha, expanded);
      ++report.forward_passes;
      const double expected = -(alpha * dV1 + alpha * alpha * dV2);
      if (std::isfinite(J_new) && J_new < J && (J - J_new) >= options_.armijo * expected) {
        accepted = true;
        break;
      }
      alpha *= options_.line_search_shrink;
    }
    if (!accepted) {
      mu *= options_.regularization_factor;
      if (mu > options_.regularization_max) {
        report.status = SolveStatus::kStalled;
        break;
      }
      continue;
    }
    std::swap(working_, candidate_);
    if (expanded) {
      std::swap(lin_, lin_candidate_);
      std::swap(cost_, cost_candidate_);
    }
    need_linearize = !expanded;
    const double decrease = J - J_new;
    J = J_new;
    mu = std::max(options_.regularization_min, mu / options_.regularization_decrease);
    mu_floor /= floor_decrease;
    if (decrease <= options_.cost_tolerance * (1.0 + std::abs(J))) {
      report.status = SolveStatus::kConverged;
      break;
    }
  }
  report.cost = J;
  report.regularization = mu;
  regularization_ = mu;
  regularization_floor_ = mu_floor;
  return finish(report, true, !need_linearize);
}

}  // namespace mpog
