// The hybrid Cartesian-curvilinear bicycle (docs/math.md section 1): analytic Jacobians of the
// continuous and discrete dynamics against central finite differences on the merge lanes, exact
// inversion of the pure integrators, consistency of the curvilinear state with the projection of
// the Cartesian pose, and parameter validation.
#include "common/bicycle.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iterator>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>

#include "common/lane.h"
#include "common/merge.h"

namespace mpog {
namespace {

using namespace car;

constexpr double kFdStep = 1e-6;          // central-difference step
constexpr double kFdTol = 1e-6;           // Jacobian vs finite differences, scaled by 1 + |entry|
constexpr double kInversionTol = 1e-12;   // (v' - v) / dt against the applied control
constexpr double kConsistencyTol = 1e-4;  // (s, n, xi) vs projection after 1 s (seen: ~1e-6)
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

template <typename Fn>
void ExpectInvalidArgument(Fn&& fn, const std::string& needle) {
  try {
    fn();
    ADD_FAILURE() << "expected std::invalid_argument containing '" << needle << "'";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos)
        << "message '" << e.what() << "' does not contain '" << needle << "'";
  }
}

// Where on the lane a random state is drawn.
enum class Region { kWholeLane, kTurn };

class BicycleTest : public ::testing::Test {
 protected:
  BicycleTest() : problem_(), lane_(problem_.scenario().lanes[0]) {}

  Bicycle MakeBicycle(Integrator integrator) const {
    BicycleParams p;
    p.integrator = integrator;
    return Bicycle(p, &lane_);
  }

  // A random state near the lane with nonzero n, xi, zeta; (px, py, theta) consistent with
  // (s, n, xi) so the tests exercise realistic poses. Stays inside (0, length) so the curvature
  // spline, not the straight extension, is used.
  CarState RandomState(std::mt19937* rng, Region region) const {
    const MergeGeometry& g = problem_.scenario().geometry;
    const double s_lo = region == Region::kTurn ? g.straight_before_m + 0.05 : 0.05;
    const double s_hi = region == Region::kTurn ? g.straight_before_m + g.turn_length_m - 0.05
                                                : lane_.length_m() - 0.05;
    std::uniform_real_distribution<double> s_dist(s_lo, s_hi);
    std::uniform_real_distribution<double> n_dist(-0.35, 0.35);
    std::uniform_real_distribution<double> xi_dist(-0.6, 0.6);
    std::uniform_real_distribution<double> zeta_dist(-0.45, 0.45);
    std::uniform_real_distribution<double> v_dist(0.3, 3.0);
    CarState x = car_state_on_lane(lane_, s_dist(*rng), n_dist(*rng), v_dist(*rng));
    const double xi = xi_dist(*rng);
    x[kTheta] += xi;
    x[kXi] = xi;
    x[kZeta] = zeta_dist(*rng);
    return x;
  }

  static CarControl RandomControl(std::mt19937* rng) {
    std::uniform_real_distribution<double> dz(-3.0, 3.0);
    std::uniform_real_distribution<double> a(-2.5, 2.5);
    CarControl u;
    u[kDzeta] = dz(*rng);
    u[kAccel] = a(*rng);
    return u;
  }

