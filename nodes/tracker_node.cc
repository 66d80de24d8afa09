#include "nodes/tracker_node.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>

#include "common/check.h"
#include "common/vehicle.h"

namespace mpog::nodes {

namespace {
// A crossing car whose rule's slack is below this counts as one this car yields to (latched by
// crossing_slack until it no longer applies): within half a metre of braking for it.
constexpr double kSafetyYieldSlackM = 0.5;

// A speed command ramped down at decel over dt (never below 0): both stop ramps (the watchdog's,
// the safety layer's).
double ramp_down(double speed_mps, double decel_mps2, double dt_s) {
  return std::max(0.0, speed_mps - decel_mps2 * dt_s);
}
}  // namespace

void validate(const TrackerParams& p) {
  MPOG_THROW_UNLESS(p.num_cars >= 1 && p.num_cars <= kMaxCars,
                    "num_cars must be in [1, " << kMaxCars << "], got " << p.num_cars);
  MPOG_THROW_UNLESS(p.car >= 0 && p.car < p.num_cars,
                    "car must be in [0, " << p.num_cars << "), got " << p.car);
  MPOG_THROW_UNLESS(p.wheelbase_m > 0, "wheelbase_m must be > 0, got " << p.wheelbase_m);
  MPOG_THROW_UNLESS(p.lookahead_s > 0, "lookahead_s must be > 0, got " << p.lookahead_s);
  MPOG_THROW_UNLESS(p.min_lookahead_m > 0,
                    "min_lookahead_m must be > 0, got " << p.min_lookahead_m);
  MPOG_THROW_UNLESS(p.speed_lead_s >= 0, "speed_lead_s must be >= 0, got " << p.speed_lead_s);
  MPOG_THROW_UNLESS(p.plan_timeout_s > 0, "plan_timeout_s must be > 0, got " << p.plan_timeout_s);
  MPOG_THROW_UNLESS(p.state_timeout_s > 0,
                    "state_timeout_s must be > 0, got " << p.state_timeout_s);
  MPOG_THROW_UNLESS(p.brake_decel_mps2 > 0,
                    "brake_decel_mps2 must be > 0, got " << p.brake_decel_mps2);
  MPOG_THROW_UNLESS(p.max_speed_mps > 0, "max_speed_mps must be > 0, got " << p.max_speed_mps);
  MPOG_THROW_UNLESS(p.max_steer_rad > 0, "max_steer_rad must be > 0, got " << p.max_steer_rad);
  MPOG_THROW_UNLESS(p.resume_fresh_plans >= 1 && p.resume_fresh_plans <= 1000,
                    "resume_fresh_plans must be in [1, 1000], got " << p.resume_fresh_plans);
  MPOG_THROW_UNLESS(p.max_clock_skew_s >= 0 && p.max_clock_skew_s <= 1.0,
                    "max_clock_skew_s must be in [0, 1], got " << p.max_clock_skew_s);
  const SafetyParams& f = p.safety;
  MPOG_THROW_UNLESS(std::isfinite(f.max_decel_mps2) && f.max_decel_mps2 > 0,
                    "safety.max_decel_mps2 must be > 0, got " << f.max_decel_mps2);
  MPOG_THROW_UNLESS(std::isfinite(f.reaction_time_s) && f.reaction_time_s >= 0,
                    "safety.reaction_time_s must be >= 0, got " << f.reaction_time_s);
  MPOG_THROW_UNLESS(std::isfinite(f.margin_m) && f.margin_m >= 0,
                    "safety.margin_m must be >= 0, got " << f.margin_m);
  MPOG_THROW_UNLESS(std::isfinite(f.radius_m) && f.radius_m > 0,
                    "safety.radius_m must be > 0, got " << f.radius_m);
  MPOG_THROW_UNLESS(f.other_state_timeout_s > 0,
                    "safety.other_state_timeout_s must be > 0, got " << f.other_state_timeout_s);
  MPOG_THROW_UNLESS(std::isfinite(p.horizon_s) && p.horizon_s > 0,
                    "horizon_s must be > 0, got " << p.horizon_s);
  const std::string bad = delay_error("command_delay_s", p.command_delay_s, p.horizon_s);
  MPOG_THROW_UNLESS(bad.empty(), bad);
  MPOG_THROW_UNLESS(std::isfinite(p.rate_hz) && p.rate_hz > 0,
                    "rate_hz must be > 0, got " << p.rate_hz);
  MPOG_THROW_UNLESS(f.num_lanes >= 0 && f.num_lanes <= kMaxLanes,
                    "safety.num_lanes must be in [0, " << kMaxLanes << "], got " << f.num_lanes);
}

TrackerNode::TrackerNode(const TrackerParams& params, hw::VescClient* vesc, const Clock* clock)
    : params_(params),
      vesc_(vesc),
      clock_(clock),
      command_delay_(static_cast<int64_t>(std::llround(params.command_delay_s * 1e9)),
                     DelayLine<Command>::capacity_for(params.command_delay_s, params.rate_hz)) {
  validate(params);
  MPOG_THROW_UNLESS(vesc != nullptr && clock != nullptr, "the tracker needs a VESC and a clock");
  status_.car_id = static_cast<uint8_t>(params.car);
  status_.watchdog = kWatchdogNoPlan;
  status_.plan_age_ns = -1;
  status_.state_age_ns = -1;
  max_skew_ns_ = static_cast<int64_t>(std::llround(params.max_clock_skew_s * 1e9));
}

double TrackerNode::safety_slack(int64_t now, double* gap_out, double* floor_out,
                                 uint32_t* yield_out) const {
  const SafetyParams& f = params_.safety;
  double worst = INFINITY;
  *gap_out = -1.0;
  *floor_out = 0.0;
  uint32_t dummy = 0;
  uint32_t* yield_mask = yield_out != nullptr ? yield_out : &dummy;
  *yield_mask = 0;
  // The braking rules that apply (slack < 0) each allow a speed no lower than their floor; all of
  // them hold at the lowest.
  double floor_min = std::numeric_limits<double>::infinity();
  if (!has_state_ || state_.lane_id >= f.num_lanes) return worst;
  const int li = state_.lane_id;
  const double pi = state_.s_m - f.conflict_s_m[static_cast<std::size_t>(li)];
  const double vi = std::max(0.0, state_.speed_mps);
  const double a2 = 2.0 * f.max_decel_mps2;
  const double di = vi * f.reaction_time_s + vi * vi / a2;
  for (int j = 0; j < params_.num_cars; ++j) {
    if (j == params_.car) continue;
    const Other& o = others_[static_cast<std::size_t>(j)];
    if (o.rx_ns < 0 || o.s.lane_id >= f.num_lanes) continue;
    if (static_cast<double>(remote_age_ns(now, o.rx_ns, o.s.stamp_ns)) * 1e-9 >
        f.other_state_timeout_s) {
      continue;
    }
    const int lj = o.s.lane_id;
    const double pj = o.s.s_m - f.conflict_s_m[static_cast<std::size_t>(lj)];
    const double vj = std::max(0.0, o.s.speed_mps);
    if (lj != li) {
      double floor = 0.0;
      const double crossing = crossing_slack(li, pi, vi, di, j, lj, pj, vj, &floor);
      if (crossing < kSafetyYieldSlackM) *yield_mask |= 1u << j;
      if (crossing < 0.0) floor_min = std::min(floor_min, floor);
      if (crossing < worst) {
        worst = crossing;
        *gap_out = f.box_start_m[static_cast<std::size_t>(li)][static_cast<std::size_t>(lj)] - pi;
      }
    }
    if (pj < pi || (pj == pi && j > params_.car)) continue;  // not ahead
    if (lj != li && (pj >= f.zone_end_m[static_cast<std::size_t>(lj)] ||
                     pi >= f.zone_end_m[static_cast<std::size_t>(li)])) {
      continue;  // their lanes have parted (past an intersection box)
    }
    // A car ahead counts when it is on the same lane, past the conflict point (on the shared
    // lane), being stopped by its own tracker, or slow inside the zone where the lanes meet (an
    // obstacle there); two moving cars still approaching the merge are the game's to order. And
    // only where this car could not stop before the zone.
    const double zone = f.zone_start_m[static_cast<std::size_t>(li)];
    const bool stopping = o.stop.stopped(now, f.peer_status_timeout_s);
    const bool obstacle =
        lj == li || pj >= 0.0 || stopping || (pj >= zone && vj < f.slow_speed_mps);
    if (!obstacle || (lj != li && pi + di + f.margin_m < zone)) continue;
    const double gap = pj - pi - vehicle::contact_distance_m(f.radius_m);
    const double slack = gap - (di - vj * vj / a2 + f.margin_m);
    if (slack < 0.0) floor_min = 0.0;  // this rule brakes to a stop
    if (slack < worst) {
      worst = slack;
      *gap_out = gap;
    }
  }
  *floor_out = std::isfinite(floor_min) ? floor_min : 0.0;
  return worst;
}

double TrackerNode::crossing_slack(int li, double pi, double vi, double di, int j, int lj,
                                   double pj, double vj, double* floor_mps) const {
  *floor_mps = 0.0;
  const SafetyParams& f = params_.safety;
  const std::size_t a = static_cast<std::size_t>(li), b = static_cast<std::size_t>(lj);
  const double bi = f.box_start_m[a][b], bj = f.box_start_m[b][a];
  const double si = bi - f.margin_m, ei = f.box_end_m[a][b] + f.margin_m;
  const double sj = bj - f.margin_m, ej = f.box_end_m[b][a] + f.margin_m;
  constexpr double kInf = std::numeric_limits<double>::infinity();
  // Not crossing lanes, this car in its box (it goes on: braking there helps no one), or car j
  // past its box (widened).
  if (!(bi < f.box_end_m[a][b]) || !(bj < f.box_end_m[b][a]) || pi >= bi || pj >= ej) {
    return kInf;
  }
  // Time to travel from p to q at speed v (0 once there; never when standing before it).
  auto time_to = [&](double p, double q, double v) {
    return p >= q ? 0.0 : (v > 0.0 ? (q - p) / v : kInf);
  };
  // When each arrives (at its widened box; inside that margin: at the box itself, so that a car
  // held at the edge does not count as arriving now) and leaves, at the present speeds.
  const double in_i = time_to(pi, pi >= si ? bi : si, vi);
  const double in_j = pj >= bj ? 0.0 : time_to(pj, pj >= sj ? bj : sj, vj);
  const double out_i = time_to(pi, ei, vi), out_j = time_to(pj, ej, vj);
  if (out_j <= in_i || out_i <= in_j) return kInf;  // one clears before the other arrives
  // Both would be in their boxes at once: who goes first. Car j when it is in its box, arrives
  // kCrossingTieS earlier, or within kCrossingTieS with the lower id, or when this car already
  // yields to it and does not arrive kCrossingTieS earlier: a near tie must not flip with each
  // speed change (both trackers decide it from the same states).
  constexpr double kTie = SafetyParams::kCrossingTieS;
  const bool yielding = ((yielding_to_ >> j) & 1u) != 0;
  const bool j_first = pj >= bj || in_j + kTie < in_i ||
                       (std::abs(in_j - in_i) <= kTie && (j < params_.car || yielding)) ||
                       (yielding && !(in_i + kTie < in_j));
  if (!j_first) return kInf;
  // Brake once this car is within its braking distance (its actuator's lag, the margin) of its
  // widened box, down to the speed at which it arrives there as car j leaves (it yields; it need
  // not stop unless car j stands); held at the edge.
  *floor_mps = std::isfinite(out_j) && pi < si ? (si - pi) / out_j : 0.0;
  const double slack = (si - pi) - (di + vi * SafetyParams::kActuatorLagS + f.margin_m);
  // Once yielding, held (the layer stays engaged and the floor sets the speed) until the rule no
  // longer applies: released by the slack, the plan's speed would come back and the ramp restart
  // from the measured speed at every re-engagement.
  return yielding ? std::min(slack, -1.0) : slack;
}

int64_t TrackerNode::remote_age_ns(int64_t now_ns, int64_t rx_ns, int64_t stamp_ns) const {
  return (now_ns - rx_ns) + std::max<int64_t>(0, (rx_ns - stamp_ns) - max_skew_ns_);
}

void TrackerNode::check_skew(const char* what, int64_t now_ns, int64_t stamp_ns) {
  const int64_t ahead = stamp_ns - now_ns;
  if (ahead <= max_skew_ns_) return;
  ++skewed_samples_;
  uint64_t suppressed = 0;
  if (skew_log_.allow(now_ns, &suppressed)) {
    spdlog::warn(
        "a {} stamped {:.1f} ms ahead of this clock: its sender's clock is off by more than the "
        "declared maximum skew ({:.1f} ms, max_clock_skew_s); staleness checks are not reliable "
        "beyond it ({} such samples so far)",
        what, static_cast<double>(ahead) * 1e-6, static_cast<double>(max_skew_ns_) * 1e-6,
        skewed_samples_);
  }
}

void TrackerNode::log_drop(const char* what, SampleCheck c, const char* why) {
  uint64_t suppressed = 0;
  if (drop_log_.allow(clock_->now_ns(), &suppressed)) {
    spdlog::warn("dropped a {} sample: {} ({}); {} more dropped since the last message", what,
                 to_string(c), why, suppressed);
  }
}

bool TrackerNode::on_state(const VehicleState& s) {
  const SampleCheck c = check_vehicle_state(s, params_.num_cars);
  if (c != SampleCheck::kOk) {
    ++bad_states_;
    log_drop("VehicleState", c, "check_vehicle_state");
    return false;
  }
  Other& o = others_[s.car_id];
  if (o.rx_ns < 0 || s.stamp_ns > o.s.stamp_ns) {  // every car's newest, for the safety layer
    o.s = s;
    o.rx_ns = clock_->now_ns();
  }
  if (s.car_id != params_.car) return false;
  if (has_state_ && s.stamp_ns <= state_.stamp_ns) return false;  // old or repeated
  state_ = s;
  has_state_ = true;
  state_rx_ns_ = clock_->now_ns();
  check_skew("VehicleState", state_rx_ns_, s.stamp_ns);
  state_used_ = false;
  return true;
}

bool TrackerNode::on_peer_status(const TrackerStatus& s) {
  if (s.car_id == params_.car || s.car_id >= params_.num_cars) return false;
  Other& o = others_[s.car_id];
  o.stop.on_status(s, clock_->now_ns());
  return true;
}

bool TrackerNode::on_plan(const EgoPlan& p, const WriterId* writer) {
  if (p.car_id != params_.car) return false;  // another car's plan (one keyed topic for all)
  if (writer != nullptr) {
    const int64_t now = clock_->now_ns();
    const bool current_active = has_writer_ && plan_rx_ns_ >= 0 &&
                                static_cast<double>(now - plan_rx_ns_) * 1e-9 <= kWriterSwitchS;
    if (current_active && *writer != writer_) {
      ++foreign_plans_;
      uint64_t suppressed = 0;
      if (foreign_log_.allow(now, &suppressed)) {
        spdlog::warn(
            "a plan for car {} from a second writer while its planner writes: dropped ({} so far; "
            "one planner per car)",
            params_.car, foreign_plans_);
      }
      return false;
    }
    if (!has_writer_ || *writer != writer_) {
      if (has_writer_) spdlog::info("car {}'s plans now come from a new writer", params_.car);
      writer_ = *writer;
      has_writer_ = true;
    }
  }
  const char* why = "";
  const SampleCheck c = check_plan(p, params_.car, &why);
  if (c != SampleCheck::kOk) {
    ++bad_plans_;
    log_drop("EgoPlan", c, why);
    return false;
  }
  const bool newer = !has_plan_ || p.stamp_ns > plan_.stamp_ns;
  if (has_plan_ && p.seq <= plan_.seq) {
    ++plan_seq_regressions_;
    uint64_t suppressed = 0;
    if (seq_log_.allow(clock_->now_ns(), &suppressed)) {
      spdlog::warn(
          "EgoPlan seq {} after {}: a restarted planner or a second writer of car {}'s "
          "plans ({} regressions so far)",
          p.seq, plan_.seq, params_.car, plan_seq_regressions_);
    }
  }
  plan_ = p;  // a fixed-capacity copy: no allocation
  has_plan_ = true;
  const int64_t now = clock_->now_ns();
  plan_rx_ns_ = now;
  check_skew("EgoPlan", now, p.stamp_ns);
  // A fresh plan counts toward releasing a latched stop (a repeated or old one does not).
  const double age_s = static_cast<double>(remote_age_ns(now, now, p.stamp_ns)) * 1e-9;
  if (latched_ && newer && age_s <= params_.plan_timeout_s) ++fresh_plans_;
  return true;
}

void TrackerNode::report(int64_t now, uint8_t wd, int64_t plan_age, int64_t state_age) {
  status_.stamp_ns = now;
  status_.seq = ++seq_;
  status_.watchdog = wd;
  status_.plan_age_ns = plan_age;
  status_.state_age_ns = state_age;
  status_.bad_states = bad_states_;
  status_.bad_plans = bad_plans_;
  status_.watchdog_stops = watchdog_stops_;
  status_.last_stop_cause = last_stop_cause_;
  status_.resumes = resumes_;
  status_.plan_seq_regressions = plan_seq_regressions_;
  status_.skewed_samples = skewed_samples_;
  status_.safety_override = safety_engaged_;
  status_.safety_overrides = safety_overrides_;
  status_.foreign_plans = foreign_plans_;
}

PlanPoint TrackerNode::plan_at(int64_t t_ns, bool* beyond) const {
  const auto& pts = plan_.points;
  // Time since the plan's first point: its age (remote_age_ns) plus how much older its start is
  // than its stamp (both of the planner's message).
  const int64_t since_start =
      remote_age_ns(t_ns, plan_rx_ns_, plan_.stamp_ns) + (plan_.stamp_ns - plan_.start_stamp_ns);
  const double f = static_cast<double>(since_start) * 1e-9 / plan_.dt_s;
  const int last = plan_.num_points - 1;
  *beyond = f > last;
  if (f <= 0 || last == 0) return pts[0];
  if (f >= last) return pts[static_cast<std::size_t>(last)];
  const int k = static_cast<int>(std::floor(f));
  const double w = f - k;
  const PlanPoint& a = pts[static_cast<std::size_t>(k)];
  const PlanPoint& b = pts[static_cast<std::size_t>(k + 1)];
  PlanPoint q = a;
  q.px_m = a.px_m + w * (b.px_m - a.px_m);
  q.py_m = a.py_m + w * (b.py_m - a.py_m);
  q.speed_mps = a.speed_mps + w * (b.speed_mps - a.speed_mps);
  q.steer_rad = a.steer_rad + w * (b.steer_rad - a.steer_rad);
  double dh = b.heading_rad - a.heading_rad;
  dh = std::atan2(std::sin(dh), std::cos(dh));
  q.heading_rad = a.heading_rad + w * dh;
  return q;
}

void TrackerNode::tick() {
  const int64_t now = clock_->now_ns();
  // Time since the last tick (its status stamp): what the stop ramps decelerate over.
  const double tick_dt_s = status_.stamp_ns > 0
                               ? std::max(0.0, static_cast<double>(now - status_.stamp_ns) * 1e-9)
                               : 0.01;
  vesc_->poll();
  const int64_t plan_age = has_plan_ ? remote_age_ns(now, plan_rx_ns_, plan_.stamp_ns) : -1;
  const int64_t state_age = has_state_ ? remote_age_ns(now, state_rx_ns_, state_.stamp_ns) : -1;
  uint8_t wd = kWatchdogOk;
  if (!has_plan_) {
    wd = kWatchdogNoPlan;
  } else if (static_cast<double>(plan_age) * 1e-9 > params_.plan_timeout_s) {
    wd = kWatchdogStalePlan;
  } else if (!has_state_ || static_cast<double>(state_age) * 1e-9 > params_.state_timeout_s) {
    wd = kWatchdogNoState;
  } else if ((plan_.flags & kPlanBrake) != 0) {
    wd = kWatchdogPlanBrake;
  }
  // Latching: a stale-plan / no-state stop of a car that was driven holds until the resume
  // condition (resume_fresh_plans consecutive fresh plans, with a fresh state) holds.
  if ((wd == kWatchdogStalePlan || wd == kWatchdogNoState) && commanded_) {
    if (!latched_) {
      latched_ = true;
      ++watchdog_stops_;
      last_stop_cause_ = wd;
      spdlog::warn("watchdog stop ({}): latched until {} consecutive fresh plans",
                   wd == kWatchdogStalePlan ? "stale plan" : "no fresh state",
                   params_.resume_fresh_plans);
    }
    fresh_plans_ = 0;
  } else if (latched_ && wd == kWatchdogOk) {
    // The resume condition: a clear path (the safety layer sees no car ahead too close) and
    // resume_fresh_plans consecutive fresh plans, or an explicit resume command.
    double gap = -1.0;
    double floor = 0.0;
    const bool clear = !params_.safety.enabled || safety_slack(now, &gap, &floor) >= 0.0;
    if (clear && (fresh_plans_ >= params_.resume_fresh_plans || resume_requested_)) {
      latched_ = false;
      ++resumes_;
      if (resume_requested_) {
        spdlog::info("latched stop released by a resume command ({} fresh plans)", fresh_plans_);
      } else {
        spdlog::info("latched stop released after {} fresh plans", fresh_plans_);
      }
    } else {
      if (resume_requested_) spdlog::warn("resume command refused: a car ahead is too close");
      wd = kWatchdogLatched;
    }
  } else if (latched_ && resume_requested_) {
    spdlog::warn("resume command refused: no fresh plan and own state");
  }
  resume_requested_ = false;

  double speed_cmd = 0.0;
  double steer_cmd = steer_cmd_rad_;
  double cross_track = 0.0, speed_err = 0.0;
  if (wd == kWatchdogOk) {
    ramping_ = false;
    bool beyond = false;
    const PlanPoint ref = plan_at(now, &beyond);
    const PlanPoint ahead_v =
        plan_at(now + static_cast<int64_t>(params_.speed_lead_s * 1e9), &beyond);
    speed_cmd = std::clamp(ahead_v.speed_mps, 0.0, params_.max_speed_mps);
    const double x = state_.px_m, y = state_.py_m, th = state_.heading_rad;
    cross_track = std::hypot(ref.px_m - x, ref.py_m - y);
    speed_err = ref.speed_mps - state_.speed_mps;
    // Pure pursuit toward the plan's point lookahead_s ahead, pushed out along its heading to at
    // least min_lookahead_m from the car.
    PlanPoint target = plan_at(now + static_cast<int64_t>(params_.lookahead_s * 1e9), &beyond);
    double dx = target.px_m - x, dy = target.py_m - y;
    double ld = std::hypot(dx, dy);
    if (ld < params_.min_lookahead_m) {
      const double extra = params_.min_lookahead_m - ld;
      dx += extra * std::cos(target.heading_rad);
      dy += extra * std::sin(target.heading_rad);
      ld = std::hypot(dx, dy);
    }
    const double lx = std::cos(th) * dx + std::sin(th) * dy;
    const double ly = -std::sin(th) * dx + std::cos(th) * dy;
    const double alpha = std::atan2(ly, lx);
    steer_cmd = std::atan2(2.0 * params_.wheelbase_m * std::sin(alpha), ld);
    steer_cmd = std::clamp(steer_cmd, -params_.max_steer_rad, params_.max_steer_rad);
    // The safety layer: independent of the plan, from every car's observed state.
    if (params_.safety.enabled) {
      double gap = -1.0, floor = 0.0;
      uint32_t yield = 0;
      const double slack = safety_slack(now, &gap, &floor, &yield);
      // The crossing cars this car yields to (or is about to): held while the rule applies.
      yielding_to_ = yield;
      status_.safety_gap_m = gap;
      if (!safety_engaged_ && slack < 0) {
        safety_engaged_ = true;
        ++safety_overrides_;
        safety_ramp_mps_ = std::clamp(state_.speed_mps, 0.0, params_.max_speed_mps);
        spdlog::warn("safety layer: braking for the car ahead (gap {:.2f} m, short by {:.2f} m)",
                     gap, -slack);
      } else if (safety_engaged_ && slack > SafetyParams::kReleaseHysteresisM) {
        safety_engaged_ = false;
        spdlog::info("safety layer: released (gap {:.2f} m)", gap);
      }
      if (safety_engaged_) {
        safety_ramp_mps_ = ramp_down(safety_ramp_mps_, params_.safety.max_decel_mps2, tick_dt_s);
        speed_cmd = std::min(speed_cmd, std::max(safety_ramp_mps_, floor));
      }
    }
  } else if (wd == kWatchdogNoPlan || (!has_state_ && !commanded_)) {
    // No plan has ever arrived, or no own state yet and nothing commanded so far (there is no
    // speed to ramp down from): command nothing. The motor stays released (a car at rest stays
    // at rest; the VESC's own timeout releases a motor that was driven before).
    ramping_ = false;
    report(now, wd, plan_age, state_age);
    status_.state_to_command_ns = -1;
    state_used_ = true;
    if (command_delay_.enabled()) send_due(now);
    return;
  } else {
    // Stop ramp from the speed measured when it began (or the last command).
    if (!ramping_) {
      ramping_ = true;
      const double v0 = has_state_ ? state_.speed_mps : status_.speed_cmd_mps;
      ramp_speed_mps_ = std::clamp(v0, 0.0, params_.max_speed_mps);
    }
    ramp_speed_mps_ = ramp_down(ramp_speed_mps_, params_.brake_decel_mps2, tick_dt_s);
    speed_cmd = ramp_speed_mps_;
  }

  // Last line of defence: nothing non-finite reaches the motor.
  if (!std::isfinite(speed_cmd)) speed_cmd = 0.0;
  if (!std::isfinite(steer_cmd)) steer_cmd = 0.0;
  commanded_ = true;
  const int64_t from_state = has_state_ && !state_used_ ? state_.stamp_ns : -1;
  steer_cmd_rad_ = steer_cmd;
  report(now, wd, plan_age, state_age);
  status_.speed_cmd_mps = speed_cmd;  // what this tick decided (with a command delay: sent later)
  status_.steer_cmd_rad = steer_cmd;
  status_.cross_track_error_m = cross_track;
  status_.speed_error_mps = speed_err;
  state_used_ = true;
  if (command_delay_.enabled()) {
    uint64_t suppressed = 0;
    if (!command_delay_.push(now, {speed_cmd, steer_cmd, from_state}) &&
        drop_log_.allow(now, &suppressed)) {
      spdlog::warn("command delay line full ({} commands): a command dropped ({} so far)",
                   command_delay_.capacity(), command_delay_.overflows());
    }
    send_due(now);
  } else {
    const hw::CommandStatus a = vesc_->set_speed(speed_cmd);
    const hw::CommandStatus b = vesc_->set_steering_angle(steer_cmd);
    if (a != hw::CommandStatus::kSent) ++command_failures_;
    if (b != hw::CommandStatus::kSent) ++command_failures_;
    // From the sample's stamp (the plant's / mocap's measurement time, same monotonic clock on
    // one machine) to the command on the bus; only for the tick a new state triggered.
    status_.state_to_command_ns = from_state >= 0 ? clock_->now_ns() - from_state : -1;
  }
  const hw::VescHealth health = vesc_->health();
  status_.commands_sent = health.counters.commands_sent;
  status_.command_failures = command_failures_;
  status_.can_bus_state = static_cast<uint8_t>(health.bus.state);
  status_.vesc_status_fresh = health.status_fresh;
  status_.vesc_speed_mps = vesc_->feedback().speed_mps;
}

void TrackerNode::send_due(int64_t now) {
  status_.state_to_command_ns = -1;
  Command c;
  while (command_delay_.pop_due(now, &c)) {  // every due command, in issue order
    const hw::CommandStatus a = vesc_->set_speed(c.speed_mps);
    const hw::CommandStatus b = vesc_->set_steering_angle(c.steer_rad);
    if (a != hw::CommandStatus::kSent) ++command_failures_;
    if (b != hw::CommandStatus::kSent) ++command_failures_;
    status_.state_to_command_ns = c.state_stamp_ns >= 0 ? clock_->now_ns() - c.state_stamp_ns : -1;
  }
}

}  // namespace mpog::nodes
