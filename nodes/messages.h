// Conversions between the game core's types and the nodes' messages (nodes/types.h), and the
// checks every received message passes before a node uses it. No DDS: the same code runs in the
// services and in the simulator (tests/unit/nodes_messages_test.cc).
//
// A GameModes' sequences are sized once (size_game_modes, the only allocating call); the fill
// functions below then write into that storage and allocate nothing. The game-dependent ones are
// templates on the number of cars N, compiled for N = 2..kMaxPlayers in messages.cc.
#pragma once

#include <cstdint>

#include "common/car_problem.h"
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

// Sizes every sequence of `out` for `num_modes` modes of a game of `num_agents` cars and horizon
// T (the only allocating call); sets the dimensions. Throws std::invalid_argument out of bounds.
void size_game_modes(int num_modes, int num_agents, int horizon, GameModes* out);
// One solved mode into a sized ModeSolution: its statuses, `order` (its passing order: the
// table entry, or kNeutralOrder) and its nominal. Allocation-free.
template <int N>
void to_mode_solution(const ModeResult<CarDims<N>>& mode, int order, ModeSolution* out);
// Checks a received GameModes for `ego` of a game of N cars: sizes against the game, finite
// nominals of the valid modes, dt, beta, the fixed cars. Returns kOk or why it must be dropped;
// *why names the field.
template <int N>
SampleCheck check_game_modes(const GameModes& m, const CarGame<N>& game, int ego, const char** why);
// Rebuilds a checked mode's LqGameSolution: its nominal from the message, then the MaxEnt LQ
// game pass around it with `game` (the farm's game with the same fixed cars) and `beta`. The pass
// is the farm's own code on the same inputs, so every agent's policy and value function repeats
// the farm's bit for bit (tests/unit/nodes_messages_test.cc). `out` sized for the horizon.
// Allocation-free; returns the pass's status.
template <int N>
LqStatus to_lq_solution(const ModeSolution& m, const CarGame<N>& game, double beta,
                        LqGameSolution<CarDims<N>>* out);

// Checks a received plan for `car`: car id, point count, finite points, sizes, dt.
SampleCheck check_plan(const EgoPlan& p, int car, const char** why);

}  // namespace mpog::nodes
