// The tracker of one car (mpog-tracker): follows the planner's EgoPlan with the car's own
// VehicleState by pure pursuit (steering toward the plan's point lookahead_s ahead in time, at
// least min_lookahead_m away) and the plan's speed, and sends speed and steering to the car's VESC
// over CAN (hw/vesc_client.h). Ages of received samples: remote_age_ns() (their stamps are another
// process's clock; docs/stack.md, "Time"). Watchdog: no plan, a plan older than plan_timeout_s, a
// plan that asks to brake, or an own state older than state_timeout_s → the speed command ramps
// down to 0 at brake_decel_mps2 from the last measured speed (steering held), reported in
// TrackerStatus. A stale-plan or no-state stop latches: the car stays stopped (kWatchdogLatched)
// until resume_fresh_plans consecutive fresh plans have arrived with a fresh own state and the
// path is clear (the safety layer sees no car ahead too close), or an explicit resume command
// (request_resume) finds a fresh plan, a fresh state and a clear path; it never simply drives off
// on the first plan after a fault (a planner that was SIGSTOPped and continued, or restarted). A
// plan that asks to brake is the planner's own decision and does not latch.
//
// Received samples pass nodes/messages.h's checks first: a bad one is counted, logged
// (rate-limited) and dropped, and never reaches the motor; commands are checked finite again
// before they are sent. No DDS: the main wires topics; tests drive it with a mem: CAN bus.
// Allocation-free after construction.
#pragma once

#include <array>
#include <cstdint>
#include <limits>

#include "common/clock.h"
#include "common/vehicle.h"
#include "hw/vesc_client.h"
#include "nodes/delay_line.h"
#include "nodes/messages.h"
#include "runtime/loop.h"
#include "runtime/runtime.h"

namespace mpog::nodes {

// The safety layer (docs/stack.md, "Safety layer"): independent of the game, from the observed
// states of every car. Each car's progress along its lane is p = s - conflict_s_m[lane] (the
// conflict point at p = 0; past it the lanes are shared). A car j ahead of this car i (p_j > p_i)
// counts when it is on the same lane, past the conflict point, being stopped by its own tracker
// (its TrackerStatus says so, on_peer_status, or has gone silent for peer_status_timeout_s:
// PeerStop), or slower than slow_speed_mps inside the zone where
// the lanes meet (zone_start_m <= p_j: two cars at equal progress there would touch; until
// zone_end_m where crossing lanes part again); two moving
// cars still approaching the merge are the game's to order. With the
// braking distances at max_decel_mps2 (d_i after reaction_time_s: v_i t_r + v_i^2 / 2a; d_j =
// v_j^2 / 2a, the car ahead braking as hard), the layer brakes when the gap p_j - p_i - 2 radius_m
// is below d_i - d_j + margin_m and this car could not stop before the zone (p_i + d_i + margin_m
// >= zone_start_m of its lane; always on the same lane). It releases once the gap exceeds that by
// kReleaseHysteresisM. Braking: the speed command ramps down at max_decel_mps2 from the speed
// measured when it engaged; steering keeps following the plan.
//
// Crossing lanes (an intersection): where lanes cross, equal progress says nothing of who touches
// whom (at 120 degrees a car at the centre touches one 0.6 m out), so each pair of crossing lanes
// has a box (box_start_m, box_end_m, widened by margin_m). When, at the present speeds, car j and
// this car would be in their boxes at once (neither leaves before the other arrives), the later
// one yields: later by more than kCrossingTieS, or within it with the higher id, or already
// yielding and not kCrossingTieS earlier (a latch: a near tie must not flip); a car in its box is
// first. The yielding car brakes once within its braking distance (plus the speed loop's lag,
// kActuatorLagS, and margin_m) of its box, down to the speed at which it reaches the box as car j
// leaves it, and holds that while it yields (it stops only when car j stands in its box). With
// several braking rules at once the car keeps the lowest of their floors (0 for the rules above).
struct SafetyParams {
  bool enabled = true;
  double max_decel_mps2 = 2.5;
  double reaction_time_s = 0.1;
  double margin_m = 0.1;
  double radius_m = vehicle::kRadiusM;
  double other_state_timeout_s = 1.0;  // another car's state older than this is not judged
  // Another car whose TrackerStatus has been silent this long (after a first) counts as stopping.
  double peer_status_timeout_s = kPeerStatusTimeoutS;
  double slow_speed_mps = 0.3;  // a car slower than this in the zone is an obstacle
  int num_lanes = 0;            // lanes with conflict data (lane_id < num_lanes)
  std::array<double, kMaxLanes> conflict_s_m{};
  std::array<double, kMaxLanes> zone_start_m{};
  // Where the lane has parted from every other again (the first progress p >= 0 from which no
  // other lane comes within two radii at equal progress: past an intersection box); infinity
  // where the lanes stay shared (after a merge). A car on another lane past its zone's end, or
  // this car past its own, is no obstacle: their paths have parted.
  std::array<double, kMaxLanes> zone_end_m = infinities();
  // Crossing lanes (lanes that part again, as at an intersection box): box_start_m[a][b] and
  // box_end_m[a][b] bound the progress on lane a from which a car could touch a car somewhere on
  // lane b (the closest approach of the two paths below two radii: lane_box). Empty (start >= end)
  // where the lanes do not cross or stay joined (a merge): there the rule below is off.
  std::array<std::array<double, kMaxLanes>, kMaxLanes> box_start_m{};
  std::array<std::array<double, kMaxLanes>, kMaxLanes> box_end_m{};
  static constexpr double kReleaseHysteresisM = 0.05;
  // Crossing: arrivals within this of each other are a tie (the lower car id goes first).
  static constexpr double kCrossingTieS = 0.3;
  // Crossing: the speed loop's lag (the VESC's, ~0.15 s) added to the braking distance there.
  static constexpr double kActuatorLagS = 0.15;

