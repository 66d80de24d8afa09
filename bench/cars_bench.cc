// Games of N cars (issue 12): one warm NE tick, every mode of the scenario's table solved warm on
// the thread pool (iLQR and the MaxEnt game pass each, the relabelling and the admissibility
// checks), for N = 2, 3, 4 and horizons T = 30, 60, 120.
//   build/bin/mpog-cars-bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
// reports medians. Each iteration first solves every mode cold from the scenario's start (not
// timed), then times the farm's next tick: the state 2 steps (0.1 s, one 10 Hz farm period)
// along mode 0's prediction, every mode warm-started from its solution shifted 2 steps.
// Arguments: /T/threads/feedback (1: the problem's options, warm starts closed around the shifted
// solution; 0: open loop, the shifted controls as they are). BM_GamePass*: the MaxEnt game pass
// alone, /T, with GFLOPs (its products per CPU second, bench/flops.h). Counters: Z (modes in the
// table), valid (valid after the warm tick), it_max (the most iLQR iterations of any mode in the
// warm tick), recovered / recovering (modes re-solved cold in it / whose re-solve goes on at the
// next tick). BM_WarmTick*Uncapped: the same tick with no per-solve iteration limit
// (ModeOptions::iterations_per_solve = 0), the baseline of the cap. BM_WarmTick*Budget40: the tick
// with the deployed farms' budget of 40 iterations over all modes (ModeOptions::
// iterations_per_tick; counter it_tick, MultiModeSolver::last_iterations(), what it bounds, in
// every warm tick's counters; retry_pending: retries left waiting). BM_ColdTick*/threads: the
// first tick, every mode cold (*NoMemory: without IlqrOptions::regularization_memory).
#include <benchmark/benchmark.h>

#include <memory>
#include <string>

#include "bench/game_pass_flops.h"
#include "common/car_problem.h"
#include "common/car_setup.h"
#include "common/merge_scenario.h"
#include "common/thread_pool.h"

