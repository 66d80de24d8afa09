// Explicit instantiations declared extern in planner.h: the planners of games of 3 and 4 cars.
#include "common/car_problem.h"
#include "common/planner_impl.h"

namespace mpog {

template class CarPlanner<3>;
template class CarPlanner<4>;

}  // namespace mpog
