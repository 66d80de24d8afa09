// The merge's outcome from the VehicleState stream (mpog-monitor, the launcher's recorder) for 2 to
// kMaxPlayers cars on a merge road, with sim/merge_sim.cc's definitions. States the plant marks
// as held at the start (kStateHeld: the cars wait for every car's stack) are counted, not
// recorded. The joint start is the first sample with a state of every car; then: collision = the
// centre distance of any pair below twice car_radius_m; min_dist_m = over every pair; freeze = a
// car slower than freeze_speed_mps before the merge point; a car crosses the merge point at the
// first of its samples at or past it (a car already past it at the joint start crosses then);
// pass_order = the cars in the order they crossed (crossings at the same time: the one further past
// first); merge_order "ego_first" (car 0 crossed before car 1) / "other_first" / null;
// time_to_merge_s = when the last car crossed it (from the joint start); success = every car
// merged_margin_m past the merge point at the end, no collision, no freeze. The accelerations'
// total variation is over the plant's published accel_mps2 (the applied control) at the state rate.
// The ego's (car 0's) acceleration oscillation: its accel_mps2 sampled every
// 1 / oscillation_rate_hz from the joint start (at each sample time the newest of its states) over
// the first oscillation_window_s, and that signal's dominant component (nodes/oscillation.h), of
// every frequency and of those at or above oscillation_min_hz.
// Also the stack's statistics: every service's last LoopStats and the tracker's state-to-command
// latency. No DDS.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "common/limits.h"
#include "common/merge.h"
#include "common/vehicle.h"
#include "nodes/messages.h"
#include "nodes/oscillation.h"

namespace mpog::nodes {

struct RecorderParams {
  int num_cars = 2;  // 2..kMaxPlayers: states of car_id >= num_cars are ignored
  double car_radius_m = vehicle::kRadiusM;
  double freeze_speed_mps = 0.1;
  double merged_margin_m = 0.5;
  double stopped_speed_mps = 0.05;  // a car slower than this is stopped (watchdog checks)
  // The scenario's passing orders by table entry ("merge:0<2<1", ModeTable::key), to name car 0's
  // modes in the JSON ("mode_orders"); empty: by entry number.
  std::vector<std::string> order_keys;
  // The ego's acceleration oscillation (see above); a rate of 0 samples nothing. The simulator
  // and the monitor sample at the scenario's planner rate; mpog-sim study latency's --window-s and
  // --min-hz default to the values here.
  double oscillation_rate_hz = 0.0;
  double oscillation_window_s = 5.0;
  double oscillation_min_hz = 1.0;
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

// The outcome's headline fields (json() prints them first). Per-car arrays: entries of car_id <
// num_cars.
struct MergeOutcome {
  bool success = false;
  bool collision = false;
  bool freeze = false;
  double min_dist_m = NAN;        // over every pair; NaN before the first joint sample
  int merge_order = 0;            // +1 car 0 crossed before car 1, -1 car 1 first, 0 undecided
  double time_to_merge_s = -1.0;  // when the last car crossed; -1: some car never did
  int num_cars = 0;
  std::vector<int> pass_order;  // the car ids in the order they crossed the merge point
  std::array<double, kMaxPlayers> accel_tv{};
  // Largest |change of accel_mps2| / dt between samples.
  std::array<double, kMaxPlayers> peak_jerk_mps3{};
  // Car 0's newest Belief (as mpog-sim reports it): probability[z] of its modes z < belief_modes,
  // NaN beyond (and before any Belief, belief_modes = 0).
  std::array<double, kMaxModes> belief_final{};
  int belief_modes = 0;
  double duration_s = 0.0;
  // Car 0's acceleration oscillation (RecorderParams::oscillation_*), over `oscillation_samples`.
  DominantComponent ego_dominant;     // of every frequency
  DominantComponent ego_oscillation;  // at or above oscillation_min_hz
  int oscillation_samples = 0;
  MergeOutcome() { belief_final.fill(NAN); }
};

class MergeRecorder {
 public:
  // Throws std::invalid_argument for params.num_cars outside [2, kMaxPlayers], a negative or
  // non-finite oscillation rate, a window that is not positive or a negative minimum frequency.
  // The road's lanes and conflict point (a car has passed it once its s is past its lane's
  // conflict arclength; its lane is its VehicleState's lane_id).
  MergeRecorder(Road road, const RecorderParams& params);
  MergeRecorder(const MergeScenario* merge, const RecorderParams& params)
      : MergeRecorder(Road::of(*merge), params) {}

