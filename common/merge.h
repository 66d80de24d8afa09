// The two-car merge of the paper's Section V, assembled from the library: the merge lanes, the
// car game with its costs, the two modes (ego first / other first) with their initialisations and
// the classifier that tells them apart, and the symmetric start.
#pragma once

#include <array>

#include "common/car_game.h"
#include "common/lane.h"
#include "common/modes.h"

namespace mpog {

using MergeDims = CarDims<2>;
using MergeGame = CarGame<2>;
using MergeState = MergeDims::State;
using MergeControl = MergeDims::Control;

inline constexpr int kEgo = 0;
inline constexpr int kOther = 1;
// Mode indices of the merge.
inline constexpr int kEgoFirst = 0;
inline constexpr int kOtherFirst = 1;

struct MergeParams {
  MergeGeometry geometry;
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

class MergeInitializer final : public ModeInitializer<MergeDims> {
 public:
  MergeInitializer(const MergeScenario* scenario, const MergeGame* game, const MergeParams& params)
      : scenario_(scenario), game_(game), params_(params) {}
  void initialize(int z, const MergeState& x0, AlignedVector<MergeControl>* u) const override;
  // kEgoFirst when the ego is further past its merge point than the other at the horizon's end.
  int classify(const Trajectory<MergeDims>& trajectory) const override;

 private:
  const MergeScenario* scenario_;
  const MergeGame* game_;
  MergeParams params_;
};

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
