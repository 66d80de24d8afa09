// The merge's car game (CarGame<2>): every player's running and terminal cost expansion and the
// potential's against central finite differences, in every regime of the piecewise terms (the
// collision cost's smoothing band and its quadratic region, the soft limits and boundary
// hinges); the potential property along whole trajectories; the collision cost's symmetry and
// concavity; the decoupled linearisation; parameter validation.
#include "common/car_game.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>

#include "common/block_ops.h"
#include "common/merge.h"
#include "common/potential_game.h"

namespace mpog {
namespace {

using D = MergeDims;
using State = D::State;
using Control = D::Control;

constexpr double kFdStep = 1e-6;      // central differences of the value and of the gradient
constexpr double kGradTol = 1e-6;     // gradient vs FD of the value, scaled by 1 + |value|
constexpr double kHessTol = 1e-6;     // Hessian vs FD of the gradient, scaled by 1 + |entry|
constexpr double kKinkMargin = 1e-3;  // stay this far from every hinge and band edge
constexpr double kPotentialRelTol = 1e-9;
constexpr double kConcavityTol = 1e-12;
constexpr double kSymmetryTol = 1e-14;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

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

// Which regime of the piecewise cost terms a sample should exercise.
enum class Regime {
  kFree,                // collision inactive, no hinge active
  kCollisionBand,       // 0 < z < band: h = z^2 / (2 band)
  kCollisionQuadratic,  // z >= band: h = z - band / 2, quadratic and concave in the positions
  kLimits,              // soft speed, steering, control limits and the boundary hinges active
};

const char* Name(Regime r) {
  switch (r) {
    case Regime::kFree:
      return "free";
    case Regime::kCollisionBand:
      return "band";
    case Regime::kCollisionQuadratic:
      return "quadratic";
    case Regime::kLimits:
      return "limits";
  }
  return "?";
}

class CarGameTest : public ::testing::Test {
 protected:
  CarGameTest() : problem_(Params()) {}

  static MergeParams Params() {
    MergeParams p;
    // Distinct per-car weights and a non-unit terminal weight so a mix-up of players or of the
    // terminal scale shows up.
    p.costs[1].w_speed = 1.7;
    p.costs[1].target_speed_mps = 2.3;
    p.costs[1].w_centreline = 2.5;
    p.costs[0].terminal_weight = 3.0;
    p.costs[1].terminal_weight = 0.5;
    return p;
  }

  const MergeGame& game() const { return problem_.game(); }
  const CollisionParams& collision() const { return game().params().collision; }

  double CollisionZ(const State& x) const {
    const double dx = x[car::kPx] - x[D::state_offset(1) + car::kPx];
    const double dy = x[car::kPy] - x[D::state_offset(1) + car::kPy];
    const double d = collision().safe_distance_m;
    return d * d - (dx * dx + dy * dy);
  }

  // Distance of (x, u) to the nearest kink of any piecewise term (hinges and band edges).
  double KinkDistance(const State& x, const Control& u) const {
    double m = std::numeric_limits<double>::infinity();
    const double z = CollisionZ(x);
    m = std::min({m, std::abs(z), std::abs(z - collision().band_m2)});
    for (int i = 0; i < 2; ++i) {
      const CarCostParams& p = game().cost_params(i);
      const int o = D::state_offset(i), c = D::control_offset(i);
      const double n_max = 0.5 * game().bicycle(i).lane().width_m() - p.car_half_width_m;
      const double n = x[o + car::kN], v = x[o + car::kV], zeta = x[o + car::kZeta];
      const double dz = u[c + car::kDzeta], a = u[c + car::kAccel];
      m = std::min({m, std::abs(std::abs(n) - n_max), std::abs(v - p.max_speed_mps),
                    std::abs(v - p.min_speed_mps), std::abs(std::abs(zeta) - p.max_steer_rad),
                    std::abs(std::abs(dz) - p.soft_steer_rate_radps),
                    std::abs(a - p.soft_accel_max_mps2), std::abs(a - p.soft_accel_min_mps2)});
    }
    return m;
  }

