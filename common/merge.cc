#include "common/merge.h"

#include <algorithm>

namespace mpog {

CarState car_state_on_lane(const Lane& lane, double s_m, double n_m, double v_mps) {
  const LanePoint p = lane.at(s_m);
  CarState x = CarState::Zero();
  x[car::kPx] = p.x_m - n_m * std::sin(p.heading_rad);
  x[car::kPy] = p.y_m + n_m * std::cos(p.heading_rad);
  x[car::kV] = v_mps;
  x[car::kTheta] = p.heading_rad;
  x[car::kZeta] = 0.0;
  x[car::kS] = s_m;
  x[car::kN] = n_m;
  x[car::kXi] = 0.0;
  return x;
}

MergeInitializer::MergeInitializer(const MergeScenario* scenario, const MergeGame* game,
                                   const MergeParams& params,
                                   std::initializer_list<MergeModeKind> kinds)
    : scenario_(scenario), game_(game), params_(params) {
  MPOG_THROW_UNLESS(kinds.size() >= 1 && kinds.size() <= 2,
                    "a merge initializer has 1 or 2 modes, got " << kinds.size());
  for (MergeModeKind k : kinds) kinds_[num_kinds_++] = k;
}

void MergeInitializer::initialize(int z, const MergeState& x0,
                                  AlignedVector<MergeControl>* u) const {
  const int T = static_cast<int>(u->size());
  const int active = static_cast<int>(params_.init_fraction * T);
  const MergeModeKind kind = kinds_[std::clamp(z, 0, num_kinds_ - 1)];
  const int first = kind == MergeModeKind::kCar0First   ? kEgo
                    : kind == MergeModeKind::kCar1First ? kOther
                                                        : -1;
  MergeState x = x0;
  MergeState x_next;
  for (int t = 0; t < T; ++t) {
    MergeControl& ut = (*u)[t];
    for (int i = 0; i < 2; ++i) {
      const int ox = MergeDims::state_offset(i), ou = MergeDims::control_offset(i);
      ut[ou + car::kDzeta] = lane_keeping_steer_rate(game_->bicycle(i), game_->cost_params(i),
                                                     x.segment<car::kStateDim>(ox));
      // With a fixed car in the game every free car starts braking, whatever the mode: a start
      // that holds its speed or accelerates runs into a car stopped ahead, and from there the
      // solve finds the way around it off the road (the lane boundary is a soft cost).
      const double sign = game_->fixed_mask() != 0 ? -1.0
                          : first < 0              ? 0.0
                          : (i == first)           ? 1.0
                                                   : -1.0;
      ut[ou + car::kAccel] = t < active ? sign * params_.init_accel_mps2 : 0.0;
    }
    game_->step(t, x, ut, &x_next, nullptr);
    x = x_next;
  }
}

double merge_lead_m(const MergeScenario& scenario, const MergeState& x) {
  const double ego = x[MergeDims::state_offset(kEgo) + car::kS] - scenario.merge_s_m;
  const double other = x[MergeDims::state_offset(kOther) + car::kS] - scenario.merge_s_m;
  return ego - other;
}

MergeModeKind merge_order(const MergeScenario& scenario, const MergeState& x_end) {
  return merge_lead_m(scenario, x_end) >= 0 ? MergeModeKind::kCar0First : MergeModeKind::kCar1First;
}

int MergeInitializer::classify(const Trajectory<MergeDims>& trajectory) const {
  const MergeModeKind order = merge_order(*scenario_, trajectory.x.back());
  for (int z = 0; z < num_kinds_; ++z) {
    if (kinds_[z] == order) return z;
  }
  return -1;
}

bool MergeInitializer::matches(int z, const Trajectory<MergeDims>& trajectory) const {
  // With a fixed car the order is not the players' to choose (a stopped car ahead stays ahead):
  // every mode keeps whatever order its solve reaches.
  if (game_->fixed_mask() != 0) return true;
  const MergeModeKind kind = kinds_[std::clamp(z, 0, num_kinds_ - 1)];
  return kind == MergeModeKind::kNeutral || merge_order(*scenario_, trajectory.x.back()) == kind;
}

MergeProblem::MergeProblem(const MergeParams& params)
    : params_(params),
      scenario_(params.scenario),
      game_(params.game, {&scenario_.lanes[0], &scenario_.lanes[1]}, params.costs),
      initializer_(&scenario_, &game_, params) {
  MPOG_THROW_UNLESS(params.init_fraction > 0 && params.init_fraction <= 1,
                    "init_fraction must be in (0, 1], got " << params.init_fraction);
  MPOG_THROW_UNLESS(std::isfinite(params.init_accel_mps2) && params.init_accel_mps2 >= 0,
                    "init_accel_mps2 must be >= 0, got " << params.init_accel_mps2);
}

MergeState MergeProblem::symmetric_start(double distance_to_merge_m, double v_mps) const {
  MergeState x;
  for (int i = 0; i < 2; ++i) {
    x.segment<car::kStateDim>(MergeDims::state_offset(i)) = car_state_on_lane(
        scenario_.lanes[i], scenario_.merge_s_m - distance_to_merge_m, 0.0, v_mps);
  }
  return x;
}

}  // namespace mpog
