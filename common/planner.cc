#include "common/planner.h"

#include <algorithm>
#include <cmath>
#include <nlopt.hpp>
#include <vector>

#include "common/check.h"
#include "common/planner_impl.h"

namespace mpog {

CarControl estimate_car_controls(const CarState& x_prev, const CarState& x, double dt_s) {
  CarControl u;
  u[car::kDzeta] = (x[car::kZeta] - x_prev[car::kZeta]) / dt_s;
  u[car::kAccel] = (x[car::kV] - x_prev[car::kV]) / dt_s;
  return u;
}

double car_dynamics_residual(const Bicycle& bicycle, const CarState& x_prev, const CarControl& u,
                             const CarState& x, double dt_s, double substep_s) {
  const int n = std::max(1, static_cast<int>(std::ceil(dt_s / substep_s - 1e-9)));
  const double h = dt_s / n;
  CarState xk = x_prev;
  for (int k = 0; k < n; ++k) bicycle.integrate(xk, u, h, &xk);
  return (xk - x).squaredNorm();
}

namespace {

struct LeastSquaresData {
  const Bicycle* bicycle;
  const CarState* x_prev;
  const CarState* x;
  double dt_s;
  double substep_s;
  int evaluations;
};

double least_squares_objective(const std::vector<double>& v, std::vector<double>& /*grad*/,
                               void* data) {
  auto* d = static_cast<LeastSquaresData*>(data);
  ++d->evaluations;
  const CarControl u(v[0], v[1]);
  const double r = car_dynamics_residual(*d->bicycle, *d->x_prev, u, *d->x, d->dt_s, d->substep_s);
  return std::isfinite(r) ? r : HUGE_VAL;
}

}  // namespace

ControlEstimate estimate_car_controls_bounded(const Bicycle& bicycle, const CarState& x_prev,
                                              const CarState& x, double dt_s, const CarControl& lo,
                                              const CarControl& hi, double substep_s,
                                              bool force_least_squares) {
  ControlEstimate e;
  if (!(dt_s > 0) || !std::isfinite(dt_s) || !(substep_s > 0) || !x_prev.allFinite() ||
      !x.allFinite()) {
    return e;
  }
  CarControl exact;
  exact[car::kDzeta] = (x[car::kZeta] - x_prev[car::kZeta]) / dt_s;
  exact[car::kAccel] = (x[car::kV] - x_prev[car::kV]) / dt_s;
  const bool inside = exact.allFinite() &&
                      (exact.array() >= lo.array() - kExactBoundTolerance).all() &&
                      (exact.array() <= hi.array() + kExactBoundTolerance).all();
  if (inside && !force_least_squares) {
    e.u = exact.cwiseMax(lo).cwiseMin(hi);
    e.ok = true;
    e.exact = true;
    e.residual = car_dynamics_residual(bicycle, x_prev, e.u, x, dt_s, substep_s);
    return e;
  }
  CarControl start = exact.allFinite() ? exact : CarControl::Zero();
  start = start.cwiseMax(lo).cwiseMin(hi);
  LeastSquaresData data{&bicycle, &x_prev, &x, dt_s, substep_s, 0};
  nlopt::opt opt(nlopt::LN_BOBYQA, car::kControlDim);
  opt.set_lower_bounds(std::vector<double>{lo[0], lo[1]});
  opt.set_upper_bounds(std::vector<double>{hi[0], hi[1]});
  opt.set_min_objective(least_squares_objective, &data);
  opt.set_xtol_abs(1e-10);
  opt.set_ftol_abs(1e-24);
  opt.set_maxeval(500);
  // The initial trust region: a tenth of the box (BOBYQA needs it inside the bounds).
  opt.set_initial_step(std::vector<double>{0.1 * (hi[0] - lo[0]), 0.1 * (hi[1] - lo[1])});
  std::vector<double> v{start[0], start[1]};
  double f = HUGE_VAL;
  try {
    e.nlopt_result = static_cast<int>(opt.optimize(v, f));
  } catch (const std::exception&) {
    // roundoff_limited and friends: keep the best point NLopt reports (v holds it).
    e.nlopt_result = static_cast<int>(nlopt::FAILURE);
    f = data.evaluations > 0 ? least_squares_objective(v, v, &data) : HUGE_VAL;
  }
  e.u = CarControl(v[0], v[1]).cwiseMax(lo).cwiseMin(hi);
  e.residual = car_dynamics_residual(bicycle, x_prev, e.u, x, dt_s, substep_s);
  e.evaluations = data.evaluations;
  e.ok = std::isfinite(e.residual) && e.u.allFinite();
  e.exact = false;
  return e;
}

template class CarPlanner<2>;

}  // namespace mpog
