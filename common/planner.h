// The MPOGames policy step for one car of a game of N cars (the paper's Section IV, docs/math.md
// section 4): estimate every other car's controls from consecutive observed states, update the
// belief over the modes with each mode's MaxEnt Gaussian policies of the other cars (the product
// over them; or the naive Gaussian measurement model on each mode's predicted positions), and
// compute the car's control by the chosen strategy (QMDP over the weighted valid modes).
// CarPlanner<N> is compiled for N = 2 (MergePlanner, planner.cc), 3 and 4 (planner_n.cc).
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
#include "common/car_game.h"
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
  int car = 0;  // which car this planner drives (its ego)
  Strategy strategy = Strategy::kMpogames;
  Inference inference = Inference::kMaxEnt;
  double naive_sigma_m = 0.3;  // std of the naive measurement model on positions
  double stale_after_s = 0.5;  // modes older than this are stale (flagged)
};

// One set of mode solutions and the time of the state they were solved from.
template <int N>
struct CarModeSet {
  static constexpr int kMaxModes = mpog::kMaxModes;
  int num_modes = 0;
  std::array<const LqGameSolution<CarDims<N>>*, kMaxModes> modes{};
  std::array<bool, kMaxModes> valid{};
  int64_t base_ns = 0;  // time of the state the modes were solved from
};
using ModeSet = CarModeSet<2>;

struct PlannerStep {
  bool ok = false;                          // a control was computed from valid modes
  bool stale = false;                       // the modes are older than stale_after_s
  CarControl control = CarControl::Zero();  // [dzeta, a], clipped to the bounds
  std::array<double, kMaxModes> belief{};
  int mode_used = -1;  // ML / NoInf: the mode followed; MPOGames: the argmax
  // The strategy's weights of the modes (MergeStrategy::weigh) the control was computed with.
  std::array<double, kMaxModes> weights{};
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
  // Observations with every other car's motion set aside (set_no_evidence): belief kept.
  int64_t no_evidence_updates = 0;
};

// Estimate of a car's controls from two consecutive observed states dt_s apart: the speed and the
// steering angle are pure integrators of [a, dzeta] in the model, so zero-order-hold controls
// are recovered exactly from their differences.
CarControl estimate_car_controls(const CarState& x_prev, const CarState& x, double dt_s);

// Least squares on the discrete dynamics (issue 3, section 1): the exact inversion above when it
// is finite and inside the box [lo, hi] (up to kExactBoundTolerance) and force_least_squares is
// false; otherwise min || f(x_prev, u, dt_s) - x ||^2 over the box, f the bicycle's RK4 over
// dt_s in sub-steps of at most substep_s, by NLopt's bounded LN_BOBYQA from the clipped
// inversion. The exact path allocates nothing; the least squares allocates (NLopt's optimizer
// object), so it is kept off the common path.
inline constexpr double kEstimateSubstep_s = 0.005;
inline constexpr double kExactBoundTolerance = 1e-9;
ControlEstimate estimate_car_controls_bounded(const Bicycle& bicycle, const CarState& x_prev,
                                              const CarState& x, double dt_s, const CarControl& lo,
                                              const CarControl& hi,
                                              double substep_s = kEstimateSubstep_s,
                                              bool force_least_squares = false);
// || f(x_prev, u, dt_s) - x ||^2 with f integrated in sub-steps of at most substep_s.
double car_dynamics_residual(const Bicycle& bicycle, const CarState& x_prev, const CarControl& u,
                             const CarState& x, double dt_s, double substep_s = kEstimateSubstep_s);

template <int N>
class CarPlanner {
 public:
  using D = CarDims<N>;
  using State = typename D::State;
  using Control = typename D::Control;
  using Modes = CarModeSet<N>;

  // Throws std::invalid_argument naming the bad value (car outside [0, N), sigma <= 0, ...).
  CarPlanner(const CarGame<N>* game, const PlannerParams& params);

  const PlannerParams& params() const { return params_; }
  const PlannerCounters& counters() const { return counters_; }
  const ModeBelief<kMaxModes>& belief() const { return belief_; }
  // The modes in use (the last set_modes): which of them are valid.
  const Modes& modes() const { return modes_; }

  // New modes from the NE solver. The first complete valid set also sets the prior belief from
  // the modes' values (b_0 ∝ exp(-beta sum_i V^i)); later sets keep the belief (modes keep their
  // meaning: their index is their passing order). A set of another size restarts the belief.
  void set_modes(const Modes& modes);

