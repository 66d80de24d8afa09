// A game of N cars (issue 12, docs/core.md "Games of N cars"): each car on its own lane of a
// scenario, the car game with every car's own cost (common/car_game.h), and its modes, one per
// combination of passing orders at the conflict points (common/orders.h). Each mode's iLQR starts
// from a rollout that realises its order with a time-gap speed profile; after solving, a mode
// whose solution does not realise its order, brings two cars into contact, or is the same
// equilibrium as an earlier mode's is reported invalid (MultiModeSolver), so the number of valid
// modes varies from solve to solve while each mode keeps its index and its order key.
//
// CarProblem<N> is compiled for N = 2..kMaxPlayers (common/car_problem.cc).
#pragma once

#include <array>
#include <cmath>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "common/car_game.h"
#include "common/lane.h"
#include "common/merge.h"
#include "common/modes.h"
#include "common/orders.h"
#include "common/qmdp.h"
#include "common/vehicle.h"

namespace mpog {

struct CarsParams {
  std::vector<Lane> lanes;              // the scenario's lanes
  std::vector<GameConflict> conflicts;  // the points where they meet
  std::vector<GameCar> cars;            // each car's lane and the start its modes come from
  CarGameParams game;
  std::vector<CarCostParams> costs;  // one per car
  // A mode whose solution brings two cars' centres closer than this is inadmissible (contact:
  // twice the vehicle's radius).
  double contact_distance_m = 2.0 * vehicle::kRadiusM;
  // Two modes whose cars' positions stay within this of each other over the whole horizon are
  // one equilibrium.
  double same_equilibrium_m = 0.05;
  // The time-gap start of a mode: at each conflict the cars arrive in the mode's order, each at
  // the later of its own arrival (at its speed, at least init_min_speed_mps) and the previous
  // car's arrival plus init_headway_s; each car holds the constant acceleration (within
  // +-init_accel_max_mps2) that brings it there at that time, and its speed once past the point.
  double init_headway_s = 0.6;
  double init_accel_max_mps2 = 1.5;
  double init_min_speed_mps = 0.5;
};

template <int N>
class OrderInitializer final : public ModeInitializer<CarDims<N>> {
 public:
  using D = CarDims<N>;
  using State = typename D::State;
  using Control = typename D::Control;

  // orders[z]: the table entry mode z starts in, or kNeutralOrder. Throws std::invalid_argument
  // for an entry outside the table or more than kMaxModes modes.
  OrderInitializer(const ModeTable* table, const CarGame<N>* game, const CarsParams* params,
                   std::vector<int> orders);

  int num_modes() const { return static_cast<int>(orders_.size()); }
  // The table entry of mode z (kNeutralOrder for a neutral start).
  int order(int z) const { return orders_[static_cast<std::size_t>(z)]; }
  const ModeTable& table() const { return *table_; }

  void initialize(int z, const State& x0, AlignedVector<Control>* u) const override;
  // The mode whose order the trajectory realises (ModeTable::classify), or -1.
  int classify(const Trajectory<D>& trajectory) const override;
  // A neutral mode matches any order, an ordered one only its own; with a fixed car in the game
  // every mode matches (the stopped car decides the order).
  bool matches(int z, const Trajectory<D>& trajectory) const override;
  bool admissible(const Trajectory<D>& trajectory) const override;
  bool same_equilibrium(const Trajectory<D>& a, const Trajectory<D>& b) const override;
  // A solve that reaches another order's basin serves that order (MultiModeSolver swaps them).
  bool relabels() const override { return true; }

  // The table entry a trajectory realises (ModeTable::classify on the cars' arclengths).
  int realised_order(const Trajectory<D>& trajectory) const;
  // The smallest distance between two cars' centres along a trajectory.
  static double min_separation(const Trajectory<D>& trajectory);

 private:
  const ModeTable* table_;
  const CarGame<N>* game_;
  const CarsParams* params_;
  std::vector<int> orders_;
};

template <int N>
class CarProblem {
 public:
  using D = CarDims<N>;
  using State = typename D::State;

