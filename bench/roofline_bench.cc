// The roofline's kernels (issue 17, section 3): this machine's attainable double-precision rate
// on the fixed-size shapes the solvers multiply, written as the solvers write them (Eigen
// fixed-size types, `.noalias() = a.lazyProduct(b)` / `+=`), and the core's FMA peak.
//   taskset -c 1 build/bin/mpog-bench --benchmark_filter=Kernel --benchmark_repetitions=3
//     --benchmark_report_aggregates_only=true
// Every iteration works through kBatch independent operand sets (a horizon's worth, resident in
// L1/L2), writing every result to memory, so the compiler can neither hoist nor drop the work.
// Counter GFLOPs: flops per iteration (2 m k n per product, see bench/flops.h) per CPU second,
// in units of 1e9.
#include <benchmark/benchmark.h>
#include <immintrin.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <cstdint>
#include <random>

#include "bench/flops.h"
#include "common/game.h"

namespace mpog {
namespace {

constexpr int kBatch = 60;  // like a horizon: T = 60

void report_gflops(benchmark::State& state, int64_t flops_per_iteration) {
  state.counters["GFLOPs"] = benchmark::Counter(
      1e-9 * static_cast<double>(flops_per_iteration) * static_cast<double>(state.iterations()),
      benchmark::Counter::kIsRate);
}

template <class M>
AlignedVector<M> random_batch(unsigned seed) {
  std::mt19937 gen(seed);
  std::uniform_real_distribution<double> dist(-1.0, 1.0);
  AlignedVector<M> v(kBatch);
  for (M& m : v) m = M::NullaryExpr([&] { return dist(gen); });
  return v;
}

// C = A * B, (Mr x K) * (K x Nc), as `c.noalias() = a.lazyProduct(b)`; kAccumulate: `+=` (a
// rank-K update of C when K is small).
template <int Mr, int K, int Nc, bool kAccumulate>
void BM_Kernel_Product(benchmark::State& state) {
  using MA = Eigen::Matrix<double, Mr, K>;
  using MB = Eigen::Matrix<double, K, Nc>;
  using MC = Eigen::Matrix<double, Mr, Nc>;
  const AlignedVector<MA> a = random_batch<MA>(1);
  const AlignedVector<MB> b = random_batch<MB>(2);
  AlignedVector<MC> c = random_batch<MC>(3);
  for (auto _ : state) {
    for (int t = 0; t < kBatch; ++t) {
      if constexpr (kAccumulate) {
        c[t].noalias() += a[t].lazyProduct(b[t]);
      } else {
        c[t].noalias() = a[t].lazyProduct(b[t]);
      }
    }
    benchmark::DoNotOptimize(c.data());
    benchmark::ClobberMemory();
  }
  report_gflops(state, kBatch * flops::product(Mr, K, Nc));
}
// The shapes and the solvers' own (NXA = 8, NUA = 2; N = 2, 3, 4: NX = 16, 24, 32 and
// NU = 4, 6, 8). The game pass's product classes (bench/roofline.py) name these kernels.
BENCHMARK_TEMPLATE(BM_Kernel_Product, 8, 8, 8, false);     // A^II'(Z F)_IJ, Qxx blocks
BENCHMARK_TEMPLATE(BM_Kernel_Product, 16, 8, 8, false);    // Z A, Vxx A by blocks
BENCHMARK_TEMPLATE(BM_Kernel_Product, 24, 8, 8, false);    // N = 3
BENCHMARK_TEMPLATE(BM_Kernel_Product, 32, 8, 8, false);    // N = 4
BENCHMARK_TEMPLATE(BM_Kernel_Product, 16, 8, 2, false);    // Z B, Vxx B by blocks
BENCHMARK_TEMPLATE(BM_Kernel_Product, 24, 8, 2, false);    // N = 3
BENCHMARK_TEMPLATE(BM_Kernel_Product, 32, 8, 2, false);    // N = 4
BENCHMARK_TEMPLATE(BM_Kernel_Product, 2, 8, 8, false);     // B^ii' Z^i A^jj, B^jj' Z^i_jj
BENCHMARK_TEMPLATE(BM_Kernel_Product, 2, 8, 16, false);    // B^ii' Z, B'(Z F) by blocks
BENCHMARK_TEMPLATE(BM_Kernel_Product, 2, 8, 24, false);    // N = 3
BENCHMARK_TEMPLATE(BM_Kernel_Product, 2, 8, 32, false);    // N = 4
BENCHMARK_TEMPLATE(BM_Kernel_Product, 16, 16, 1, false);   // Z d
BENCHMARK_TEMPLATE(BM_Kernel_Product, 24, 24, 1, false);   // N = 3
BENCHMARK_TEMPLATE(BM_Kernel_Product, 32, 32, 1, false);   // N = 4
BENCHMARK_TEMPLATE(BM_Kernel_Product, 16, 16, 16, false);  // the dense pass's Z F, F'(Z F)
BENCHMARK_TEMPLATE(BM_Kernel_Product, 16, 16, 4, false);   // dense Z B
BENCHMARK_TEMPLATE(BM_Kernel_Product, 4, 16, 16, false);   // dense B'(Z A)
BENCHMARK_TEMPLATE(BM_Kernel_Product, 24, 24, 8, false);
BENCHMARK_TEMPLATE(BM_Kernel_Product, 32, 32, 8, false);
BENCHMARK_TEMPLATE(BM_Kernel_Product, 16, 4, 16, true);  // Z F -= (Z B) P, Vxx += K'W: rank NU
BENCHMARK_TEMPLATE(BM_Kernel_Product, 24, 6, 24, true);  // N = 3
BENCHMARK_TEMPLATE(BM_Kernel_Product, 32, 8, 32, true);  // N = 4
BENCHMARK_TEMPLATE(BM_Kernel_Product, 8, 4, 8, true);    // (P_I)'(B'Z F)_J: rank NU, a block
BENCHMARK_TEMPLATE(BM_Kernel_Product, 8, 6, 8, true);    // N = 3
BENCHMARK_TEMPLATE(BM_Kernel_Product, 8, 8, 8, true);    // N = 4

// The symmetric rank-K update as the game pass writes it for P^j' (R P^j): the NXA x NXA blocks
// on and above the diagonal of an NX x NX matrix, `Z_IJ.noalias() += Pt_I.lazyProduct(RP_J)`,
// then the mirror (not counted). Flops: the upper blocks' products only.
template <int NX, int NXA, int K>
void BM_Kernel_SymRankUpdate(benchmark::State& state) {
  static_assert(NX % NXA == 0);
  constexpr int kBlocks = NX / NXA;
  using MZ = Eigen::Matrix<double, NX, NX>;
  using MPt = Eigen::Matrix<double, NX, K>;
  using MRP = Eigen::Matrix<double, K, NX>;
  const AlignedVector<MPt> pt = random_batch<MPt>(4);
  const AlignedVector<MRP> rp = random_batch<MRP>(5);
  AlignedVector<MZ> z = random_batch<MZ>(6);
  for (auto _ : state) {
    for (int t = 0; t < kBatch; ++t) {
      MZ& Z = z[t];
      for (int I = 0; I < kBlocks; ++I) {
        for (int J = I; J < kBlocks; ++J) {
          Z.template block<NXA, NXA>(I * NXA, J * NXA).noalias() +=
              pt[t].template middleRows<NXA>(I * NXA).lazyProduct(
                  rp[t].template middleCols<NXA>(J * NXA));
        }
      }
      for (int I = 0; I < kBlocks; ++I) {
        for (int J = I + 1; J < kBlocks; ++J) {
          Z.template block<NXA, NXA>(J * NXA, I * NXA) =
              Z.template block<NXA, NXA>(I * NXA, J * NXA).transpose();
        }
      }
    }
    benchmark::DoNotOptimize(z.data());
    benchmark::ClobberMemory();
  }
  const flops::Dims d{kBlocks, NXA, 1, 1};
  report_gflops(state, kBatch * d.upper_blocks() * flops::product(NXA, K, NXA));
}
BENCHMARK_TEMPLATE(BM_Kernel_SymRankUpdate, 16, 8, 2);  // game pass, N = 2: rank NUA
BENCHMARK_TEMPLATE(BM_Kernel_SymRankUpdate, 24, 8, 2);  // N = 3
BENCHMARK_TEMPLATE(BM_Kernel_SymRankUpdate, 32, 8, 2);  // N = 4
BENCHMARK_TEMPLATE(BM_Kernel_SymRankUpdate, 16, 8, 4);  // rank NU

// Cholesky factor and solve, Eigen::LLT of a K x K symmetric positive definite matrix against a
// K x C right-hand side (the iLQR's feedback solve of Q_uu against Q_ux is K = NU, C = NX).
// Flops: K^3/3 for the factorisation, 2 K^2 C for the two triangular solves.
template <int K, int C>
void BM_Kernel_Cholesky(benchmark::State& state) {
  using MK = Eigen::Matrix<double, K, K>;
  using MR = Eigen::Matrix<double, K, C>;
  AlignedVector<MK> h = random_batch<MK>(7);
  for (MK& m : h) m = (m * m.transpose()).eval() + K * MK::Identity();
  const AlignedVector<MR> y = random_batch<MR>(8);
  AlignedVector<MR> x(kBatch, MR::Zero());
  for (auto _ : state) {
    for (int t = 0; t < kBatch; ++t) {
      const Eigen::LLT<MK> llt(h[t]);
      x[t].noalias() = llt.solve(y[t]);
    }
    benchmark::DoNotOptimize(x.data());
    benchmark::ClobberMemory();
  }
  report_gflops(state, kBatch * (K * K * K / 3 + 2 * K * K * C));
}
BENCHMARK_TEMPLATE(BM_Kernel_Cholesky, 4, 16);  // N = 2: NU x NU against NX columns
BENCHMARK_TEMPLATE(BM_Kernel_Cholesky, 6, 24);  // N = 3
BENCHMARK_TEMPLATE(BM_Kernel_Cholesky, 8, 32);  // N = 4

// The core's FMA peak: kChains independent accumulator chains of 4-wide FMAs, more than the FMA
// latency times its throughput (Zen 1: 5 cycles, one 256-bit FMA per cycle over its two 128-bit
// pipes), so the loop is throughput-bound. 2 flops per lane per FMA.
void BM_Kernel_PeakFma(benchmark::State& state) {
#if defined(__AVX__) && defined(__FMA__)
  constexpr int kChains = 12;
  constexpr int kSteps = 1000;
  double seed[3] = {1.0, 0.999999, 1e-9};
  benchmark::DoNotOptimize(seed);
  const __m256d mul = _mm256_set1_pd(seed[1]);
  const __m256d add = _mm256_set1_pd(seed[2]);
  __m256d acc[kChains];
  for (int c = 0; c < kChains; ++c) acc[c] = _mm256_set1_pd(seed[0] + c);
  for (auto _ : state) {
    for (int s = 0; s < kSteps; ++s) {
      for (int c = 0; c < kChains; ++c) acc[c] = _mm256_fmadd_pd(acc[c], mul, add);
    }
    benchmark::DoNotOptimize(acc);
  }
  report_gflops(state, int64_t{kSteps} * kChains * 4 * 2);
#else
  state.SkipWithError("built without AVX and FMA (MPOG_MARCH)");
#endif
}
BENCHMARK(BM_Kernel_PeakFma);

}  // namespace
}  // namespace mpog
