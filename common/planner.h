// The MPOGames policy step for one car of the merge (the paper's Section IV, MATH.md section 4):
// estimate the other car's controls from consecutive observed states, update the belief over the
// modes with each mode's MaxEnt Gaussian policy (or the naive Gaussian measurement model on each
// mode's predicted trajectory), and compute the car's control by the chosen strategy.
//
// The planner runs faster than the NE solves: it indexes each mode's solution by the time elapsed
// since the state that mode was solved from. Time is passed in (nanoseconds); no clocks, no I/O.
// Every call after construction is allocation-free.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>

#include "common/belief.h"
#include "common/limits.h"
#include "common/merge.h"
#include "common/qmdp.h"
#include "common/strategy.h"

namespace mpog {

enum class Inference {
  kMaxEnt,  // likelihood of the estimated controls under each mode's MaxEnt policy (eq. 15)
  kNaive,   // Gaussian measurement model on each mode's predicted positions (Peters et al.)
};

struct PlannerParams {
  int car = kEgo;  // which car this planner drives (its ego)
  Strategy strategy = Strategy::kMpogames;
  Inference inference = Inference::kMaxEnt;
  double naive_sigma_m = 0.3;  // std of the naive measurement model on positions
  double stale_after_s = 0.5;  // modes older than this are stale (flagged)
};

// One set of mode solutions and the time of the state they were solved from.
struct ModeSet {
  static constexpr int kMaxModes = mpog::kMaxModes;
  int num_modes = 0;
  std::array<const LqGameSolution<MergeDims>*, kMaxModes> modes{};
  std::array<bool, kMaxModes> valid{};
  int64_t base_ns = 0;  // time of the state the modes were solved from
};

struct PlannerStep {
  bool ok = false;                          // a control was computed from valid modes
  bool stale = false;                       // the modes are older than stale_after_s
  CarControl control = CarControl::Zero();  // [dzeta, a], clipped to the bounds
  std::array<double, ModeSet::kMaxModes> belief{};
  int mode_used = -1;  // ML / NoInf: the mode followed; MPOGames: the argmax
  // The strategy's weights of the modes (MergeStrategy::weigh) the control was computed with.
  std::array<double, ModeSet::kMaxModes> weights{};
  int tau = 0;  // time index into the modes
};

// One control estimate of a car from two consecutive observed states (see estimate_controls).
struct ControlEstimate {
  CarControl u = CarControl::Zero();
  bool ok = false;        // a finite estimate inside the control bounds
  bool exact = false;     // the exact inversion (else the bounded least squares)
  double residual = 0.0;  // || f(x_prev, u, dt) - x ||^2 of the discrete dynamics at u
  int evaluations = 0;    // residual evaluations of the least squares (0 when exact)
  int nlopt_result = 0;   // nlopt::result of the least squares (0 when exact)
};

struct PlannerCounters {
  int64_t steps = 0;
  int64_t belief_updates = 0;
  int64_t degenerate_updates = 0;    // all likelihoods underflowed: belief kept
  int64_t invalid_observations = 0;  // non-finite observed state: dropped
  int64_t failed_policies = 0;       // no valid mode / indefinite blend
  int64_t bounded_estimates = 0;     // control estimates by bounded least squares (NLopt)
};

class MergePlanner {
 public:
  // Throws std::invalid_argument naming the bad value (car not 0/1, sigma <= 0, ...).
  MergePlanner(const MergeProblem* problem, const PlannerParams& params);

  const PlannerParams& params() const { return params_; }
  const PlannerCounters& counters() const { return counters_; }
  const ModeBelief<ModeSet::kMaxModes>& belief() const { return belief_; }

  // New modes from the NE solver. The first valid set also sets the prior belief from the modes'
  // values (b_0 ∝ exp(-beta sum_i V^i)); later sets keep the belief (modes keep their meaning).
  void set_modes(const ModeSet& modes);

  // A new observation of both cars at time t_ns: re-projected onto the lanes, then (from the
  // second one on) the other car's controls are estimated from the previous observation and the
  // belief is updated with the policies at the previous observation. Bad samples are dropped.
  void observe(int64_t t_ns, const MergeState& x);

  // The car's control at time t_ns from the latest observation.
  PlannerStep act(int64_t t_ns);

  // The latest observation as the planner uses it (projected onto the lanes), and its time.
  const MergeState& observation() const { return obs_; }
  int64_t observation_ns() const { return obs_ns_; }
  bool has_observation() const { return has_obs_; }

  // The other car's controls estimated at the last update (exact inversion of the integrators).
  const CarControl& estimated_other_control() const { return u_other_hat_; }

  // Estimate of car i's controls between two observed states dt_s apart: the speed and the
  // steering angle are pure integrators of [a, dzeta] in the model, so zero-order-hold controls
  // are recovered exactly from their differences.
  static CarControl estimate_controls(const MergeState& x_prev, const MergeState& x, int car,
                                      double dt_s);

  // Least squares on the discrete dynamics (issue 3, section 1): the exact inversion above when it
  // is finite and inside the box [lo, hi] (up to kExactBoundTolerance) and force_least_squares is
  // false; otherwise min || f(x_prev, u, dt_s) - x ||^2 over the box, f the bicycle's RK4 over
  // dt_s in sub-steps of at most substep_s, by NLopt's bounded LN_BOBYQA from the clipped
  // inversion. The exact path allocates nothing; the least squares allocates (NLopt's optimizer
  // object), so it is kept off the common path.
  static ControlEstimate estimate_controls_bounded(const Bicycle& bicycle, const CarState& x_prev,
                                                   const CarState& x, double dt_s,
                                                   const CarControl& lo, const CarControl& hi,
                                                   double substep_s = kEstimateSubstep_s,
                                                   bool force_least_squares = false);
  // || f(x_prev, u, dt_s) - x ||^2 with f integrated in sub-steps of at most substep_s.
  static double dynamics_residual(const Bicycle& bicycle, const CarState& x_prev,
                                  const CarControl& u, const CarState& x, double dt_s,
                                  double substep_s = kEstimateSubstep_s);
  static constexpr double kEstimateSubstep_s = 0.005;
  static constexpr double kExactBoundTolerance = 1e-9;
  // The last estimate of the other car's controls, with how it was obtained.
  const ControlEstimate& last_control_estimate() const { return estimate_; }

 private:
  int time_index(int64_t t_ns) const;
  void update_belief(const MergeState& x_prev, int64_t t_prev_ns, const MergeState& x,
                     int64_t t_ns);

  const MergeProblem* problem_;
  PlannerParams params_;
  const MergeStrategy* strategy_ = nullptr;
  ModeSet modes_;
  ModeBelief<ModeSet::kMaxModes> belief_;
  bool prior_set_ = false;
  bool has_obs_ = false;
  MergeState obs_ = MergeState::Zero();
  int64_t obs_ns_ = 0;
  CarControl u_other_hat_ = CarControl::Zero();
  ControlEstimate estimate_;
  PlannerCounters counters_;
};

}  // namespace mpog