 private:
  static constexpr std::array<double, kMaxLanes> infinities() {
    std::array<double, kMaxLanes> a{};
    for (double& v : a) v = std::numeric_limits<double>::infinity();
    return a;
  }
};

struct TrackerParams {
  int car = 0;
  int num_cars = 2;
  double wheelbase_m = vehicle::kWheelbaseM;
  double lookahead_s = 0.3;       // pure pursuit target: the plan's point this far ahead
  double min_lookahead_m = 0.3;   // ... and at least this far from the car
  double speed_lead_s = 0.15;     // speed command: the plan's speed this far ahead (motor lag)
  double plan_timeout_s = 0.2;    // watchdog: a plan older than this is stale
  double state_timeout_s = 0.1;   // no own state for this long: stop
  double brake_decel_mps2 = 2.5;  // deceleration of the stop ramp
  double max_speed_mps = 3.5;     // command limits (the VESC client clamps again in ERPM)
  double max_steer_rad = vehicle::kMaxSteerRad;
  int resume_fresh_plans = 10;  // latched stop: consecutive fresh plans before resuming (1..1000)
  // The largest offset between this tracker's stamp clock and a sender's that its staleness
  // decisions must tolerate (docs/stack.md, "Time"): 0..1 s.
  double max_clock_skew_s = 0.05;
  // Actuation latency (nodes/delay_line.h): each tick's speed and steering commands reach the
  // VESC command_delay_s later, sent at the first tick at or after that (in issue order). 0: none.
  // At most horizon_s (the game's horizon, T dt).
  double command_delay_s = 0.0;
  double rate_hz = 100.0;  // the ticks' rate (per own state): sizes the delay line
  double horizon_s = 3.0;  // the game's horizon (tracker_params: the scenario's T dt)
  SafetyParams safety;
};

// Throws std::invalid_argument naming the bad parameter.
void validate(const TrackerParams& p);

class TrackerNode {
 public:
  // `vesc` and `clock` outlive the node.
  TrackerNode(const TrackerParams& params, hw::VescClient* vesc, const Clock* clock);

  // A received VehicleState (any car; only ours is used). False when dropped (bad or not ours).
  bool on_state(const VehicleState& s);
  // Another car's TrackerStatus: a car whose own tracker is stopping it (a watchdog stop or a
  // braking plan) counts as an obstacle for the safety layer wherever it is. False when ignored.
  bool on_peer_status(const TrackerStatus& s);
  // A received EgoPlan, with who wrote it when the edge knows (DDS writer GUID). One writer per
  // car is followed: a plan from another writer while the current one wrote within
  // kWriterSwitchS is foreign (counted in foreign_plans, logged, dropped); a writer that takes
  // over after the current one fell silent (a restarted planner) becomes the current one. False
  // when dropped.
  bool on_plan(const EgoPlan& p, const WriterId* writer = nullptr);
  static constexpr double kWriterSwitchS = 0.5;
  // The explicit resume command (mpog-tracker: SIGUSR1): at the next tick a latched stop is
  // released if a fresh plan and a fresh own state are there and the path is clear, without
  // waiting for resume_fresh_plans; otherwise it is refused (logged). One tick's worth: a refused
  // command is not kept.
  void request_resume() { resume_requested_ = true; }
  // One control tick at the clock's now: watchdog, tracking, one speed and one steering command.
  void tick();
  // Publishes-to-be: the status after the last tick (with the loop statistics given).
  const TrackerStatus& status() const { return status_; }
  TrackerStatus& mutable_status() { return status_; }