  // A random joint state and control in the requested regime, away from every kink.
  void Sample(std::mt19937* rng, Regime regime, State* x, Control* u) const {
    std::uniform_real_distribution<double> unit(-1.0, 1.0);
    std::uniform_real_distribution<double> s_dist(0.5, 6.0);
    for (int attempt = 0; attempt < 1000; ++attempt) {
      for (int i = 0; i < 2; ++i) {
        const Lane& lane = problem_.scenario().lanes[i];
        const CarCostParams& p = game().cost_params(i);
        const double n_max = 0.5 * lane.width_m() - p.car_half_width_m;
        const bool limits = regime == Regime::kLimits;
        const double n =
            limits ? (unit(*rng) > 0 ? 1 : -1) * (n_max + 0.02 + 0.1 * std::abs(unit(*rng)))
                   : 0.9 * n_max * unit(*rng);
        double v = 1.5 + 1.2 * unit(*rng);
        if (limits)
          v = (i == 0) ? p.max_speed_mps + 0.3 + 0.2 * unit(*rng) : -0.2 + 0.1 * unit(*rng);
        const int o = D::state_offset(i);
        x->segment<car::kStateDim>(o) = car_state_on_lane(lane, s_dist(*rng), n, v);
        const double xi = 0.3 * unit(*rng);
        (*x)[o + car::kXi] = xi;
        (*x)[o + car::kTheta] += xi;
        const double zeta_mag = limits ? p.max_steer_rad + 0.05 + 0.05 * std::abs(unit(*rng))
                                       : 0.9 * p.max_steer_rad * std::abs(unit(*rng));
        (*x)[o + car::kZeta] = (unit(*rng) > 0 ? 1.0 : -1.0) * zeta_mag;
        const int c = D::control_offset(i);
        if (limits) {
          (*u)[c + car::kDzeta] = (unit(*rng) > 0 ? 1.0 : -1.0) *
                                  (p.soft_steer_rate_radps + 0.1 + 0.05 * std::abs(unit(*rng)));
          (*u)[c + car::kAccel] = i == 0 ? p.soft_accel_max_mps2 + 0.2 + 0.1 * std::abs(unit(*rng))
                                         : p.soft_accel_min_mps2 - 0.2 - 0.1 * std::abs(unit(*rng));
        } else {
          (*u)[c + car::kDzeta] = 2.5 * unit(*rng);
          (*u)[c + car::kAccel] = 2.5 * unit(*rng);
        }
      }
      // Place car 1 relative to car 0 for the collision regimes (the Cartesian positions are free
      // coordinates of the joint state; the curvilinear ones stay what they were).
      const double d = collision().safe_distance_m;
      const double band = collision().band_m2;
      double dist = -1.0;
      if (regime == Regime::kCollisionBand) {
        // z in (0, band): d^2 - band < dist^2 < d^2.
        std::uniform_real_distribution<double> z(0.05 * band, 0.95 * band);
        dist = std::sqrt(d * d - z(*rng));
      } else if (regime == Regime::kCollisionQuadratic) {
        std::uniform_real_distribution<double> r(0.05, std::sqrt(d * d - band) - 0.05);
        dist = r(*rng);
      } else {
        std::uniform_real_distribution<double> r(d + 0.05, d + 1.0);
        dist = r(*rng);
      }
      const double angle = 3.14159265358979 * unit(*rng);
      (*x)[D::state_offset(1) + car::kPx] = (*x)[car::kPx] + dist * std::cos(angle);
      (*x)[D::state_offset(1) + car::kPy] = (*x)[car::kPy] + dist * std::sin(angle);
      if (KinkDistance(*x, *u) > kKinkMargin) return;
    }
    FAIL() << "could not sample regime " << Name(regime);
  }

