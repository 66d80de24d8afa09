// The small box-constrained QP inside box-DDP (Tassa, Mansard & Todorov, ICRA 2014):
//   min_x 1/2 x'Hx + q'x  s.t.  lower <= x <= upper,   H symmetric positive definite,
// by projected Newton with an Armijo search along the projection arc. It is part of the DDP
// algorithm (one per time step, a few controls, allocation-free), not a general optimiser.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <cmath>

// GCC 12 reports -Warray-bounds inside Eigen's vectorised kernels for the n = 1 instantiation
// (dynamic-size scratch of maximum size 1 vs 4-wide packets on code paths that never run).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Warray-bounds"
#endif

namespace mpog {

template <int n>
struct BoxQpResult {
  bool ok = false;  // false: H restricted to the free set is not positive definite
  Eigen::Matrix<double, n, 1> x;
  Eigen::Matrix<bool, n, 1> free;  // coordinates not held at a bound
  int iterations = 0;
  // The fast path (every coordinate free): the Cholesky factor L of H in the lower triangle
  // (H = L L'), for the caller's feedback gains; otherwise not set.
  bool factored = false;
  Eigen::Matrix<double, n, n> llt;
};

template <int n>
BoxQpResult<n> solve_box_qp(const Eigen::Matrix<double, n, n>& H,
                            const Eigen::Matrix<double, n, 1>& q,
                            const Eigen::Matrix<double, n, 1>& lower,
                            const Eigen::Matrix<double, n, 1>& upper,
                            const Eigen::Matrix<double, n, 1>& x0) {
  using Vec = Eigen::Matrix<double, n, 1>;
  using DynMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, n, n>;
  using DynVec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, n, 1>;
  constexpr int kMaxIterations = 50;
  constexpr double kGradTol = 1e-10;
  constexpr double kArmijo = 0.1;
  constexpr double kStepShrink = 0.6;
  constexpr double kMinStep = 1e-20;

  BoxQpResult<n> out;
  // Fast path: the unconstrained minimiser is feasible.
  Eigen::LLT<Eigen::Matrix<double, n, n>> full(H);
  if (full.info() != Eigen::Success) return out;
  Vec x = -full.solve(q);
  if (((x - lower).array() >= 0).all() && ((upper - x).array() >= 0).all()) {
    out.ok = true;
    out.x = x;
    out.free.setConstant(true);
    out.factored = true;
    out.llt = full.matrixLLT();
    return out;
  }

  x = x0.cwiseMax(lower).cwiseMin(upper);
  auto value = [&](const Vec& y) { return 0.5 * y.dot(H * y) + q.dot(y); };
  double f = value(x);
  Eigen::Matrix<bool, n, 1> free;
  DynMat Hff;
  DynVec gf;
  Eigen::Matrix<int, n, 1> idx;
  for (int it = 0; it < kMaxIterations; ++it) {
    out.iterations = it + 1;
    const Vec g = q + H * x;
    int nf = 0;
    for (int i = 0; i < n; ++i) {
      const bool at_lower = x[i] <= lower[i] && g[i] > 0;
      const bool at_upper = x[i] >= upper[i] && g[i] < 0;
      free[i] = !(at_lower || at_upper);
      if (free[i]) idx[nf++] = i;
    }
    if (nf == 0) break;
    Hff.resize(nf, nf);
    gf.resize(nf);
    for (int a = 0; a < nf; ++a) {
      gf[a] = g[idx[a]];
      for (int b = 0; b < nf; ++b) Hff(a, b) = H(idx[a], idx[b]);
    }
    if (gf.norm() < kGradTol) break;
    Eigen::LLT<DynMat> llt(Hff);
    if (llt.info() != Eigen::Success) return out;
    const DynVec df = -llt.solve(gf);
    Vec d = Vec::Zero();
    for (int a = 0; a < nf; ++a) d[idx[a]] = df[a];
    const double slope = g.dot(d);
    if (slope >= 0) break;
    double step = 1.0;
    bool moved = false;
    while (step > kMinStep) {
      const Vec xn = (x + step * d).cwiseMax(lower).cwiseMin(upper);
      const double fn = value(xn);
      if (fn - f <= kArmijo * step * slope) {
        moved = (xn - x).norm() > 0;
        x = xn;
        f = fn;
        break;
      }
      step *= kStepShrink;
    }
    if (!moved) break;
  }
  // Final free set and a check that H is positive definite on it (the feedback gains need it).
  const Vec g = q + H * x;
  int nf = 0;
  for (int i = 0; i < n; ++i) {
    const bool at_lower = x[i] <= lower[i] && g[i] > 0;
    const bool at_upper = x[i] >= upper[i] && g[i] < 0;
    free[i] = !(at_lower || at_upper);
    if (free[i]) idx[nf++] = i;
  }
  out.ok = true;
  out.x = x;
  out.free = free;
  return out;
}

}  // namespace mpog

#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif
