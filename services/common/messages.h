// Conversions between the core's types and the topic types (idl/), and the checks every received
// sample passes before it is used. No DDS here: the generated types are plain C++ (Fast CDR only),
// so all of this is tested without a participant (tests/unit/services_messages_test.cc).
//
// Generated types allocate on default construction (and with -typeobject register their type):
// construct message objects once, outside loops; the fill functions below then write into their
// existing storage and allocate nothing once the sequences have their final sizes.
#pragma once

#include <cstdint>

#include "Belief.h"
#include "EgoPlan.h"
#include "GameModes.h"
#include "LoopStats.h"
#include "TrackerStatus.h"
#include "VehicleState.h"
#include "common/merge.h"
#include "services/common/loop.h"

namespace mpog::services {

// Largest |speed| and |steering| a sample of the 1/10-scale car can carry; beyond is impossible.
inline constexpr double kMaxPlausibleSpeedMps = 10.0;
inline constexpr double kMaxPlausibleSteerRad = 1.0;
inline constexpr int kMaxCars = 32;

enum class SampleCheck : uint8_t {
  kOk,
  kUnknownCar,  // car_id outside the cars of this run
  kNonFinite,   // a NaN or Inf field
  kImpossible,  // a value no car can have (speed, steering, sizes, dt)
};
const char* to_string(SampleCheck c);

SampleCheck check_vehicle_state(const msg::VehicleState& s, int num_cars);
// The bicycle state [px, py, v, theta, zeta, s, n, xi] from a sample (s, n, xi as published: the
// consumer re-projects onto its lane).
CarState to_car_state(const msg::VehicleState& s);
void to_vehicle_state(const CarState& x, int car, int64_t stamp_ns, uint32_t seq,
                      msg::VehicleState* out);

void to_msg(const LoopReport& r, msg::LoopStats* out);

// Sizes every sequence of `out` for `num_modes` modes of horizon T (the only allocating call).
void size_game_modes(int num_modes, int horizon, msg::GameModes* out);
// One mode of `ego`'s game into a sized ModeSolution. Allocation-free.
void to_msg(const ModeResult<MergeDims>& mode, int ego, msg::ModeSolution* out);
// Checks a received GameModes for `ego`: sizes against the game, finite values, dt and beta.
// Returns kOk or why it must be dropped; *why names the field.
SampleCheck check_game_modes(const msg::GameModes& m, const MergeGame& game, int ego,
                             const char** why);
// Rebuilds the LqGameSolution the planner needs from a checked mode: nominal, policies (P,
// alpha, H; covariance from H), the ego's value function; the dynamics linearisation and the
// ego's cost expansion are recomputed from the nominal with `game` (the same code that produced
// them). The other agents' value functions are not carried: zero. `out` sized for the horizon.
// Allocation-free.
void from_msg(const msg::ModeSolution& m, const MergeGame& game, int ego, double beta,
              LqGameSolution<MergeDims>* out);

// Checks a received plan for `car`: car id, finite points, sizes, dt.
SampleCheck check_plan(const msg::EgoPlan& p, int car, const char** why);

}  // namespace mpog::services
