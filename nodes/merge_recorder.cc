#include "nodes/merge_recorder.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <utility>

#include "common/check.h"
#include "common/vehicle.h"
#include "runtime/loop.h"

namespace mpog::nodes {

MergeRecorder::MergeRecorder(Road road, const RecorderParams& params)
    : road_(std::move(road)), params_(params) {
  MPOG_THROW_UNLESS(!road_.lanes.empty() && road_.conflict_s_m.size() == road_.lanes.size(),
                    "the recorder's road needs one conflict arclength per lane, got "
                        << road_.conflict_s_m.size() << " for " << road_.lanes.size() << " lanes");
  MPOG_THROW_UNLESS(params.num_cars >= 2 && params.num_cars <= kMaxPlayers,
                    "num_cars must be in [2, " << kMaxPlayers << "], got " << params.num_cars);
  MPOG_THROW_UNLESS(std::isfinite(params.oscillation_rate_hz) && params.oscillation_rate_hz >= 0,
                    "oscillation_rate_hz must be >= 0, got " << params.oscillation_rate_hz);
  MPOG_THROW_UNLESS(std::isfinite(params.oscillation_window_s) && params.oscillation_window_s > 0,
                    "oscillation_window_s must be > 0, got " << params.oscillation_window_s);
  MPOG_THROW_UNLESS(std::isfinite(params.oscillation_min_hz) && params.oscillation_min_hz >= 0,
                    "oscillation_min_hz must be >= 0, got " << params.oscillation_min_hz);
  belief_final_.fill(NAN);
  latency_ns_.reserve(1 << 16);
  // The sample times n / rate below the window's end (the simulator's ticks t < window).
  ego_accel_capacity_ = static_cast<std::size_t>(
      std::ceil(params.oscillation_window_s * params.oscillation_rate_hz - 1e-9));
  ego_accel_samples_.reserve(ego_accel_capacity_);
}

void MergeRecorder::sample_ego_accel(double t_s, double accel_mps2) {
  // Sample times before this state's take the previous state's value; one at its time, its own.
  constexpr double kSameTime = 1e-9;
  while (ego_accel_samples_.size() < ego_accel_capacity_) {
    const double g = static_cast<double>(ego_accel_samples_.size()) / params_.oscillation_rate_hz;
    if (g < t_s - kSameTime) {
      ego_accel_samples_.push_back(ego_accel_last_);
    } else {
      if (g <= t_s + kSameTime) ego_accel_samples_.push_back(accel_mps2);
      break;
    }
  }
  ego_accel_last_ = accel_mps2;
}

double MergeRecorder::conflict_s(int k) const {
  const int lane = latest_[static_cast<std::size_t>(k)].lane_id;
  // A state without a lane (kNoLane) or of a lane this road does not have: the first lane's.
  return road_.conflict_s_m[lane < static_cast<int>(road_.conflict_s_m.size())
                                ? static_cast<std::size_t>(lane)
                                : 0];
}

bool MergeRecorder::all_seen() const {
  for (int i = 0; i < params_.num_cars; ++i) {
    if (!has_[i]) return false;
  }
  return true;
}

bool MergeRecorder::passed_before(int i, int j) const {
  if (pass_s_[i] < 0 || pass_s_[j] < 0) return false;
  if (pass_s_[i] != pass_s_[j]) return pass_s_[i] < pass_s_[j];
  return pass_excess_m_[i] > pass_excess_m_[j];
}

void MergeRecorder::on_state(const VehicleState& s) {
  const int n = params_.num_cars;
  if (check_vehicle_state(s, n) != SampleCheck::kOk) {
    if (s.car_id < n) ++bad_states_[s.car_id];
    return;
  }
  const int k = s.car_id;
  if ((s.flags & kStateHeld) != 0) {
    ++held_samples_[k];
    return;
  }
  if (has_[k] && s.stamp_ns <= latest_[k].stamp_ns) return;
  latest_[k] = s;
  has_[k] = true;
  ++samples_[k];
  const bool joint_start = t0_ns_ < 0;
  if (joint_start) {
    if (!all_seen()) return;
    t0_ns_ = latest_[0].stamp_ns;
    for (int i = 1; i < n; ++i) t0_ns_ = std::min(t0_ns_, latest_[i].stamp_ns);
  }
  last_ns_ = std::max(last_ns_, s.stamp_ns);
  const double t_s = static_cast<double>(s.stamp_ns - t0_ns_) * 1e-9;
  if (joint_start) {
    ego_accel_last_ = latest_[0].accel_mps2;
    sample_ego_accel(static_cast<double>(latest_[0].stamp_ns - t0_ns_) * 1e-9,
                     latest_[0].accel_mps2);
  } else if (k == 0) {
    sample_ego_accel(t_s, s.accel_mps2);
  }
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      const double d =
          std::hypot(latest_[i].px_m - latest_[j].px_m, latest_[i].py_m - latest_[j].py_m);
      min_dist_m_ = std::min(min_dist_m_, d);
      if (d < vehicle::contact_distance_m(params_.car_radius_m)) collision_ = true;
    }
  }
  // A car crosses at its first sample at or past the merge point; at the joint start every car
  // already past it crosses then (pass_order puts the one further past first).
  for (int i = 0; i < n; ++i) {
    const double conflict = conflict_s(i);
    if ((i == k || joint_start) && pass_s_[i] < 0 && latest_[i].s_m >= conflict) {
      pass_s_[i] = t_s;
      pass_excess_m_[i] = latest_[i].s_m - conflict;
    }
  }
  if (s.s_m < conflict_s(k) && s.speed_mps < params_.freeze_speed_mps) freeze_ = true;
  if (has_accel_[k]) {
    const double da = std::abs(s.accel_mps2 - last_accel_[k]);
    accel_tv_[k] += da;
    const double dt = static_cast<double>(s.stamp_ns - last_accel_ns_[k]) * 1e-9;
    if (dt > 0) peak_jerk_[k] = std::max(peak_jerk_[k], da / dt);
  }
  last_accel_[k] = s.accel_mps2;
  last_accel_ns_[k] = s.stamp_ns;
  has_accel_[k] = true;
  max_speed_[k] = std::max(max_speed_[k], s.speed_mps);
  if (std::abs(s.speed_mps) < params_.stopped_speed_mps) {
    if (stopped_since_s_[k] < 0) stopped_since_s_[k] = t_s;
  } else {
    stopped_since_s_[k] = -1;
  }
}

