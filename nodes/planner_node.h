// The planner of one car (mpog-planner) in a game of N cars: keeps the newest VehicleState of every
// car and the newest GameModes for its car (each valid mode's policies and values rebuilt by the
// MaxEnt LQ game pass around its nominal: to_lq_solution), and at each tick observes the newest
// joint state (belief update with the modes' policies of the other cars), runs the strategy with
// CarPlanner<N>, and builds the EgoPlan: plan_steps points at the game's dt from the observed
// state, rolled out with the strategy's control at each step (every other car at the followed
// mode's policy mean). Also fills Belief. PlannerNode<N> is compiled for N = 2..kMaxPlayers.
//
// GameModes are checked against the modes this car's strategy solves (their count and each
// mode's passing order): modes of another strategy or scenario are dropped.
//
// Stale modes (older than stale_modes_s, or none valid): the last plan is re-published with
// kPlanStaleModes (same start stamp, so the tracker follows its tail); once the tail has run out
// (or with no plan yet) the plan is a braking rollout flagged kPlanBrake.
//
// Evidence: the belief update leaves out a car whose newest TrackerStatus says its stack is not
// driving it by its plan (driven_by_plan: no plan yet, a stop, a braking plan, an outage, the
// safety layer), or whose tracker has gone silent for kPeerStatusTimeoutS after a first status.
// Such motion (a VESC's timeout braking a car at the start, a watchdog stop) is no game policy,
// and taken as evidence it reads as "that car yields". A car never heard from counts. Nor is a
// state the plant holds at the start (kStateHeld) any evidence.
//
// A car the modes were solved with as a fixed non-player (GameModes.fixed_agents) is one here too:
// the planner's copy of the game rebuilds those modes' linearisations with it fixed, and the
// rollout brakes it to a standstill as the game does.
//
// No DDS and no clock of its own (now_ns is passed in). Allocation-free after construction.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "common/car_problem.h"
#include "common/planner.h"
#include "nodes/delay_line.h"
#include "nodes/messages.h"
#include "runtime/runtime.h"

namespace mpog::nodes {

struct PlannerNodeParams {
  int car = 0;
  Strategy strategy = Strategy::kMpogames;
  Inference inference = Inference::kMaxEnt;
  int plan_steps = 20;         // points of the EgoPlan (20 x 0.05 s = 1 s)
  double stale_modes_s = 0.5;  // GameModes older than this (from their base state) are stale
  // Processing latency (nodes/delay_line.h): each EgoPlan is published plan_delay_s after the tick
  // that built it, at the first tick at or after that (so rounded up to whole ticks), restamped
  // with its publication time, its points still from the state it was built on. 0: none. At most
  // the game's horizon (T dt).
  double plan_delay_s = 0.0;
  double rate_hz = 50.0;  // the ticks' rate: sizes the delay line
};

// Throws std::invalid_argument naming the bad value (car outside [0, num_cars), ...).
void validate(const PlannerNodeParams& p, int num_cars);

template <int N>
class PlannerNode {
 public:
  using D = CarDims<N>;
  using State = typename D::State;
  using Control = typename D::Control;

  PlannerNode(const CarProblem<N>* problem, const PlannerNodeParams& params);

  // False when dropped (bad sample, car outside the game, not newer).
  bool on_state(const VehicleState& s, int64_t now_ns);
  // False when dropped (bad, not ours, not this strategy's modes, older than the modes in use).
  // Runs the LQ game pass of every valid mode (allocation-free).
  bool on_modes(const GameModes& m, int64_t now_ns);
  // Another car's TrackerStatus (our own car's is ignored: false): whether its motion is evidence.
  bool on_status(const TrackerStatus& s, int64_t now_ns);
  // One planner tick; returns true when plan() and belief() are to be published (from the first
  // GameModes and joint observation on; with a plan delay, when a plan comes due).
  bool tick(int64_t now_ns);

  // The plan to publish: the one this tick built, or with a plan delay the newest that came due.
  const EgoPlan& plan() const { return delay_.enabled() ? delayed_ : plan_; }
  EgoPlan& mutable_plan() { return delay_.enabled() ? delayed_ : plan_; }
  // Plans the delay line had no room for (dropped; logged rate-limited).
  uint64_t delay_overflows() const { return delay_.overflows(); }
  const Belief& belief() const { return belief_; }
  Belief& mutable_belief() { return belief_; }
  const CarPlanner<N>& planner() const { return planner_; }
  // The planner's mode weights imposed from outside (CarPlanner::impose_weights): the simulator's
  // ambiguous other car, whose plan is then its own rollout of that blend of its own modes.
  void impose_weights(const std::array<double, kMaxModes>& weight) {
    planner_.impose_weights(weight);
  }
  void clear_imposed_weights() { planner_.clear_imposed_weights(); }
  // Mode z's solution as rebuilt from the last GameModes (valid only where that mode was).
  const LqGameSolution<D>& mode_solution(int z) const {
    return buffers_[static_cast<std::size_t>(z)];
  }
  uint64_t bad_states() const { return bad_states_; }
  uint64_t bad_modes() const { return bad_modes_; }
  uint64_t modes_received() const { return modes_received_; }
  // Valid modes whose LQ game pass failed here (used as invalid).
  uint64_t failed_passes() const { return failed_passes_; }

 private:
  bool build(int64_t now_ns);  // the tick without the delay: true when plan_ was built
  void rollout(const State& x0, int tau0, const PlannerStep& step);
  void brake_rollout(const State& x0);
  void log_drop(int64_t now_ns, const char* what, SampleCheck c, const char* why);

  const CarProblem<N>* problem_;
  PlannerNodeParams params_;
  CarGame<N> game_;  // the problem's, with the modes' fixed cars
  CarPlanner<N> planner_;
  std::vector<int> orders_;                 // the passing order of each mode the strategy solves
  std::vector<LqGameSolution<D>> buffers_;  // mode z's solution, one per mode
  bool has_modes_ = false;
  CarModeSet<N> set_;
  int64_t modes_base_ns_ = 0;
  std::array<VehicleState, N> latest_;
  std::array<bool, N> has_latest_{};
  std::array<PeerStop, N> drive_{};    // stopping: not driven by its plan (driven_by_plan)
  std::array<double, N> steer_max_{};  // each car's steering limit (rollout)
  int64_t joint_ns_ = 0;               // stamp of the last joint state handed to the planner
  EgoPlan plan_;
  bool has_plan_ = false;
  DelayLine<EgoPlan> delay_;
  EgoPlan delayed_;  // the plan published last with a plan delay
  Belief belief_;
  uint32_t plan_seq_ = 0;
  uint32_t belief_seq_ = 0;
  uint64_t bad_states_ = 0;
  uint64_t bad_modes_ = 0;
  uint64_t modes_received_ = 0;
  uint64_t failed_passes_ = 0;
  runtime::RateLimiter drop_log_{std::chrono::seconds(1)};
};

extern template class PlannerNode<2>;
extern template class PlannerNode<3>;
extern template class PlannerNode<4>;

}  // namespace mpog::nodes
