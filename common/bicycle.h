// The paper's hybrid Cartesian-curvilinear kinematic bicycle (docs/math.md section 1).
// State x = [px, py, v, theta, zeta, s, n, xi], control u = [dzeta, a]; rear-axle reference point.
// The curvilinear part follows the car's own lane (its curvature kappa(s)).
#pragma once

#include <Eigen/Core>

#include "common/lane.h"
#include "common/vehicle.h"

namespace mpog {

namespace car {
enum StateIndex : int { kPx = 0, kPy, kV, kTheta, kZeta, kS, kN, kXi, kStateDim };
enum ControlIndex : int { kDzeta = 0, kAccel, kControlDim };
}  // namespace car

using CarState = Eigen::Matrix<double, car::kStateDim, 1>;
using CarControl = Eigen::Matrix<double, car::kControlDim, 1>;
using CarStateJacobian = Eigen::Matrix<double, car::kStateDim, car::kStateDim>;
using CarInputJacobian = Eigen::Matrix<double, car::kStateDim, car::kControlDim>;

enum class Integrator { kEuler, kRk4 };

struct BicycleParams {
  double wheelbase_m = vehicle::kWheelbaseM;
  double dt_s = 0.05;
  Integrator integrator = Integrator::kRk4;
  // 1 - n*kappa is kept above this so s' stays finite far off the centreline.
  double min_curvilinear_scale = 0.2;
};

class Bicycle {
 public:
  // Throws std::invalid_argument for wheelbase_m <= 0, dt_s <= 0, a non-finite parameter.
  Bicycle(const BicycleParams& params, const Lane* lane);

  const BicycleParams& params() const { return params_; }
  const Lane& lane() const { return *lane_; }

  // Continuous time: xdot = f(x, u); Jacobians fx, fu when non-null.
  void derivative(const CarState& x, const CarControl& u, CarState* xdot, CarStateJacobian* fx,
                  CarInputJacobian* fu) const;

  // One step of dt_s with the configured integrator; analytic Jacobians of the discrete map when
  // A and B are non-null. Allocation-free.
  void step(const CarState& x, const CarControl& u, CarState* x_next, CarStateJacobian* A,
            CarInputJacobian* B) const;

  // Same with an explicit step (the plant's finer integration); no Jacobians.
  void integrate(const CarState& x, const CarControl& u, double dt_s, CarState* x_next) const;

  // Re-projects the Cartesian pose onto the lane: sets s, n, xi of *x from px, py, theta.
  void project_onto_lane(CarState* x, double s_hint_m) const;

  // The structure of fx (docs/core.md, "Lane and vehicle model"): nothing depends on px or py,
  // and v' and zeta' are the controls, so fx is zero outside the rows kJacobianRows and the
  // columns kJacobianCols. The columns list v and zeta first, then theta, s, n, xi, the four
  // states that are both: a product of two such matrices sums over those four only.
  static constexpr int kJacobianBlock = 6;  // rows and columns of the nonzero block
  static constexpr int kJacobianRows[kJacobianBlock] = {car::kPx, car::kPy, car::kTheta,
                                                        car::kS,  car::kN,  car::kXi};
  static constexpr int kJacobianCols[kJacobianBlock] = {car::kV, car::kZeta, car::kTheta,
                                                        car::kS, car::kN,    car::kXi};
  static constexpr int kJacobianShared = 4;  // the last four of each list: theta, s, n, xi
  // fx on those rows and columns.
  using CompactJacobian = Eigen::Matrix<double, kJacobianBlock, kJacobianBlock>;

 private:
  // f(x, u) and, when J is non-null, fx on kJacobianRows x kJacobianCols (fu is constant: 1 at
  // (v, a) and (zeta, dzeta)). The one place of the model's formulas.
  void derivative_compact(const CarState& x, const CarControl& u, CarState* xdot,
                          CompactJacobian* J) const;

  BicycleParams params_;
  const Lane* lane_;
};

}  // namespace mpog