  // Every mode of the table (ordered starts), or the table entries `orders` (kNeutralOrder for a
  // neutral start; empty: every mode). Throws std::invalid_argument naming the bad value (cars or
  // costs not N, a car's lane out of range, the table's errors, a bad initialisation parameter).
  explicit CarProblem(const CarsParams& params) : CarProblem(params, {}) {}
  CarProblem(const CarsParams& params, std::vector<int> orders);
  CarProblem(const CarProblem&) = delete;
  CarProblem& operator=(const CarProblem&) = delete;

  const CarsParams& params() const { return params_; }
  const CarGame<N>& game() const { return game_; }
  const ModeTable& table() const { return table_; }
  const OrderInitializer<N>& initializer() const { return initializer_; }
  int num_modes() const { return initializer_.num_modes(); }

  // Each car on its lane's centreline at its enumeration start (CarsParams::cars), aligned with
  // the lane, at speed v.
  State start(double v_mps) const;

  // The mode solver's options for this problem: every mode of the initializer, beta, warm
  // starts closed around the shifted solution (IlqrOptions::feedback_warm_start; measured in
  // docs/core.md, "Games of N cars": a quarter to a half of the open-loop warm start's
  // iterations), at most kIterationsPerSolve iterations per mode and solve after the first
  // (ModeOptions::iterations_per_solve; docs/core.md, "Iterations per solve"), and the iLQR's
  // regularisation memory (IlqrOptions::regularization_memory; docs/core.md, "NE").
  // Warm solves converge in 2-11 iterations away from surprises; a cold re-solve takes 60-80 on
  // intersection3. 15 bounds a farm tick of six modes on two threads to about 45 iterations per
  // thread, and spreads a cold re-solve over four to six ticks.
  static constexpr int kIterationsPerSolve = 15;
  ModeOptions mode_options(double beta) const {
    ModeOptions o;
    o.num_modes = num_modes();
    o.beta = beta;
    o.ilqr.feedback_warm_start = true;
    o.iterations_per_solve = kIterationsPerSolve;
    o.ilqr.regularization_memory = true;
    return o;
  }

 private:
  CarsParams params_;
  ModeTable table_;
  CarGame<N> game_;
  OrderInitializer<N> initializer_;
};

// Calls f(std::integral_constant<int, N>()) for N = num_cars, one of the compiled games (2 to
// kMaxPlayers cars), and returns what it returns: how an entry point that reads N from a scenario
// picks its templates. Throws std::invalid_argument naming num_cars for any other count.
template <class F>
auto with_num_cars(int num_cars, F&& f) {
  static_assert(kMaxPlayers == 4, "with_num_cars: one case per compiled N");
  switch (num_cars) {
    case 2:
      return f(std::integral_constant<int, 2>());
    case 3:
      return f(std::integral_constant<int, 3>());
    case 4:
      return f(std::integral_constant<int, 4>());
    default:
      break;
  }
  throw std::invalid_argument(std::to_string(num_cars) + " cars: a game has 2 to " +
                              std::to_string(kMaxPlayers));
}

// The solvers for N = 3 and 4 cars are compiled once, in car_problem*.cc (N = 2: common/merge.h).
#define MPOG_CAR_PROBLEM_EXTERN(n)                                              \
  extern template class CarGame<n>;                                             \
  extern template class OrderInitializer<n>;                                    \
  extern template class CarProblem<n>;                                          \
  extern template class IlqrSolver<CarDims<n>>;                                 \
  extern template class MaxEntLqGame<CarDims<n>>;                               \
  extern template class MultiModeSolver<CarDims<n>>;                            \
  extern template EgoPolicy<CarDims<n>> qmdp_policy<CarDims<n>>(                \
      const LqGameSolution<CarDims<n>>* const*, const double*, const int*, int, \
      const CarDims<n>::State&, int, double);
extern template class OrderInitializer<2>;
extern template class CarProblem<2>;
MPOG_CAR_PROBLEM_EXTERN(3)
MPOG_CAR_PROBLEM_EXTERN(4)
#undef MPOG_CAR_PROBLEM_EXTERN

}  // namespace mpog
