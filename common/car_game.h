// N cars, each a hybrid Cartesian-curvilinear bicycle on its own lane, with the paper's costs
// (Section V): stay near the centreline, track a target speed, soft road-boundary constraint,
// control effort, soft limits on speed, steering and controls, and the symmetric soft collision
// cost on Cartesian positions. The collision cost is concave in the relative position where it is
// active, which is what gives the merge its two local Nash equilibria (who passes first).
//
// Beyond the paper (docs/core.md, "A stopped car"): a car can be fixed (set_fixed): a non-player
// whose trajectory is fixed (it brakes at fixed_decel_mps2 to a standstill, steering held,
// whatever its controls), as the farm models a car its own stack has stopped. Between a fixed car
// and any other, a symmetric relaxed log barrier, active only within barrier_band_m of the safe
// distance, makes the safe distance a constraint, so that avoidance binds where the soft cost
// alone does not (the soft cost's worth is bounded; a player's speed cost for stopping behind a
// stopped car is not, and with only contact kept out the cheaper plan is to squeeze past off the
// road). Between two players the paper's soft cost alone acts, as in the paper: the barrier
// there stalls the equilibrium solves (measured: docs/core.md).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "common/bicycle.h"
#include "common/check.h"
#include "common/potential_game.h"
#include "common/vehicle.h"

