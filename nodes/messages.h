// Conversions between the game core's types and the nodes' messages (nodes/types.h), and the
// checks every received message passes before a node uses it. No DDS: the same code runs in the
// services and in the simulator (tests/unit/nodes_messages_test.cc).
//
// A GameModes' sequences are sized once (size_game_modes, the only allocating call); the fill
// functions below then write into that storage and allocate nothing.
#pragma once

#include <cstdint>

#include "common/merge.h"
#include "nodes/types.h"

namespace mpog::nodes {

// Largest |speed| and |steering| a sample of the 1/10-scale car can carry; beyond is impossible.
inline constexpr double kMaxPlausibleSpeedMps = 10.0;
inline constexpr double kMaxPlausibleSteerRad = 1.0;

enum class SampleCheck : uint8_t {
  kOk,
  kUnknownCar,  // car_id outside the cars of this run
  kNonFinite,   // a NaN or Inf field
  kImpossible,  // a value no car can have (speed, steering, sizes, dt)
};
const char* to_string(SampleCheck c);

SampleCheck check_vehicle_state(const VehicleState& s, int num_cars);
// The bicycle state [px, py, v, theta, zeta, s, n, xi] from a sample (s, n, xi as published: the
// consumer re-projects onto its lane; s is NaN without a lane).
CarState to_car_state(const VehicleState& s);
// A sample of car `car` on its own lane (lane_id = car) from a bicycle state.
void to_vehicle_state(const CarState& x, int car, int64_t stamp_ns, uint32_t seq,
                      VehicleState* out);

// Sizes every sequence of `out` for `num_modes` modes of horizon T (the only allocating call).
void size_game_modes(int num_modes, int horizon, GameModes* out);
// One mode of `ego`'s game into a sized ModeSolution. Allocation-free.
void to_mode_solution(const ModeResult<MergeDims>& mode, int ego, ModeSolution* out);
// Checks a received GameModes for `ego`: sizes against the game, finite values, dt and beta.
// Returns kOk or why it must be dropped; *why names the field.
SampleCheck check_game_modes(const GameModes& m, const MergeGame& game, int ego, const char** why);
// Rebuilds the LqGameSolution the planner needs from a checked mode: nominal, policies (P,
// alpha, H; covariance from H), the ego's value function; the dynamics linearisation and the
// ego's cost expansion are recomputed from the nominal with `game` (the same code that produced
// them). The other agents' value functions are not carried: zero. `out` sized for the horizon.
// Allocation-free.
void to_lq_solution(const ModeSolution& m, const MergeGame& game, int ego, double beta,
                    LqGameSolution<MergeDims>* out);

// Checks a received plan for `car`: car id, point count, finite points, sizes, dt.
SampleCheck check_plan(const EgoPlan& p, int car, const char** why);

}  // namespace mpog::nodes
