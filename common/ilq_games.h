// A generic iterative LQ game Nash solver in the style of iLQGames (Fridovich-Keil et al. 2020):
// around the current nominal, the (deterministic) feedback-Nash LQ game of lq_game.h gives per
// step the gains P_t and feedforward terms alpha_t; the new nominal is rolled out under
//   u_t = u_bar_t - P_t (x_t - x_bar_t) - eps * alpha_t,
// with eps halved until max|alpha| at the new nominal is smaller than at the old one. Converged
// when max|alpha| < tolerance and every H^ii is positive definite (a stationary point where some
// player's stage problem is not convex is not a local Nash equilibrium and is reported as such).
//
// Unlike iLQR on the potential (ilqr.h), this needs no potential: it finds local feedback Nash
// equilibria of any Game<D> with smooth costs (the paper's toy game is not a potential game).
// Workspaces are sized at construction; solve() allocates nothing.
#pragma once

#include <array>
#include <cmath>
#include <limits>
#include <utility>

#include "common/check.h"
#include "common/game.h"
#include "common/lq_game.h"

namespace mpog {

struct IterativeLqGameOptions {
  int max_iterations = 100;
  double tolerance = 1e-10;    // converged when max_t max_k |alpha_t[k]| falls below this
  double initial_step = 1.0;   // eps of the first trial of every iteration
  double step_shrink = 0.5;    // eps <- eps * step_shrink after a rejected trial
  int max_step_halvings = 20;  // rejected trials per iteration before giving up (stalled)
};

struct IterativeLqGameReport {
  bool converged = false;
  int iterations = 0;                                           // accepted steps
  double max_alpha = std::numeric_limits<double>::quiet_NaN();  // at the returned nominal
  LqStatus status = LqStatus::kInvalidInput;  // of the LQ game at the returned nominal
  double last_step = 0.0;                     // eps of the last accepted step (0: none)
  bool stalled = false;  // no trial step decreased max|alpha| (returned nominal = last accepted)
};

template <class D>
class IterativeLqGameSolver {
 public:
  using State = typename D::State;
  using Control = typename D::Control;

  // Throws std::invalid_argument for a null game or inconsistent options.
  explicit IterativeLqGameSolver(const Game<D>* game,
                                 const IterativeLqGameOptions& options = IterativeLqGameOptions())
      : game_(checked(game)), options_(options), lq_(game, 1.0) {
    MPOG_THROW_UNLESS(options.max_iterations >= 0,
                      "max_iterations must be >= 0, got " << options.max_iterations);
    MPOG_THROW_UNLESS(std::isfinite(options.tolerance) && options.tolerance > 0,
                      "tolerance must be > 0, got " << options.tolerance);
    MPOG_THROW_UNLESS(std::isfinite(options.initial_step) && options.initial_step > 0,
                      "initial_step must be > 0, got " << options.initial_step);
    MPOG_THROW_UNLESS(options.step_shrink > 0 && options.step_shrink < 1,
                      "step_shrink must be in (0, 1), got " << options.step_shrink);
    MPOG_THROW_UNLESS(options.max_step_halvings >= 0,
                      "max_step_halvings must be >= 0, got " << options.max_step_halvings);
    const int T = game->horizon();
    solutions_[0] = LqGameSolution<D>(T);
    solutions_[1] = LqGameSolution<D>(T);
    candidate_ = Trajectory<D>(T);
  }

  int horizon() const { return candidate_.horizon(); }
  const IterativeLqGameOptions& options() const { return options_; }

  // Solves from x0 starting at `initial_controls` (one per step). A wrong size or non-finite
  // input returns status kInvalidInput without solving.
  IterativeLqGameReport solve(const State& x0, const AlignedVector<Control>& initial_controls);

  // The feedback-Nash LQ game at the returned nominal (deterministic: the values c^i carry no
  // MaxEnt terms). solution().nominal is the equilibrium trajectory when converged.
  const LqGameSolution<D>& solution() const { return solutions_[current_]; }
  const Trajectory<D>& trajectory() const { return solutions_[current_].nominal; }

 private:
  static const Game<D>* checked(const Game<D>* game) {
    MPOG_THROW_UNLESS(game != nullptr, "the iterative LQ game solver needs a game");
    return game;
  }
  // Statuses whose gains can be stepped along: an indefinite H^ii still gives finite P, alpha.
  static bool usable(LqStatus s) { return s == LqStatus::kOk || s == LqStatus::kIndefinite; }

  static double max_alpha(const LqGameSolution<D>& sol) {
    double m = 0.0;
    for (const Control& a : sol.alpha) {
      if (!a.allFinite()) return std::numeric_limits<double>::quiet_NaN();
      m = std::fmax(m, a.cwiseAbs().maxCoeff());
    }
    return m;
  }

  // candidate_ <- rollout of u_bar - P (x - x_bar) - eps alpha; false when it leaves the finite.
  bool feedback_rollout(const LqGameSolution<D>& sol, double eps) {
    for (int t = 0; t < horizon(); ++t) {
      Control& u = candidate_.u[t];
      u = sol.nominal.u[t] - eps * sol.alpha[t];
      u.noalias() -= sol.P[t] * (candidate_.x[t] - sol.nominal.x[t]);
      game_->step(t, candidate_.x[t], u, &candidate_.x[t + 1], nullptr);
      if (!u.allFinite() || !candidate_.x[t + 1].allFinite()) return false;
    }
    return true;
  }

  const Game<D>* game_;
  IterativeLqGameOptions options_;
  MaxEntLqGame<D> lq_;  // beta is irrelevant: the solves are deterministic
  std::array<LqGameSolution<D>, 2> solutions_;
  int current_ = 0;
  Trajectory<D> candidate_;
};

template <class D>
IterativeLqGameReport IterativeLqGameSolver<D>::solve(
    const State& x0, const AlignedVector<Control>& initial_controls) {
  IterativeLqGameReport report;
  const int T = horizon();
  if (static_cast<int>(initial_controls.size()) != T || !x0.allFinite()) return report;
  candidate_.x[0] = x0;
  for (int t = 0; t < T; ++t) {
    if (!initial_controls[t].allFinite()) return report;
    candidate_.u[t] = initial_controls[t];
  }
  rollout(*game_, &candidate_);
  current_ = 0;
  report.status = lq_.solve(candidate_, &solutions_[current_], /*deterministic=*/true);
  if (!usable(report.status)) return report;
  report.max_alpha = max_alpha(solutions_[current_]);
  if (!std::isfinite(report.max_alpha)) {
    report.status = LqStatus::kNonFinite;
    return report;
  }

  for (int it = 0; it < options_.max_iterations; ++it) {
    if (report.max_alpha < options_.tolerance) break;
    const LqGameSolution<D>& sol = solutions_[current_];
    LqGameSolution<D>& trial = solutions_[1 - current_];
    double eps = options_.initial_step;
    bool accepted = false;
    for (int k = 0; k <= options_.max_step_halvings && !accepted;
         ++k, eps *= options_.step_shrink) {
      if (!feedback_rollout(sol, eps)) continue;
      const LqStatus status = lq_.solve(candidate_, &trial, /*deterministic=*/true);
      if (!usable(status)) continue;
      const double a = max_alpha(trial);
      if (!(a < report.max_alpha)) continue;
      current_ = 1 - current_;
      report.status = status;
      report.max_alpha = a;
      report.last_step = eps;
      ++report.iterations;
      accepted = true;
    }
    if (!accepted) {
      report.stalled = true;
      break;
    }
  }
  report.converged = report.max_alpha < options_.tolerance && report.status == LqStatus::kOk;
  return report;
}

}  // namespace mpog
