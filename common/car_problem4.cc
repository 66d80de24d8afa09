// Explicit instantiations declared extern in car_problem.h: the game of 4 cars and its solvers.
#include "common/car_problem_impl.h"

namespace mpog {

template class CarGame<4>;
template class OrderInitializer<4>;
template class CarProblem<4>;
template class IlqrSolver<CarDims<4>>;
template class MaxEntLqGame<CarDims<4>>;
template class MultiModeSolver<CarDims<4>>;
template EgoPolicy<CarDims<4>> qmdp_policy<CarDims<4>>(const LqGameSolution<CarDims<4>>* const*,
                                                       const double*, const int*, int,
                                                       const CarDims<4>::State&, int, double);

}  // namespace mpog
