#include "nodes/merge_recorder.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "runtime/loop.h"

namespace mpog::nodes {

MergeRecorder::MergeRecorder(const MergeScenario* scenario, const RecorderParams& params)
    : scenario_(scenario), params_(params) {
  latency_ns_.reserve(1 << 16);
}

void MergeRecorder::on_state(const VehicleState& s) {
  if (check_vehicle_state(s, MergeDims::N) != SampleCheck::kOk) {
    if (s.car_id < 2) ++bad_states_[s.car_id];
    return;
  }
  const int k = s.car_id;
  if (has_[k] && s.stamp_ns <= latest_[k].stamp_ns) return;
  latest_[k] = s;
  has_[k] = true;
  ++samples_[k];
  if (!has_[0] || !has_[1]) return;
  if (t0_ns_ < 0) t0_ns_ = std::min(latest_[0].stamp_ns, latest_[1].stamp_ns);
  last_ns_ = std::max(last_ns_, s.stamp_ns);
  const double t_s = static_cast<double>(s.stamp_ns - t0_ns_) * 1e-9;
  const double d = std::hypot(latest_[0].px_m - latest_[1].px_m, latest_[0].py_m - latest_[1].py_m);
  min_dist_m_ = std::min(min_dist_m_, d);
  if (d < 2.0 * params_.car_radius_m) collision_ = true;
  const double sk = s.s_m;
  if (pass_s_[k] < 0 && sk >= scenario_->merge_s_m) pass_s_[k] = t_s;
  if (sk < scenario_->merge_s_m && s.speed_mps < params_.freeze_speed_mps) freeze_ = true;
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
  if (b.car_id != 0) return;  // the ego's belief, as mpog-sim reports it
  for (int z = 0; z < 2; ++z) belief_final_[z] = z < b.num_modes ? b.probability[z] : NAN;
}

void MergeRecorder::on_plan(const EgoPlan& p) {
  if (p.car_id >= 2) return;
  planner_[p.car_id].update(p.loop);
  if (t0_ns_ >= 0) last_plan_s_[p.car_id] = static_cast<double>(p.stamp_ns - t0_ns_) * 1e-9;
}

void MergeRecorder::on_modes(const GameModes& m) {
  if (m.car_id >= 2) return;
  farm_[m.car_id].update(m.loop);
}

void MergeRecorder::on_tracker_status(const TrackerStatus& st) {
  if (st.car_id >= 2) return;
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

bool MergeRecorder::both_merged() const {
  if (!has_[0] || !has_[1]) return false;
  for (int i = 0; i < 2; ++i) {
    if (latest_[i].s_m < scenario_->merge_s_m + params_.merged_margin_m) return false;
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
  MergeOutcome r;
  r.collision = collision_;
  r.freeze = freeze_;
  r.success = both_merged() && !collision_ && !freeze_ && end_reason_ == nullptr;
  r.min_dist_m = has_[0] && has_[1] ? min_dist_m_ : NAN;
  if (pass_s_[0] >= 0 || pass_s_[1] >= 0) {
    const double p0 = pass_s_[0] < 0 ? INFINITY : pass_s_[0];
    const double p1 = pass_s_[1] < 0 ? INFINITY : pass_s_[1];
    r.merge_order = p0 < p1 ? 1 : (p1 < p0 ? -1 : 0);
  }
  r.time_to_merge_s =
      (pass_s_[0] >= 0 && pass_s_[1] >= 0) ? std::max(pass_s_[0], pass_s_[1]) : -1.0;
  r.accel_tv = accel_tv_;
  r.peak_jerk_mps3 = peak_jerk_;
  r.belief_final = belief_final_;
  r.duration_s = elapsed_s();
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
    << ",\"belief_final\":[" << num(r.belief_final[0]) << "," << num(r.belief_final[1]) << "]";
  o << ",\"duration_s\":" << num(r.duration_s) << ",\"ended\":";
  if (end_reason_ != nullptr) {
    o << "\"" << end_reason_ << "\"";
  } else {
    o << "null";
  }
  o << ",\"cars\":[";
  for (int k = 0; k < 2; ++k) {
    o << (k ? "," : "") << "{\"samples\":" << samples_[k] << ",\"bad_states\":" << bad_states_[k]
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
      << ",\"stale_plan_ticks\":" << stale_plan_ticks_[k] << "}";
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
  const std::array<ServiceStats, 2>* all[3] = {&farm_, &planner_, &tracker_};
  for (int n = 0; n < 3; ++n) {
    o << ",\"" << names[n] << "\":[";
    for (int k = 0; k < 2; ++k) {
      if (k) o << ",";
      loop_json(o, (*all[n])[k]);
    }
    o << "]";
  }
  o << "}}";
  return o.str();
}

}  // namespace mpog::nodes