  MergeProblem problem_;
};

// Checks an expansion of a scalar function of (x, u) against central differences: the gradient
// against the value, the Hessian against the gradient (both of which the expansion provides).
using ValueFn = std::function<double(const State&, const Control&, CostExpansion<D>*)>;

void ExpectExpansionMatchesFiniteDifferences(const ValueFn& f, const State& x, const Control& u,
                                             bool terminal, const std::string& what) {
  CostExpansion<D> e;
  const double value = f(x, u, &e);
  EXPECT_EQ(value, e.value) << what;
  EXPECT_EQ(value, f(x, u, nullptr)) << what << ": value-only call differs";
  const double scale = 1.0 + std::abs(value);
  for (int j = 0; j < D::NX; ++j) {
    State xp = x, xm = x;
    xp[j] += kFdStep;
    xm[j] -= kFdStep;
    const double g_fd = (f(xp, u, nullptr) - f(xm, u, nullptr)) / (2.0 * kFdStep);
    EXPECT_NEAR(e.q[j], g_fd, kGradTol * scale) << what << ": q[" << j << "]";
    CostExpansion<D> ep, em;
    f(xp, u, &ep);
    f(xm, u, &em);
    const State col = (ep.q - em.q) / (2.0 * kFdStep);
    for (int i = 0; i < D::NX; ++i) {
      EXPECT_NEAR(e.Q(i, j), col[i], kHessTol * (1.0 + std::abs(col[i])))
          << what << ": Q(" << i << ", " << j << ")";
    }
    // The cost is separable: the control gradient does not move with the state.
    EXPECT_EQ(ep.r, em.r) << what << ": r depends on x[" << j << "]";
  }
  for (int j = 0; j < D::NU; ++j) {
    Control up = u, um = u;
    up[j] += kFdStep;
    um[j] -= kFdStep;
    const double g_fd = (f(x, up, nullptr) - f(x, um, nullptr)) / (2.0 * kFdStep);
    EXPECT_NEAR(e.r[j], g_fd, kGradTol * scale) << what << ": r[" << j << "]";
    CostExpansion<D> ep, em;
    f(x, up, &ep);
    f(x, um, &em);
    const Control col = (ep.r - em.r) / (2.0 * kFdStep);
    for (int i = 0; i < D::NU; ++i) {
      EXPECT_NEAR(e.R(i, j), col[i], kHessTol * (1.0 + std::abs(col[i])))
          << what << ": R(" << i << ", " << j << ")";
    }
    EXPECT_EQ(ep.q, em.q) << what << ": q depends on u[" << j << "]";
  }
  if (terminal) {
    EXPECT_TRUE(e.r.isZero(0.0)) << what;
    EXPECT_TRUE(e.R.isZero(0.0)) << what;
  }
  // Symmetric up to rounding (w ddh g_a g_b is evaluated in either order).
  EXPECT_LE((e.Q - e.Q.transpose()).cwiseAbs().maxCoeff(),
            kSymmetryTol * (1.0 + e.Q.cwiseAbs().maxCoeff()))
      << what << ": Q is not symmetric";
}

class CarGameRegimeTest : public CarGameTest, public ::testing::WithParamInterface<Regime> {};

TEST_P(CarGameRegimeTest, PlayerCostExpansionsMatchFiniteDifferences) {
  std::mt19937 rng(100 + static_cast<int>(GetParam()));
  for (int trial = 0; trial < 12; ++trial) {
    State x;
    Control u;
    Sample(&rng, GetParam(), &x, &u);
    for (int i = 0; i < 2; ++i) {
      const std::string what = std::string(Name(GetParam())) + " trial " + std::to_string(trial) +
                               " player " + std::to_string(i);
      ExpectExpansionMatchesFiniteDifferences(
          [&](const State& y, const Control& v, CostExpansion<D>* e) {
            return game().running_cost(i, 7, y, v, e);
          },
          x, u, false, what + " running");
      ExpectExpansionMatchesFiniteDifferences(
          [&](const State& y, const Control&, CostExpansion<D>* e) {
            return game().terminal_cost(i, y, e);
          },
          x, u, true, what + " terminal");
    }
  }
}

TEST_P(CarGameRegimeTest, PotentialExpansionsMatchFiniteDifferences) {
  const Ocp<D>& potential = game().potential();
  std::mt19937 rng(200 + static_cast<int>(GetParam()));
  for (int trial = 0; trial < 12; ++trial) {
    State x;
    Control u;
    Sample(&rng, GetParam(), &x, &u);
    const std::string what = std::string(Name(GetParam())) + " trial " + std::to_string(trial);
    ExpectExpansionMatchesFiniteDifferences(
        [&](const State& y, const Control& v, CostExpansion<D>* e) {
          return potential.running_cost(3, y, v, e);
        },
        x, u, false, what + " potential running");
    ExpectExpansionMatchesFiniteDifferences(
        [&](const State& y, const Control&, CostExpansion<D>* e) {
          return potential.terminal_cost(y, e);
        },
        x, u, true, what + " potential terminal");
  }
}

TEST_P(CarGameRegimeTest, SecondDifferencesOfTheValueMatchTheHessianDiagonal) {
  // Independent of the gradient: the Hessian's diagonal against second differences of the value.
  constexpr double kStep = 1e-4;
  constexpr double kTol = 1e-5;
  std::mt19937 rng(300 + static_cast<int>(GetParam()));
  for (int trial = 0; trial < 6; ++trial) {
    State x;
    Control u;
    Sample(&rng, GetParam(), &x, &u);
    for (int i = 0; i < 2; ++i) {
      CostExpansion<D> e;
      const double f0 = game().running_cost(i, 0, x, u, &e);
      for (int j = 0; j < D::NX; ++j) {
        State xp = x, xm = x;
        xp[j] += kStep;
        xm[j] -= kStep;
        const double dd = (game().running_cost(i, 0, xp, u, nullptr) - 2.0 * f0 +
                           game().running_cost(i, 0, xm, u, nullptr)) /
                          (kStep * kStep);
        EXPECT_NEAR(e.Q(j, j), dd, kTol * (1.0 + std::abs(dd))) << "player " << i << " j " << j;
      }
      for (int j = 0; j < D::NU; ++j) {
        Control up = u, um = u;
        up[j] += kStep;
        um[j] -= kStep;
        const double dd = (game().running_cost(i, 0, x, up, nullptr) - 2.0 * f0 +
                           game().running_cost(i, 0, x, um, nullptr)) /
                          (kStep * kStep);
        EXPECT_NEAR(e.R(j, j), dd, kTol * (1.0 + std::abs(dd))) << "player " << i << " j " << j;
      }
    }
  }
}

TEST_P(CarGameRegimeTest, RegimeIsWhatItClaims) {
  // Guards the sampler: the collision term is active exactly in the collision regimes, and the
  // soft limits contribute in the limits regime.
  std::mt19937 rng(400 + static_cast<int>(GetParam()));
  for (int trial = 0; trial < 20; ++trial) {
    State x;
    Control u;
    Sample(&rng, GetParam(), &x, &u);
    const double z = CollisionZ(x);
    const double c = game().coupling(0, 1, x, false, nullptr);
    switch (GetParam()) {
      case Regime::kCollisionBand:
        EXPECT_GT(z, 0.0);
        EXPECT_LT(z, collision().band_m2);
        EXPECT_NEAR(c, collision().weight * z * z / (2.0 * collision().band_m2), 1e-12);
        break;
      case Regime::kCollisionQuadratic:
        EXPECT_GT(z, collision().band_m2);
        EXPECT_NEAR(c, collision().weight * (z - 0.5 * collision().band_m2), 1e-12);
        break;
      case Regime::kFree:
      case Regime::kLimits:
        EXPECT_LT(z, 0.0);
        EXPECT_EQ(c, 0.0);
        break;
    }
    if (GetParam() == Regime::kLimits) {
      // The self cost exceeds the sum of its plain quadratic terms by the hinges.
      for (int i = 0; i < 2; ++i) {
        const CarCostParams& p = game().cost_params(i);
        const int o = D::state_offset(i), oc = D::control_offset(i);
        const double quadratic = p.w_centreline * x[o + car::kN] * x[o + car::kN] +
                                 p.w_heading * x[o + car::kXi] * x[o + car::kXi] +
                                 p.w_speed * std::pow(x[o + car::kV] - p.target_speed_mps, 2) +
                                 p.w_steer_rate * u[oc + car::kDzeta] * u[oc + car::kDzeta] +
                                 p.w_accel * u[oc + car::kAccel] * u[oc + car::kAccel];
        EXPECT_GT(game().self_running(i, 0, x, u, nullptr), quadratic + 1e-3);
      }
    }
  }
}

std::string RegimeName(const ::testing::TestParamInfo<Regime>& param) {
  return Name(param.param);
}

INSTANTIATE_TEST_SUITE_P(Regimes, CarGameRegimeTest,
                         ::testing::Values(Regime::kFree, Regime::kCollisionBand,
                                           Regime::kCollisionQuadratic, Regime::kLimits),
                         RegimeName);

TEST_F(CarGameTest, RunningAndTerminalCostsAreSelfPlusCoupling) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 20; ++trial) {
    State x;
    Control u;
    Sample(&rng, trial % 2 ? Regime::kCollisionQuadratic : Regime::kCollisionBand, &x, &u);
    const double c01 = game().coupling(0, 1, x, false, nullptr);
    EXPECT_GT(c01, 0.0);
    for (int i = 0; i < 2; ++i) {
      EXPECT_DOUBLE_EQ(game().running_cost(i, 0, x, u, nullptr),
                       game().self_running(i, 0, x, u, nullptr) + c01);
      EXPECT_DOUBLE_EQ(
          game().terminal_cost(i, x, nullptr),
          game().self_terminal(i, x, nullptr) + game().coupling(0, 1, x, true, nullptr));
    }
    EXPECT_DOUBLE_EQ(
        game().potential().running_cost(0, x, u, nullptr),
        game().self_running(0, 0, x, u, nullptr) + game().self_running(1, 0, x, u, nullptr) + c01);
    // The terminal cost is the state part of the running cost scaled by terminal_weight.
    Control zero = Control::Zero();
    const double state_part0 = game().self_running(0, 0, x, zero, nullptr);
    EXPECT_NEAR(game().self_terminal(0, x, nullptr),
                game().cost_params(0).terminal_weight * state_part0, 1e-12 * (1 + state_part0));
  }
}

