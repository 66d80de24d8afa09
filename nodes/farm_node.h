// The NE farm of one car (mpog-ne-farm) in a game of N cars (common/car_problem.h): keeps a short
// history of joint states (every car's newest VehicleState), and at each tick solves the car's Z
// modes (the passing orders its strategy solves: MergeStrategy::orders; MultiModeSolver on its
// thread pool, warm-started) from the joint state one planner period older than the newest, as
// the paper and sim/merge_sim.cc do, so that the planner's belief update finds the policies it
// needs at the state it updates from. Fills GameModes. No DDS, no clock (times passed in).
// Allocation-free after construction (the solver's warm solves are). FarmNode<N> is compiled for
// N = 2..kMaxPlayers (farm_node.cc).
//
// A car that its own stack is stopping (its TrackerStatus reports a watchdog stop or a braking
// plan: stack_stopping()), or whose tracker has gone silent for status_timeout_s, is solved as a
// fixed non-player (CarGame::set_fixed: it brakes to a standstill whatever it "would" do), not as
// a player that will yield or pass; GameModes.fixed_agents says so. The farm owns its copy of the
// game for that. A change of the fixed set restarts the modes cold.
#pragma once

#include <array>
#include <cstdint>

#include "common/car_problem.h"
#include "common/planner.h"
#include "common/thread_pool.h"
#include "nodes/messages.h"
#include "runtime/runtime.h"

namespace mpog::nodes {

struct FarmParams {
  int car = 0;
  Strategy strategy = Strategy::kMpogames;  // which modes to solve (MergeStrategy::orders)
  double beta = 1.0;
  double base_age_s = 0.02;  // solve from the joint state this much older than the newest
  // A car whose TrackerStatus is older than this (after a first one) is treated as stopped: its
  // tracker is dead or cut off, and its VESC's timeout brakes it.
  double status_timeout_s = kPeerStatusTimeoutS;
  // false: a stopped car stays a player (the paper's game; the tests' control runs).
  bool fix_stopped_cars = true;
  // Each mode's first (cold) solve, and every cold start after a change of the fixed cars, is
  // spread over ticks at the problem's iterations per solve (ModeOptions::spread_first_solves),
  // at most first_solve_iterations_per_tick iterations per tick over all modes, so no tick waits
  // for a whole cold solve nor for every mode's share of one. The farm publishes nothing until
  // every mode has had its first solve (the planner has no modes yet and plans nothing); later a
  // mode whose cold start after a reset is unfinished is published invalid (recovering). A spread
  // in progress goes on across a change of the fixed cars, so the first publication comes within
  // a bounded number of ticks however often the fixed cars change (mpog-ne-farm's keys
  // spread_first_solves, first_solve_iterations_per_tick). Off by default: under the sanitizer
  // build a tick of 60 iterations took ~2 s, and one of merge3's three cars got no plan within
  // the smoke test's 6 s (docs/core.md); the simulator keeps it off too
  // (SimOptions::spread_first_solves: its solves take no simulated time).
  bool spread_first_solves = false;
  // 60: four modes' shares (CarProblem::kIterationsPerSolve = 15), about the iterations of the
  // intersection's warm tick (docs/core.md), so a tick of the cold phase costs about a warm one.
  int first_solve_iterations_per_tick = 60;
  // The iLQR iterations of one tick over every mode's warm solve, continuing re-solve and cold
  // retry together (ModeOptions::iterations_per_tick: the warm solves split it evenly, the
  // retries of collapsed modes share what they leave, a retry without a share waits for a later
  // tick; 0: no budget, each mode up to CarProblem::kIterationsPerSolve and every retry at once).
  // At least the number of modes when set (mpog-ne-farm's key tick_iterations).
  int tick_iterations = 0;
};

// Throws std::invalid_argument naming the bad value (car outside [0, num_cars), ...).
void validate(const FarmParams& p, int num_cars);

template <int N>
class FarmNode {
 public:
  using D = CarDims<N>;
  using State = typename D::State;

  FarmNode(const CarProblem<N>* problem, const FarmParams& params, ThreadPool* pool);

  bool on_state(const VehicleState& s, int64_t now_ns);
  // Another car's TrackerStatus (our own car's is ignored: false).
  bool on_status(const TrackerStatus& s, int64_t now_ns);
  // Solves when there is a joint state to solve from; true when modes() is to be published.
  // now_ns stamps the sample; solve_ns_clock measures the solve (may be the same clock).
  bool tick(int64_t now_ns, const Clock& clock);

  const GameModes& modes() const { return modes_; }
  GameModes& mutable_modes() { return modes_; }
  const MultiModeSolver<D>& solver() const { return solver_; }
  const CarGame<N>& game() const { return game_; }
  const OrderInitializer<N>& initializer() const { return init_; }
  uint64_t bad_states() const { return bad_states_; }
  // Whether some mode's spread first solve is unfinished (the farm then solves on without a newer
  // state; before every mode's first solution it publishes nothing).
  bool first_solves_pending() const { return solver_.first_solves_pending(); }

 private:
  static constexpr int kHistory = 32;
  struct Joint {
    int64_t t_ns = 0;
    State x = State::Zero();
  };
  void log_drop(int64_t now_ns, SampleCheck c);
  void update_fixed(int64_t now_ns);

  const CarProblem<N>* problem_;
  FarmParams params_;
  CarGame<N> game_;  // the problem's, with the fixed cars of this farm
  OrderInitializer<N> init_;
  MultiModeSolver<D> solver_;
  std::array<VehicleState, N> latest_;
  std::array<bool, N> has_latest_{};
  std::array<Joint, kHistory> history_{};
  int history_count_ = 0;
  int history_next_ = 0;
  int64_t last_joint_ns_ = 0;
  bool solved_once_ = false;
  int pending_ticks_ = 0;  // consecutive ticks that solved but had first solves unfinished
  int64_t base_ns_ = 0;
  GameModes modes_;
  uint32_t seq_ = 0;
  uint64_t bad_states_ = 0;
  std::array<PeerStop, N> peers_{};
  runtime::RateLimiter drop_log_{std::chrono::seconds(1)};
};

extern template class FarmNode<2>;
extern template class FarmNode<3>;
extern template class FarmNode<4>;

}  // namespace mpog::nodes