  MergeProblem problem_;
  const Lane& lane_;
};

// Finite-difference Jacobians of a map CarState x CarControl -> CarState.
template <class Map>
void FdJacobians(const Map& map, const CarState& x, const CarControl& u, CarStateJacobian* fx,
                 CarInputJacobian* fu) {
  for (int j = 0; j < kStateDim; ++j) {
    CarState xp = x, xm = x;
    xp[j] += kFdStep;
    xm[j] -= kFdStep;
    fx->col(j) = (map(xp, u) - map(xm, u)) / (2.0 * kFdStep);
  }
  for (int j = 0; j < kControlDim; ++j) {
    CarControl up = u, um = u;
    up[j] += kFdStep;
    um[j] -= kFdStep;
    fu->col(j) = (map(x, up) - map(x, um)) / (2.0 * kFdStep);
  }
}

template <class M>
void ExpectMatrixNear(const M& analytic, const M& fd, const std::string& what) {
  for (int r = 0; r < analytic.rows(); ++r) {
    for (int c = 0; c < analytic.cols(); ++c) {
      EXPECT_NEAR(analytic(r, c), fd(r, c), kFdTol * (1.0 + std::abs(fd(r, c))))
          << what << "(" << r << ", " << c << ")";
    }
  }
}

TEST_F(BicycleTest, ContinuousJacobiansMatchFiniteDifferences) {
  const Bicycle bike = MakeBicycle(Integrator::kRk4);
  auto f = [&](const CarState& x, const CarControl& u) {
    CarState xdot;
    bike.derivative(x, u, &xdot, nullptr, nullptr);
    return xdot;
  };
  std::mt19937 rng(1);
  int in_turn = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const Region region = trial % 2 == 0 ? Region::kTurn : Region::kWholeLane;
    const CarState x = RandomState(&rng, region);
    const CarControl u = RandomControl(&rng);
    double dkappa = 0.0;
    if (std::abs(lane_.curvature(x[kS], &dkappa)) > 0.05) ++in_turn;
    CarState xdot;
    CarStateJacobian fx, fx_fd;
    CarInputJacobian fu, fu_fd;
    bike.derivative(x, u, &xdot, &fx, &fu);
    EXPECT_EQ(xdot, f(x, u)) << "the Jacobians must not change the value";
    FdJacobians(f, x, u, &fx_fd, &fu_fd);
    ExpectMatrixNear(fx, fx_fd, "fx trial " + std::to_string(trial));
    ExpectMatrixNear(fu, fu_fd, "fu trial " + std::to_string(trial));
  }
  // The curved part of the lane (kappa and dkappa/ds nonzero) must really have been sampled.
  EXPECT_GT(in_turn, 60);
}

TEST_F(BicycleTest, ContinuousJacobiansMatchWhereTheCurvilinearScaleIsClamped) {
  // Far to the inside of the turn 1 - n kappa drops below min_curvilinear_scale: s' uses the
  // clamped scale, whose n and s partials vanish.
  const Bicycle bike = MakeBicycle(Integrator::kRk4);
  auto f = [&](const CarState& x, const CarControl& u) {
    CarState xdot;
    bike.derivative(x, u, &xdot, nullptr, nullptr);
    return xdot;
  };
  const MergeGeometry& g = problem_.scenario().geometry;
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> s_dist(g.straight_before_m + 0.3 * g.turn_length_m,
                                                g.straight_before_m + 0.7 * g.turn_length_m);
  for (int trial = 0; trial < 50; ++trial) {
    CarState x = RandomState(&rng, Region::kTurn);
    x[kS] = s_dist(rng);
    const double kappa = lane_.curvature(x[kS], nullptr);
    x[kN] = 1.5 / kappa;  // 1 - n kappa = -0.5 < 0.2
    ASSERT_LT(1.0 - x[kN] * kappa, bike.params().min_curvilinear_scale - 0.1);
    const CarControl u = RandomControl(&rng);
    CarState xdot;
    CarStateJacobian fx, fx_fd;
    CarInputJacobian fu, fu_fd;
    bike.derivative(x, u, &xdot, &fx, &fu);
    EXPECT_NEAR(xdot[kS], x[kV] * std::cos(x[kXi]) / bike.params().min_curvilinear_scale, 1e-12);
    FdJacobians(f, x, u, &fx_fd, &fu_fd);
    ExpectMatrixNear(fx, fx_fd, "clamped fx trial " + std::to_string(trial));
    ExpectMatrixNear(fu, fu_fd, "clamped fu trial " + std::to_string(trial));
  }
}

class BicycleIntegratorTest : public BicycleTest,
                              public ::testing::WithParamInterface<Integrator> {};

TEST_P(BicycleIntegratorTest, DiscreteJacobiansMatchFiniteDifferences) {
  const Bicycle bike = MakeBicycle(GetParam());
  auto step = [&](const CarState& x, const CarControl& u) {
    CarState xn;
    bike.step(x, u, &xn, nullptr, nullptr);
    return xn;
  };
  std::mt19937 rng(GetParam() == Integrator::kEuler ? 3 : 4);
  for (int trial = 0; trial < 200; ++trial) {
    const Region region = trial % 2 == 0 ? Region::kTurn : Region::kWholeLane;
    const CarState x = RandomState(&rng, region);
    const CarControl u = RandomControl(&rng);
    CarState xn;
    CarStateJacobian A, A_fd;
    CarInputJacobian B, B_fd;
    bike.step(x, u, &xn, &A, &B);
    EXPECT_EQ(xn, step(x, u)) << "the Jacobians must not change the value";
    FdJacobians(step, x, u, &A_fd, &B_fd);
    ExpectMatrixNear(A, A_fd, "A trial " + std::to_string(trial));
    ExpectMatrixNear(B, B_fd, "B trial " + std::to_string(trial));
  }
}

TEST_P(BicycleIntegratorTest, PureIntegratorsInvertExactly) {
  // v' = a and zeta' = dzeta do not depend on the state, so every RK4 stage sees the same slope
  // and both integrators give v_next = v + dt a, zeta_next = zeta + dt dzeta.
  const Bicycle bike = MakeBicycle(GetParam());
  const double dt = bike.params().dt_s;
  std::mt19937 rng(5);
  for (int trial = 0; trial < 500; ++trial) {
    const CarState x = RandomState(&rng, Region::kWholeLane);
    const CarControl u = RandomControl(&rng);
    CarState xn;
    bike.step(x, u, &xn, nullptr, nullptr);
    EXPECT_NEAR((xn[kV] - x[kV]) / dt, u[kAccel], kInversionTol) << "trial " << trial;
    EXPECT_NEAR((xn[kZeta] - x[kZeta]) / dt, u[kDzeta], kInversionTol) << "trial " << trial;
  }
}

std::string IntegratorName(const ::testing::TestParamInfo<Integrator>& param) {
  return param.param == Integrator::kEuler ? "Euler" : "Rk4";
}

INSTANTIATE_TEST_SUITE_P(Integrators, BicycleIntegratorTest,
                         ::testing::Values(Integrator::kEuler, Integrator::kRk4), IntegratorName);

TEST_F(BicycleTest, TheContinuousJacobianIsZeroOutsideItsDeclaredRowsAndColumns) {
  // step() multiplies only the rows and columns Bicycle declares: every other entry must be an
  // exact zero wherever the car is (the clamped curvilinear scale included).
  const Bicycle bike = MakeBicycle(Integrator::kRk4);
  std::mt19937 rng(11);
  for (int trial = 0; trial < 200; ++trial) {
    CarState x = RandomState(&rng, trial % 2 == 0 ? Region::kTurn : Region::kWholeLane);
    if (trial % 5 == 0) x[kN] = 40.0;  // far off the centreline: clamped where it curves
    const CarControl u = RandomControl(&rng);
    CarState xdot;
    CarStateJacobian fx;
    CarInputJacobian fu;
    bike.derivative(x, u, &xdot, &fx, &fu);
    for (int r = 0; r < kStateDim; ++r) {
      for (int c = 0; c < kStateDim; ++c) {
        const bool declared =
            std::find(std::begin(Bicycle::kJacobianRows), std::end(Bicycle::kJacobianRows), r) !=
                std::end(Bicycle::kJacobianRows) &&
            std::find(std::begin(Bicycle::kJacobianCols), std::end(Bicycle::kJacobianCols), c) !=
                std::end(Bicycle::kJacobianCols);
        if (!declared) {
          EXPECT_EQ(fx(r, c), 0.0) << "(" << r << ", " << c << ")";
        }
      }
    }
  }
}

