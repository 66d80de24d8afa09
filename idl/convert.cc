#include "idl/convert.h"

#include <algorithm>
#include <cstddef>
#include <tuple>
#include <type_traits>
#include <utility>

#include "common/bicycle.h"

namespace mpog::msg {

// The topic types' bounds are the core's (common/limits.h): one source, checked here.
static_assert(kMaxCars == mpog::kMaxCars);
static_assert(kMaxPlanPoints == mpog::kMaxPlanPoints);
static_assert(kMaxModes == mpog::kMaxModes);
static_assert(kNoLane == nodes::kNoLane);
static_assert(kStateHeld == nodes::kStateHeld);
static_assert(kPlanStaleModes == nodes::kPlanStaleModes);
static_assert(kPlanBrake == nodes::kPlanBrake);
static_assert(kPlanPolicyFailed == nodes::kPlanPolicyFailed);
static_assert(kWatchdogOk == nodes::kWatchdogOk);
static_assert(kWatchdogNoPlan == nodes::kWatchdogNoPlan);
static_assert(kWatchdogStalePlan == nodes::kWatchdogStalePlan);
static_assert(kWatchdogPlanBrake == nodes::kWatchdogPlanBrake);
static_assert(kWatchdogNoState == nodes::kWatchdogNoState);
static_assert(kWatchdogLatched == nodes::kWatchdogLatched);
namespace {
// GameModes' nominals: (T+1) x NX and T x NU for kMaxPlayers cars of 8 states and 2 controls.
constexpr std::size_t T = mpog::kMaxHorizonSteps;
constexpr std::size_t NX = mpog::kMaxPlayers * car::kStateDim;
constexpr std::size_t NU = mpog::kMaxPlayers * car::kControlDim;
// The length of the array an accessor returns (std::array<T, n>&).
template <typename Ref>
constexpr std::size_t kLength = std::tuple_size<std::decay_t<Ref>>::value;
using B = const Belief&;
}  // namespace
static_assert(kNominalXMax == (T + 1) * NX);
static_assert(kNominalUMax == T * NU);
// Belief's arrays have literal lengths (idl/Belief.idl says why): kMaxModes and kMaxPlayers.
static_assert(kLength<decltype(std::declval<B>().probability())> == mpog::kMaxModes);
static_assert(kLength<decltype(std::declval<B>().order())> == mpog::kMaxModes);
static_assert(kLength<decltype(std::declval<B>().estimated_steer_rate_radps())> ==
              mpog::kMaxPlayers);
static_assert(kLength<decltype(std::declval<B>().estimated_accel_mps2())> == mpog::kMaxPlayers);

// Field lists: X(name) per field of both types, converted by the same name.
#define MPOG_LOOP_FIELDS(X) \
  X(period_s)               \
  X(rate_hz)                \
  X(ticks)                  \
  X(deadline_misses)        \
  X(compute_p50_s)          \
  X(compute_p99_s)          \
  X(compute_max_s)

#define MPOG_STATE_FIELDS(X) \
  X(car_id)                  \
  X(stamp_ns)                \
  X(seq)                     \
  X(px_m)                    \
  X(py_m)                    \
  X(heading_rad)             \
  X(speed_mps)               \
  X(steer_rad)               \
  X(yaw_rate_radps)          \
  X(accel_mps2)              \
  X(lane_id)                 \
  X(s_m)                     \
  X(n_m)                     \
  X(xi_rad)                  \
  X(flags)

#define MPOG_POINT_FIELDS(X) \
  X(px_m)                    \
  X(py_m)                    \
  X(heading_rad)             \
  X(speed_mps)               \
  X(steer_rad)               \
  X(steer_rate_radps)        \
  X(accel_mps2)

#define MPOG_PLAN_FIELDS(X) \
  X(car_id)                 \
  X(stamp_ns)               \
  X(seq)                    \
  X(start_stamp_ns)         \
  X(dt_s)                   \
  X(strategy)               \
  X(flags)                  \
  X(mode_used)

#define MPOG_MODE_FIELDS(X) \
  X(valid)                  \
  X(lq_status)              \
  X(solve_status)           \
  X(order)                  \
  X(label)                  \
  X(warm)                   \
  X(recovered)              \
  X(iterations)             \
  X(nominal_x)              \
  X(nominal_u)

#define MPOG_MODES_FIELDS(X) \
  X(car_id)                  \
  X(stamp_ns)                \
  X(seq)                     \
  X(base_stamp_ns)           \
  X(solve_duration_ns)       \
  X(strategy)                \
  X(num_agents)              \
  X(state_dim)               \
  X(control_dim)             \
  X(horizon_steps)           \
  X(dt_s)                    \
  X(beta)                    \
  X(fixed_agents)

#define MPOG_BELIEF_FIELDS(X)   \
  X(car_id)                     \
  X(stamp_ns)                   \
  X(seq)                        \
  X(observation_stamp_ns)       \
  X(modes_base_stamp_ns)        \
  X(num_modes)                  \
  X(probability)                \
  X(order)                      \
  X(num_agents)                 \
  X(estimated_steer_rate_radps) \
  X(estimated_accel_mps2)       \
  X(belief_updates)             \
  X(degenerate_updates)         \
  X(no_evidence_updates)        \
  X(invalid_observations)

#define MPOG_TRACKER_FIELDS(X) \
  X(car_id)                    \
  X(stamp_ns)                  \
  X(seq)                       \
  X(watchdog)                  \
  X(plan_age_ns)               \
  X(state_age_ns)              \
  X(speed_cmd_mps)             \
  X(steer_cmd_rad)             \
  X(cross_track_error_m)       \
  X(speed_error_mps)           \
  X(state_to_command_ns)       \
  X(commands_sent)             \
  X(command_failures)          \
  X(bad_states)                \
  X(bad_plans)                 \
  X(can_rx_frames)             \
  X(can_tx_frames)             \
  X(can_errors)                \
  X(can_bus_state)             \
  X(vesc_status_fresh)         \
  X(vesc_speed_mps)            \
  X(watchdog_stops)            \
  X(last_stop_cause)           \
  X(resumes)                   \
  X(plan_seq_regressions)      \
  X(skewed_samples)            \
  X(safety_override)           \
  X(safety_overrides)          \
  X(safety_gap_m)              \
  X(foreign_plans)

#define MPOG_TO_MSG(f) out->f(in.f);
#define MPOG_FROM_MSG(f) out->f = in.f();

void to_msg(const runtime::LoopReport& in, msg::LoopStats* out) {
  MPOG_LOOP_FIELDS(MPOG_TO_MSG)
}
void from_msg(const msg::LoopStats& in, runtime::LoopReport* out) {
  MPOG_LOOP_FIELDS(MPOG_FROM_MSG)
}

void to_msg(const nodes::VehicleState& in, msg::VehicleState* out) {
  MPOG_STATE_FIELDS(MPOG_TO_MSG)
}
void from_msg(const msg::VehicleState& in, nodes::VehicleState* out) {
  MPOG_STATE_FIELDS(MPOG_FROM_MSG)
}

void to_msg(const nodes::EgoPlan& in, msg::EgoPlan* out) {
  MPOG_PLAN_FIELDS(MPOG_TO_MSG)
  const std::size_t n =
      static_cast<std::size_t>(std::clamp(in.num_points, 0, mpog::kMaxPlanPoints));
  if (out->points().size() != n) out->points().resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    const nodes::PlanPoint& in_p = in.points[k];
    msg::PlanPoint* out_p = &out->points()[k];
#define MPOG_POINT_TO_MSG(f) out_p->f(in_p.f);
    MPOG_POINT_FIELDS(MPOG_POINT_TO_MSG)
#undef MPOG_POINT_TO_MSG
  }
  to_msg(in.loop, &out->loop());
}
void from_msg(const msg::EgoPlan& in, nodes::EgoPlan* out) {
  MPOG_PLAN_FIELDS(MPOG_FROM_MSG)
  const std::size_t n = in.points().size();
  out->num_points = static_cast<int>(n);  // above kMaxPlanPoints: nodes::check_plan rejects it
  for (std::size_t k = 0; k < std::min<std::size_t>(n, mpog::kMaxPlanPoints); ++k) {
    const msg::PlanPoint& in_p = in.points()[k];
    nodes::PlanPoint* out_p = &out->points[k];
#define MPOG_POINT_FROM_MSG(f) out_p->f = in_p.f();
    MPOG_POINT_FIELDS(MPOG_POINT_FROM_MSG)
#undef MPOG_POINT_FROM_MSG
  }
  from_msg(in.loop(), &out->loop);
}

