// The definitions of common/planner.h's CarPlanner<N>: included only by the files that
// instantiate it (planner.cc for N = 2, planner_n.cc for 3 and 4).
#pragma once

#include <algorithm>
#include <cmath>

#include "common/check.h"
#include "common/planner.h"

namespace mpog {

template <int N>
CarPlanner<N>::CarPlanner(const CarGame<N>* game, const PlannerParams& params)
    : game_(game), params_(params) {
  MPOG_THROW_UNLESS(game != nullptr, "the planner needs a game");
  MPOG_THROW_UNLESS(params.car >= 0 && params.car < N,
                    "planner car must be in [0, " << N << "), got " << params.car);
  MPOG_THROW_UNLESS(std::isfinite(params.naive_sigma_m) && params.naive_sigma_m > 0,
                    "naive_sigma_m must be > 0, got " << params.naive_sigma_m);
  MPOG_THROW_UNLESS(std::isfinite(params.stale_after_s) && params.stale_after_s > 0,
                    "stale_after_s must be > 0, got " << params.stale_after_s);
  strategy_ = &strategy(params.strategy);  // throws for an unknown id
  belief_.reset_uniform(1);  // until the first modes: their number is the game's (set_modes)
}

template <int N>
int CarPlanner<N>::time_index(int64_t t_ns) const {
  const double dt_ns = game_->params().bicycle.dt_s * 1e9;
  const double elapsed = static_cast<double>(t_ns - modes_.base_ns);
  return static_cast<int>(std::floor(elapsed / dt_ns + 1e-9));
}

template <int N>
void CarPlanner<N>::set_modes(const Modes& modes) {
  modes_ = modes;
  if (modes.num_modes >= 1 && modes.num_modes != belief_.num_modes()) {
    // Another table of modes: what the belief held was over other modes.
    belief_.reset_uniform(modes.num_modes);
    prior_set_ = false;
  }
  if (prior_set_ || modes.num_modes < 2) return;
  double sums[kMaxModes] = {};
  for (int z = 0; z < modes.num_modes; ++z) {
    if (!modes.valid[z]) return;  // wait for a complete set for the prior
    sums[z] = value_sum(*modes.modes[z], 0, modes.modes[z]->nominal.x[0]);
  }
  double prior[kMaxModes];
  prior_from_values(sums, modes.num_modes, modes.modes[0]->beta, prior);
  belief_.reset(prior, modes.num_modes);
  prior_set_ = true;
}

template <int N>
void CarPlanner<N>::observe(int64_t t_ns, const State& x_in) {
  if (!x_in.allFinite()) {
    ++counters_.invalid_observations;
    return;
  }
  State x = x_in;
  project_onto_lanes(*game_, &x, has_obs_ ? &obs_ : nullptr);
  if (has_obs_ && t_ns > obs_ns_) update_belief(obs_, obs_ns_, x, t_ns);
  obs_ = x;
  obs_ns_ = t_ns;
  has_obs_ = true;
}

template <int N>
void CarPlanner<N>::update_belief(const State& x_prev, int64_t t_prev_ns, const State& x,
                                  int64_t t_ns) {
  const double dt_s = static_cast<double>(t_ns - t_prev_ns) * 1e-9;
  const Control& lo = game_->control_lower();
  const Control& hi = game_->control_upper();
  // Every other car's controls between the two observations.
  for (int j = 0; j < N; ++j) {
    if (j == params_.car) continue;
    const int oo = D::state_offset(j), oc = D::control_offset(j);
    ControlEstimate& e = estimates_[static_cast<std::size_t>(j)];
    e = estimate_controls_bounded(game_->bicycle(j), x_prev.template segment<car::kStateDim>(oo),
                                  x.template segment<car::kStateDim>(oo), dt_s,
                                  lo.template segment<car::kControlDim>(oc),
                                  hi.template segment<car::kControlDim>(oc));
    if (!e.exact) ++counters_.bounded_estimates;
    u_hat_.template segment<car::kControlDim>(oc) =
        e.ok ? e.u : estimate_controls(x_prev, x, j, dt_s);
  }
  if (modes_.num_modes < 2) return;  // nothing to infer
  const int tau = time_index(t_prev_ns);
  const int T = game_->horizon();
  if (tau < 0 || tau >= T) return;  // no policy for that time: stale or future modes
  const unsigned others = ((1u << N) - 1u) & ~(1u << params_.car);
  if ((others & ~no_evidence_) == 0) {  // no other car's motion is evidence now
    ++counters_.no_evidence_updates;
    return;
  }
  double ll[kMaxModes];
  for (int z = 0; z < modes_.num_modes; ++z) {
    if (!modes_.valid[z]) {
      ll[z] = NAN;
      continue;
    }
    const LqGameSolution<D>& m = *modes_.modes[z];
    if (params_.inference == Inference::kMaxEnt) {
      ll[z] = others_log_likelihood(m, params_.car, tau, x_prev, u_hat_, no_evidence_);
    } else {
      // Each other car's predicted position at t from the mode's nominal, linearly interpolated.
      const double dt_ns = game_->params().bicycle.dt_s * 1e9;
      const double f = static_cast<double>(t_ns - modes_.base_ns) / dt_ns;
      const int k = std::clamp(static_cast<int>(std::floor(f)), 0, T - 1);
      const double w = std::clamp(f - k, 0.0, 1.0);
      const State pred = (1.0 - w) * m.nominal.x[k] + w * m.nominal.x[k + 1];
      const double s2 = params_.naive_sigma_m * params_.naive_sigma_m;
      ll[z] = 0.0;
      for (int j = 0; j < N; ++j) {
        if (j == params_.car || ((no_evidence_ >> j) & 1u) != 0) continue;
        const int oo = D::state_offset(j);
        const double ex = x[oo + car::kPx] - pred[oo + car::kPx];
        const double ey = x[oo + car::kPy] - pred[oo + car::kPy];
        ll[z] += -0.5 * (ex * ex + ey * ey) / s2 - std::log(2.0 * M_PI * s2);
      }
    }
  }
  ++counters_.belief_updates;
  if (!belief_.update(ll)) ++counters_.degenerate_updates;
}

template <int N>
PlannerStep CarPlanner<N>::act(int64_t t_ns) {
  PlannerStep out;
  ++counters_.steps;
  for (int z = 0; z < belief_.num_modes(); ++z) out.belief[z] = belief_.probability(z);
  if (!has_obs_ || modes_.num_modes == 0) {
    ++counters_.failed_policies;
    return out;
  }
  const int T = game_->horizon();
  int tau = time_index(t_ns);
  out.stale = static_cast<double>(t_ns - modes_.base_ns) * 1e-9 > params_.stale_after_s;
  tau = std::clamp(tau, 0, T - 1);
  out.tau = tau;

  // The strategy weighs the modes from the belief; invalid modes get none.
  const int Z = modes_.num_modes;
  std::array<double, kMaxModes> p{};
  for (int z = 0; z < Z; ++z) p[z] = Z == 1 ? 1.0 : belief_.probability(z);
  ModeWeights mw = has_imposed_ ? belief_weights(imposed_, modes_.valid, Z) : ModeWeights{};
  if (!mw.ok) mw = strategy_->weigh(p, modes_.valid, Z);
  if (!mw.ok) {
    ++counters_.failed_policies;
    return out;
  }
  const int best = mw.mode_used;
  int taus[kMaxModes];
  std::fill(taus, taus + kMaxModes, tau);
  const EgoPolicy<D> policy = qmdp_policy<D>(modes_.modes.data(), mw.weight.data(), taus, Z, obs_,
                                             params_.car, modes_.modes[best]->beta);
  if (!policy.ok) {
    ++counters_.failed_policies;
    return out;
  }
  const int oc = D::control_offset(params_.car);
  const Control& lo = game_->control_lower();
  const Control& hi = game_->control_upper();
  for (int k = 0; k < car::kControlDim; ++k) {
    out.control[k] = std::clamp(policy.mean[k], lo[oc + k], hi[oc + k]);
  }
  out.mode_used = best;
  out.weights = mw.weight;
  out.ok = true;
  return out;
}

}  // namespace mpog
