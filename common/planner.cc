#include "common/planner.h"

#include <algorithm>
#include <cmath>
#include <nlopt.hpp>
#include <vector>

#include "common/check.h"

namespace mpog {

MergePlanner::MergePlanner(const MergeProblem* problem, const PlannerParams& params)
    : problem_(problem), params_(params) {
  MPOG_THROW_UNLESS(problem != nullptr, "the planner needs a merge problem");
  MPOG_THROW_UNLESS(params.car == kEgo || params.car == kOther,
                    "planner car must be 0 or 1, got " << params.car);
  MPOG_THROW_UNLESS(std::isfinite(params.naive_sigma_m) && params.naive_sigma_m > 0,
                    "naive_sigma_m must be > 0, got " << params.naive_sigma_m);
  MPOG_THROW_UNLESS(std::isfinite(params.stale_after_s) && params.stale_after_s > 0,
                    "stale_after_s must be > 0, got " << params.stale_after_s);
  strategy_ = &strategy(params.strategy);  // throws for an unknown id
  belief_.reset_uniform(strategy_->num_modes());
}

CarControl MergePlanner::estimate_controls(const MergeState& x_prev, const MergeState& x, int car,
                                           double dt_s) {
  const int o = MergeDims::state_offset(car);
  CarControl u;
  u[car::kDzeta] = (x[o + car::kZeta] - x_prev[o + car::kZeta]) / dt_s;
  u[car::kAccel] = (x[o + car::kV] - x_prev[o + car::kV]) / dt_s;
  return u;
}

double MergePlanner::dynamics_residual(const Bicycle& bicycle, const CarState& x_prev,
                                       const CarControl& u, const CarState& x, double dt_s,
                                       double substep_s) {
  const int n = std::max(1, static_cast<int>(std::ceil(dt_s / substep_s - 1e-9)));
  const double h = dt_s / n;
  CarState xk = x_prev;
  for (int k = 0; k < n; ++k) bicycle.integrate(xk, u, h, &xk);
  return (xk - x).squaredNorm();
}

namespace {

struct LeastSquaresData {
  const Bicycle* bicycle;
  const CarState* x_prev;
  const CarState* x;
  double dt_s;
  double substep_s;
  int evaluations;
};

double least_squares_objective(const std::vector<double>& v, std::vector<double>& /*grad*/,
                               void* data) {
  auto* d = static_cast<LeastSquaresData*>(data);
  ++d->evaluations;
  const CarControl u(v[0], v[1]);
  const double r =
      MergePlanner::dynamics_residual(*d->bicycle, *d->x_prev, u, *d->x, d->dt_s, d->substep_s);
  return std::isfinite(r) ? r : HUGE_VAL;
}

}  // namespace

ControlEstimate MergePlanner::estimate_controls_bounded(const Bicycle& bicycle,
                                                        const CarState& x_prev, const CarState& x,
                                                        double dt_s, const CarControl& lo,
                                                        const CarControl& hi, double substep_s,
                                                        bool force_least_squares) {
  ControlEstimate e;
  if (!(dt_s > 0) || !std::isfinite(dt_s) || !(substep_s > 0) || !x_prev.allFinite() ||
      !x.allFinite()) {
    return e;
  }
  CarControl exact;
  exact[car::kDzeta] = (x[car::kZeta] - x_prev[car::kZeta]) / dt_s;
  exact[car::kAccel] = (x[car::kV] - x_prev[car::kV]) / dt_s;
  const bool inside = exact.allFinite() &&
                      (exact.array() >= lo.array() - kExactBoundTolerance).all() &&
                      (exact.array() <= hi.array() + kExactBoundTolerance).all();
  if (inside && !force_least_squares) {
    e.u = exact.cwiseMax(lo).cwiseMin(hi);
    e.ok = true;
    e.exact = true;
    e.residual = dynamics_residual(bicycle, x_prev, e.u, x, dt_s, substep_s);
    return e;
  }
  CarControl start = exact.allFinite() ? exact : CarControl::Zero();
  start = start.cwiseMax(lo).cwiseMin(hi);
  LeastSquaresData data{&bicycle, &x_prev, &x, dt_s, substep_s, 0};
  nlopt::opt opt(nlopt::LN_BOBYQA, car::kControlDim);
  opt.set_lower_bounds(std::vector<double>{lo[0], lo[1]});
  opt.set_upper_bounds(std::vector<double>{hi[0], hi[1]});
  opt.set_min_objective(least_squares_objective, &data);
  opt.set_xtol_abs(1e-10);
  opt.set_ftol_abs(1e-24);
  opt.set_maxeval(500);
  // The initial trust region: a tenth of the box (BOBYQA needs it inside the bounds).
  opt.set_initial_step(std::vector<double>{0.1 * (hi[0] - lo[0]), 0.1 * (hi[1] - lo[1])});
  std::vector<double> v{start[0], start[1]};
  double f = HUGE_VAL;
  try {
    e.nlopt_result = static_cast<int>(opt.optimize(v, f));
  } catch (const std::exception&) {
    // roundoff_limited and friends: keep the best point NLopt reports (v holds it).
    e.nlopt_result = static_cast<int>(nlopt::FAILURE);
    f = data.evaluations > 0 ? least_squares_objective(v, v, &data) : HUGE_VAL;
  }
  e.u = CarControl(v[0], v[1]).cwiseMax(lo).cwiseMin(hi);
  e.residual = dynamics_residual(bicycle, x_prev, e.u, x, dt_s, substep_s);
  e.evaluations = data.evaluations;
  e.ok = std::isfinite(e.residual) && e.u.allFinite();
  e.exact = false;
  return e;
}

int MergePlanner::time_index(int64_t t_ns) const {
  const double dt_ns = problem_->game().params().bicycle.dt_s * 1e9;
  const double elapsed = static_cast<double>(t_ns - modes_.base_ns);
  return static_cast<int>(std::floor(elapsed / dt_ns + 1e-9));
}

void MergePlanner::set_modes(const ModeSet& modes) {
  modes_ = modes;
  if (prior_set_ || modes.num_modes < 2) return;
  double sums[ModeSet::kMaxModes] = {0.0, 0.0};
  for (int z = 0; z < modes.num_modes; ++z) {
    if (!modes.valid[z]) return;  // wait for a complete set for the prior
    sums[z] = value_sum(*modes.modes[z], 0, modes.modes[z]->nominal.x[0]);
  }
  double prior[ModeSet::kMaxModes];
  prior_from_values(sums, modes.num_modes, modes.modes[0]->beta, prior);
  belief_.reset(prior, modes.num_modes);
  prior_set_ = true;
}

void MergePlanner::observe(int64_t t_ns, const MergeState& x_in) {
  if (!x_in.allFinite()) {
    ++counters_.invalid_observations;
    return;
  }
  MergeState x = x_in;
  project_onto_lanes(problem_->game(), &x, has_obs_ ? &obs_ : nullptr);
  if (has_obs_ && t_ns > obs_ns_) update_belief(obs_, obs_ns_, x, t_ns);
  obs_ = x;
  obs_ns_ = t_ns;
  has_obs_ = true;
}

void MergePlanner::update_belief(const MergeState& x_prev, int64_t t_prev_ns, const MergeState& x,
                                 int64_t t_ns) {
  const int other = 1 - params_.car;
  const double dt_s = static_cast<double>(t_ns - t_prev_ns) * 1e-9;
  const int oo = MergeDims::state_offset(other);
  const int oc = MergeDims::control_offset(other);
  const MergeControl& lo = problem_->game().control_lower();
  const MergeControl& hi = problem_->game().control_upper();
  const CarState xo_prev = x_prev.segment<car::kStateDim>(oo);
  const CarState xo = x.segment<car::kStateDim>(oo);
  estimate_ =
      estimate_controls_bounded(problem_->game().bicycle(other), xo_prev, xo, dt_s,
                                lo.segment<car::kControlDim>(oc), hi.segment<car::kControlDim>(oc));
  if (!estimate_.exact) ++counters_.bounded_estimates;
  u_other_hat_ = estimate_.ok ? estimate_.u : estimate_controls(x_prev, x, other, dt_s);
  if (modes_.num_modes < 2) return;  // nothing to infer
  const int tau = time_index(t_prev_ns);
  const int T = problem_->game().horizon();
  if (tau < 0 || tau >= T) return;  // no policy for that time: stale or future modes
  double ll[ModeSet::kMaxModes];
  for (int z = 0; z < modes_.num_modes; ++z) {
    if (!modes_.valid[z]) {
      ll[z] = NAN;
      continue;
    }
    const LqGameSolution<MergeDims>& m = *modes_.modes[z];
    if (params_.inference == Inference::kMaxEnt) {
      MergeControl u_hat = MergeControl::Zero();
      u_hat.segment<car::kControlDim>(oc) = u_other_hat_;
      ll[z] = others_log_likelihood(m, params_.car, tau, x_prev, u_hat);
    } else {
      // Predicted position of the other car at t from the mode's nominal, linearly interpolated.
      const double dt_ns = problem_->game().params().bicycle.dt_s * 1e9;
      const double f = static_cast<double>(t_ns - modes_.base_ns) / dt_ns;
      const int k = std::clamp(static_cast<int>(std::floor(f)), 0, T - 1);
      const double w = std::clamp(f - k, 0.0, 1.0);
      const MergeState pred = (1.0 - w) * m.nominal.x[k] + w * m.nominal.x[k + 1];
      const double ex = x[oo + car::kPx] - pred[oo + car::kPx];
      const double ey = x[oo + car::kPy] - pred[oo + car::kPy];
      const double s2 = params_.naive_sigma_m * params_.naive_sigma_m;
      ll[z] = -0.5 * (ex * ex + ey * ey) / s2 - std::log(2.0 * M_PI * s2);
    }
  }
  ++counters_.belief_updates;
  if (!belief_.update(ll)) ++counters_.degenerate_updates;
}

PlannerStep MergePlanner::act(int64_t t_ns) {
  PlannerStep out;
  ++counters_.steps;
  for (int z = 0; z < belief_.num_modes(); ++z) out.belief[z] = belief_.probability(z);
  if (!has_obs_ || modes_.num_modes == 0) {
    ++counters_.failed_policies;
    return out;
  }
  const int T = problem_->game().horizon();
  int tau = time_index(t_ns);
  out.stale = static_cast<double>(t_ns - modes_.base_ns) * 1e-9 > params_.stale_after_s;
  tau = std::clamp(tau, 0, T - 1);
  out.tau = tau;

  // The strategy weighs the modes from the belief; invalid modes get none.
  const int Z = modes_.num_modes;
  std::array<double, ModeSet::kMaxModes> p{};
  for (int z = 0; z < Z; ++z) p[z] = Z == 1 ? 1.0 : belief_.probability(z);
  const ModeWeights mw = strategy_->weigh(p, modes_.valid, Z);
  if (!mw.ok) {
    ++counters_.failed_policies;
    return out;
  }
  const int best = mw.mode_used;
  int taus[ModeSet::kMaxModes] = {tau, tau};
  const EgoPolicy<MergeDims> policy = qmdp_policy<MergeDims>(
      modes_.modes.data(), mw.weight.data(), taus, Z, obs_, params_.car, modes_.modes[best]->beta);
  if (!policy.ok) {
    ++counters_.failed_policies;
    return out;
  }
  const int oc = MergeDims::control_offset(params_.car);
  const MergeControl& lo = problem_->game().control_lower();
  const MergeControl& hi = problem_->game().control_upper();
  for (int k = 0; k < car::kControlDim; ++k) {
    out.control[k] = std::clamp(policy.mean[k], lo[oc + k], hi[oc + k]);
  }
  out.mode_used = best;
  out.weights = mw.weight;
  out.ok = true;
  return out;
}

}  // namespace mpog