  uint64_t bad_states() const { return bad_states_; }
  uint64_t bad_plans() const { return bad_plans_; }
  uint64_t plan_seq_regressions() const { return plan_seq_regressions_; }
  uint8_t watchdog() const { return status_.watchdog; }
  bool latched() const { return latched_; }
  // Receive time of the own state the last command was computed from (-1: none).
  int64_t last_state_receive_ns() const { return state_rx_ns_; }
  // Samples stamped further ahead of this clock than the declared maximum skew (a sender's clock
  // that is off by more than max_clock_skew_s): counted, warned about, still used.
  uint64_t skewed_samples() const { return skewed_samples_; }
  // The safety layer overrides the plan (braking for a car ahead).
  bool safety_override() const { return safety_engaged_; }
  uint32_t safety_overrides() const { return safety_overrides_; }
  // Commands the command delay line had no room for (dropped; logged rate-limited).
  uint64_t delay_overflows() const { return command_delay_.overflows(); }

  // The age at now of a sample from another process received at rx_ns with stamp stamp_ns: the
  // time since receipt on this clock, plus whatever part of its age at receipt (rx - stamp: the
  // transport's latency plus the clocks' offset) exceeds the declared maximum skew. With the
  // clocks within the skew this never exceeds the true age, and a sample that was older than
  // that at receipt counts as old as it must at least be.
  int64_t remote_age_ns(int64_t now_ns, int64_t rx_ns, int64_t stamp_ns) const;

 private:
  // The plan's interpolated point at time t_ns (clamped to its span); *beyond: past its end.
  PlanPoint plan_at(int64_t t_ns, bool* beyond) const;
  void log_drop(const char* what, SampleCheck c, const char* why);
  // The safety layer's judgement at now: the smallest slack (gap - need, m) over the cars ahead
  // that matter, +inf when none; *gap the gap to that car (-1 when none).
  // yield_mask (optional): the crossing cars whose rule applies within kSafetyYieldSlackM.
  double safety_slack(int64_t now, double* gap, double* floor_mps,
                      uint32_t* yield_mask = nullptr) const;
  // The crossing rule (SafetyParams) for car j: the slack (m) or infinity when it does not apply.
  // floor_mps: the speed it need not brake below (it reaches its box as car j leaves).
  double crossing_slack(int li, double pi, double vi, double di, int j, int lj, double pj,
                        double vj, double* floor_mps) const;
  // Counts and warns (rate-limited) when a sample's stamp is ahead of now by more than the skew.
  void check_skew(const char* what, int64_t now_ns, int64_t stamp_ns);
  // Sends the commands due at now (command_delay_s); their state-to-command latency into status_.
  void send_due(int64_t now);
  // The status fields every tick sets, commanded or not: stamp, seq, watchdog, ages, counters.
  void report(int64_t now, uint8_t wd, int64_t plan_age, int64_t state_age);

  TrackerParams params_;
  hw::VescClient* vesc_;
  const Clock* clock_;
  VehicleState state_;
  bool has_state_ = false;
  int64_t state_rx_ns_ = -1;
  bool state_used_ = true;
  EgoPlan plan_;
  bool has_plan_ = false;
  int64_t plan_rx_ns_ = -1;
  bool has_writer_ = false;
  WriterId writer_{};
  uint64_t foreign_plans_ = 0;
  runtime::RateLimiter foreign_log_{std::chrono::seconds(1)};
  struct Other {
    VehicleState s;
    int64_t rx_ns = -1;
    PeerStop stop;  // its tracker's status: stopping it, or silent
  };
  std::array<Other, kMaxCars> others_{};  // every car's newest state (ours too)
  bool safety_engaged_ = false;
  uint32_t yielding_to_ = 0;  // bit j: yielding to crossing car j (crossing_slack's latch)
  double safety_ramp_mps_ = 0.0;
  uint32_t safety_overrides_ = 0;
  int64_t max_skew_ns_ = 0;
  uint64_t skewed_samples_ = 0;
  TrackerStatus status_;
  double ramp_speed_mps_ = 0.0;
  bool ramping_ = false;
  bool commanded_ = false;  // a command was ever sent
  double steer_cmd_rad_ = 0.0;
  bool latched_ = false;
  bool resume_requested_ = false;
  int fresh_plans_ = 0;  // consecutive fresh plans while latched
  uint32_t watchdog_stops_ = 0;
  uint32_t resumes_ = 0;
  uint64_t plan_seq_regressions_ = 0;
  uint8_t last_stop_cause_ = 0;
  uint64_t bad_states_ = 0;
  uint64_t bad_plans_ = 0;
  uint64_t command_failures_ = 0;
  struct Command {
    double speed_mps = 0.0;
    double steer_rad = 0.0;
    int64_t state_stamp_ns = -1;  // the new own state it was computed from (-1: none)
  };
  DelayLine<Command> command_delay_;
  uint32_t seq_ = 0;
  runtime::RateLimiter drop_log_{std::chrono::seconds(1)};
  runtime::RateLimiter seq_log_{std::chrono::seconds(1)};
  runtime::RateLimiter skew_log_{std::chrono::seconds(1)};
};

}  // namespace mpog::nodes