namespace mpog {

// One car's own cost. Every term is per planner step (not multiplied by dt).
struct CarCostParams {
  double target_speed_mps = 2.0;
  double w_speed = 1.0;       // (v - v_target)^2
  double w_centreline = 2.0;  // n^2
  double w_heading = 1.0;     // xi^2 (heading relative to the lane)
  double car_half_width_m = 0.155;
  double w_boundary = 100.0;   // hinge^2 beyond lane_width/2 - car_half_width
  double w_steer_rate = 0.1;   // dzeta^2
  double w_accel = 0.2;        // a^2
  double min_speed_mps = 0.0;  // soft speed limits
  double max_speed_mps = 3.0;
  double w_speed_limit = 100.0;
  double max_steer_rad = vehicle::kMaxSteerRad;  // soft steering limit
  double w_steer_limit = 100.0;
  double soft_steer_rate_radps = 3.0;  // soft control limits (inside the hard bounds below)
  double soft_accel_min_mps2 = -2.7;
  double soft_accel_max_mps2 = 2.7;
  double w_control_limit = 100.0;
  double terminal_weight = 1.0;  // Phi = terminal_weight * (state terms at x_T)
  // Hard control bounds (iLQR's box and the NLopt backend's bounds).
  double steer_rate_bound_radps = 3.2;
  double accel_min_bound_mps2 = -3.0;
  double accel_max_bound_mps2 = 3.0;
};

// The symmetric soft collision cost between two cars: with z = d_safe^2 - |p_i - p_j|^2,
// c = w * h(z), h a smoothed hinge: 0 for z <= 0, z^2/(2 band) on (0, band), z - band/2 beyond.
// Where z >= band the cost is w (d_safe^2 - d^2): quadratic and concave in the positions.
//
// The barrier (only between a fixed car and another, CarGame::set_fixed) makes the safe distance a
// constraint: on g = |p_i - p_j|^2 - safe_distance_m^2, with g_a = (safe_distance_m +
// barrier_band_m)^2 - safe_distance_m^2 and delta = barrier_relax * g_a,
// b = mu (-ln(g / g_a) + g / g_a - 1) on [delta, g_a) (zero with zero slope at g_a, unbounded
// toward the safe distance), 0 beyond g_a, and below delta the quadratic that continues b, b', b''
// from delta (finite inside the safe distance, so an infeasible start still has a descent
// direction). barrier_weight = 0 turns it off.
struct CollisionParams {
  double safe_distance_m = 1.0;
  double weight = 4.0;
  double band_m2 = 0.1;
  double barrier_band_m = 0.2;
  double barrier_weight = 1.0;  // mu, per planner step
  double barrier_relax = 0.01;
};

// The barrier of CollisionParams as a function of r2 = |p_i - p_j|^2: value, d/dr2, d2/dr2^2.
inline double collision_barrier(const CollisionParams& c, double r2, double* d1, double* d2) {
  *d1 = 0.0;
  *d2 = 0.0;
  if (c.barrier_weight <= 0.0) return 0.0;
  const double dmin2 = c.safe_distance_m * c.safe_distance_m;
  const double da = c.safe_distance_m + c.barrier_band_m;
  const double ga = da * da - dmin2;
  const double g = r2 - dmin2;
  if (g >= ga) return 0.0;
  const double mu = c.barrier_weight;
  const double delta = c.barrier_relax * ga;
  if (g >= delta) {
    *d1 = mu * (-1.0 / g + 1.0 / ga);
    *d2 = mu / (g * g);
    return mu * (-std::log(g / ga) + g / ga - 1.0);
  }
  const double b0 = mu * (-std::log(delta / ga) + delta / ga - 1.0);
  const double b1 = mu * (-1.0 / delta + 1.0 / ga);
  const double b2 = mu / (delta * delta);
  const double e = g - delta;
  *d1 = b1 + b2 * e;
  *d2 = b2;
  return b0 + b1 * e + 0.5 * b2 * e * e;
}

struct CarGameParams {
  int horizon = 60;
  BicycleParams bicycle;
  CollisionParams collision;
  // A fixed car's deceleration to its standstill (set_fixed).
  double fixed_decel_mps2 = 2.5;
};

// The control of a fixed car (CarGame::set_fixed) at state x: steering held, braking at decel_mps2
// until it stands (the last step's deceleration is v / dt, so it stops at v = 0 exactly).
inline CarControl fixed_car_control(const CarState& x, double decel_mps2, double dt_s) {
  CarControl u;
  u[car::kDzeta] = 0.0;
  u[car::kAccel] = -std::min(decel_mps2, std::max(0.0, x[car::kV]) / dt_s);
  return u;
}

// The steering rate of the modes' initial rollouts (common/merge.h, common/car_problem.h): toward
// the lane's steady-state angle atan(L kappa), corrected by the lateral and heading errors, within
// the steering limit, reached with a 0.1 s time constant and within the soft steering-rate limit.
inline double lane_keeping_steer_rate(const Bicycle& bike, const CarCostParams& cost,
                                      const CarState& x) {
  constexpr double kLateralGain = 1.0;  // rad per m
  constexpr double kHeadingGain = 1.0;  // rad per rad
  constexpr double kSteerTimeConstant_s = 0.1;
  const double kappa = bike.lane().curvature(x[car::kS], nullptr);
  double zeta_ref = std::atan(bike.params().wheelbase_m * kappa) - kLateralGain * x[car::kN] -
                    kHeadingGain * x[car::kXi];
  zeta_ref = std::clamp(zeta_ref, -cost.max_steer_rad, cost.max_steer_rad);
  const double dzeta = (zeta_ref - x[car::kZeta]) / kSteerTimeConstant_s;
  return std::clamp(dzeta, -cost.soft_steer_rate_radps, cost.soft_steer_rate_radps);
}

template <int kCars>
using CarDims = GameDims<kCars, car::kStateDim, car::kControlDim>;

template <int kCars>
class CarGame final : public PotentialGame<CarDims<kCars>> {
 public:
  using D = CarDims<kCars>;
  using State = typename D::State;
  using Control = typename D::Control;

  // One lane and one cost per car. Throws std::invalid_argument naming the bad value.
  CarGame(const CarGameParams& params, const std::array<const Lane*, kCars>& lanes,
          const std::array<CarCostParams, kCars>& costs);

