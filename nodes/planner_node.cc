#include "nodes/planner_node.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "common/check.h"
#include "common/qmdp.h"

namespace mpog::nodes {

void validate(const PlannerNodeParams& p, int num_cars) {
  MPOG_THROW_UNLESS(p.car >= 0 && p.car < num_cars,
                    "car must be in [0, " << num_cars - 1 << "], got " << p.car);
  MPOG_THROW_UNLESS(p.plan_steps >= 2 && p.plan_steps <= kMaxPlanPoints,
                    "plan_steps must be in [2, " << kMaxPlanPoints << "], got " << p.plan_steps);
  MPOG_THROW_UNLESS(std::isfinite(p.stale_modes_s) && p.stale_modes_s > 0,
                    "stale_modes_s must be > 0, got " << p.stale_modes_s);
  MPOG_THROW_UNLESS(std::isfinite(p.plan_delay_s) && p.plan_delay_s >= 0,
                    "plan_delay_s must be >= 0, got " << p.plan_delay_s);
  MPOG_THROW_UNLESS(std::isfinite(p.rate_hz) && p.rate_hz > 0,
                    "rate_hz must be > 0, got " << p.rate_hz);
}

namespace {
PlannerParams planner_params(const PlannerNodeParams& p, int num_cars) {
  validate(p, num_cars);
  PlannerParams q;
  q.car = p.car;
  q.strategy = p.strategy;
  q.inference = p.inference;
  q.stale_after_s = p.stale_modes_s;
  return q;
}
}  // namespace

template <int N>
PlannerNode<N>::PlannerNode(const CarProblem<N>* problem, const PlannerNodeParams& params)
    : problem_(problem),
      params_(params),
      game_(problem->game()),
      planner_(&problem->game(), planner_params(params, N)),
      orders_(strategy(params.strategy).orders(problem->table(), params.car)),
      delay_(static_cast<int64_t>(std::llround(params.plan_delay_s * 1e9)),
             DelayLine<EgoPlan>::capacity_for(params.plan_delay_s, params.rate_hz)) {
  const int T = problem->game().horizon();
  const std::string bad =
      delay_error("plan_delay_s", params.plan_delay_s, T * problem->game().params().bicycle.dt_s);
  MPOG_THROW_UNLESS(bad.empty(), bad);
  buffers_.reserve(orders_.size());
  for (std::size_t z = 0; z < orders_.size(); ++z) buffers_.emplace_back(T);
  plan_.car_id = static_cast<uint8_t>(params.car);
  plan_.strategy = static_cast<uint8_t>(params.strategy);
  plan_.dt_s = problem->game().params().bicycle.dt_s;
  plan_.num_points = params.plan_steps;
  plan_.mode_used = -1;
  for (int k = 0; k < N; ++k) {
    steer_max_[static_cast<std::size_t>(k)] = problem->game().cost_params(k).max_steer_rad;
  }
  belief_.car_id = static_cast<uint8_t>(params.car);
  belief_.num_agents = static_cast<uint8_t>(N);
  for (std::size_t z = 0; z < orders_.size(); ++z) {
    belief_.order[z] = static_cast<int8_t>(orders_[z]);
  }
}

template <int N>
void PlannerNode<N>::log_drop(int64_t now_ns, const char* what, SampleCheck c, const char* why) {
  uint64_t suppressed = 0;
  if (drop_log_.allow(now_ns, &suppressed)) {
    spdlog::warn("dropped a {} sample: {} ({}); {} more dropped since the last message", what,
                 to_string(c), why, suppressed);
  }
}

template <int N>
bool PlannerNode<N>::on_state(const VehicleState& s, int64_t now_ns) {
  const SampleCheck c = check_vehicle_state(s, N);
  if (c != SampleCheck::kOk) {
    ++bad_states_;
    log_drop(now_ns, "VehicleState", c, "check_vehicle_state");
    return false;
  }
  const std::size_t k = s.car_id;
  if (has_latest_[k] && s.stamp_ns <= latest_[k].stamp_ns) return false;
  latest_[k] = s;
  has_latest_[k] = true;
  return true;
}

template <int N>
bool PlannerNode<N>::on_status(const TrackerStatus& s, int64_t now_ns) {
  if (s.car_id >= N || s.car_id == params_.car) return false;
  PeerStop& d = drive_[s.car_id];
  d.on_status(s, now_ns);
  d.stopping = !driven_by_plan(s);
  return true;
}

template <int N>
bool PlannerNode<N>::on_modes(const GameModes& m, int64_t now_ns) {
  const char* why = "";
  SampleCheck c = check_game_modes<N>(m, problem_->game(), params_.car, &why);
  if (c == SampleCheck::kOk) {
    // The modes this car's strategy solves, each its own passing order (their index is their
    // meaning to the belief).
    bool same = m.num_modes == static_cast<int>(orders_.size());
    for (int z = 0; same && z < m.num_modes; ++z) {
      same = m.modes[static_cast<std::size_t>(z)].order == orders_[static_cast<std::size_t>(z)];
    }
    if (!same) {
      c = SampleCheck::kImpossible;
      why = "modes (not the passing orders this car's strategy solves)";
    }
  }
  if (c != SampleCheck::kOk) {
    ++bad_modes_;
    log_drop(now_ns, "GameModes", c, why);
    return false;
  }
  if (has_modes_ && m.base_stamp_ns <= modes_base_ns_) return false;
  // One buffer per mode, rebuilt in place: on_modes() and tick() run on one thread, so the
  // planner never sees a half-written mode.
  for (int k = 0; k < N; ++k) game_.set_fixed(k, (m.fixed_agents >> k) & 1u);
  CarModeSet<N> set;
  set.num_modes = m.num_modes;
  for (int z = 0; z < set.num_modes; ++z) {
    LqGameSolution<D>* out = &buffers_[static_cast<std::size_t>(z)];
    const ModeSolution& ms = m.modes[static_cast<std::size_t>(z)];
    bool valid = ms.valid;
    if (valid && to_lq_solution<N>(ms, game_, m.beta, out) != LqStatus::kOk) {
      ++failed_passes_;
      valid = false;
    }
    set.valid[static_cast<std::size_t>(z)] = valid;
    set.modes[static_cast<std::size_t>(z)] = out;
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

template <int N>
bool PlannerNode<N>::tick(int64_t now_ns) {
  const bool built = build(now_ns);
  if (!delay_.enabled()) return built;
  uint64_t suppressed = 0;
  if (built && !delay_.push(now_ns, plan_) && drop_log_.allow(now_ns, &suppressed)) {
    spdlog::warn("plan delay line full ({} plans): plan {} dropped ({} so far)", delay_.capacity(),
                 plan_.seq, delay_.overflows());
  }
  // The newest plan due (in a loop that fell behind, older due ones are superseded by it).
  bool due = false;
  while (delay_.pop_due(now_ns, &delayed_)) due = true;
  if (due) delayed_.stamp_ns = now_ns;  // its publication time (the tracker's watchdog)
  return due;
}

template <int N>
bool PlannerNode<N>::build(int64_t now_ns) {
  // The newest joint observation: every car, stamped by the oldest of their samples.
  bool joint = true;
  int64_t t = INT64_MAX;
  for (int i = 0; i < N; ++i) {
    joint = joint && has_latest_[static_cast<std::size_t>(i)];
    if (joint) t = std::min(t, latest_[static_cast<std::size_t>(i)].stamp_ns);
  }
  if (joint) {
    if (t > joint_ns_) {
      State x;
      for (int i = 0; i < N; ++i) {
        x.template segment<car::kStateDim>(D::state_offset(i)) =
            to_car_state(latest_[static_cast<std::size_t>(i)]);
      }
      unsigned no_evidence = 0;
      for (int i = 0; i < N; ++i) {
        // A car held at its start by the plant (kStateHeld) does not move whatever its stack
        // commands: no evidence either.
        if (drive_[static_cast<std::size_t>(i)].stopped(now_ns, kPeerStatusTimeoutS) ||
            (latest_[static_cast<std::size_t>(i)].flags & kStateHeld) != 0) {
          no_evidence |= 1u << i;
        }
      }
      planner_.set_no_evidence(no_evidence);
      planner_.observe(t, x);  // projects onto the lanes (or drops a non-finite state)
      joint_ns_ = t;
    }
  }
  // Nothing to publish before the first observation and the first modes: the tracker then has no
  // plan and commands nothing (rather than braking on a plan made of nothing).
  if (!planner_.has_observation() || !has_modes_) return false;
  // The rollout starts from the lane-projected state the planner uses.
  const State& observed = planner_.observation();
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
  for (int z = 0; z < kMaxModes; ++z) {
    belief_.probability[static_cast<std::size_t>(z)] = z < b.num_modes() ? b.probability(z) : 0;
  }
  for (int k = 0; k < N; ++k) {
    const CarControl u = k == params_.car ? CarControl::Zero() : planner_.estimated_control(k);
    belief_.estimated_steer_rate_radps[static_cast<std::size_t>(k)] = u[car::kDzeta];
    belief_.estimated_accel_mps2[static_cast<std::size_t>(k)] = u[car::kAccel];
  }
  const PlannerCounters& c = planner_.counters();
  belief_.belief_updates = static_cast<uint64_t>(c.belief_updates);
  belief_.degenerate_updates = static_cast<uint64_t>(c.degenerate_updates);
  belief_.no_evidence_updates = static_cast<uint64_t>(c.no_evidence_updates);
  belief_.invalid_observations = static_cast<uint64_t>(c.invalid_observations) + bad_states_;
  return true;
}

template <int N>
void PlannerNode<N>::rollout(const State& x0, int tau0, const PlannerStep& step) {
  const CarGame<N>& game = game_;
  const int T = game.horizon();
  const int ego = params_.car;
  const int oe = D::state_offset(ego);
  const int ce = D::control_offset(ego);
  const double dt = game.params().bicycle.dt_s;
  const Control& lo = game.control_lower();
  const Control& hi = game.control_upper();
  // The weights the planner's control came from (the strategy's, CarPlanner::act), held over the
  // rollout: the belief does not change within it.
  const double* w = step.weights.data();
  const int Z = set_.num_modes;
  const LqGameSolution<D>& followed = *set_.modes[static_cast<std::size_t>(step.mode_used)];

  State x = x0;
  CarControl u_ego = step.control;
  auto& pts = plan_.points;
  for (std::size_t k = 0; k < static_cast<std::size_t>(plan_.num_points); ++k) {
    const int tau = std::min(tau0 + static_cast<int>(k), T - 1);
    if (k > 0) {
      int taus[kMaxModes];
      std::fill(taus, taus + kMaxModes, tau);
      const EgoPolicy<D> pol = qmdp_policy<D>(set_.modes.data(), w, taus, Z, x, ego, followed.beta);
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
    // Every other car at the followed mode's policy mean (a fixed car: braking to its standstill).
    const Control u_all = followed.policy_mean(tau, x);
    State xn = x;
    for (int i = 0; i < N; ++i) {
      const int oi = D::state_offset(i), ci = D::control_offset(i);
      CarControl u = u_ego;
      if (i != ego) {
        u = game.fixed(i) ? fixed_car_control(x.template segment<car::kStateDim>(oi),
                                              game.params().fixed_decel_mps2, dt)
                          : CarControl(u_all.template segment<car::kControlDim>(ci));
        for (int j = 0; j < car::kControlDim; ++j) u[j] = std::clamp(u[j], lo[ci + j], hi[ci + j]);
      }
      CarState yn;
      game.bicycle(i).integrate(x.template segment<car::kStateDim>(oi), u, dt, &yn);
      yn[car::kV] = std::max(0.0, yn[car::kV]);
      // The servo saturates at the vehicle's steering limit (the game's limit is a soft cost): a
      // rollout past it would be a plan no car can drive, and the tracker would drop it.
      const double steer_max = steer_max_[static_cast<std::size_t>(i)];
      yn[car::kZeta] = std::clamp(yn[car::kZeta], -steer_max, steer_max);
      xn.template segment<car::kStateDim>(oi) = yn;
    }
    x = xn;
  }
}

template <int N>
void PlannerNode<N>::brake_rollout(const State& x0) {
  const CarGame<N>& game = problem_->game();
  const int ego = params_.car;
  const int oe = D::state_offset(ego);
  const double dt = game.params().bicycle.dt_s;
  CarControl u;
  u[car::kDzeta] = 0.0;
  u[car::kAccel] = game.cost_params(ego).accel_min_bound_mps2;
  CarState x = x0.template segment<car::kStateDim>(oe);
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

template class PlannerNode<2>;
template class PlannerNode<3>;
template class PlannerNode<4>;

}  // namespace mpog::nodes
