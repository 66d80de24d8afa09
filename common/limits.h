// The bounds every part of mpog sizes its buffers by: one source. The topic types' bounds (idl/)
// are tied to these at compile time (idl/convert.cc static_asserts each one), and
// the scenario loader rejects a file that exceeds them.
#pragma once

namespace mpog {

// Cars a run can have: the keyed topics' car_id range and the plant's car table.
inline constexpr int kMaxCars = 32;
// Modes (local Nash equilibria) one farm solves for its car.
inline constexpr int kMaxModes = 2;
// Points of one EgoPlan (the planner's plan_steps <= this).
inline constexpr int kMaxPlanPoints = 64;
// Steps of the game's horizon a GameModes sample can carry.
inline constexpr int kMaxHorizonSteps = 80;
// Lanes of one scenario.
inline constexpr int kMaxLanes = 8;
// Agents of one game (the merge's two cars); GameModes carries every agent's policy.
inline constexpr int kMaxGameAgents = 2;

}  // namespace mpog