TEST_F(CarGameTest, PotentialChangesExactlyAsEachPlayersCostUnderUnilateralDeviations) {
  // Both cars start close to the merge point so the collision term is active along the rollout.
  const MergeState x0 = problem_.symmetric_start(0.6, 2.0);
  const int T = game().horizon();
  Trajectory<D> base(T);
  base.x[0] = x0;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  for (int t = 0; t < T; ++t) {
    base.u[t][car::kDzeta] = 0.3 * unit(rng);
    base.u[t][car::kAccel] = 0.5 * unit(rng);
    base.u[t][D::control_offset(1) + car::kDzeta] = 0.3 * unit(rng);
    base.u[t][D::control_offset(1) + car::kAccel] = 0.5 * unit(rng);
  }
  rollout(game(), &base);
  int collision_steps = 0;
  for (int t = 0; t <= T; ++t) collision_steps += CollisionZ(base.x[t]) > 0.0 ? 1 : 0;
  ASSERT_GT(collision_steps, 3) << "the coupling must take part in the check";

  const double P0 = ocp_cost(game().potential(), base);
  const double J0[2] = {player_cost(game(), 0, base), player_cost(game(), 1, base)};
  double worst = 0.0;
  double largest_other_mismatch = 0.0;
  for (int i = 0; i < 2; ++i) {
    for (int trial = 0; trial < 20; ++trial) {
      const double scale = std::pow(10.0, -3.0 + 3.0 * (trial % 4) / 3.0);  // 1e-3 .. 1
      Trajectory<D> dev = base;
      for (int t = 0; t < T; ++t) {
        for (int k = 0; k < car::kControlDim; ++k) {
          dev.u[t][D::control_offset(i) + k] += scale * unit(rng);
        }
      }
      rollout(game(), &dev);
      const double dP = ocp_cost(game().potential(), dev) - P0;
      const double dJ = player_cost(game(), i, dev) - J0[i];
      const double dJ_other = player_cost(game(), 1 - i, dev) - J0[1 - i];
      const double ref = std::abs(P0) + std::abs(J0[i]) + std::abs(dP);
      EXPECT_NEAR(dJ, dP, kPotentialRelTol * ref) << "player " << i << " trial " << trial;
      worst = std::max(worst, std::abs(dJ - dP) / ref);
      largest_other_mismatch = std::max(largest_other_mismatch, std::abs(dJ_other - dP));
    }
  }
  // The check has teeth: the *other* player's cost does not follow the potential.
  EXPECT_GT(largest_other_mismatch, 1e-3);
  RecordProperty("worst_potential_mismatch_rel", std::to_string(worst));
}

