#include "common/bicycle.h"

#include <cmath>

#include "common/check.h"

#ifdef MPOG_USE_LIBMVEC  // CMake's option of that name (the top-level CMakeLists.txt)
#ifndef __AVX2__
#error "MPOG_USE_LIBMVEC needs a build for AVX2 (MPOG_MARCH x86-64-v3)"
#endif
#include <immintrin.h>
// glibc's libmvec (the x86-64 vector function ABI, AVX2 variants; within 4 ulp of the scalar
// functions): sin and cos of four doubles at once.
extern "C" __m256d _ZGVdN4v_sin(__m256d);  // NOLINT(bugprone-reserved-identifier)
extern "C" __m256d _ZGVdN4v_cos(__m256d);  // NOLINT(bugprone-reserved-identifier)
#endif

namespace mpog {

Bicycle::Bicycle(const BicycleParams& params, const Lane* lane) : params_(params), lane_(lane) {
  MPOG_THROW_UNLESS(lane != nullptr, "bicycle needs a lane");
  MPOG_THROW_UNLESS(std::isfinite(params.wheelbase_m) && params.wheelbase_m > 0,
                    "wheelbase_m must be > 0, got " << params.wheelbase_m);
  MPOG_THROW_UNLESS(std::isfinite(params.dt_s) && params.dt_s > 0,
                    "dt_s must be > 0, got " << params.dt_s);
  MPOG_THROW_UNLESS(
      std::isfinite(params.min_curvilinear_scale) && params.min_curvilinear_scale > 0 &&
          params.min_curvilinear_scale <= 1,
      "min_curvilinear_scale must be in (0, 1], got " << params.min_curvilinear_scale);
}

namespace {
// Positions in Bicycle::kJacobianRows and kJacobianCols.
enum CompactRow : int { rPx = 0, rPy, rTheta, rS, rN, rXi };
enum CompactCol : int { cV = 0, cZeta, cTheta, cS, cN, cXi };
// The states that are both rows and columns: the last kShared of each list, in the same order.
constexpr int kShared = Bicycle::kJacobianShared;
static_assert(kShared == 4 && Bicycle::kJacobianRows[rTheta] == Bicycle::kJacobianCols[cTheta] &&
              Bicycle::kJacobianRows[rS] == Bicycle::kJacobianCols[cS] &&
              Bicycle::kJacobianRows[rN] == Bicycle::kJacobianCols[cN] &&
              Bicycle::kJacobianRows[rXi] == Bicycle::kJacobianCols[cXi]);
constexpr int kBlock = Bicycle::kJacobianBlock;
using CompactInput = Eigen::Matrix<double, kBlock, car::kControlDim>;
}  // namespace

void Bicycle::derivative_compact(const CarState& x, const CarControl& u, CarState* xdot,
                                 CompactJacobian* fx) const {
  using namespace car;
  const double v = x[kV];
  const double theta = x[kTheta];
  const double zeta = x[kZeta];
  const double s = x[kS];
  const double n = x[kN];
  const double xi = x[kXi];
  const double L = params_.wheelbase_m;

  double dkappa = 0.0;
  const double kappa = lane_->curvature(s, &dkappa);
#ifdef MPOG_USE_LIBMVEC
  alignas(32) double sine[4], cosine[4];
  const __m256d angles = _mm256_set_pd(0.0, zeta, xi, theta);
  _mm256_store_pd(sine, _ZGVdN4v_sin(angles));
  _mm256_store_pd(cosine, _ZGVdN4v_cos(angles));
  const double ct = cosine[0], st = sine[0];
  const double cx = cosine[1], sx = sine[1];
  const double tz = sine[2] / cosine[2];
#else
  const double ct = std::cos(theta), st = std::sin(theta);
  const double cx = std::cos(xi), sx = std::sin(xi);
  const double tz = std::tan(zeta);
#endif
  const double sec2z = 1.0 + tz * tz;

  // s' = v cos(xi) / D with D = 1 - n kappa, clamped away from zero.
  double D = 1.0 - n * kappa;
  const bool clamped = D < params_.min_curvilinear_scale;
  if (clamped) D = params_.min_curvilinear_scale;
  const double sdot = v * cx / D;
  const double yaw_rate = v * tz / L;

  CarState& f = *xdot;
  f[kPx] = v * ct;
  f[kPy] = v * st;
  f[kV] = u[kAccel];
  f[kTheta] = yaw_rate;
  f[kZeta] = u[kDzeta];
  f[kS] = sdot;
  f[kN] = v * sx;
  f[kXi] = yaw_rate - kappa * sdot;

  if (fx == nullptr) return;
  CompactJacobian& J = *fx;
  J.setZero();
  J(rPx, cV) = ct;
  J(rPx, cTheta) = -v * st;
  J(rPy, cV) = st;
  J(rPy, cTheta) = v * ct;
  J(rTheta, cV) = tz / L;
  J(rTheta, cZeta) = v * sec2z / L;
  // s' partials.
  const double ds_dv = cx / D;
  const double ds_dxi = -v * sx / D;
  const double ds_dn = clamped ? 0.0 : v * cx * kappa / (D * D);
  const double ds_ds = clamped ? 0.0 : v * cx * n * dkappa / (D * D);
  J(rS, cV) = ds_dv;
  J(rS, cXi) = ds_dxi;
  J(rS, cN) = ds_dn;
  J(rS, cS) = ds_ds;
  J(rN, cV) = sx;
  J(rN, cXi) = v * cx;
  J(rXi, cV) = tz / L - kappa * ds_dv;
  J(rXi, cZeta) = v * sec2z / L;
  J(rXi, cXi) = -kappa * ds_dxi;
  J(rXi, cN) = -kappa * ds_dn;
  J(rXi, cS) = -dkappa * sdot - kappa * ds_ds;
}

void Bicycle::derivative(const CarState& x, const CarControl& u, CarState* xdot,
                         CarStateJacobian* fx, CarInputJacobian* fu) const {
  CompactJacobian J;
  derivative_compact(x, u, xdot, fx != nullptr ? &J : nullptr);
  if (fx != nullptr) {
    fx->setZero();
    for (int r = 0; r < kBlock; ++r) {
      for (int c = 0; c < kBlock; ++c) (*fx)(kJacobianRows[r], kJacobianCols[c]) = J(r, c);
    }
  }
  if (fu != nullptr) {
    fu->setZero();
    (*fu)(car::kV, car::kAccel) = 1.0;
    (*fu)(car::kZeta, car::kDzeta) = 1.0;
  }
}

void Bicycle::step(const CarState& x, const CarControl& u, CarState* x_next, CarStateJacobian* A,
                   CarInputJacobian* B) const {
  const double h = params_.dt_s;
  const bool jac = A != nullptr && B != nullptr;
  if (params_.integrator == Integrator::kEuler) {
    CarState f;
    CarStateJacobian fx;
    CarInputJacobian fu;
    derivative(x, u, &f, jac ? &fx : nullptr, jac ? &fu : nullptr);
    *x_next = x + h * f;
    if (jac) {
      A->setIdentity();
      A->noalias() += h * fx;
      B->noalias() = h * fu;
    }
    return;
  }
  // Classic RK4 with the chain rule through every stage:
  // k1 = f(x), k2 = f(x + h/2 k1), k3 = f(x + h/2 k2), k4 = f(x + h k3).
  CarState k1, k2, k3, k4, xs;
  CompactJacobian F1, F2, F3, F4;
  derivative_compact(x, u, &k1, jac ? &F1 : nullptr);
  xs = x + 0.5 * h * k1;
  derivative_compact(xs, u, &k2, jac ? &F2 : nullptr);
  xs = x + 0.5 * h * k2;
  derivative_compact(xs, u, &k3, jac ? &F3 : nullptr);
  xs = x + h * k3;
  derivative_compact(xs, u, &k4, jac ? &F4 : nullptr);
  *x_next = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
  if (!jac) return;

  // The stages' Jacobians dk_i/dx = F_i (I + c K_{i-1}) = F_i + c F_i K_{i-1} and
  // dk_i/du = G + D_i, with G = fu (constant) and D_i = c F_i (G + D_{i-1}), D_1 = 0, all on
  // kJacobianRows x kJacobianCols: F_i K is a sum over the kShared states, and F_i G is F_i's
  // zeta and v columns (G's 1s pick them). Products of the compact blocks only (no zeros
  // multiplied; lazy: small fixed sizes, no GEMM packing).
  auto FG = [](const CompactJacobian& F) {
    CompactInput g;
    g.col(car::kDzeta) = F.col(cZeta);
    g.col(car::kAccel) = F.col(cV);
    return g;
  };
  CompactJacobian K2, K3, K4;
  CompactInput D2, D3, D4;
  K2 = F2;
  K2.noalias() += (0.5 * h) * F2.rightCols<kShared>().lazyProduct(F1.bottomRows<kShared>());
  D2.noalias() = (0.5 * h) * FG(F2);
  K3 = F3;
  K3.noalias() += (0.5 * h) * F3.rightCols<kShared>().lazyProduct(K2.bottomRows<kShared>());
  D3 = FG(F3);
  D3.noalias() += F3.rightCols<kShared>().lazyProduct(D2.bottomRows<kShared>());
  D3 *= 0.5 * h;
  K4 = F4;
  K4.noalias() += h * F4.rightCols<kShared>().lazyProduct(K3.bottomRows<kShared>());
  D4 = FG(F4);
  D4.noalias() += F4.rightCols<kShared>().lazyProduct(D3.bottomRows<kShared>());
  D4 *= h;
  // A = I + h/6 (F1 + 2 K2 + 2 K3 + K4), B = h/6 (6 G + 2 D2 + 2 D3 + D4).
  const CompactJacobian SA = (h / 6.0) * (F1 + 2.0 * K2 + 2.0 * K3 + K4);
  const CompactInput SB = (h / 6.0) * (2.0 * D2 + 2.0 * D3 + D4);
  A->setIdentity();
  for (int c = 0; c < kBlock; ++c) {
    for (int r = 0; r < kBlock; ++r) (*A)(kJacobianRows[r], kJacobianCols[c]) += SA(r, c);
  }
  B->setZero();
  (*B)(car::kV, car::kAccel) = h;
  (*B)(car::kZeta, car::kDzeta) = h;
  for (int c = 0; c < car::kControlDim; ++c) {
    for (int r = 0; r < kBlock; ++r) (*B)(kJacobianRows[r], c) = SB(r, c);
  }
}

void Bicycle::integrate(const CarState& x, const CarControl& u, double dt_s,
                        CarState* x_next) const {
  CarState k1, k2, k3, k4;
  derivative(x, u, &k1, nullptr, nullptr);
  derivative(x + 0.5 * dt_s * k1, u, &k2, nullptr, nullptr);
  derivative(x + 0.5 * dt_s * k2, u, &k3, nullptr, nullptr);
  derivative(x + dt_s * k3, u, &k4, nullptr, nullptr);
  *x_next = x + (dt_s / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
}

void Bicycle::project_onto_lane(CarState* x, double s_hint_m) const {
  using namespace car;
  const FrenetPose f = lane_->project((*x)[kPx], (*x)[kPy], (*x)[kTheta], s_hint_m);
  (*x)[kS] = f.s_m;
  (*x)[kN] = f.n_m;
  (*x)[kXi] = f.xi_rad;
}

}  // namespace mpog