void MergeRecorder::on_belief(const Belief& b) {
  if (b.car_id != 0) return;                  // the ego's belief, as mpog-sim reports it
  if (b.stamp_ns < belief_stamp_ns_) return;  // older than the newest one
  belief_stamp_ns_ = b.stamp_ns;
  belief_modes_ = std::min<int>(b.num_modes, kMaxModes);
  for (int z = 0; z < kMaxModes; ++z) belief_final_[z] = z < belief_modes_ ? b.probability[z] : NAN;
  belief_order_ = b.order;
}

void MergeRecorder::on_plan(const EgoPlan& p) {
  if (p.car_id >= params_.num_cars) return;
  planner_[p.car_id].update(p.loop);
  if (t0_ns_ >= 0) last_plan_s_[p.car_id] = static_cast<double>(p.stamp_ns - t0_ns_) * 1e-9;
}

void MergeRecorder::on_modes(const GameModes& m) {
  if (m.car_id >= params_.num_cars) return;
  farm_[m.car_id].update(m.loop);
}

void MergeRecorder::on_tracker_status(const TrackerStatus& st) {
  if (st.car_id >= params_.num_cars) return;
  tracker_[st.car_id].update(st.loop);
  const int k = st.car_id;
  last_watchdog_[k] = st.watchdog;
  watchdog_stops_[k] = std::max(watchdog_stops_[k], st.watchdog_stops);
  if (st.watchdog_stops > 0) last_stop_cause_[k] = st.last_stop_cause;
  resumes_[k] = std::max(resumes_[k], st.resumes);
  plan_seq_regressions_[k] = std::max(plan_seq_regressions_[k], st.plan_seq_regressions);
  skewed_samples_[k] = std::max(skewed_samples_[k], st.skewed_samples);
  safety_overrides_[k] = std::max(safety_overrides_[k], st.safety_overrides);
  foreign_plans_[k] = std::max(foreign_plans_[k], st.foreign_plans);
  if (t0_ns_ >= 0) tracker_last_s_[k] = static_cast<double>(st.stamp_ns - t0_ns_) * 1e-9;
  if (st.watchdog == kWatchdogStalePlan) ++stale_plan_ticks_[st.car_id];
  if (st.state_to_command_ns >= 0 && latency_ns_.size() < latency_ns_.capacity()) {
    latency_ns_.push_back(st.state_to_command_ns);
  }
}

bool MergeRecorder::all_merged() const {
  if (!all_seen()) return false;
  for (int i = 0; i < params_.num_cars; ++i) {
    if (latest_[i].s_m < conflict_s(i) + params_.merged_margin_m) return false;
  }
  return true;
}

