// The two-car merge of the paper's Section V, assembled from the library: the merge lanes, the
// car game with its costs, the two modes (ego first / other first) with their initialisations and
// the classifier that tells them apart, and the symmetric start.
#pragma once

#include <array>

#include "common/car_game.h"
#include "common/lane.h"
#include "common/modes.h"
#include "common/qmdp.h"

namespace mpog {

using MergeDims = CarDims<2>;
using MergeGame = CarGame<2>;
using MergeState = MergeDims::State;
using MergeControl = MergeDims::Control;

// The solvers for the merge's dimensions are compiled once, in merge_ilqr.cc and merge_lq.cc: every
// other translation unit that includes this header links them instead of instantiating them again.
extern template class PotentialGame<MergeDims>;
extern template class CarGame<2>;
extern template class IlqrSolver<MergeDims>;
extern template struct LqGameSolution<MergeDims>;
extern template class MaxEntLqGame<MergeDims>;
extern template class MultiModeSolver<MergeDims>;
extern template bool ego_q_function<MergeDims>(const LqGameSolution<MergeDims>&, int, int,
                                               const MergeState&, MergeDims::PlayerControlMatrix*,
                                               MergeDims::PlayerControl*);
extern template EgoPolicy<MergeDims> qmdp_policy<MergeDims>(const LqGameSolution<MergeDims>* const*,
                                                            const double*, const int*, int,
                                                            const MergeState&, int, double);
extern template double value_sum<MergeDims>(const LqGameSolution<MergeDims>&, int,
                                            const MergeState&);

inline constexpr int kEgo = 0;
inline constexpr int kOther = 1;
// Mode indices of the merge.
inline constexpr int kEgoFirst = 0;
inline constexpr int kOtherFirst = 1;

struct MergeParams {
  // The lanes and the merge point: today's compiled-in merge unless a scenario file says
  // otherwise (common/merge_scenario.h).
  MergeScenario scenario = MergeScenario::make(MergeGeometry());
  CarGameParams game;
  std::array<CarCostParams, 2> costs;
  // Initialisation of the modes: a lane-keeping rollout in which the car that goes first
  // accelerates with +init_accel and the other brakes with -init_accel for the first
  // `init_fraction` of the horizon (then both hold their speed).
  double init_accel_mps2 = 1.0;
  double init_fraction = 0.5;
};

// Initial state of one car on its lane at (s, n) with speed v, aligned with the lane.
CarState car_state_on_lane(const Lane& lane, double s_m, double n_m, double v_mps);

// How a mode is initialised: car 0 (the ego of the problem) first, car 1 first, or neutral (both
// hold their speed: the single-NE methods' start, which lands in whichever basin is nearer).
enum class MergeModeKind { kCar0First, kCar1First, kNeutral };

class MergeInitializer final : public ModeInitializer<MergeDims> {
 public:
  // Mode 0 = car 0 first (kEgoFirst), mode 1 = car 1 first (kOtherFirst). With a fixed car in the
  // game (CarGame::set_fixed) every mode starts with the free cars braking and keeps the order it
  // reaches (matches() is true): the stopped car decides the order.
  MergeInitializer(const MergeScenario* scenario, const MergeGame* game, const MergeParams& params)
      : MergeInitializer(scenario, game, params,
                         {MergeModeKind::kCar0First, MergeModeKind::kCar1First}) {}
  // Mode z initialised as kinds[z] (1 or 2 modes).
  MergeInitializer(const MergeScenario* scenario, const MergeGame* game, const MergeParams& params,
                   std::initializer_list<MergeModeKind> kinds);

  void initialize(int z, const MergeState& x0, AlignedVector<MergeControl>* u) const override;
  // The index of the mode whose kind matches the trajectory's merge order (who is further past
  // the merge point at the horizon's end), or -1 if none does (neutral modes never collapse).
  int classify(const Trajectory<MergeDims>& trajectory) const override;
  // A neutral mode matches any order; a biased one only its own; with a fixed car in the game
  // (CarGame::set_fixed) every mode matches.
  bool matches(int z, const Trajectory<MergeDims>& trajectory) const override;
  MergeModeKind kind(int z) const { return kinds_[z]; }
  int num_kinds() const { return num_kinds_; }

 private:
  const MergeScenario* scenario_;
  const MergeGame* game_;
  MergeParams params_;
  std::array<MergeModeKind, 2> kinds_{};
  int num_kinds_ = 0;
};

// The merge order of a trajectory's end state: kCar0First or kCar1First, as a mode kind.
MergeModeKind merge_order(const MergeScenario& scenario, const MergeState& x_end);

// Merge order of a trajectory: +1 ego ahead, -1 other ahead (by progress past the merge point).
double merge_lead_m(const MergeScenario& scenario, const MergeState& x);

class MergeProblem {
 public:
  // Throws std::invalid_argument naming the bad value.
  explicit MergeProblem(const MergeParams& params = MergeParams());
  MergeProblem(const MergeProblem&) = delete;
  MergeProblem& operator=(const MergeProblem&) = delete;

  const MergeParams& params() const { return params_; }
  const MergeScenario& scenario() const { return scenario_; }
  const MergeGame& game() const { return game_; }
  const MergeInitializer& initializer() const { return initializer_; }

  // Both cars `distance_to_merge_m` before the merge point, on their centrelines, at speed v.
  MergeState symmetric_start(double distance_to_merge_m, double v_mps) const;

 private:
  MergeParams params_;
  MergeScenario scenario_;
  MergeGame game_;
  MergeInitializer initializer_;
};

}  // namespace mpog