  int horizon() const override { return params_.horizon; }
  const CarGameParams& params() const { return params_; }
  const CarCostParams& cost_params(int car) const { return costs_[car]; }
  const Bicycle& bicycle(int car) const { return bikes_[car]; }

  void step(int /*t*/, const State& x, const Control& u, State* x_next,
            Linearization<D>* lin) const override;

  double self_running(int player, int /*t*/, const State& x, const Control& u,
                      CostExpansion<D>* e) const override;

  double self_terminal(int player, const State& x, CostExpansion<D>* e) const override;

  double coupling(int i, int j, const State& x, bool /*terminal*/,
                  CostExpansion<D>* e) const override;

  const Control& control_lower() const override { return lower_; }
  const Control& control_upper() const override { return upper_; }

  // Fixes car k (a non-player: its controls have no effect, it brakes to a standstill, B's block
  // is zero) or makes it a player again. Not thread-safe against a running solve: call between
  // solves.
  void set_fixed(int k, bool fixed) { fixed_[static_cast<std::size_t>(k)] = fixed; }
  bool fixed(int k) const { return fixed_[static_cast<std::size_t>(k)]; }
  // Bit k set: car k fixed.
  unsigned fixed_mask() const {
    unsigned m = 0;
    for (int k = 0; k < kCars; ++k) m |= fixed_[static_cast<std::size_t>(k)] ? 1u << k : 0u;
    return m;
  }

 private:
  static void validate(const CarCostParams& p, int car) {
    const double values[] = {
        p.target_speed_mps,      p.w_speed,         p.w_centreline,    p.w_heading,
        p.car_half_width_m,      p.w_boundary,      p.w_steer_rate,    p.w_accel,
        p.max_speed_mps,         p.w_speed_limit,   p.max_steer_rad,   p.w_steer_limit,
        p.soft_steer_rate_radps, p.w_control_limit, p.terminal_weight, p.steer_rate_bound_radps};
    for (double v : values) {
      MPOG_THROW_UNLESS(
          std::isfinite(v) && v >= 0,
          "car " << car << ": cost weights and limits must be finite and >= 0, got " << v);
    }
    const double signed_limits[] = {p.min_speed_mps, p.soft_accel_min_mps2, p.soft_accel_max_mps2,
                                    p.accel_min_bound_mps2, p.accel_max_bound_mps2};
    for (double v : signed_limits) {
      MPOG_THROW_UNLESS(
          std::isfinite(v),
          "car " << car << ": speed and acceleration limits must be finite, got " << v);
    }
    MPOG_THROW_UNLESS(p.w_steer_rate > 0 && p.w_accel > 0,
                      "car " << car << ": control effort weights must be > 0 (got w_steer_rate="
                             << p.w_steer_rate << ", w_accel=" << p.w_accel << ")");
    MPOG_THROW_UNLESS(p.accel_min_bound_mps2 < 0 && p.accel_max_bound_mps2 > 0,
                      "car " << car << ": acceleration bounds must bracket 0, got ["
                             << p.accel_min_bound_mps2 << ", " << p.accel_max_bound_mps2 << "]");
    MPOG_THROW_UNLESS(p.min_speed_mps < p.max_speed_mps,
                      "car " << car << ": min_speed_mps " << p.min_speed_mps
                             << " must be < max_speed_mps " << p.max_speed_mps);
  }