double MergeRecorder::elapsed_s() const {
  return t0_ns_ < 0 ? 0.0 : static_cast<double>(last_ns_ - t0_ns_) * 1e-9;
}

namespace {
std::string num(double v) {
  if (!std::isfinite(v)) return "null";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.6g", v);
  return buf;
}
void loop_json(std::ostringstream& o, const ServiceStats& s) {
  if (!s.seen) {
    o << "null";
    return;
  }
  const LoopReport& l = s.loop;
  const double miss = l.ticks > 0 ? static_cast<double>(l.deadline_misses) / l.ticks : 0.0;
  o << "{\"rate_hz\":" << num(l.rate_hz) << ",\"ticks\":" << l.ticks
    << ",\"deadline_misses\":" << l.deadline_misses << ",\"miss_ratio\":" << num(miss)
    << ",\"compute_p50_ms\":" << num(l.compute_p50_s * 1e3)
    << ",\"compute_p99_ms\":" << num(l.compute_p99_s * 1e3)
    << ",\"compute_max_ms\":" << num(l.compute_max_s * 1e3)
    << ",\"worst_window_p99_ms\":" << num(s.worst_p99_s * 1e3)
    << ",\"run_max_ms\":" << num(s.worst_max_s * 1e3) << ",\"samples\":" << s.samples << "}";
}
}  // namespace

MergeOutcome MergeRecorder::outcome() const {
  const int n = params_.num_cars;
  MergeOutcome r;
  r.num_cars = n;
  r.collision = collision_;
  r.freeze = freeze_;
  r.success = all_merged() && !collision_ && !freeze_ && end_reason_ == nullptr;
  r.min_dist_m = t0_ns_ >= 0 ? min_dist_m_ : NAN;
  for (int i = 0; i < n; ++i) {
    if (pass_s_[i] >= 0) r.pass_order.push_back(i);
  }
  // By crossing time, then the one further past first (stable: by id when both are equal).
  std::stable_sort(r.pass_order.begin(), r.pass_order.end(),
                   [this](int i, int j) { return passed_before(i, j); });
  if (pass_s_[0] >= 0 || pass_s_[1] >= 0) {
    if (pass_s_[1] < 0 || passed_before(0, 1)) {
      r.merge_order = 1;
    } else if (pass_s_[0] < 0 || passed_before(1, 0)) {
      r.merge_order = -1;
    }
  }
  if (static_cast<int>(r.pass_order.size()) == n) r.time_to_merge_s = pass_s_[r.pass_order.back()];
  r.accel_tv = accel_tv_;
  r.peak_jerk_mps3 = peak_jerk_;
  r.belief_final = belief_final_;
  r.belief_modes = belief_modes_;
  r.duration_s = elapsed_s();
  const std::size_t m = ego_accel_samples_.size();
  r.oscillation_samples = static_cast<int>(m);
  const DominantComponents d = dominant_components(
      ego_accel_samples_.data(), m, params_.oscillation_rate_hz, params_.oscillation_min_hz);
  r.ego_dominant = d.every;
  r.ego_oscillation = d.band;
  return r;
}

