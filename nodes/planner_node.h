// The planner of one car (mpog-planner): keeps the newest VehicleState of both cars and the newest
// GameModes for its car, and at each tick observes the newest joint state (belief update with the
// modes' policies), runs the strategy with MergePlanner, and builds the EgoPlan: plan_steps points
// at the game's dt from the observed state, rolled out with the strategy's control at each step
// (the other car at the followed mode's policy mean). Also fills Belief.
//
// Stale modes (older than stale_modes_s, or none valid): the last plan is re-published with
// kPlanStaleModes (same start stamp, so the tracker follows its tail); once the tail has run out
// (or with no plan yet) the plan is a braking rollout flagged kPlanBrake.
//
// A car the modes were solved with as a fixed non-player (GameModes.fixed_agents) is one here too:
// the planner's copy of the game rebuilds those modes' linearisations with it fixed, and the
// rollout brakes it to a standstill as the game does.
//
// No DDS and no clock of its own (now_ns is passed in). Allocation-free after construction.
#pragma once

#include <array>
#include <cstdint>

#include "common/merge.h"
#include "common/planner.h"
#include "nodes/messages.h"
#include "runtime/runtime.h"

namespace mpog::nodes {

struct PlannerNodeParams {
  int car = 0;
  Strategy strategy = Strategy::kMpogames;
  Inference inference = Inference::kMaxEnt;
  int plan_steps = 20;         // points of the EgoPlan (20 x 0.05 s = 1 s)
  double stale_modes_s = 0.5;  // GameModes older than this (from their base state) are stale
};

void validate(const PlannerNodeParams& p);

class PlannerNode {
 public:
  PlannerNode(const MergeProblem* problem, const PlannerNodeParams& params);

  // False when dropped (bad sample, car outside the merge, not newer).
  bool on_state(const VehicleState& s, int64_t now_ns);
  // False when dropped (bad, not ours, older than the modes in use).
  bool on_modes(const GameModes& m, int64_t now_ns);
  // One planner tick; returns true when plan() and belief() are to be published (from the first
  // GameModes and joint observation on).
  bool tick(int64_t now_ns);

  const EgoPlan& plan() const { return plan_; }
  EgoPlan& mutable_plan() { return plan_; }
  const Belief& belief() const { return belief_; }
  Belief& mutable_belief() { return belief_; }
  const MergePlanner& planner() const { return planner_; }
  uint64_t bad_states() const { return bad_states_; }
  uint64_t bad_modes() const { return bad_modes_; }
  uint64_t modes_received() const { return modes_received_; }

 private:
  void rollout(const MergeState& x0, int tau0, const PlannerStep& step);
  void brake_rollout(const MergeState& x0);
  void log_drop(int64_t now_ns, const char* what, SampleCheck c, const char* why);

  const MergeProblem* problem_;
  PlannerNodeParams params_;
  MergeGame game_;  // the problem's, with the modes' fixed cars
  MergePlanner planner_;
  std::array<LqGameSolution<MergeDims>, kMaxModes> buffers_;  // mode z's solution (the wire's)
  bool has_modes_ = false;
  ModeSet set_;
  int64_t modes_base_ns_ = 0;
  std::array<VehicleState, 2> latest_;
  std::array<bool, 2> has_latest_{};
  std::array<double, 2> steer_max_{};  // the ego's and the other's steering limits (rollout)
  int64_t joint_ns_ = 0;               // stamp of the last joint state handed to the planner
  EgoPlan plan_;
  bool has_plan_ = false;
  Belief belief_;
  uint32_t plan_seq_ = 0;
  uint32_t belief_seq_ = 0;
  uint64_t bad_states_ = 0;
  uint64_t bad_modes_ = 0;
  uint64_t modes_received_ = 0;
  runtime::RateLimiter drop_log_{std::chrono::seconds(1)};
};

}  // namespace mpog::nodes
