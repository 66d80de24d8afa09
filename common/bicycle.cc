#include "common/bicycle.h"

#include <cmath>

#include "common/check.h"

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

void Bicycle::derivative(const CarState& x, const CarControl& u, CarState* xdot,
                         CarStateJacobian* fx, CarInputJacobian* fu) const {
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
  const double ct = std::cos(theta), st = std::sin(theta);
  const double cx = std::cos(xi), sx = std::sin(xi);
  const double tz = std::tan(zeta);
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

  if (fx != nullptr) {
    CarStateJacobian& J = *fx;
    J.setZero();
    J(kPx, kV) = ct;
    J(kPx, kTheta) = -v * st;
    J(kPy, kV) = st;
    J(kPy, kTheta) = v * ct;
    J(kTheta, kV) = tz / L;
    J(kTheta, kZeta) = v * sec2z / L;
    // s' partials.
    const double ds_dv = cx / D;
    const double ds_dxi = -v * sx / D;
    const double ds_dn = clamped ? 0.0 : v * cx * kappa / (D * D);
    const double ds_ds = clamped ? 0.0 : v * cx * n * dkappa / (D * D);
    J(kS, kV) = ds_dv;
    J(kS, kXi) = ds_dxi;
    J(kS, kN) = ds_dn;
    J(kS, kS) = ds_ds;
    J(kN, kV) = sx;
    J(kN, kXi) = v * cx;
    J(kXi, kV) = tz / L - kappa * ds_dv;
    J(kXi, kZeta) = v * sec2z / L;
    J(kXi, kXi) = -kappa * ds_dxi;
    J(kXi, kN) = -kappa * ds_dn;
    J(kXi, kS) = -dkappa * sdot - kappa * ds_ds;
  }
  if (fu != nullptr) {
    fu->setZero();
    (*fu)(kV, kAccel) = 1.0;
    (*fu)(kZeta, kDzeta) = 1.0;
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
  CarStateJacobian F1, F2, F3, F4;
  CarInputJacobian G1, G2, G3, G4;
  CarStateJacobian* F[4] = {jac ? &F1 : nullptr, jac ? &F2 : nullptr, jac ? &F3 : nullptr,
                            jac ? &F4 : nullptr};
  CarInputJacobian* G[4] = {jac ? &G1 : nullptr, jac ? &G2 : nullptr, jac ? &G3 : nullptr,
                            jac ? &G4 : nullptr};
  derivative(x, u, &k1, F[0], G[0]);
  xs = x + 0.5 * h * k1;
  derivative(xs, u, &k2, F[1], G[1]);
  xs = x + 0.5 * h * k2;
  derivative(xs, u, &k3, F[2], G[2]);
  xs = x + h * k3;
  derivative(xs, u, &k4, F[3], G[3]);
  *x_next = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
  if (!jac) return;

  // dk_i/dx and dk_i/du (lazy products: small fixed sizes, no GEMM packing).
  const CarStateJacobian I = CarStateJacobian::Identity();
  CarStateJacobian K2x, K3x, K4x, M;
  CarInputJacobian K2u, K3u, K4u;
  M = I + (0.5 * h) * F1;
  K2x.noalias() = F2.lazyProduct(M);
  K2u.noalias() = (0.5 * h) * F2.lazyProduct(G1);
  K2u += G2;
  M = I + (0.5 * h) * K2x;
  K3x.noalias() = F3.lazyProduct(M);
  K3u.noalias() = (0.5 * h) * F3.lazyProduct(K2u);
  K3u += G3;
  M = I + h * K3x;
  K4x.noalias() = F4.lazyProduct(M);
  K4u.noalias() = h * F4.lazyProduct(K3u);
  K4u += G4;
  *A = I + (h / 6.0) * (F1 + 2.0 * K2x + 2.0 * K3x + K4x);
  *B = (h / 6.0) * (G1 + 2.0 * K2u + 2.0 * K3u + K4u);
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