TEST_F(BicycleTest, RungeKuttaJacobiansAreTheDenseChainRuleToRounding) {
  // The oracle: the chain rule through the four stages with the full 8x8 and 8x2 stage
  // Jacobians, dk_i/dx = f_x(x_i) (I + c dk_{i-1}/dx), dk_i/du = f_x(x_i) c dk_{i-1}/du + f_u.
  const Bicycle bike = MakeBicycle(Integrator::kRk4);
  const double h = bike.params().dt_s;
  std::mt19937 rng(12);
  double worst = 0.0;
  for (int trial = 0; trial < 200; ++trial) {
    const CarState x = RandomState(&rng, trial % 2 == 0 ? Region::kTurn : Region::kWholeLane);
    const CarControl u = RandomControl(&rng);
    const CarStateJacobian I = CarStateJacobian::Identity();
    CarState k, xs = x;
    CarStateJacobian Fx, Kx[4];
    CarInputJacobian Fu, Ku[4];
    const double c[4] = {0.0, 0.5 * h, 0.5 * h, h};
    for (int i = 0; i < 4; ++i) {
      if (i > 0) xs = x + c[i] * k;
      bike.derivative(xs, u, &k, &Fx, &Fu);
      Kx[i] = i == 0 ? Fx : CarStateJacobian(Fx * (I + c[i] * Kx[i - 1]));
      Ku[i] = i == 0 ? Fu : CarInputJacobian(c[i] * Fx * Ku[i - 1] + Fu);
    }
    const CarStateJacobian A_ref = I + (h / 6.0) * (Kx[0] + 2.0 * Kx[1] + 2.0 * Kx[2] + Kx[3]);
    const CarInputJacobian B_ref = (h / 6.0) * (Ku[0] + 2.0 * Ku[1] + 2.0 * Ku[2] + Ku[3]);
    CarState xn;
    CarStateJacobian A;
    CarInputJacobian B;
    bike.step(x, u, &xn, &A, &B);
    worst = std::max({worst, (A - A_ref).cwiseAbs().maxCoeff() / A_ref.cwiseAbs().maxCoeff(),
                      (B - B_ref).cwiseAbs().maxCoeff() / B_ref.cwiseAbs().maxCoeff()});
  }
  EXPECT_LT(worst, 1e-14);
}

TEST_F(BicycleTest, EulerStepIsTheExplicitFormula) {
  const Bicycle bike = MakeBicycle(Integrator::kEuler);
  std::mt19937 rng(6);
  for (int trial = 0; trial < 100; ++trial) {
    const CarState x = RandomState(&rng, Region::kTurn);
    const CarControl u = RandomControl(&rng);
    CarState xdot, xn;
    bike.derivative(x, u, &xdot, nullptr, nullptr);
    bike.step(x, u, &xn, nullptr, nullptr);
    const CarState expected = x + bike.params().dt_s * xdot;
    for (int k = 0; k < kStateDim; ++k) EXPECT_EQ(xn[k], expected[k]) << "k=" << k;
  }
}

TEST_F(BicycleTest, RungeKuttaIsFourthOrder) {
  // Halving the step of integrate() must shrink the one-step error by ~2^5 (local error O(h^5)).
  const Bicycle bike = MakeBicycle(Integrator::kRk4);
  std::mt19937 rng(7);
  const CarState x = RandomState(&rng, Region::kTurn);
  const CarControl u = RandomControl(&rng);
  auto fine = [&](double h) {  // reference: 1000 substeps
    CarState y = x, yn;
    for (int k = 0; k < 1000; ++k) {
      bike.integrate(y, u, h / 1000.0, &yn);
      y = yn;
    }
    return y;
  };
  const double h = 0.1;
  CarState big, small;
  bike.integrate(x, u, h, &big);
  bike.integrate(x, u, 0.5 * h, &small);
  const double err_big = (big - fine(h)).norm();
  const double err_small = (small - fine(0.5 * h)).norm();
  EXPECT_GT(err_big / err_small, 20.0) << err_big << " vs " << err_small;
}