TEST_F(CarGameTest, CollisionCostIsSymmetric) {
  std::mt19937 rng(12);
  for (int trial = 0; trial < 40; ++trial) {
    State x;
    Control u;
    Sample(&rng, trial % 2 ? Regime::kCollisionQuadratic : Regime::kCollisionBand, &x, &u);
    CostExpansion<D> e01, e10;
    const double c01 = game().coupling(0, 1, x, false, &e01);
    const double c10 = game().coupling(1, 0, x, false, &e10);
    EXPECT_EQ(c01, c10);
    EXPECT_EQ(e01.q, e10.q);
    EXPECT_EQ(e01.Q, e10.Q);
    EXPECT_EQ(c01, game().coupling(0, 1, x, true, nullptr));
    // Swapping the cars' positions leaves the value unchanged and swaps the gradient blocks.
    State swapped = x;
    for (const int k : {car::kPx, car::kPy}) {
      std::swap(swapped[k], swapped[D::state_offset(1) + k]);
    }
    CostExpansion<D> es;
    EXPECT_DOUBLE_EQ(game().coupling(0, 1, swapped, false, &es), c01);
    for (const int k : {car::kPx, car::kPy}) {
      EXPECT_NEAR(es.q[k], e01.q[D::state_offset(1) + k], 1e-12);
      EXPECT_NEAR(es.q[D::state_offset(1) + k], e01.q[k], 1e-12);
    }
    // Translation invariance: the gradient blocks are opposite.
    for (const int k : {car::kPx, car::kPy}) {
      EXPECT_NEAR(e01.q[k] + e01.q[D::state_offset(1) + k], 0.0, 1e-12);
    }
    // It only touches the four position coordinates.
    for (int k = 0; k < D::NX; ++k) {
      const bool position = k == car::kPx || k == car::kPy || k == D::state_offset(1) + car::kPx ||
                            k == D::state_offset(1) + car::kPy;
      if (!position) {
        EXPECT_EQ(e01.q[k], 0.0) << k;
        EXPECT_TRUE(e01.Q.row(k).isZero(0.0)) << k;
      }
    }
  }
}

// The 4x4 Hessian of the collision term over (px_i, py_i, px_j, py_j).
Eigen::Matrix4d PositionHessian(const CostExpansion<D>& e) {
  const int idx[4] = {car::kPx, car::kPy, D::state_offset(1) + car::kPx,
                      D::state_offset(1) + car::kPy};
  Eigen::Matrix4d H;
  for (int a = 0; a < 4; ++a) {
    for (int b = 0; b < 4; ++b) H(a, b) = e.Q(idx[a], idx[b]);
  }
  return H;
}

TEST_F(CarGameTest, CollisionCostIsConcaveInItsQuadraticRegion) {
  std::mt19937 rng(13);
  for (int trial = 0; trial < 50; ++trial) {
    State x;
    Control u;
    Sample(&rng, Regime::kCollisionQuadratic, &x, &u);
    CostExpansion<D> e;
    game().coupling(0, 1, x, false, &e);
    const Eigen::Matrix4d H = PositionHessian(e);
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> eig(H);
    EXPECT_LE(eig.eigenvalues().maxCoeff(), kConcavityTol) << "trial " << trial;
    // w (d^2 - |p_i - p_j|^2): eigenvalues -4w (relative motion, twice) and 0 (common motion).
    EXPECT_NEAR(eig.eigenvalues().minCoeff(), -4.0 * collision().weight, 1e-9);
    // Concavity along random segments, from values only.
    std::normal_distribution<double> g(0.0, 1.0);
    Eigen::Vector4d dir;
    for (int k = 0; k < 4; ++k) dir[k] = g(rng);
    dir *= 0.01 / dir.norm();
    State xp = x, xm = x;
    const int idx[4] = {car::kPx, car::kPy, D::state_offset(1) + car::kPx,
                        D::state_offset(1) + car::kPy};
    for (int k = 0; k < 4; ++k) {
      xp[idx[k]] += dir[k];
      xm[idx[k]] -= dir[k];
    }
    ASSERT_GT(CollisionZ(xp), collision().band_m2);
    ASSERT_GT(CollisionZ(xm), collision().band_m2);
    const double mid = game().coupling(0, 1, x, false, nullptr);
    EXPECT_LE(0.5 * (game().coupling(0, 1, xp, false, nullptr) +
                     game().coupling(0, 1, xm, false, nullptr)),
              mid + 1e-12);
  }
}

TEST_F(CarGameTest, CollisionCostIsNotConcaveInItsSmoothingBand) {
  // For the record (the file comment of car_game.h says "concave ... where it is active"): in the
  // band 0 < z < band the smoothing h = z^2 / (2 band) makes the cost convex along the relative
  // position, with Hessian eigenvalue w (4 |r|^2 - 2 z) / band > 0 there.
  std::mt19937 rng(14);
  for (int trial = 0; trial < 20; ++trial) {
    State x;
    Control u;
    Sample(&rng, Regime::kCollisionBand, &x, &u);
    CostExpansion<D> e;
    game().coupling(0, 1, x, false, &e);
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> eig(PositionHessian(e));
    const double z = CollisionZ(x);
    const double r2 = collision().safe_distance_m * collision().safe_distance_m - z;
    const double expected = 2.0 * collision().weight * (4.0 * r2 - 2.0 * z) / collision().band_m2;
    EXPECT_NEAR(eig.eigenvalues().maxCoeff(), expected, 1e-9 * expected);
  }
}