  double state_terms(int player, const State& x, double scale, CostExpansion<D>* e) const {
    const CarCostParams& p = costs_[player];
    const int o = D::state_offset(player);
    const Lane& lane = bikes_[player].lane();
    const double v = x[o + car::kV], n = x[o + car::kN], xi = x[o + car::kXi];
    const double zeta = x[o + car::kZeta];
    const double n_max = 0.5 * lane.width_m() - p.car_half_width_m;
    double value = 0.0;
    value += quad_x(e, o + car::kN, scale * p.w_centreline, n);
    value += quad_x(e, o + car::kXi, scale * p.w_heading, xi);
    value += quad_x(e, o + car::kV, scale * p.w_speed, v - p.target_speed_mps);
    value += hinge_x(e, o + car::kN, scale * p.w_boundary, 1.0, n - n_max);
    value += hinge_x(e, o + car::kN, scale * p.w_boundary, -1.0, -n - n_max);
    value += hinge_x(e, o + car::kV, scale * p.w_speed_limit, 1.0, v - p.max_speed_mps);
    value += hinge_x(e, o + car::kV, scale * p.w_speed_limit, -1.0, p.min_speed_mps - v);
    value += hinge_x(e, o + car::kZeta, scale * p.w_steer_limit, 1.0, zeta - p.max_steer_rad);
    value += hinge_x(e, o + car::kZeta, scale * p.w_steer_limit, -1.0, -zeta - p.max_steer_rad);
    return value;
  }

  // w r^2 with r = x[idx] - const (dr/dx = 1).
  static double quad_x(CostExpansion<D>* e, int idx, double w, double r) {
    if (e != nullptr) {
      e->q[idx] += 2.0 * w * r;
      e->Q(idx, idx) += 2.0 * w;
    }
    return w * r * r;
  }
  static double quad_u(CostExpansion<D>* e, int idx, double w, double r) {
    if (e != nullptr) {
      e->r[idx] += 2.0 * w * r;
      e->R(idx, idx) += 2.0 * w;
    }
    return w * r * r;
  }
  // w max(0, r)^2 with r = sign * x[idx] + const (sign = +-1): a one-sided soft limit.
  static double hinge_x(CostExpansion<D>* e, int idx, double w, double sign, double r) {
    if (r <= 0.0) return 0.0;
    if (e != nullptr) {
      e->q[idx] += 2.0 * w * r * sign;
      e->Q(idx, idx) += 2.0 * w;
    }
    return w * r * r;
  }
  static double hinge_u(CostExpansion<D>* e, int idx, double w, double sign, double r) {
    if (r <= 0.0) return 0.0;
    if (e != nullptr) {
      e->r[idx] += 2.0 * w * r * sign;
      e->R(idx, idx) += 2.0 * w;
    }
    return w * r * r;
  }