std::string MergeRecorder::json() const {
  const MergeOutcome r = outcome();
  std::ostringstream o;
  o << "{\"success\":" << (r.success ? "true" : "false")
    << ",\"collision\":" << (r.collision ? "true" : "false")
    << ",\"freeze\":" << (r.freeze ? "true" : "false") << ",\"min_dist_m\":" << num(r.min_dist_m)
    << ",\"merge_order\":"
    << (r.merge_order == 1 ? "\"ego_first\"" : (r.merge_order == -1 ? "\"other_first\"" : "null"))
    << ",\"time_to_merge_s\":" << num(r.time_to_merge_s)
    << ",\"ego_accel_tv\":" << num(r.accel_tv[0]) << ",\"other_accel_tv\":" << num(r.accel_tv[1])
    << ",\"ego_dominant_amplitude_mps2\":" << num(r.ego_dominant.amplitude)
    << ",\"ego_dominant_frequency_hz\":" << num(r.ego_dominant.frequency_hz)
    << ",\"ego_oscillation_amplitude_mps2\":" << num(r.ego_oscillation.amplitude)
    << ",\"ego_oscillation_frequency_hz\":" << num(r.ego_oscillation.frequency_hz)
    << ",\"oscillation_samples\":" << r.oscillation_samples << ",\"belief_final\":[";
  for (int z = 0; z < r.belief_modes; ++z) o << (z ? "," : "") << num(r.belief_final[z]);
  o << "],\"duration_s\":" << num(r.duration_s) << ",\"ended\":";
  if (end_reason_ != nullptr) {
    o << "\"" << end_reason_ << "\"";
  } else {
    o << "null";
  }
  o << ",\"num_cars\":" << r.num_cars << ",\"pass_order\":[";
  for (std::size_t i = 0; i < r.pass_order.size(); ++i) o << (i ? "," : "") << r.pass_order[i];
  // Car 0's modes (Z of them, as its last Belief has them) by their passing orders.
  o << "],\"num_modes\":" << r.belief_modes << ",\"mode_orders\":[";
  for (int z = 0; z < r.belief_modes; ++z) {
    const int entry = belief_order_[static_cast<std::size_t>(z)];
    o << (z ? "," : "") << "\"";
    if (entry < 0) {
      o << "neutral";
    } else if (static_cast<std::size_t>(entry) < params_.order_keys.size()) {
      o << params_.order_keys[static_cast<std::size_t>(entry)];
    } else {
      o << entry;
    }
    o << "\"";
  }
  o << "],\"cars\":[";
  for (int k = 0; k < r.num_cars; ++k) {
    o << (k ? "," : "") << "{\"samples\":" << samples_[k] << ",\"held_states\":" << held_samples_[k]
      << ",\"bad_states\":" << bad_states_[k]
      << ",\"final_s_m\":" << num(has_[k] ? latest_[k].s_m : NAN)
      << ",\"final_speed_mps\":" << num(has_[k] ? latest_[k].speed_mps : NAN)
      << ",\"max_speed_mps\":" << num(max_speed_[k]) << ",\"passed_merge_s\":" << num(pass_s_[k])
      << ",\"last_plan_s\":" << num(last_plan_s_[k])
      << ",\"stopped_since_s\":" << num(stopped_since_s_[k]) << ",\"stopped_after_last_plan_s\":"
      << num(stopped_since_s_[k] >= 0 && last_plan_s_[k] >= 0
                 ? std::max(0.0, stopped_since_s_[k] - last_plan_s_[k])
                 : NAN)
      << ",\"last_watchdog\":" << last_watchdog_[k] << ",\"watchdog_stops\":" << watchdog_stops_[k]
      << ",\"last_stop_cause\":" << last_stop_cause_[k] << ",\"resumes\":" << resumes_[k]
      << ",\"plan_seq_regressions\":" << plan_seq_regressions_[k]
      << ",\"skewed_samples\":" << skewed_samples_[k]
      << ",\"safety_overrides\":" << safety_overrides_[k]
      << ",\"foreign_plans\":" << foreign_plans_[k]
      << ",\"last_tracker_status_s\":" << num(tracker_last_s_[k])
      << ",\"stale_plan_ticks\":" << stale_plan_ticks_[k] << ",\"lane_id\":";
    if (has_[k] && latest_[k].lane_id != kNoLane) {
      o << static_cast<int>(latest_[k].lane_id);
    } else {
      o << "null";
    }
    o << ",\"accel_tv\":" << num(r.accel_tv[k])
      << ",\"peak_jerk_mps3\":" << num(r.peak_jerk_mps3[k]) << "}";
  }
  o << "],\"stack\":{";
  std::vector<int64_t> lat = latency_ns_;
  o << "\"state_to_command\":{\"samples\":" << lat.size();
  if (!lat.empty()) {
    const double p50 =
        static_cast<double>(runtime::percentile_in_place(lat.data(), lat.size(), 0.5));
    const double p99 =
        static_cast<double>(runtime::percentile_in_place(lat.data(), lat.size(), 0.99));
    const double mx = static_cast<double>(*std::max_element(lat.begin(), lat.end()));
    o << ",\"p50_ms\":" << num(p50 * 1e-6) << ",\"p99_ms\":" << num(p99 * 1e-6)
      << ",\"max_ms\":" << num(mx * 1e-6);
  }
  o << "}";
  const char* names[3] = {"ne_farm", "planner", "tracker"};
  const PerCar<ServiceStats>* all[3] = {&farm_, &planner_, &tracker_};
  for (int n = 0; n < 3; ++n) {
    o << ",\"" << names[n] << "\":[";
    for (int k = 0; k < r.num_cars; ++k) {
      if (k) o << ",";
      loop_json(o, (*all[n])[k]);
    }
    o << "]";
  }
  o << "}}";
  return o.str();
}

}  // namespace mpog::nodes