TEST_F(CarGameTest, LinearizationIsDecoupledAndMatchesEachBicycle) {
  std::mt19937 rng(15);
  for (int trial = 0; trial < 20; ++trial) {
    State x;
    Control u;
    Sample(&rng, Regime::kFree, &x, &u);
    Linearization<D> lin;
    State xn, xn_value_only;
    game().step(0, x, u, &xn, &lin);
    game().step(0, x, u, &xn_value_only, nullptr);
    EXPECT_EQ(xn, xn_value_only);
    EXPECT_TRUE(blockdiag::is_decoupled<D>(lin.A, lin.B)) << "trial " << trial;
    for (int i = 0; i < 2; ++i) {
      CarState xi_next;
      CarStateJacobian A;
      CarInputJacobian B;
      game().bicycle(i).step(x.segment<car::kStateDim>(D::state_offset(i)),
                             u.segment<car::kControlDim>(D::control_offset(i)), &xi_next, &A, &B);
      EXPECT_EQ(xn.segment<car::kStateDim>(D::state_offset(i)), xi_next);
      EXPECT_EQ(
          (lin.A.block<car::kStateDim, car::kStateDim>(D::state_offset(i), D::state_offset(i))), A);
      EXPECT_EQ(
          (lin.B.block<car::kStateDim, car::kControlDim>(D::state_offset(i), D::control_offset(i))),
          B);
    }
    // The predicate itself can fail.
    Linearization<D> coupled = lin;
    coupled.A(0, D::state_offset(1)) = 1e-300;
    EXPECT_FALSE(blockdiag::is_decoupled<D>(coupled.A, coupled.B));
    coupled = lin;
    coupled.B(D::state_offset(1) + car::kV, D::control_offset(0) + car::kAccel) = 1.0;
    EXPECT_FALSE(blockdiag::is_decoupled<D>(coupled.A, coupled.B));
  }
}

TEST_F(CarGameTest, ControlBoundsComeFromTheCostParameters) {
  for (int i = 0; i < 2; ++i) {
    const CarCostParams& p = game().cost_params(i);
    const int o = D::control_offset(i);
    EXPECT_EQ(game().control_lower()[o + car::kDzeta], -p.steer_rate_bound_radps);
    EXPECT_EQ(game().control_upper()[o + car::kDzeta], p.steer_rate_bound_radps);
    EXPECT_EQ(game().control_lower()[o + car::kAccel], p.accel_min_bound_mps2);
    EXPECT_EQ(game().control_upper()[o + car::kAccel], p.accel_max_bound_mps2);
  }
  EXPECT_EQ(game().potential().control_lower(), game().control_lower());
  EXPECT_EQ(game().potential().control_upper(), game().control_upper());
  EXPECT_EQ(game().potential().horizon(), game().horizon());
}

TEST_F(CarGameTest, RejectsBadParameters) {
  const MergeScenario& sc = problem_.scenario();
  const std::array<const Lane*, 2> lanes = {&sc.lanes[0], &sc.lanes[1]};
  const std::array<CarCostParams, 2> costs = {CarCostParams{}, CarCostParams{}};
  auto make_game = [&](const CarGameParams& gp, const std::array<CarCostParams, 2>& c) {
    return MergeGame(gp, lanes, c);
  };
  auto with_game = [&](auto edit) {
    CarGameParams gp;
    edit(&gp);
    return [&, gp] { make_game(gp, costs); };
  };
  auto with_cost = [&](int index, auto edit) {
    std::array<CarCostParams, 2> c = costs;
    edit(&c[index]);
    return [&, c] { make_game(CarGameParams{}, c); };
  };
  ExpectInvalidArgument(with_game([](CarGameParams* p) { p->horizon = 0; }),
                        "horizon must be > 0, got 0");
  ExpectInvalidArgument(with_game([](CarGameParams* p) { p->horizon = -4; }),
                        "horizon must be > 0, got -4");
  ExpectInvalidArgument(with_game([](CarGameParams* p) { p->collision.band_m2 = 0.0; }),
                        "band_m2 must be > 0, got 0");
  ExpectInvalidArgument(with_game([](CarGameParams* p) { p->collision.band_m2 = -0.25; }),
                        "band_m2 must be > 0, got -0.25");
  ExpectInvalidArgument(with_game([](CarGameParams* p) { p->collision.band_m2 = kNaN; }),
                        "band_m2 must be > 0, got nan");
  ExpectInvalidArgument(with_game([](CarGameParams* p) { p->collision.weight = -1.5; }),
                        "weight must be >= 0, got -1.5");
  ExpectInvalidArgument(with_game([](CarGameParams* p) { p->collision.safe_distance_m = 0.0; }),
                        "safe_distance_m must be > 0, got 0");
  ExpectInvalidArgument(with_game([](CarGameParams* p) { p->bicycle.dt_s = -0.05; }),
                        "dt_s must be > 0, got -0.05");
  ExpectInvalidArgument(with_cost(0, [](CarCostParams* p) { p->w_speed = -2.0; }), "got -2");
  ExpectInvalidArgument(with_cost(1, [](CarCostParams* p) { p->w_boundary = -7.0; }),
                        "car 1: cost weights and limits must be finite and >= 0, got -7");
  ExpectInvalidArgument(with_cost(0, [](CarCostParams* p) { p->w_centreline = kNaN; }), "got nan");
  ExpectInvalidArgument(with_cost(0, [](CarCostParams* p) { p->w_accel = 0.0; }), "w_accel=0");
  ExpectInvalidArgument(with_cost(0, [](CarCostParams* p) { p->accel_min_bound_mps2 = 0.5; }),
                        "acceleration bounds must bracket 0, got [0.5, 3]");
  ExpectInvalidArgument(with_cost(1, [](CarCostParams* p) { p->accel_max_bound_mps2 = -1.0; }),
                        "car 1: acceleration bounds must bracket 0, got [-3, -1]");
  ExpectInvalidArgument(with_cost(0, [](CarCostParams* p) { p->accel_max_bound_mps2 = 0.0; }),
                        "got [-3, 0]");
  ExpectInvalidArgument(with_cost(0, [](CarCostParams* p) { p->min_speed_mps = 3.5; }),
                        "min_speed_mps 3.5 must be < max_speed_mps 3");
  // Through the merge problem as well.
  MergeParams mp;
  mp.game.horizon = 0;
  ExpectInvalidArgument([&] { MergeProblem bad(mp); }, "horizon must be > 0, got 0");
  mp = MergeParams();
  mp.game.collision.band_m2 = -1.0;
  ExpectInvalidArgument([&] { MergeProblem bad(mp); }, "band_m2 must be > 0, got -1");
  EXPECT_NO_THROW(make_game(CarGameParams{}, costs));
}