  // A new observation of every car at time t_ns: re-projected onto the lanes, then (from the
  // second one on) the other cars' controls are estimated from the previous observation and the
  // belief is updated with the policies at the previous observation. Bad samples are dropped.
  void observe(int64_t t_ns, const State& x);

  // Cars whose motion is no evidence of the mode (bit k: car k; the ego's bit is ignored): their
  // own stack is not driving them by their policy (no plan yet, a watchdog stop, a braking plan,
  // the safety layer), so the belief update leaves their controls out of the likelihood product.
  // With every other car set aside an observation updates nothing (no_evidence_updates). Holds
  // until changed; 0 (every car counts) at construction.
  void set_no_evidence(unsigned mask) { no_evidence_ = mask & ~(1u << params_.car); }
  unsigned no_evidence() const { return no_evidence_; }

  // The car's control at time t_ns from the latest observation.
  PlannerStep act(int64_t t_ns);

  // Imposed mode weights (the simulator's ambiguous other car, SimOptions::perturb): while set,
  // act() weighs the valid modes by weight[z] (belief_weights: renormalised over the valid modes)
  // instead of by its strategy from the belief; with none of them on a valid mode it falls back to
  // the strategy. The belief is updated as always. Allocation-free.
  void impose_weights(const std::array<double, kMaxModes>& weight) {
    imposed_ = weight;
    has_imposed_ = true;
  }
  void clear_imposed_weights() { has_imposed_ = false; }
  bool has_imposed_weights() const { return has_imposed_; }

  // The latest observation as the planner uses it (projected onto the lanes), and its time.
  const State& observation() const { return obs_; }
  int64_t observation_ns() const { return obs_ns_; }
  bool has_observation() const { return has_obs_; }

  // Car k's controls estimated at the last update (k != the ego; zero before one).
  CarControl estimated_control(int k) const {
    return u_hat_.template segment<car::kControlDim>(D::control_offset(k));
  }
  // The one other car's (N = 2).
  CarControl estimated_other_control() const {
    return estimated_control(N == 2 ? 1 - params_.car : 0);
  }

  // The shorthands of the free functions above (estimate_car_controls*, car_dynamics_residual)
  // on joint states.
  static CarControl estimate_controls(const State& x_prev, const State& x, int car, double dt_s) {
    const int o = D::state_offset(car);
    return estimate_car_controls(x_prev.template segment<car::kStateDim>(o),
                                 x.template segment<car::kStateDim>(o), dt_s);
  }
  static ControlEstimate estimate_controls_bounded(const Bicycle& bicycle, const CarState& x_prev,
                                                   const CarState& x, double dt_s,
                                                   const CarControl& lo, const CarControl& hi,
                                                   double substep_s = kEstimateSubstep_s,
                                                   bool force_least_squares = false) {
    return estimate_car_controls_bounded(bicycle, x_prev, x, dt_s, lo, hi, substep_s,
                                         force_least_squares);
  }
  static double dynamics_residual(const Bicycle& bicycle, const CarState& x_prev,
                                  const CarControl& u, const CarState& x, double dt_s,
                                  double substep_s = kEstimateSubstep_s) {
    return car_dynamics_residual(bicycle, x_prev, u, x, dt_s, substep_s);
  }
  static constexpr double kEstimateSubstep_s = mpog::kEstimateSubstep_s;
  static constexpr double kExactBoundTolerance = mpog::kExactBoundTolerance;
  // The last estimate of the controls of car k (k != the ego), with how it was obtained.
  const ControlEstimate& last_control_estimate(int k) const {
    return estimates_[static_cast<std::size_t>(k)];
  }
  // The one other car's (N = 2).
  const ControlEstimate& last_control_estimate() const {
    return last_control_estimate(N == 2 ? 1 - params_.car : 0);
  }

 private:
  int time_index(int64_t t_ns) const;
  void update_belief(const State& x_prev, int64_t t_prev_ns, const State& x, int64_t t_ns);

  const CarGame<N>* game_;
  PlannerParams params_;
  const MergeStrategy* strategy_ = nullptr;
  Modes modes_;
  ModeBelief<kMaxModes> belief_;
  bool prior_set_ = false;
  bool has_obs_ = false;
  State obs_ = State::Zero();
  int64_t obs_ns_ = 0;
  Control u_hat_ = Control::Zero();
  std::array<ControlEstimate, N> estimates_{};
  unsigned no_evidence_ = 0;
  std::array<double, kMaxModes> imposed_{};
  bool has_imposed_ = false;
  PlannerCounters counters_;
};

using MergePlanner = CarPlanner<2>;
extern template class CarPlanner<2>;
extern template class CarPlanner<3>;
extern template class CarPlanner<4>;

}  // namespace mpog