namespace mpog {
namespace {

constexpr int kShift = 2;  // planner steps per farm tick (dt 0.05 s, 10 Hz)

template <int N>
void BM_WarmTick(benchmark::State& state, const std::string& scenario, bool capped = true,
                 int tick_budget = 0) {
  CarsSetup setup = load_cars_setup(scenario);
  setup.params.game.horizon = static_cast<int>(state.range(0));
  const CarProblem<N> problem(setup.params);
  ThreadPool pool(static_cast<int>(state.range(1)));
  ModeOptions options = problem.mode_options(1.0);
  // feedback_warm_start = false: the open-loop warm start, for the comparison (range(2) = 0).
  options.ilqr.feedback_warm_start = state.range(2) != 0;
  // The *Uncapped baselines: every solve may take up to ilqr.max_iterations at once.
  if (!capped) options.iterations_per_solve = 0;
  options.iterations_per_tick = tick_budget;
  const typename CarDims<N>::State x0 = problem.start(2.0);
  // Every iteration on a fresh solver, so that nothing (a retry's cooldown) carries over.
  auto fresh = [&] {
    auto s = std::make_unique<MultiModeSolver<CarDims<N>>>(&problem.game(), &problem.initializer(),
                                                           options, &pool);
    s->solve(x0, 0);
    return s;
  };
  std::unique_ptr<MultiModeSolver<CarDims<N>>> solver = fresh();
  const typename CarDims<N>::State x1 = solver->mode(0).lq.nominal.x[kShift];
  int valid = 0, it_max = 0;
  for (auto _ : state) {
    state.PauseTiming();
    solver = fresh();
    state.ResumeTiming();
    solver->solve(x1, kShift);
    benchmark::DoNotOptimize(solver->mode(0).lq.c[0][0]);
  }
  int it_sum = 0, recovered = 0, recovering = 0, pending = 0;
  for (int z = 0; z < solver->num_modes(); ++z) {
    pending += solver->mode(z).retry_pending ? 1 : 0;
    valid += solver->mode(z).valid ? 1 : 0;
    it_max = std::max(it_max, solver->mode(z).report.iterations);
    it_sum += solver->mode(z).report.iterations;
    recovered += solver->mode(z).recovered ? 1 : 0;
    recovering += solver->mode(z).recovering ? 1 : 0;
  }
  state.counters["it_sum"] = it_sum;
  state.counters["it_tick"] = solver->last_iterations();
  state.counters["retry_pending"] = pending;
  state.counters["recovered"] = recovered;
  state.counters["recovering"] = recovering;
  state.counters["N"] = N;
  state.counters["Z"] = solver->num_modes();
  state.counters["valid"] = valid;
  state.counters["it_max"] = it_max;
}

// The same tick on the two-car merge as the stack solves it today (common/merge.h, MergeProblem
// with its own initialisation): the baseline of BM_WarmTickMerge2.
void BM_WarmTickMergeProblem(benchmark::State& state) {
  MergeSetup setup = load_merge_setup("merge2");
  setup.params.game.horizon = static_cast<int>(state.range(0));
  const MergeProblem problem(setup.params);
  ThreadPool pool(static_cast<int>(state.range(1)));
  ModeOptions options;  // the stack's
  options.ilqr.feedback_warm_start = state.range(2) != 0;
  const std::vector<CarStart> starts = merge_starts(setup, 0);
  MergeState x0;
  for (int i = 0; i < 2; ++i) {
    x0.segment<car::kStateDim>(MergeDims::state_offset(i)) = car_state_on_lane(
        problem.scenario().lanes[i], starts[i].s_m, starts[i].n_m, starts[i].speed_mps);
  }
  auto fresh = [&] {
    auto s = std::make_unique<MultiModeSolver<MergeDims>>(&problem.game(), &problem.initializer(),
                                                          options, &pool);
    s->solve(x0, 0);
    return s;
  };
  std::unique_ptr<MultiModeSolver<MergeDims>> solver = fresh();
  const MergeState x1 = solver->mode(0).lq.nominal.x[kShift];
  for (auto _ : state) {
    state.PauseTiming();
    solver = fresh();
    state.ResumeTiming();
    solver->solve(x1, kShift);
    benchmark::DoNotOptimize(solver->mode(0).lq.c[0][0]);
  }
  int it_max = 0;
  for (int z = 0; z < 2; ++z) it_max = std::max(it_max, solver->mode(z).report.iterations);
  state.counters["it_max"] = it_max;
  state.counters["recovered"] = solver->mode(1).recovered ? 1 : 0;
}

// The MaxEnt game pass alone (every player's policy and value, MaxEntLqGame::solve) around mode
// 0's converged nominal: its cost per step grows with the joint state's size, NX = 8 N, as NX^3.
template <int N>
void BM_GamePass(benchmark::State& state, const std::string& scenario) {
  CarsSetup setup = load_cars_setup(scenario);
  setup.params.game.horizon = static_cast<int>(state.range(0));
  const CarProblem<N> problem(setup.params);
  ThreadPool pool(1);
  ModeOptions options;
  options.num_modes = problem.num_modes();
  MultiModeSolver<CarDims<N>> solver(&problem.game(), &problem.initializer(), options, &pool);
  solver.solve(problem.start(2.0), 0);
  const MaxEntLqGame<CarDims<N>> lq(&problem.game(), 1.0);
  LqGameSolution<CarDims<N>> out(problem.game().horizon());
  for (auto _ : state) {
    benchmark::DoNotOptimize(lq.solve(solver.mode(0).lq.nominal, &out));
    benchmark::DoNotOptimize(out.c[0][0]);
  }
  state.counters["N"] = N;
  report_game_pass_flops(state, out);  // bench/flops.h, docs/core.md "Roofline"
}
void BM_GamePassMerge2(benchmark::State& s) {
  BM_GamePass<2>(s, "merge2");
}
void BM_GamePassMerge3(benchmark::State& s) {
  BM_GamePass<3>(s, "merge3");
}
void BM_GamePassMerge4(benchmark::State& s) {
  BM_GamePass<4>(s, "merge4");
}
BENCHMARK(BM_GamePassMerge2)->Arg(30)->Arg(60)->Arg(120)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_GamePassMerge3)->Arg(30)->Arg(60)->Arg(120)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_GamePassMerge4)->Arg(30)->Arg(60)->Arg(120)->Unit(benchmark::kMicrosecond);

void Args(benchmark::internal::Benchmark* b) {
  for (const int T : {30, 60, 120}) b->Args({T, 2, 1});
  b->Args({60, 1, 1});
  b->Args({60, 2, 0});
  b->UseRealTime()->Unit(benchmark::kMillisecond)->MinTime(0.5);
}

