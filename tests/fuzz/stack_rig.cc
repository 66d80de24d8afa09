#include "tests/fuzz/stack_rig.h"

#include "common/clock.h"
#include "nodes/messages.h"
#include "nodes/setup.h"
#include "tests/fuzz/fuzz_target.h"

namespace mpog::fuzz {

namespace {

struct Shared {
  CarsSetup setup = load_cars_setup("merge2");
  CarProblem<StackRig::N> problem{setup.params};
  ThreadPool pool{1};
};

Shared& shared() {
  static Shared s;
  return s;
}

}  // namespace

StackRig::StackRig() {
  quiet_logging();
  Shared& s = shared();
  farm_ = std::make_unique<nodes::FarmNode<N>>(&s.problem, nodes::farm_params(s.setup, 0), &s.pool);
  planner_ = std::make_unique<nodes::PlannerNode<N>>(&s.problem, nodes::planner_params(s.setup, 0));
}

const CarProblem<StackRig::N>& StackRig::problem() const {
  return shared().problem;
}

void StackRig::feed_start_states(int64_t t_ns) {
  const auto x = problem().start(2.0);
  nodes::VehicleState vs;
  for (int i = 0; i < N; ++i) {
    nodes::to_vehicle_state(x.template segment<car::kStateDim>(CarDims<N>::state_offset(i)), i,
                            t_ns, static_cast<uint32_t>(t_ns / 1'000'000), &vs);
    farm_->on_state(vs, t_ns);
    planner_->on_state(vs, t_ns);
  }
}

bool StackRig::solve(int64_t t_ns) {
  ManualClock clock;
  clock.set_ns(t_ns);
  // The farm spreads its first solves over ticks (FarmParams::spread_first_solves): it ticks on
  // at t_ns until they end, as the service's loop would at the same state.
  for (int k = 0; k < 100; ++k) {
    const bool published = farm_->tick(t_ns, clock);
    if (!farm_->first_solves_pending()) return published;
  }
  return false;
}

}  // namespace mpog::fuzz
