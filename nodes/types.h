// The nodes' messages in core types: what the farm, the planner, the tracker and the merge
// recorder take and return. Plain C++ (no DDS, no generated types): the services convert them to
// and from the topic types at the DDS edge (idl/convert.h), the simulator hands them
// from node to node in process (sim/merge_sim.h). Field for field the topics of idl/ (their
// comments say what each field means); the bounds are common/limits.h's.
//
// Fixed capacity where the topic has a bounded sequence (plan points, modes): copying a message
// allocates nothing. A count above the capacity (a sample from the wire that is too big) is kept
// as the count, with only the capacity's worth of elements: the checks (nodes/checks.h) reject it.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "common/limits.h"
#include "runtime/loop.h"

namespace mpog::nodes {

using runtime::LoopReport;

// VehicleState.lane_id when the publisher did not project the car onto a lane.
inline constexpr uint8_t kNoLane = 255;
// VehicleState.flags bits: the plant holds the car at its start until every car's stack commands.
inline constexpr uint8_t kStateHeld = 1;

// One car's measured state (topic mpog/vehicle_state).
struct VehicleState {
  uint8_t car_id = 0;
  int64_t stamp_ns = 0;  // measurement time
  uint32_t seq = 0;
  double px_m = 0.0;
  double py_m = 0.0;
  double heading_rad = 0.0;
  double speed_mps = 0.0;
  double steer_rad = 0.0;
  double yaw_rate_radps = 0.0;
  double accel_mps2 = 0.0;
  uint8_t lane_id = kNoLane;
  double s_m = 0.0;
  double n_m = 0.0;
  double xi_rad = 0.0;
  uint8_t flags = 0;  // kStateHeld
};

// EgoPlan.flags bits.
inline constexpr uint8_t kPlanStaleModes = 1;    // GameModes too old: the last plan's tail
inline constexpr uint8_t kPlanBrake = 2;         // the tail ran out (or no modes yet): brake
inline constexpr uint8_t kPlanPolicyFailed = 4;  // the strategy gave no control this tick

struct PlanPoint {
  double px_m = 0.0;
  double py_m = 0.0;
  double heading_rad = 0.0;
  double speed_mps = 0.0;
  double steer_rad = 0.0;
  double steer_rate_radps = 0.0;  // control applied from this point to the next
  double accel_mps2 = 0.0;
};

// The planner's reference plan for its car's tracker (topic mpog/ego_plan).
struct EgoPlan {
  uint8_t car_id = 0;
  int64_t stamp_ns = 0;  // publication time: the tracker's watchdog uses it
  uint32_t seq = 0;
  int64_t start_stamp_ns = 0;  // time of points[0]
  double dt_s = 0.0;
  uint8_t strategy = 0;
  uint8_t flags = 0;
  int8_t mode_used = -1;
  int num_points = 0;  // <= kMaxPlanPoints in a valid plan
  std::array<PlanPoint, kMaxPlanPoints> points{};
  LoopReport loop;
};

// One mode of a car's game (topic mpog/game_modes, ModeSolution): which passing order it is, how
// its solve went, and its joint nominal trajectory (column-major, time-major), sized by
// size_game_modes(). The policies and values along the nominal are not carried: the planner
// re-runs the MaxEnt LQ game pass around the nominal with its copy of the game, which repeats the
// farm's bit for bit (nodes/messages.h, to_lq_solution).
struct ModeSolution {
  bool valid = false;
  uint8_t lq_status = 0;
  uint8_t solve_status = 0;
  int8_t order = -1;  // the entry of the game's table of passing orders (-1: a neutral start)
  int8_t label = -1;  // the order the nominal realises, as a mode index (-1: none of the modes)
  bool warm = false;
  bool recovered = false;
  uint32_t iterations = 0;
  std::vector<double> nominal_x;  // (T+1) x NX
  std::vector<double> nominal_u;  // T x NU
};

// The farm's solved modes for one ego car.
struct GameModes {
  uint8_t car_id = 0;
  int64_t stamp_ns = 0;
  uint32_t seq = 0;
  int64_t base_stamp_ns = 0;  // stamp of the state the modes were solved from
  int64_t solve_duration_ns = 0;
  uint8_t strategy = 0;
  uint8_t num_agents = 0;
  uint8_t state_dim = 0;
  uint8_t control_dim = 0;
  uint16_t horizon_steps = 0;
  double dt_s = 0.0;
  double beta = 0.0;
  uint8_t fixed_agents = 0;  // bit k: car k solved as a fixed non-player (its stack stopped it)
  int num_modes = 0;         // <= kMaxModes in a valid sample
  std::array<ModeSolution, kMaxModes> modes{};
  LoopReport loop;
};

// One planner's belief (topic mpog/belief).
struct Belief {
  uint8_t car_id = 0;
  int64_t stamp_ns = 0;
  uint32_t seq = 0;
  int64_t observation_stamp_ns = 0;
  int64_t modes_base_stamp_ns = 0;
  uint8_t num_modes = 0;
  std::array<double, kMaxModes> probability{};  // mode z of the car's GameModes
  std::array<int8_t, kMaxModes> order{};        // mode z's passing order (ModeSolution::order)
  uint8_t num_agents = 0;
  // Every car's controls as the planner estimated them at its last update (the ego's own: 0).
  std::array<double, kMaxPlayers> estimated_steer_rate_radps{};
  std::array<double, kMaxPlayers> estimated_accel_mps2{};
  uint64_t belief_updates = 0;
  uint64_t degenerate_updates = 0;
  uint64_t no_evidence_updates = 0;  // observations with no other car's motion as evidence
  uint64_t invalid_observations = 0;
  LoopReport loop;
};

// TrackerStatus.watchdog (idl/TrackerStatus.idl says what each means).
inline constexpr uint8_t kWatchdogOk = 0;
inline constexpr uint8_t kWatchdogNoPlan = 1;
inline constexpr uint8_t kWatchdogStalePlan = 2;
inline constexpr uint8_t kWatchdogPlanBrake = 3;
inline constexpr uint8_t kWatchdogNoState = 4;
inline constexpr uint8_t kWatchdogLatched = 5;

// Who wrote a sample (the DDS writer GUID at the edge; opaque to the nodes).
using WriterId = std::array<uint8_t, 16>;

// One tracker's status (topic mpog/tracker_status).
struct TrackerStatus {
  uint8_t car_id = 0;
  int64_t stamp_ns = 0;
  uint32_t seq = 0;
  uint8_t watchdog = kWatchdogNoPlan;
  int64_t plan_age_ns = -1;
  int64_t state_age_ns = -1;
  double speed_cmd_mps = 0.0;
  double steer_cmd_rad = 0.0;
  double cross_track_error_m = 0.0;
  double speed_error_mps = 0.0;
  int64_t state_to_command_ns = -1;
  uint64_t commands_sent = 0;
  uint64_t command_failures = 0;
  uint64_t bad_states = 0;
  uint64_t bad_plans = 0;
  uint64_t can_rx_frames = 0;
  uint64_t can_tx_frames = 0;
  uint64_t can_errors = 0;
  uint8_t can_bus_state = 0;
  bool vesc_status_fresh = false;
  double vesc_speed_mps = 0.0;
  uint32_t watchdog_stops = 0;
  uint8_t last_stop_cause = 0;
  uint32_t resumes = 0;
  uint64_t plan_seq_regressions = 0;
  uint64_t skewed_samples = 0;
  bool safety_override = false;
  uint32_t safety_overrides = 0;
  double safety_gap_m = -1.0;
  uint64_t foreign_plans = 0;
  LoopReport loop;
};

// Whether a car's own stack is stopping it, by its tracker's status: a watchdog stop (stale plan,
// no state once it has commanded, latched), a plan that asks to brake, or a tracker that drives a
// plan but hears nothing from its VESC (a CAN outage: its commands are not arriving either, and the
// VESC's timeout brakes the car). The other cars' trackers (safety layer) and farms (a fixed
// non-player) treat such a car as an obstacle that will not yield or pass.
inline bool stack_stopping(const TrackerStatus& s) {
  // No own state before the first command is the start-up (DDS has not matched the state's writer
  // yet), as no plan yet is: the tracker commands nothing, the car is as before any plan.
  return s.watchdog == kWatchdogStalePlan ||
         (s.watchdog == kWatchdogNoState && s.commands_sent > 0) ||
         s.watchdog == kWatchdogLatched || s.watchdog == kWatchdogPlanBrake ||
         (s.watchdog == kWatchdogOk && !s.vesc_status_fresh);
}

// Whether a car's motion is its planner's plan as its tracker drives it: a plan and a fresh own
// state (watchdog ok), its VESC answering, and the safety layer not overriding the plan. Else (no
// plan yet, a watchdog stop, a braking plan, a CAN outage, the layer braking) the car moves as no
// game policy says: the other cars' planners take its motion as no evidence of the mode
// (PlannerNode::on_status).
inline bool driven_by_plan(const TrackerStatus& s) {
  return s.watchdog == kWatchdogOk && s.vesc_status_fresh && !s.safety_override;
}

// A tracker publishes its status at the state rate (100 Hz): one silent for this long (20
// statuses) is dead or cut off, and its car's VESC brakes it (its timeout, common/vehicle.h).
inline constexpr double kPeerStatusTimeoutS = 0.2;

// What another car's TrackerStatus stream says of it: stopped by its own stack (the newest status
// says so), or silent for longer than a timeout after a first status. Before any status: nothing.
struct PeerStop {
  bool stopping = false;
  int64_t rx_ns = -1;  // when the newest status arrived
  void on_status(const TrackerStatus& s, int64_t now_ns) {
    stopping = stack_stopping(s);
    rx_ns = now_ns;
  }
  bool silent(int64_t now_ns, double timeout_s) const {
    return rx_ns >= 0 && static_cast<double>(now_ns - rx_ns) * 1e-9 > timeout_s;
  }
  bool stopped(int64_t now_ns, double timeout_s) const {
    return rx_ns >= 0 && (stopping || silent(now_ns, timeout_s));
  }
};

}  // namespace mpog::nodes