void BM_WarmTickMerge2(benchmark::State& s) {
  BM_WarmTick<2>(s, "merge2");
}
void BM_WarmTickMerge3(benchmark::State& s) {
  BM_WarmTick<3>(s, "merge3");
}
void BM_WarmTickIntersection3(benchmark::State& s) {
  BM_WarmTick<3>(s, "intersection3");
}
void BM_WarmTickMerge4(benchmark::State& s) {
  BM_WarmTick<4>(s, "merge4");
}
BENCHMARK(BM_WarmTickMergeProblem)->Apply(Args);
BENCHMARK(BM_WarmTickMerge2)->Apply(Args);
BENCHMARK(BM_WarmTickMerge3)->Apply(Args);
BENCHMARK(BM_WarmTickIntersection3)->Apply(Args);
BENCHMARK(BM_WarmTickMerge4)->Apply(Args);
// The farm tick without ModeOptions::iterations_per_solve (the problems' options before it).
void UncappedArgs(benchmark::internal::Benchmark* b) {
  b->Args({60, 2, 1})->Args({60, 1, 1})->UseRealTime()->Unit(benchmark::kMillisecond)->MinTime(0.5);
}
void BM_WarmTickMerge3Uncapped(benchmark::State& s) {
  BM_WarmTick<3>(s, "merge3", false);
}
void BM_WarmTickIntersection3Uncapped(benchmark::State& s) {
  BM_WarmTick<3>(s, "intersection3", false);
}
void BM_WarmTickMerge4Uncapped(benchmark::State& s) {
  BM_WarmTick<4>(s, "merge4", false);
}
void BM_WarmTickMerge3Budget40(benchmark::State& s) {
  BM_WarmTick<3>(s, "merge3", true, 40);
}
void BM_WarmTickIntersection3Budget40(benchmark::State& s) {
  BM_WarmTick<3>(s, "intersection3", true, 40);
}
void BM_WarmTickMerge4Budget40(benchmark::State& s) {
  BM_WarmTick<4>(s, "merge4", true, 40);
}
// The farm's first tick: every mode cold from the scenario's start, /threads; *NoMemory without
// IlqrOptions::regularization_memory (the problems' options before it).
template <int N>
void BM_ColdTick(benchmark::State& state, const std::string& scenario, bool memory) {
  const CarsSetup setup = load_cars_setup(scenario);
  const CarProblem<N> problem(setup.params);
  ThreadPool pool(static_cast<int>(state.range(0)));
  ModeOptions options = problem.mode_options(1.0);
  options.ilqr.regularization_memory = memory;
  const typename CarDims<N>::State x0 = problem.start(2.0);
  int it_sum = 0, passes = 0;
  for (auto _ : state) {
    state.PauseTiming();
    auto solver = std::make_unique<MultiModeSolver<CarDims<N>>>(
        &problem.game(), &problem.initializer(), options, &pool);
    state.ResumeTiming();
    solver->solve(x0, 0);
    state.PauseTiming();
    it_sum = passes = 0;
    for (int z = 0; z < solver->num_modes(); ++z) {
      it_sum += solver->mode(z).report.iterations;
      passes += solver->mode(z).report.backward_passes;
    }
    solver.reset();
    state.ResumeTiming();
  }
  state.counters["it_sum"] = it_sum;
  state.counters["backward_passes"] = passes;
}
void ColdArgs(benchmark::internal::Benchmark* b) {
  b->Arg(2)->Arg(1)->UseRealTime()->Unit(benchmark::kMillisecond)->MinTime(0.5);
}
void BM_ColdTickMerge3(benchmark::State& s) {
  BM_ColdTick<3>(s, "merge3", true);
}
void BM_ColdTickMerge3NoMemory(benchmark::State& s) {
  BM_ColdTick<3>(s, "merge3", false);
}
void BM_ColdTickIntersection3(benchmark::State& s) {
  BM_ColdTick<3>(s, "intersection3", true);
}
void BM_ColdTickIntersection3NoMemory(benchmark::State& s) {
  BM_ColdTick<3>(s, "intersection3", false);
}
BENCHMARK(BM_ColdTickMerge3)->Apply(ColdArgs);
BENCHMARK(BM_ColdTickMerge3NoMemory)->Apply(ColdArgs);
BENCHMARK(BM_ColdTickIntersection3)->Apply(ColdArgs);
BENCHMARK(BM_ColdTickIntersection3NoMemory)->Apply(ColdArgs);
BENCHMARK(BM_WarmTickMerge3Uncapped)->Apply(UncappedArgs);
BENCHMARK(BM_WarmTickIntersection3Uncapped)->Apply(UncappedArgs);
BENCHMARK(BM_WarmTickMerge4Uncapped)->Apply(UncappedArgs);
BENCHMARK(BM_WarmTickMerge3Budget40)->Apply(UncappedArgs);
BENCHMARK(BM_WarmTickIntersection3Budget40)->Apply(UncappedArgs);
BENCHMARK(BM_WarmTickMerge4Budget40)->Apply(UncappedArgs);

}  // namespace
}  // namespace mpog