  CarGameParams params_;
  std::array<CarCostParams, kCars> costs_;
  std::vector<Bicycle> bikes_;
  Control lower_ = Control::Zero();
  Control upper_ = Control::Zero();
  std::array<bool, kCars> fixed_{};
};

template <int kCars>
CarGame<kCars>::CarGame(const CarGameParams& params, const std::array<const Lane*, kCars>& lanes,
                        const std::array<CarCostParams, kCars>& costs)
    : params_(params), costs_(costs) {
  MPOG_THROW_UNLESS(params.horizon > 0, "horizon must be > 0, got " << params.horizon);
  const CollisionParams& c = params.collision;
  MPOG_THROW_UNLESS(std::isfinite(c.safe_distance_m) && c.safe_distance_m > 0,
                    "collision safe_distance_m must be > 0, got " << c.safe_distance_m);
  MPOG_THROW_UNLESS(std::isfinite(c.weight) && c.weight >= 0,
                    "collision weight must be >= 0, got " << c.weight);
  MPOG_THROW_UNLESS(std::isfinite(c.band_m2) && c.band_m2 > 0,
                    "collision band_m2 must be > 0, got " << c.band_m2);
  MPOG_THROW_UNLESS(std::isfinite(c.barrier_weight) && c.barrier_weight >= 0,
                    "collision barrier_weight must be >= 0, got " << c.barrier_weight);
  MPOG_THROW_UNLESS(std::isfinite(c.barrier_band_m) && c.barrier_band_m > 0,
                    "collision barrier_band_m must be > 0, got " << c.barrier_band_m);
  MPOG_THROW_UNLESS(std::isfinite(c.barrier_relax) && c.barrier_relax > 0 && c.barrier_relax < 1,
                    "collision barrier_relax must be in (0, 1), got " << c.barrier_relax);
  MPOG_THROW_UNLESS(std::isfinite(params.fixed_decel_mps2) && params.fixed_decel_mps2 > 0,
                    "fixed_decel_mps2 must be > 0, got " << params.fixed_decel_mps2);
  bikes_.reserve(kCars);
  for (int i = 0; i < kCars; ++i) {
    validate(costs[i], i);
    bikes_.emplace_back(params.bicycle, lanes[i]);
    const int o = D::control_offset(i);
    lower_[o + car::kDzeta] = -costs[i].steer_rate_bound_radps;
    upper_[o + car::kDzeta] = costs[i].steer_rate_bound_radps;
    lower_[o + car::kAccel] = costs[i].accel_min_bound_mps2;
    upper_[o + car::kAccel] = costs[i].accel_max_bound_mps2;
  }
}

template <int kCars>
void CarGame<kCars>::step(int /*t*/, const State& x, const Control& u, State* x_next,
                          Linearization<D>* lin) const {
  if (lin != nullptr) {
    lin->A.setZero();
    lin->B.setZero();
  }
  for (int i = 0; i < kCars; ++i) {
    const int ox = D::state_offset(i), ou = D::control_offset(i);
    const CarState xi = x.template segment<car::kStateDim>(ox);
    CarState xn;
    if (fixed_[static_cast<std::size_t>(i)]) {
      // A non-player: its own braking control, whatever u says; B's block stays zero.
      const double dt = params_.bicycle.dt_s;
      const CarControl uf = fixed_car_control(xi, params_.fixed_decel_mps2, dt);
      if (lin != nullptr) {
        CarStateJacobian A;
        CarInputJacobian B;
        bikes_[i].step(xi, uf, &xn, &A, &B);
        // Where the last step's deceleration is v / dt, the control depends on v.
        if (xi[car::kV] > 0.0 && xi[car::kV] / dt < params_.fixed_decel_mps2) {
          A.col(car::kV) -= B.col(car::kAccel) / dt;
        }
        lin->A.template block<car::kStateDim, car::kStateDim>(ox, ox) = A;
      } else {
        bikes_[i].step(xi, uf, &xn, nullptr, nullptr);
      }
      x_next->template segment<car::kStateDim>(ox) = xn;
      continue;
    }
    const CarControl ui = u.template segment<car::kControlDim>(ou);
    if (lin != nullptr) {
      CarStateJacobian A;
      CarInputJacobian B;
      bikes_[i].step(xi, ui, &xn, &A, &B);
      lin->A.template block<car::kStateDim, car::kStateDim>(ox, ox) = A;
      lin->B.template block<car::kStateDim, car::kControlDim>(ox, ou) = B;
    } else {
      bikes_[i].step(xi, ui, &xn, nullptr, nullptr);
    }
    x_next->template segment<car::kStateDim>(ox) = xn;
  }
}

template <int kCars>
double CarGame<kCars>::self_running(int player, int /*t*/, const State& x, const Control& u,
                                    CostExpansion<D>* e) const {
  const CarCostParams& p = costs_[player];
  double value = state_terms(player, x, 1.0, e);
  const int o = D::control_offset(player);
  const double dz = u[o + car::kDzeta], a = u[o + car::kAccel];
  value += quad_u(e, o + car::kDzeta, p.w_steer_rate, dz);
  value += quad_u(e, o + car::kAccel, p.w_accel, a);
  value += hinge_u(e, o + car::kDzeta, p.w_control_limit, 1.0, dz - p.soft_steer_rate_radps);
  value += hinge_u(e, o + car::kDzeta, p.w_control_limit, -1.0, -dz - p.soft_steer_rate_radps);
  value += hinge_u(e, o + car::kAccel, p.w_control_limit, 1.0, a - p.soft_accel_max_mps2);
  value += hinge_u(e, o + car::kAccel, p.w_control_limit, -1.0, p.soft_accel_min_mps2 - a);
  return value;
}

template <int kCars>
double CarGame<kCars>::self_terminal(int player, const State& x, CostExpansion<D>* e) const {
  return state_terms(player, x, costs_[player].terminal_weight, e);
}

template <int kCars>
double CarGame<kCars>::coupling(int i, int j, const State& x, bool /*terminal*/,
                                CostExpansion<D>* e) const {
  const CollisionParams& c = params_.collision;
  const int oi = D::state_offset(i), oj = D::state_offset(j);
  const double dx = x[oi + car::kPx] - x[oj + car::kPx];
  const double dy = x[oi + car::kPy] - x[oj + car::kPy];
  const double r2 = dx * dx + dy * dy;
  // Both terms as functions of r2 = |d|^2: value f, f' = df/dr2, f'' = d2f/dr2^2.
  double f = 0.0, f1 = 0.0, f2 = 0.0;
  const double z = c.safe_distance_m * c.safe_distance_m - r2;
  if (z > 0.0) {
    double h, dh, ddh;
    if (z < c.band_m2) {
      h = z * z / (2.0 * c.band_m2);
      dh = z / c.band_m2;
      ddh = 1.0 / c.band_m2;
    } else {
      h = z - 0.5 * c.band_m2;
      dh = 1.0;
      ddh = 0.0;
    }
    const double w = c.weight;
    f = w * h;
    f1 = -(w * dh);  // dz/dr2 = -1
    f2 = w * ddh;
  }
  // The barrier only where a fixed car is involved (see the header).
  if (fixed_[static_cast<std::size_t>(i)] || fixed_[static_cast<std::size_t>(j)]) {
    double b1 = 0.0, b2 = 0.0;
    f += collision_barrier(c, r2, &b1, &b2);
    f1 += b1;
    f2 += b2;
  }
  if (f == 0.0 && f1 == 0.0) return 0.0;
  if (e != nullptr) {
    // grad r2 = [2 d; -2 d] over (p_i, p_j); Hessian of r2 = 2 [[I, -I], [-I, I]].
    const double g[2] = {2.0 * dx, 2.0 * dy};
    const int idx_i[2] = {oi + car::kPx, oi + car::kPy};
    const int idx_j[2] = {oj + car::kPx, oj + car::kPy};
    for (int a = 0; a < 2; ++a) {
      e->q[idx_i[a]] += f1 * g[a];
      e->q[idx_j[a]] -= f1 * g[a];
      for (int k = 0; k < 2; ++k) {
        const double gauss = f2 * g[a] * g[k];
        const double curv = (a == k) ? 2.0 * f1 : 0.0;
        e->Q(idx_i[a], idx_i[k]) += gauss + curv;
        e->Q(idx_j[a], idx_j[k]) += gauss + curv;
        e->Q(idx_i[a], idx_j[k]) += -gauss - curv;
        e->Q(idx_j[a], idx_i[k]) += -gauss - curv;
      }
    }
  }
  return f;
}

// Re-projects each car of x onto its own lane (s, n, xi from px, py, theta), searching near the s
// values of *s_hint (nullptr: near each car's own s in x; a NaN s: the whole lane). The one lane
// projection of a joint state: the farm, the planner and the simulator all use it.
template <int kCars>
void project_onto_lanes(const CarGame<kCars>& game, typename CarDims<kCars>::State* x,
                        const typename CarDims<kCars>::State* s_hint = nullptr) {
  using D = CarDims<kCars>;
  for (int i = 0; i < kCars; ++i) {
    const int o = D::state_offset(i);
    CarState xi = x->template segment<car::kStateDim>(o);
    const double hint = s_hint != nullptr ? (*s_hint)[o + car::kS] : xi[car::kS];
    game.bicycle(i).project_onto_lane(&xi, hint);
    x->template segment<car::kStateDim>(o) = xi;
  }
}

}  // namespace mpog
