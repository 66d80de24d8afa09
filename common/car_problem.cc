// Explicit instantiations declared extern in car_problem.h: the problems for 2 and 3 cars and the
// solvers for 3 (4 cars: car_problem4.cc, so that the two compile in parallel).
#include "common/car_problem_impl.h"

namespace mpog {

template class OrderInitializer<2>;
template class CarProblem<2>;

template class CarGame<3>;
template class OrderInitializer<3>;
template class CarProblem<3>;
template class IlqrSolver<CarDims<3>>;
template class MaxEntLqGame<CarDims<3>>;
template class MultiModeSolver<CarDims<3>>;
template EgoPolicy<CarDims<3>> qmdp_policy<CarDims<3>>(const LqGameSolution<CarDims<3>>* const*,
                                                       const double*, const int*, int,
                                                       const CarDims<3>::State&, int, double);

}  // namespace mpog
