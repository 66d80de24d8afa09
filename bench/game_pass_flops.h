// The MaxEnt game pass's flop count (bench/flops.h) for a solution it produced: the nonzero
// control-Hessian blocks it multiplied, counted from the solution's cost expansions, and whether
// every step took the structured branch (the only one bench/flops.h counts).
#pragma once

#include <benchmark/benchmark.h>

#include <cstdint>

#include "bench/flops.h"
#include "common/block_ops.h"
#include "common/lq_game.h"

namespace mpog {

template <class D>
struct GamePassFlops {
  int64_t pass = 0;       // the pass's products (flops::lq_game_structured_step over t)
  int64_t jacobians = 0;  // the RK4 Jacobians of its linearisation (flops::rk4_jacobian_step)
  bool structured = true;
};

template <class D>
GamePassFlops<D> game_pass_flops(const LqGameSolution<D>& s, bool deterministic = false) {
  const flops::Dims d{D::N, D::NXA, D::NUA, s.horizon};
  GamePassFlops<D> f;
  for (int t = 0; t < s.horizon; ++t) {
    f.structured = f.structured && blockdiag::is_decoupled<D>(s.lin[t].A, s.lin[t].B);
    int64_t r_blocks = 0;
    for (int i = 0; i < D::N; ++i) {
      const auto& R = s.cost[i][t].R;
      for (int j = 0; j < D::N; ++j) {
        for (int k = 0; k < D::N; ++k) {
          const bool zero =
              R.template block<D::NUA, D::NUA>(D::control_offset(j), D::control_offset(k))
                  .isZero(0.0);
          if (j == k && !zero) ++r_blocks;
          if (j != k && !zero) f.structured = false;
        }
      }
    }
    f.pass += flops::lq_game_structured_step(d, r_blocks, deterministic);
  }
  f.jacobians = flops::rollout_jacobians(d);
  return f;
}

// Counters GFLOPs (the pass's products per CPU second, 1e9) and GFLOPs_jac (with the
// linearisation's Jacobian products), and flops (per pass); an error when a step took the dense
// branch.
template <class D>
void report_game_pass_flops(benchmark::State& state, const LqGameSolution<D>& s,
                            bool linearises = true) {
  const GamePassFlops<D> f = game_pass_flops(s);
  if (!f.structured)
    state.SkipWithError("a step took the dense pass: bench/flops.h counts only the structured one");
  const double it = static_cast<double>(state.iterations());
  state.counters["GFLOPs"] =
      benchmark::Counter(1e-9 * static_cast<double>(f.pass) * it, benchmark::Counter::kIsRate);
  if (linearises) {
    state.counters["GFLOPs_jac"] = benchmark::Counter(
        1e-9 * static_cast<double>(f.pass + f.jacobians) * it, benchmark::Counter::kIsRate);
  }
  state.counters["flops"] = static_cast<double>(f.pass);
}

}  // namespace mpog
