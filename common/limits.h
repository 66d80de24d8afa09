// The bounds every part of mpog sizes its buffers by: one source. The topic types' bounds (idl/)
// are tied to these at compile time (idl/convert.cc static_asserts each one), and
// the scenario loader rejects a file that exceeds them.
#pragma once

namespace mpog {

// Cars a run can have: the keyed topics' car_id range and the plant's car table.
inline constexpr int kMaxCars = 32;
// Points of one EgoPlan (the planner's plan_steps <= this).
inline constexpr int kMaxPlanPoints = 64;
// Steps of the game's horizon a GameModes sample can carry.
inline constexpr int kMaxHorizonSteps = 80;
// Lanes of one scenario.
inline constexpr int kMaxLanes = 8;

// The game of N cars (common/car_problem.h, common/orders.h): the cars one game can have (its
// players; CarGame<N>, the farm and the planner are compiled for N = 2..kMaxPlayers), the modes
// (passing orders) one game enumerates and one farm solves (GameModes and Belief carry up to
// this many), and the conflict points it orders the cars at.
inline constexpr int kMaxPlayers = 4;
inline constexpr int kMaxModes = 24;
inline constexpr int kMaxConflicts = 4;

}  // namespace mpog