void to_msg(const nodes::GameModes& in, msg::GameModes* out) {
  MPOG_MODES_FIELDS(MPOG_TO_MSG)
  const std::size_t n = static_cast<std::size_t>(std::clamp(in.num_modes, 0, mpog::kMaxModes));
  if (out->modes().size() != n) out->modes().resize(n);
  for (std::size_t z = 0; z < n; ++z) {
    const nodes::ModeSolution& in_m = in.modes[z];
    msg::ModeSolution* out_m = &out->modes()[z];
#define MPOG_MODE_TO_MSG(f) out_m->f(in_m.f);
    MPOG_MODE_FIELDS(MPOG_MODE_TO_MSG)
#undef MPOG_MODE_TO_MSG
  }
  to_msg(in.loop, &out->loop());
}
void from_msg(const msg::GameModes& in, nodes::GameModes* out) {
  MPOG_MODES_FIELDS(MPOG_FROM_MSG)
  const std::size_t n = in.modes().size();
  out->num_modes = static_cast<int>(n);  // above kMaxModes: nodes::check_game_modes rejects it
  for (std::size_t z = 0; z < std::min<std::size_t>(n, mpog::kMaxModes); ++z) {
    const msg::ModeSolution& in_m = in.modes()[z];
    nodes::ModeSolution* out_m = &out->modes[z];
#define MPOG_MODE_FROM_MSG(f) out_m->f = in_m.f();
    MPOG_MODE_FIELDS(MPOG_MODE_FROM_MSG)
#undef MPOG_MODE_FROM_MSG
  }
  from_msg(in.loop(), &out->loop);
}

void to_msg(const nodes::Belief& in, msg::Belief* out) {
  MPOG_BELIEF_FIELDS(MPOG_TO_MSG)
  to_msg(in.loop, &out->loop());
}
void from_msg(const msg::Belief& in, nodes::Belief* out) {
  MPOG_BELIEF_FIELDS(MPOG_FROM_MSG)
  from_msg(in.loop(), &out->loop);
}

void to_msg(const nodes::TrackerStatus& in, msg::TrackerStatus* out) {
  MPOG_TRACKER_FIELDS(MPOG_TO_MSG)
  to_msg(in.loop, &out->loop());
}
void from_msg(const msg::TrackerStatus& in, nodes::TrackerStatus* out) {
  MPOG_TRACKER_FIELDS(MPOG_FROM_MSG)
  from_msg(in.loop(), &out->loop);
}

}  // namespace mpog::msg