TEST_F(CarGameTest, RejectsNonFiniteLimits) {
  // Every cost parameter must be finite: a NaN soft acceleration limit would make the cost NaN
  // whenever it is evaluated, an infinite hard bound would reach the box QP.
  const MergeScenario& sc = problem_.scenario();
  const std::array<const Lane*, 2> lanes = {&sc.lanes[0], &sc.lanes[1]};
  const double kInf = std::numeric_limits<double>::infinity();
  for (int which = 0; which < 5; ++which) {
    std::array<CarCostParams, 2> c = {CarCostParams{}, CarCostParams{}};
    CarCostParams& p = c[1];
    double* fields[] = {&p.soft_accel_min_mps2, &p.soft_accel_max_mps2, &p.accel_min_bound_mps2,
                        &p.accel_max_bound_mps2, &p.min_speed_mps};
    const bool lower = which == 0 || which == 2 || which == 4;
    *fields[which] = which < 2 ? kNaN : (lower ? -kInf : kInf);
    ExpectInvalidArgument([&] { MergeGame(CarGameParams{}, lanes, c); }, "car 1");
    ExpectInvalidArgument([&] { MergeGame(CarGameParams{}, lanes, c); },
                          which < 2 ? "got nan" : "inf");
  }
}

// ---- A fixed car (a non-player its own stack has stopped) and the barrier against it ----------

TEST_F(CarGameTest, AFixedCarBrakesToAStandstillWhateverItsControls) {
  MergeGame fixed(game());
  fixed.set_fixed(1, true);
  EXPECT_EQ(fixed.fixed_mask(), 2u);
  EXPECT_EQ(game().fixed_mask(), 0u);  // a copy: the original is untouched
  const double dt = fixed.params().bicycle.dt_s;
  const double decel = fixed.params().fixed_decel_mps2;
  std::mt19937 rng(21);
  std::uniform_real_distribution<double> ctl(-2.5, 2.5);
  State x;
  Control u;
  Sample(&rng, Regime::kFree, &x, &u);
  x[D::state_offset(1) + car::kV] = 1.0;
  const int o1 = D::state_offset(1);
  double v_prev = x[o1 + car::kV];
  for (int t = 0; t < 30; ++t) {
    Control u1 = u, u2 = u;
    for (int j = 0; j < car::kControlDim; ++j) {
      u1[D::control_offset(1) + j] = ctl(rng);
      u2[D::control_offset(1) + j] = ctl(rng);
    }
    State xn1, xn2;
    Linearization<D> lin;
    fixed.step(t, x, u1, &xn1, &lin);
    fixed.step(t, x, u2, &xn2, nullptr);
    // Its own controls do not matter; the free car's step is the bicycle's.
    EXPECT_EQ(xn1, xn2) << "t " << t;
    EXPECT_TRUE(
        (lin.B.block<car::kStateDim, car::kControlDim>(o1, D::control_offset(1))).isZero(0));
    const double v = xn1[o1 + car::kV];
    EXPECT_NEAR(v, std::max(0.0, v_prev - decel * dt), 1e-12) << "t " << t;
    EXPECT_EQ(xn1[o1 + car::kZeta], x[o1 + car::kZeta]);  // steering held
    // The Jacobian of the discrete map against central differences (also where it stops).
    for (int j = 0; j < D::NX; ++j) {
      State xp = x, xm = x, yp, ym;
      xp[j] += kFdStep;
      xm[j] -= kFdStep;
      fixed.step(t, xp, u1, &yp, nullptr);
      fixed.step(t, xm, u1, &ym, nullptr);
      const State col = (yp - ym) / (2.0 * kFdStep);
      if (j == o1 + car::kV && std::abs(x[o1 + car::kV] - decel * dt) < 2 * kFdStep) continue;
      if (j == o1 + car::kV && x[o1 + car::kV] < 2 * kFdStep) continue;  // the standstill kink
      for (int i = 0; i < D::NX; ++i) {
        EXPECT_NEAR(lin.A(i, j), col[i], 1e-6 * (1.0 + std::abs(col[i])))
            << "t " << t << " A(" << i << ", " << j << ")";
      }
    }
    v_prev = v;
    x = xn1;
  }
  EXPECT_EQ(x[o1 + car::kV], 0.0);
}

// Places car 1 at `dist` from car 0 (as Sample does), away from every kink of the soft cost.
State AtDistance(const State& x0, double dist, double angle) {
  State x = x0;
  x[D::state_offset(1) + car::kPx] = x[car::kPx] + dist * std::cos(angle);
  x[D::state_offset(1) + car::kPy] = x[car::kPy] + dist * std::sin(angle);
  return x;
}

