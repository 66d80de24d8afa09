// The game core's benchmarks (issue: one mode of the two-car merge, T = 60).
//   build/bin/mpog-bench --benchmark_repetitions=10 --benchmark_report_aggregates_only=true
// reports medians. Every case solves the same problem from the same symmetric start.
#include <benchmark/benchmark.h>

#include "bench/game_pass_flops.h"
#include "common/merge.h"
#include "common/merge_nlopt.h"
#include "common/planner.h"

namespace mpog {
namespace {

constexpr double kStartDistance_m = 3.0;
constexpr double kStartSpeed_mps = 2.0;

struct Fixture {
  MergeProblem problem{MergeParams()};
  MergeState x0 = problem.symmetric_start(kStartDistance_m, kStartSpeed_mps);
  AlignedVector<MergeControl> cold = AlignedVector<MergeControl>(problem.game().horizon());
  IlqrSolver<MergeDims> ilqr{&problem.game().potential(), IlqrOptions()};

  explicit Fixture(int mode) { problem.initializer().initialize(mode, x0, &cold); }
  SolveReport solve_cold() {
    ilqr.set_initial_controls(cold);
    return ilqr.solve(x0);
  }
};

// GFLOPs_bwd: the backward passes' products alone (bench/flops.h, every control free) per CPU
// second of the whole solve (rollouts, line search and cost expansions not counted).
void report(benchmark::State& state, const SolveReport& r, int horizon) {
  state.counters["iterations"] = r.iterations;
  state.counters["converged"] = r.status == SolveStatus::kConverged ? 1 : 0;
  const flops::Dims d{MergeDims::N, MergeDims::NXA, MergeDims::NUA, horizon};
  state.counters["GFLOPs_bwd"] = benchmark::Counter(
      1e-9 * static_cast<double>(r.backward_passes * flops::ilqr_backward_pass(d)) *
          static_cast<double>(state.iterations()),
      benchmark::Counter::kIsRate);
}

// iLQR from the mode's heuristic initialisation.
void BM_ColdSolve(benchmark::State& state) {
  Fixture f(static_cast<int>(state.range(0)));
  SolveReport r;
  for (auto _ : state) {
    r = f.solve_cold();
    benchmark::DoNotOptimize(r.cost);
  }
  report(state, r, f.problem.game().horizon());
}
BENCHMARK(BM_ColdSolve)->Arg(kEgoFirst)->Arg(kOtherFirst)->Unit(benchmark::kMillisecond);

// The receding-horizon case: one planner step after a converged solve, from the predicted next
// state, warm-started from the previous solution shifted one step.
void BM_WarmResolve(benchmark::State& state) {
  Fixture f(static_cast<int>(state.range(0)));
  f.solve_cold();
  const MergeState x1 = f.ilqr.solution().x[1];
  SolveReport r;
  for (auto _ : state) {
    state.PauseTiming();
    f.solve_cold();
    state.ResumeTiming();
    f.ilqr.warm_start_from_solution(1);
    r = f.ilqr.solve(x1);
    benchmark::DoNotOptimize(r.cost);
  }
  report(state, r, f.problem.game().horizon());
}
BENCHMARK(BM_WarmResolve)->Arg(kEgoFirst)->Arg(kOtherFirst)->Unit(benchmark::kMicrosecond);

// The MaxEnt LQ feedback game backward pass alone around the converged nominal, with its
// quadratisation, and either with its own linearisation or (reuse_jacobians) as MultiModeSolver,
// the NE farm, runs it: with the iLQR's dynamics Jacobians along its solution
// (IlqrSolver::solution_linearization); the cost expansions are the pass's own either way (each
// player's, not the potential's). GFLOPs: the pass's products (bench/flops.h, docs/core.md
// "Roofline") per CPU second.
void game_pass(benchmark::State& state, bool reuse_jacobians) {
  Fixture f(kEgoFirst);
  f.solve_cold();
  MaxEntLqGame<MergeDims> lq(&f.problem.game(), 1.0);
  LqGameSolution<MergeDims> out(f.problem.game().horizon());
  const auto* lin = reuse_jacobians ? f.ilqr.solution_linearization() : nullptr;
  if (reuse_jacobians && lin == nullptr) {
    state.SkipWithError("the iLQR's linearisation is not along its solution");
    return;
  }
  for (auto _ : state) {
    const LqStatus s = lq.solve(f.ilqr.solution(), &out, false, lin);
    benchmark::DoNotOptimize(s);
    benchmark::DoNotOptimize(out.c[0][0]);
  }
  report_game_pass_flops(state, out, /*linearises=*/!reuse_jacobians);
}
void BM_BackwardPass(benchmark::State& state) {
  game_pass(state, false);
}
BENCHMARK(BM_BackwardPass)->Unit(benchmark::kMicrosecond);
void BM_BackwardPassReusingJacobians(benchmark::State& state) {
  game_pass(state, true);
}
BENCHMARK(BM_BackwardPassReusingJacobians)->Unit(benchmark::kMicrosecond);

// Z modes (cold iLQR + LQ pass each) on a pool of `threads`: range(0) = Z, range(1) = threads.
// Z = 2 on two threads against Z = 1 on one thread is the parallel-efficiency figure.
void BM_Modes(benchmark::State& state) {
  MergeProblem problem{MergeParams()};
  const MergeState x0 = problem.symmetric_start(kStartDistance_m, kStartSpeed_mps);
  ThreadPool pool(static_cast<int>(state.range(1)));
  ModeOptions options;
  options.num_modes = static_cast<int>(state.range(0));
  MultiModeSolver<MergeDims> modes(&problem.game(), &problem.initializer(), options, &pool);
  for (auto _ : state) {
    modes.reset();
    modes.solve(x0, 0);
    benchmark::DoNotOptimize(modes.mode(0).lq.c[0][0]);
  }
  state.counters["valid"] = modes.mode(modes.num_modes() - 1).valid ? 1 : 0;
}
BENCHMARK(BM_Modes)->Args({1, 1})->Args({2, 1})->Args({2, 2})->UseRealTime()->Unit(
    benchmark::kMillisecond);

// The NLopt backend on the same potential OCP and initialisation as BM_ColdSolve.
void BM_NloptSolve(benchmark::State& state) {
  Fixture f(static_cast<int>(state.range(0)));
  NloptOcpSolver<MergeDims> nlopt(&f.problem.game().potential(), NloptOptions());
  NloptReport r;
  for (auto _ : state) {
    r = nlopt.solve(f.x0, f.cold);
    benchmark::DoNotOptimize(r.cost);
  }
  state.counters["evaluations"] = r.evaluations;
  state.counters["ok"] = r.ok ? 1 : 0;
}
BENCHMARK(BM_NloptSolve)->Arg(kEgoFirst)->Unit(benchmark::kMillisecond);

// One policy tick of the planner: re-project the observation, estimate the other car's controls,
// update the belief over both modes, and the QMDP control (issue 3's 20 us target).
void BM_PolicyStep(benchmark::State& state) {
  MergeProblem problem{MergeParams()};
  const MergeState x0 = problem.symmetric_start(kStartDistance_m, kStartSpeed_mps);
  ThreadPool pool(1);
  MultiModeSolver<MergeDims> modes(&problem.game(), &problem.initializer(), ModeOptions(), &pool);
  modes.solve(x0, 0);
  ModeSet set;
  set.num_modes = 2;
  for (int z = 0; z < 2; ++z) {
    set.modes[z] = &modes.mode(z).lq;
    set.valid[z] = modes.mode(z).valid;
  }
  MergePlanner planner(&problem.game(), PlannerParams{});
  planner.set_modes(set);
  const Trajectory<MergeDims>& truth = modes.mode(kOtherFirst).lq.nominal;
  constexpr int64_t kTick_ns = 20'000'000;
  int64_t t = 0;
  int k = 0;
  for (auto _ : state) {
    planner.observe(t, truth.x[k / 3]);  // 50 Hz ticks along the 20 Hz nominal
    const PlannerStep step = planner.act(t);
    benchmark::DoNotOptimize(step.control);
    t += kTick_ns;
    if (++k == 150) {  // stay inside the horizon
      k = 0;
      t = 0;
      state.PauseTiming();
      planner = MergePlanner(&problem.game(), PlannerParams{});
      planner.set_modes(set);
      state.ResumeTiming();
    }
  }
}
BENCHMARK(BM_PolicyStep)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace mpog
