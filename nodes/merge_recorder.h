// The merge's outcome from the VehicleState stream (mpog-monitor, the launcher's recorder), with
// sim/merge_sim.cc's definitions: collision = centre distance below twice car_radius_m; freeze =
// a car slower than freeze_speed_mps before the merge point (after the first joint sample);
// merge_order "ego_first" (car 0) / "other_first" / null by who crossed the merge point first;
// time_to_merge_s = when the second car crossed it (from the first joint sample); success = both
// cars merged_margin_m past the merge point at the end, no collision, no freeze. The accelerations'
// total variation is over the plant's published accel_mps2 (the applied control) at the state
// rate. Also the stack's statistics: every service's last LoopStats and the tracker's
// state-to-command latency. No DDS.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "common/merge.h"
#include "common/vehicle.h"
#include "nodes/messages.h"

namespace mpog::nodes {

struct RecorderParams {
  double car_radius_m = vehicle::kRadiusM;
  double freeze_speed_mps = 0.1;
  double merged_margin_m = 0.5;
  double stopped_speed_mps = 0.05;  // a car slower than this is stopped (watchdog checks)
};

struct ServiceStats {
  bool seen = false;
  LoopReport loop;  // the last report window (totals since start)
  uint64_t samples = 0;
  double worst_p99_s = 0.0;  // over every report window seen
  double worst_max_s = 0.0;
  void update(const LoopReport& l) {
    seen = true;
    loop = l;
    ++samples;
    worst_p99_s = std::max(worst_p99_s, l.compute_p99_s);
    worst_max_s = std::max(worst_max_s, l.compute_max_s);
  }
};

// The outcome's headline fields (json() prints them first).
struct MergeOutcome {
  bool success = false;
  bool collision = false;
  bool freeze = false;
  double min_dist_m = NAN;        // NaN before the first joint sample
  int merge_order = 0;            // +1 car 0 first, -1 car 1 first, 0 undecided
  double time_to_merge_s = -1.0;  // -1: the second car never passed the merge point
  std::array<double, 2> accel_tv{};
  std::array<double, 2> peak_jerk_mps3{};  // largest |change of accel_mps2| / dt between samples
  std::array<double, 2> belief_final{NAN, NAN};  // car 0's belief (as mpog-sim reports it)
  double duration_s = 0.0;
};

class MergeRecorder {
 public:
  MergeRecorder(const MergeScenario* scenario, const RecorderParams& params);

  void on_state(const VehicleState& s);
  void on_belief(const Belief& b);
  void on_plan(const EgoPlan& p);
  void on_modes(const GameModes& m);
  void on_tracker_status(const TrackerStatus& s);

  // Both cars merged_margin_m past the merge point (the run can end).
  bool both_merged() const;
  double elapsed_s() const;  // since the first joint sample
  bool started() const { return t0_ns_ >= 0; }
  // Why the recording ended when it was not the run's own end (duration or both merged):
  // "start_timeout", "state_silence", "wall_timeout". In the JSON as "ended" (null otherwise); a
  // run with an end reason is never a success.
  void set_end_reason(const char* reason) { end_reason_ = reason; }
  MergeOutcome outcome() const;
  // One JSON object: the mpog-sim merge --json fields, then "stack" (statistics) and "cars".
  std::string json() const;

 private:
  const MergeScenario* scenario_;
  RecorderParams params_;
  std::array<VehicleState, 2> latest_;
  std::array<bool, 2> has_{};
  int64_t t0_ns_ = -1;
  int64_t last_ns_ = -1;
  double min_dist_m_ = 1e300;
  bool collision_ = false;
  bool freeze_ = false;
  std::array<double, 2> pass_s_{-1, -1};
  std::array<double, 2> accel_tv_{0, 0};
  std::array<double, 2> peak_jerk_{0, 0};
  std::array<int64_t, 2> last_accel_ns_{0, 0};
  std::array<double, 2> last_accel_{0, 0};
  std::array<bool, 2> has_accel_{};
  std::array<double, 2> max_speed_{0, 0};
  // Each car's last plan time and since when it is stopped (-1: moving at the end).
  std::array<double, 2> last_plan_s_{-1, -1};
  std::array<double, 2> stopped_since_s_{-1, -1};
  std::array<double, 2> belief_final_{NAN, NAN};
  std::array<uint64_t, 2> bad_states_{};
  std::array<uint64_t, 2> samples_{};
  std::array<ServiceStats, 2> farm_, planner_, tracker_;
  std::array<int, 2> last_watchdog_{-1, -1};
  std::array<uint32_t, 2> watchdog_stops_{};
  std::array<int, 2> last_stop_cause_{-1, -1};
  std::array<uint32_t, 2> resumes_{};
  std::array<uint64_t, 2> plan_seq_regressions_{};
  std::array<uint64_t, 2> skewed_samples_{};
  std::array<uint32_t, 2> safety_overrides_{};
  std::array<uint64_t, 2> foreign_plans_{};
  std::array<double, 2> tracker_last_s_{-1, -1};
  std::array<uint64_t, 2> stale_plan_ticks_{};
  std::vector<int64_t> latency_ns_;
  const char* end_reason_ = nullptr;
};

}  // namespace mpog::nodes
