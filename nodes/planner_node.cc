#include "nodes/planner_node.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>

#include "common/check.h"
#include "common/qmdp.h"

namespace mpog::nodes {

void validate(const PlannerNodeParams& p) {
  MPOG_THROW_UNLESS(p.car == 0 || p.car == 1, "car must be 0 or 1, got " << p.car);
  MPOG_THROW_UNLESS(p.plan_steps >= 2 && p.plan_steps <= kMaxPlanPoints,
                    "plan_steps must be in [2, " << kMaxPlanPoints << "], got " << p.plan_steps);
  MPOG_THROW_UNLESS(std::isfinite(p.stale_modes_s) && p.stale_modes_s > 0,
                    "stale_modes_s must be > 0, got " << p.stale_modes_s);
}

namespace {
PlannerParams planner_params(const PlannerNodeParams& p) {
  validate(p);
  PlannerParams q;
  q.car = p.car;
  q.strategy = p.strategy;
  q.inference = p.inference;
  q.stale_after_s = p.stale_modes_s;
  return q;
}
}  // namespace

PlannerNode::PlannerNode(const MergeProblem* problem, const PlannerNodeParams& params)
    : problem_(problem),
      params_(params),
      game_(problem->game()),
      planner_(&problem->game(), planner_params(params)) {
  const int T = problem->game().horizon();
  for (auto& b : buffers_) b = LqGameSolution<MergeDims>(T);
  plan_.car_id = static_cast<uint8_t>(params.car);
  plan_.strategy = static_cast<uint8_t>(params.strategy);
  plan_.dt_s = problem->game().params().bicycle.dt_s;
  plan_.num_points = params.plan_steps;
  plan_.mode_used = -1;
  steer_max_[0] = problem->game().cost_params(params.car).max_steer_rad;
  steer_max_[1] = problem->game().cost_params(1 - params.car).max_steer_rad;
  belief_.car_id = static_cast<uint8_t>(params.car);
}

void PlannerNode::log_drop(int64_t now_ns, const char* what, SampleCheck c, const char* why) {
  uint64_t suppressed = 0;
  if (drop_log_.allow(now_ns, &suppressed)) {
    spdlog::warn("dropped a {} sample: {} ({}); {} more dropped since the last message", what,
                 to_string(c), why, suppressed);
  }
}

bool PlannerNode::on_state(const VehicleState& s, int64_t now_ns) {
  const SampleCheck c = check_vehicle_state(s, MergeDims::N);
  if (c != SampleCheck::kOk) {
    ++bad_states_;
    log_drop(now_ns, "VehicleState", c, "check_vehicle_state");
    return false;
  }
  const int k = s.car_id;
  if (has_latest_[k] && s.stamp_ns <= latest_[k].stamp_ns) return false;
  latest_[k] = s;
  has_latest_[k] = true;
  return true;
}

bool PlannerNode::on_modes(const GameModes& m, int64_t now_ns) {
  const char* why = "";
  const SampleCheck c = check_game_modes(m, problem_->game(), params_.car, &why);
  if (c != SampleCheck::kOk) {
    ++bad_modes_;
    log_drop(now_ns, "GameModes", c, why);
    return false;
  }
  if (has_modes_ && m.base_stamp_ns <= modes_base_ns_) return false;
  // One buffer per mode, rebuilt in place: on_modes() and tick() run on one thread, so the
  // planner never sees a half-written mode.
  for (int k = 0; k < MergeDims::N; ++k) game_.set_fixed(k, (m.fixed_agents >> k) & 1u);
  ModeSet set;
  set.num_modes = m.num_modes;
  for (int z = 0; z < set.num_modes; ++z) {
    LqGameSolution<MergeDims>* out = &buffers_[static_cast<std::size_t>(z)];
    const ModeSolution& ms = m.modes[static_cast<std::size_t>(z)];
    set.valid[z] = ms.valid;
    if (ms.valid) to_lq_solution(ms, game_, params_.car, m.beta, out);
    set.modes[z] = out;
  }
  set.base_ns = m.base_stamp_ns;
  planner_.set_modes(set);
  set_ = set;
  has_modes_ = true;
  modes_base_ns_ = m.base_stamp_ns;
  ++modes_received_;
  belief_.modes_base_stamp_ns = modes_base_ns_;
  return true;
}

bool PlannerNode::tick(int64_t now_ns) {
  // The newest joint observation: both cars, stamped by the older of the two.
  if (has_latest_[0] && has_latest_[1]) {
    const int64_t t = std::min(latest_[0].stamp_ns, latest_[1].stamp_ns);
    if (t > joint_ns_) {
      MergeState x;
      for (int i = 0; i < 2; ++i) {
        x.segment<car::kStateDim>(MergeDims::state_offset(i)) = to_car_state(latest_[i]);
      }
      planner_.observe(t, x);  // projects onto the lanes (or drops a non-finite state)
      joint_ns_ = t;
    }
  }
  // Nothing to publish before the first observation and the first modes: the tracker then has no
  // plan and commands nothing (rather than braking on a plan made of nothing).
  if (!planner_.has_observation() || !has_modes_) return false;
  // The rollout starts from the lane-projected state the planner uses.
  const MergeState& observed = planner_.observation();
  const int64_t observed_ns = planner_.observation_ns();

  const PlannerStep step = planner_.act(observed_ns);
  const bool fresh = step.ok && !step.stale;
  uint8_t flags = 0;
  if (fresh) {
    rollout(observed, step.tau, step);
    plan_.start_stamp_ns = observed_ns;
    plan_.mode_used = static_cast<int8_t>(step.mode_used);
    has_plan_ = true;
  } else {
    flags = step.stale ? kPlanStaleModes : kPlanPolicyFailed;
    const double span_s = plan_.dt_s * static_cast<double>(plan_.num_points - 1);
    // The tail ends by the clock (now), not by the observations: states that stop coming must
    // not stretch it.
    const double plan_age_s = static_cast<double>(now_ns - plan_.start_stamp_ns) * 1e-9;
    const bool tail_left = has_plan_ && plan_age_s < span_s && (plan_.flags & kPlanBrake) == 0;
    if (!tail_left) {
      // Keep braking from the plan we already brake along; start one only once.
      if (!has_plan_ || (plan_.flags & kPlanBrake) == 0 || plan_age_s >= span_s) {
        brake_rollout(observed);
        plan_.start_stamp_ns = observed_ns;
        plan_.mode_used = -1;
        has_plan_ = true;
      }
      flags |= kPlanBrake;
    }
  }
  plan_.flags = flags;
  plan_.stamp_ns = now_ns;
  plan_.seq = ++plan_seq_;

  belief_.stamp_ns = now_ns;
  belief_.seq = ++belief_seq_;
  belief_.observation_stamp_ns = observed_ns;
  const auto& b = planner_.belief();
  belief_.num_modes = static_cast<uint8_t>(b.num_modes());
  for (int z = 0; z < 2; ++z) belief_.probability[z] = z < b.num_modes() ? b.probability(z) : 0;
  belief_.other_steer_rate_radps = planner_.estimated_other_control()[car::kDzeta];
  belief_.other_accel_mps2 = planner_.estimated_other_control()[car::kAccel];
  const PlannerCounters& c = planner_.counters();
  belief_.belief_updates = static_cast<uint64_t>(c.belief_updates);
  belief_.degenerate_updates = static_cast<uint64_t>(c.degenerate_updates);
  belief_.invalid_observations = static_cast<uint64_t>(c.invalid_observations) + bad_states_;
  return true;
}

void PlannerNode::rollout(const MergeState& x0, int tau0, const PlannerStep& step) {
  const MergeGame& game = game_;
  const int T = game.horizon();
  const int ego = params_.car, other = 1 - ego;
  const int oe = MergeDims::state_offset(ego), oo = MergeDims::state_offset(other);
  const int ce = MergeDims::control_offset(ego), co = MergeDims::control_offset(other);
  const double dt = game.params().bicycle.dt_s;
  const MergeControl& lo = game.control_lower();
  const MergeControl& hi = game.control_upper();
  // The weights the planner's control came from (the strategy's, MergePlanner::act), held over the
  // rollout: the belief does not change within it.
  const double* w = step.weights.data();
  const int Z = set_.num_modes;
  const LqGameSolution<MergeDims>& followed = *set_.modes[step.mode_used];

  MergeState x = x0;
  CarControl u_ego = step.control;
  auto& pts = plan_.points;
  for (std::size_t k = 0; k < static_cast<std::size_t>(plan_.num_points); ++k) {
    const int tau = std::min(tau0 + static_cast<int>(k), T - 1);
    if (k > 0) {
      int taus[kMaxOrderModes];
      std::fill(taus, taus + kMaxOrderModes, tau);
      const EgoPolicy<MergeDims> pol =
          qmdp_policy<MergeDims>(set_.modes.data(), w, taus, Z, x, ego, followed.beta);
      if (pol.ok) {
        for (int j = 0; j < car::kControlDim; ++j) {
          u_ego[j] = std::clamp(pol.mean[j], lo[ce + j], hi[ce + j]);
        }
      }
    }
    PlanPoint& p = pts[k];
    p.px_m = x[oe + car::kPx];
    p.py_m = x[oe + car::kPy];
    p.heading_rad = x[oe + car::kTheta];
    p.speed_mps = x[oe + car::kV];
    p.steer_rad = x[oe + car::kZeta];
    p.steer_rate_radps = u_ego[car::kDzeta];
    p.accel_mps2 = u_ego[car::kAccel];
    // The other car at the followed mode's policy mean (a fixed car: braking to its standstill).
    const MergeControl u_all = followed.policy_mean(tau, x);
    CarControl u_other = game.fixed(other) ? fixed_car_control(x.segment<car::kStateDim>(oo),
                                                               game.params().fixed_decel_mps2, dt)
                                           : CarControl(u_all.segment<car::kControlDim>(co));
    for (int j = 0; j < car::kControlDim; ++j) {
      u_other[j] = std::clamp(u_other[j], lo[co + j], hi[co + j]);
    }
    CarState xn;
    game.bicycle(ego).integrate(x.segment<car::kStateDim>(oe), u_ego, dt, &xn);
    xn[car::kV] = std::max(0.0, xn[car::kV]);
    // The servo saturates at the vehicle's steering limit (the game's limit is a soft cost): a
    // rollout past it would be a plan no car can drive, and the tracker would drop it.
    xn[car::kZeta] = std::clamp(xn[car::kZeta], -steer_max_[0], steer_max_[0]);
    CarState yn;
    game.bicycle(other).integrate(x.segment<car::kStateDim>(oo), u_other, dt, &yn);
    yn[car::kV] = std::max(0.0, yn[car::kV]);
    yn[car::kZeta] = std::clamp(yn[car::kZeta], -steer_max_[1], steer_max_[1]);
    x.segment<car::kStateDim>(oe) = xn;
    x.segment<car::kStateDim>(oo) = yn;
  }
}

void PlannerNode::brake_rollout(const MergeState& x0) {
  const MergeGame& game = problem_->game();
  const int ego = params_.car;
  const int oe = MergeDims::state_offset(ego);
  const double dt = game.params().bicycle.dt_s;
  CarControl u;
  u[car::kDzeta] = 0.0;
  u[car::kAccel] = game.cost_params(ego).accel_min_bound_mps2;
  CarState x = x0.segment<car::kStateDim>(oe);
  for (int k = 0; k < plan_.num_points; ++k) {
    PlanPoint& p = plan_.points[static_cast<std::size_t>(k)];
    p.px_m = x[car::kPx];
    p.py_m = x[car::kPy];
    p.heading_rad = x[car::kTheta];
    p.speed_mps = x[car::kV];
    p.steer_rad = x[car::kZeta];
    p.steer_rate_radps = 0.0;
    p.accel_mps2 = x[car::kV] > 0 ? u[car::kAccel] : 0.0;
    CarState xn;
    game.bicycle(ego).integrate(x, x[car::kV] > 0 ? u : CarControl::Zero(), dt, &xn);
    xn[car::kV] = std::max(0.0, xn[car::kV]);
    x = xn;
  }
}

}  // namespace mpog::nodes
