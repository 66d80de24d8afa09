// Car 0's NE farm and planner of the merge2 scenario (a game of two cars), with the parameters
// mpog-ne-farm and mpog-planner build them from (nodes/setup.h: farm_params, planner_params), on
// one problem built once per process; each rig is a fresh pair of nodes (runs are independent).
#pragma once

#include <cstdint>
#include <memory>

#include "common/car_problem.h"
#include "common/car_setup.h"
#include "common/thread_pool.h"
#include "nodes/farm_node.h"
#include "nodes/planner_node.h"

namespace mpog::fuzz {

class StackRig {
 public:
  static constexpr int N = 2;
  static constexpr int64_t kStartNs = 10'000'000'000;

  StackRig();

  nodes::FarmNode<N>& farm() { return *farm_; }
  nodes::PlannerNode<N>& planner() { return *planner_; }
  const CarProblem<N>& problem() const;

  // Both cars' states of the problem's start (2 m/s), stamped t_ns, to the farm and the planner.
  void feed_start_states(int64_t t_ns);
  // The farm's solves at t_ns until its first solves have ended (true when it has modes to
  // publish: farm().modes()).
  bool solve(int64_t t_ns);

 private:
  std::unique_ptr<nodes::FarmNode<N>> farm_;
  std::unique_ptr<nodes::PlannerNode<N>> planner_;
};

}  // namespace mpog::fuzz