TEST_F(BicycleTest, CurvilinearStateStaysConsistentWithTheCartesianPose) {
  // Integrate 1 s with small steps and compare (s, n, xi) with the projection of (px, py, theta):
  // the two halves of the state describe the same motion, so they may differ only by the
  // integration and spline interpolation errors.
  const Bicycle bike = MakeBicycle(Integrator::kRk4);
  constexpr double kSubstep = 0.002;
  constexpr int kSteps = 500;  // 1 s
  std::mt19937 rng(8);
  std::uniform_real_distribution<double> dz(-0.6, 0.6);
  std::uniform_real_distribution<double> a(-0.8, 0.8);
  double worst = 0.0;
  const MergeGeometry& g = problem_.scenario().geometry;
  for (int trial = 0; trial < 20; ++trial) {
    // Start before or inside the turn so the motion crosses the curved part.
    std::uniform_real_distribution<double> s0(0.3, g.straight_before_m + 0.5 * g.turn_length_m);
    CarState x = car_state_on_lane(lane_, s0(rng), 0.15 * (trial % 3 - 1), 1.5);
    x[kXi] = 0.1 * ((trial % 5) - 2) / 2.0;
    x[kTheta] += x[kXi];
    x[kZeta] = 0.05 * ((trial % 4) - 1.5);
    CarControl u;
    u[kDzeta] = 0.1 * dz(rng);
    u[kAccel] = a(rng);
    CarState xn;
    for (int k = 0; k < kSteps; ++k) {
      bike.integrate(x, u, kSubstep, &xn);
      x = xn;
    }
    ASSERT_GT(x[kV], 0.0);
    const FrenetPose f = lane_.project(x[kPx], x[kPy], x[kTheta], x[kS]);
    EXPECT_NEAR(f.s_m, x[kS], kConsistencyTol) << "trial " << trial;
    EXPECT_NEAR(f.n_m, x[kN], kConsistencyTol) << "trial " << trial;
    EXPECT_NEAR(f.xi_rad, x[kXi], kConsistencyTol) << "trial " << trial;
    worst = std::max(
        {worst, std::abs(f.s_m - x[kS]), std::abs(f.n_m - x[kN]), std::abs(f.xi_rad - x[kXi])});
    // project_onto_lane writes exactly the projection.
    CarState y = x;
    bike.project_onto_lane(&y, x[kS]);
    EXPECT_EQ(y[kS], f.s_m);
    EXPECT_EQ(y[kN], f.n_m);
    EXPECT_EQ(y[kXi], f.xi_rad);
  }
  RecordProperty("worst_curvilinear_drift", std::to_string(worst));
  std::printf("[ info     ] worst (s, n, xi) drift from the projected pose after 1 s: %.3e\n",
              worst);
}

TEST_F(BicycleTest, PlannerStepsStayConsistentOverOneSecond) {
  // The same with the planner's own RK4 step (dt = 0.05 s, 20 steps).
  const Bicycle bike = MakeBicycle(Integrator::kRk4);
  const MergeGeometry& g = problem_.scenario().geometry;
  CarState x = car_state_on_lane(lane_, g.straight_before_m - 0.5, 0.1, 2.0);
  CarControl u;
  u[kDzeta] = 0.05;
  u[kAccel] = 0.5;
  const int steps = static_cast<int>(std::lround(1.0 / bike.params().dt_s));
  CarState xn;
  for (int k = 0; k < steps; ++k) {
    bike.step(x, u, &xn, nullptr, nullptr);
    x = xn;
  }
  const FrenetPose f = lane_.project(x[kPx], x[kPy], x[kTheta], x[kS]);
  EXPECT_NEAR(f.s_m, x[kS], kConsistencyTol);
  EXPECT_NEAR(f.n_m, x[kN], kConsistencyTol);
  EXPECT_NEAR(f.xi_rad, x[kXi], kConsistencyTol);
}

TEST_F(BicycleTest, RejectsBadParameters) {
  auto make = [&](double wheelbase, double dt, double scale) {
    BicycleParams p;
    p.wheelbase_m = wheelbase;
    p.dt_s = dt;
    p.min_curvilinear_scale = scale;
    return Bicycle(p, &lane_);
  };
  ExpectInvalidArgument([&] { make(0.0, 0.05, 0.2); }, "wheelbase_m must be > 0, got 0");
  ExpectInvalidArgument([&] { make(-0.33, 0.05, 0.2); }, "wheelbase_m must be > 0, got -0.33");
  ExpectInvalidArgument([&] { make(kNaN, 0.05, 0.2); }, "wheelbase_m must be > 0, got nan");
  ExpectInvalidArgument([&] { make(kInf, 0.05, 0.2); }, "wheelbase_m must be > 0, got inf");
  ExpectInvalidArgument([&] { make(0.33, 0.0, 0.2); }, "dt_s must be > 0, got 0");
  ExpectInvalidArgument([&] { make(0.33, -0.05, 0.2); }, "dt_s must be > 0, got -0.05");
  ExpectInvalidArgument([&] { make(0.33, kNaN, 0.2); }, "dt_s must be > 0, got nan");
  ExpectInvalidArgument([&] { make(0.33, 0.05, 0.0); }, "min_curvilinear_scale");
  ExpectInvalidArgument([&] { make(0.33, 0.05, 1.5); }, "got 1.5");
  ExpectInvalidArgument([&] { make(0.33, 0.05, kNaN); }, "got nan");
  ExpectInvalidArgument([&] { Bicycle(BicycleParams{}, nullptr); }, "lane");
  EXPECT_NO_THROW(make(0.33, 0.05, 1.0));
}

}  // namespace
}  // namespace mpog