TEST_F(CarGameTest, TheBarrierActsOnlyAgainstAFixedCarAndItsExpansionsMatchFiniteDifferences) {
  MergeGame fixed(game());
  fixed.set_fixed(1, true);
  const CollisionParams& c = collision();
  const double safe = c.safe_distance_m;
  const double da = safe + c.barrier_band_m;
  const double ga = da * da - safe * safe;
  const double d_delta = std::sqrt(safe * safe + c.barrier_relax * ga);  // log part below it
  std::mt19937 rng(22);
  std::uniform_real_distribution<double> angle(-3.14, 3.14);
  // Log part, relaxed part (inside the safe distance: the soft cost is active too, away from its
  // band edge) and beyond the activation.
  const std::array<std::pair<double, double>, 3> ranges = {
      {{d_delta + 0.005, da - 0.005},
       {0.2, std::sqrt(safe * safe - c.band_m2) - 0.02},
       {da + 0.01, da + 0.5}}};
  for (std::size_t r = 0; r < ranges.size(); ++r) {
    std::uniform_real_distribution<double> dist(ranges[r].first, ranges[r].second);
    for (int trial = 0; trial < 10; ++trial) {
      State x;
      Control u;
      Sample(&rng, Regime::kFree, &x, &u);
      x = AtDistance(x, dist(rng), angle(rng));
      const double with = fixed.coupling(0, 1, x, false, nullptr);
      const double without = game().coupling(0, 1, x, false, nullptr);
      double b1 = 0, b2 = 0;
      const double dx = x[car::kPx] - x[D::state_offset(1) + car::kPx];
      const double dy = x[car::kPy] - x[D::state_offset(1) + car::kPy];
      const double b = collision_barrier(c, dx * dx + dy * dy, &b1, &b2);
      EXPECT_NEAR(with, without + b, 1e-12 * (1.0 + std::abs(with)));
      EXPECT_EQ(fixed.coupling(1, 0, x, false, nullptr), with);  // symmetric
      if (r < 2) {
        EXPECT_GT(b, 0.0) << "range " << r;
      } else {
        EXPECT_EQ(b, 0.0);
      }
      const std::string what = "range " + std::to_string(r) + " trial " + std::to_string(trial);
      ExpectExpansionMatchesFiniteDifferences(
          [&](const State& y, const Control& v, CostExpansion<D>* e) {
            return fixed.running_cost(0, 2, y, v, e);
          },
          x, u, false, what + " player 0");
      ExpectExpansionMatchesFiniteDifferences(
          [&](const State& y, const Control& v, CostExpansion<D>* e) {
            return fixed.potential().running_cost(2, y, v, e);
          },
          x, u, false, what + " potential");
    }
  }
}

TEST_F(CarGameTest, TheBarrierIsSmoothAtItsJoinsAndGrowsTowardTheSafeDistance) {
  const CollisionParams& c = collision();
  const double safe2 = c.safe_distance_m * c.safe_distance_m;
  const double da = c.safe_distance_m + c.barrier_band_m;
  const double ga = da * da - safe2;
  const double delta = c.barrier_relax * ga;
  constexpr double kEps = 1e-9;
  double b1l, b2l, b1r, b2r;
  // Zero with zero slope at the activation.
  const double at_a = collision_barrier(c, safe2 + ga - kEps, &b1l, &b2l);
  EXPECT_NEAR(at_a, 0.0, 1e-12);
  EXPECT_NEAR(b1l, 0.0, 1e-6);
  EXPECT_EQ(collision_barrier(c, safe2 + ga + kEps, &b1r, &b2r), 0.0);
  // Value, slope and curvature continuous where the quadratic takes over.
  const double below = collision_barrier(c, safe2 + delta - kEps, &b1l, &b2l);
  const double above = collision_barrier(c, safe2 + delta + kEps, &b1r, &b2r);
  EXPECT_NEAR(below, above, 1e-6);
  EXPECT_NEAR(b1l, b1r, 1e-6 * std::abs(b1r));
  EXPECT_NEAR(b2l, b2r, 1e-6 * b2r);
  // Strictly decreasing in r2 on the active part: it pushes the cars apart, ever harder.
  double prev = std::numeric_limits<double>::infinity();
  for (double r2 = 0.0; r2 < safe2 + ga; r2 += 0.01) {
    double d1, d2;
    const double v = collision_barrier(c, r2, &d1, &d2);
    EXPECT_LT(v, prev) << "r2 " << r2;
    EXPECT_LT(d1, 0.0) << "r2 " << r2;
    prev = v;
  }
  // Off with a zero weight; bad parameters are refused.
  CollisionParams off = c;
  off.barrier_weight = 0.0;
  double d1, d2;
  EXPECT_EQ(collision_barrier(off, 0.5 * safe2, &d1, &d2), 0.0);
  const MergeScenario& sc = problem_.scenario();
  const std::array<const Lane*, 2> lanes = {&sc.lanes[0], &sc.lanes[1]};
  const std::array<CarCostParams, 2> costs = {CarCostParams{}, CarCostParams{}};
  CarGameParams gp;
  gp.collision.barrier_relax = 1.0;
  ExpectInvalidArgument([&] { MergeGame(gp, lanes, costs); }, "barrier_relax must be in (0, 1)");
  gp = CarGameParams();
  gp.collision.barrier_band_m = 0.0;
  ExpectInvalidArgument([&] { MergeGame(gp, lanes, costs); }, "barrier_band_m must be > 0, got 0");
  gp = CarGameParams();
  gp.fixed_decel_mps2 = -1.0;
  ExpectInvalidArgument([&] { MergeGame(gp, lanes, costs); }, "fixed_decel_mps2 must be > 0");
}

}  // namespace
}  // namespace mpog
