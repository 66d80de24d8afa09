// The merge study's speed targets (issue 3, section 5).
//   build/bin/mpog-sim-bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
// reports medians; the machine is shared, so read the CPU time and the ratios within one run.
//   BM_BeliefQmdpStep  one belief update over both modes (MaxEnt policy likelihoods of the other
//                      car's controls, eq. 15) plus the QMDP control: target <= 20 us.
//   BM_Merge10s        one closed-loop 10 s merge (both cars, NE at 10 Hz, policy at 50 Hz, the
//                      plant at 200 Hz) on one core; the counter realtime_factor is 10 s over the
//                      CPU time of one merge: target >= 10.
#include <benchmark/benchmark.h>

#include <ctime>

#include "common/belief.h"
#include "common/merge.h"
#include "common/qmdp.h"
#include "sim/merge_sim.h"

namespace mpog {
namespace {

constexpr double kStartDistance_m = 3.0;
constexpr double kStartSpeed_mps = 2.0;

void BM_BeliefQmdpStep(benchmark::State& state) {
  MergeProblem problem{MergeParams()};
  const MergeState x0 = problem.symmetric_start(kStartDistance_m, kStartSpeed_mps);
  ThreadPool pool(1);
  MultiModeSolver<MergeDims> solver(&problem.game(), &problem.initializer(), ModeOptions(), &pool);
  solver.solve(x0, 0);
  const LqGameSolution<MergeDims>* modes[2] = {&solver.mode(0).lq, &solver.mode(1).lq};
  const Trajectory<MergeDims>& truth = modes[kOtherFirst]->nominal;
  const int T = problem.game().horizon();
  ModeBelief<2> belief;
  belief.reset_uniform(2);
  const int oc = MergeDims::control_offset(kOther);
  int tau = 0;
  double ok = 0;
  for (auto _ : state) {
    const CarControl u_other = truth.u[tau].segment<car::kControlDim>(oc);
    double ll[2];
    for (int z = 0; z < 2; ++z) {
      ll[z] = policy_log_likelihood(*modes[z], kOther, tau, truth.x[tau], u_other);
    }
    belief.update(ll);
    const double w[2] = {belief.probability(0), belief.probability(1)};
    const int taus[2] = {tau, tau};
    const EgoPolicy<MergeDims> p =
        qmdp_policy<MergeDims>(modes, w, taus, 2, truth.x[tau], kEgo, modes[0]->beta);
    benchmark::DoNotOptimize(p.mean);
    ok += p.ok ? 1 : 0;
    if (++tau == T) {
      tau = 0;
      belief.reset_uniform(2);
    }
  }
  state.counters["ok_fraction"] = ok / static_cast<double>(state.iterations());
}
BENCHMARK(BM_BeliefQmdpStep)->Unit(benchmark::kMicrosecond);

double cpu_seconds() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// Arg: 0 mpogames-mpogames, 1 ml-mpogames, 2 mpogames-yield, 3 yield-noyield.
void BM_Merge10s(benchmark::State& state) {
  const Strategy pairs[4][2] = {{Strategy::kMpogames, Strategy::kMpogames},
                                {Strategy::kMl, Strategy::kMpogames},
                                {Strategy::kMpogames, Strategy::kYield},
                                {Strategy::kYield, Strategy::kNoYield}};
  SimOptions o;
  o.strategy[0] = pairs[state.range(0)][0];
  o.strategy[1] = pairs[state.range(0)][1];
  o.duration_s = 10.0;
  o.record = false;
  o.seed = 1;
  double cpu_s = 0.0;
  int64_t iterations = 0;
  bool success = true;
  for (auto _ : state) {
    const double c0 = cpu_seconds();
    const SimResult r = run_merge(o);
    cpu_s += cpu_seconds() - c0;
    benchmark::DoNotOptimize(r.min_dist_m);
    iterations = r.ne_iterations;
    success = success && r.success;
  }
  state.SetLabel(std::string(to_string(o.strategy[0])) + "-" + to_string(o.strategy[1]));
  state.counters["realtime_factor"] =
      o.duration_s * static_cast<double>(state.iterations()) / cpu_s;
  state.counters["ne_iterations"] = static_cast<double>(iterations);
  state.counters["success"] = success ? 1 : 0;
}
BENCHMARK(BM_Merge10s)->DenseRange(0, 3)->Unit(benchmark::kMillisecond)->Iterations(3);

}  // namespace
}  // namespace mpog