  void on_state(const VehicleState& s);
  void on_belief(const Belief& b);
  void on_plan(const EgoPlan& p);
  void on_modes(const GameModes& m);
  void on_tracker_status(const TrackerStatus& s);

  // Every car merged_margin_m past the merge point (the run can end).
  bool all_merged() const;
  int num_cars() const { return params_.num_cars; }
  double elapsed_s() const;  // since the first joint sample
  bool started() const { return t0_ns_ >= 0; }
  // Why the recording ended when it was not the run's own end (duration or all merged):
  // "start_timeout", "state_silence", "wall_timeout". In the JSON as "ended" (null otherwise); a
  // run with an end reason is never a success.
  void set_end_reason(const char* reason) { end_reason_ = reason; }
  MergeOutcome outcome() const;
  // One JSON object: the mpog-sim merge --json fields, "ended", "num_cars", "pass_order", then
  // "cars" (one entry per car) and "stack" (statistics, per service one entry per car).
  std::string json() const;

 private:
  template <typename T>
  using PerCar = std::array<T, kMaxPlayers>;
  template <typename T>
  static PerCar<T> filled(T v) {
    PerCar<T> a;
    a.fill(v);
    return a;
  }

  bool all_seen() const;  // a state of every car
  void sample_ego_accel(double t_s, double accel_mps2);
  bool passed_before(int i, int j) const;  // both crossed, i first (see pass_order)

  Road road_;
  // The conflict point's arclength on the lane of car k's newest state.
  double conflict_s(int k) const;
  RecorderParams params_;
  PerCar<VehicleState> latest_;
  PerCar<bool> has_{};
  int64_t t0_ns_ = -1;
  int64_t last_ns_ = -1;
  double min_dist_m_ = 1e300;
  bool collision_ = false;
  bool freeze_ = false;
  // When each car crossed the merge point (-1: not yet) and how far past it was then.
  PerCar<double> pass_s_ = filled(-1.0);
  PerCar<double> pass_excess_m_{};
  PerCar<double> accel_tv_{};
  PerCar<double> peak_jerk_{};
  PerCar<int64_t> last_accel_ns_{};
  PerCar<double> last_accel_{};
  PerCar<bool> has_accel_{};
  PerCar<double> max_speed_{};
  // Each car's last plan time and since when it is stopped (-1: moving at the end).
  PerCar<double> last_plan_s_ = filled(-1.0);
  PerCar<double> stopped_since_s_ = filled(-1.0);
  std::array<double, kMaxModes> belief_final_{};  // NaN-filled by the constructor
  int belief_modes_ = 0;
  std::array<int8_t, kMaxModes> belief_order_{};  // each mode's passing order (Belief::order)
  int64_t belief_stamp_ns_ = -1;
  PerCar<uint64_t> bad_states_{};
  PerCar<uint64_t> samples_{};
  PerCar<uint64_t> held_samples_{};  // kStateHeld: counted, not recorded
  PerCar<ServiceStats> farm_, planner_, tracker_;
  PerCar<int> last_watchdog_ = filled(-1);
  PerCar<uint32_t> watchdog_stops_{};
  PerCar<int> last_stop_cause_ = filled(-1);
  PerCar<uint32_t> resumes_{};
  PerCar<uint64_t> plan_seq_regressions_{};
  PerCar<uint64_t> skewed_samples_{};
  PerCar<uint32_t> safety_overrides_{};
  PerCar<uint64_t> foreign_plans_{};
  PerCar<double> tracker_last_s_ = filled(-1.0);
  PerCar<uint64_t> stale_plan_ticks_{};
  std::vector<int64_t> latency_ns_;
  // Car 0's acceleration at the oscillation's sample times (reserved to the window's count) and
  // the value of its newest state.
  std::vector<double> ego_accel_samples_;
  std::size_t ego_accel_capacity_ = 0;
  double ego_accel_last_ = 0.0;
  const char* end_reason_ = nullptr;
};

}  // namespace mpog::nodes
