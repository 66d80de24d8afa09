// The definitions of common/car_problem.h's templates: included only by the files that
// instantiate them (car_problem.cc, car_problem4.cc).
#pragma once

#include <algorithm>
#include <limits>
#include <utility>

#include "common/car_problem.h"
#include "common/check.h"

namespace mpog {

template <int N>
OrderInitializer<N>::OrderInitializer(const ModeTable* table, const CarGame<N>* game,
                                      const CarsParams* params, std::vector<int> orders)
    : table_(table), game_(game), params_(params), orders_(std::move(orders)) {
  MPOG_THROW_UNLESS(table != nullptr && game != nullptr && params != nullptr,
                    "the order initializer needs a table, a game and parameters");
  MPOG_THROW_UNLESS(!orders_.empty() && orders_.size() <= static_cast<std::size_t>(kMaxModes),
                    orders_.size() << " modes: a game has 1 to " << kMaxModes);
  for (int m : orders_) {
    MPOG_THROW_UNLESS(
        m == kNeutralOrder || (m >= 0 && m < table->num_modes()),
        "mode order " << m << " outside the table's " << table->num_modes() << " orders");
  }
}

template <int N>
void OrderInitializer<N>::initialize(int z, const State& x0, AlignedVector<Control>* u) const {
  const int T = static_cast<int>(u->size());
  const double dt = game_->params().bicycle.dt_s;
  const CarsParams& p = *params_;
  const int m = orders_[static_cast<std::size_t>(std::clamp(z, 0, num_modes() - 1))];
  const bool fixed = game_->fixed_mask() != 0;
  // Each car's acceleration, held while its arclength is below until_s.
  std::array<double, N> accel{};
  std::array<double, N> until_s{};
  until_s.fill(-std::numeric_limits<double>::infinity());
  if (m != kNeutralOrder && !fixed) {
    const PassingOrder& order = table_->mode(m);
    for (int c = 0; c < table_->num_conflicts(); ++c) {
      const ConflictCars& cc = table_->conflict(c);
      double prev = -std::numeric_limits<double>::infinity();
      for (int r = 0; r < cc.num_cars; ++r) {
        const int k = order.order[static_cast<std::size_t>(c)][static_cast<std::size_t>(r)];
        double s_c = 0.0;
        for (int j = 0; j < cc.num_cars; ++j) {
          if (cc.car[static_cast<std::size_t>(j)] == k) s_c = cc.s_m[static_cast<std::size_t>(j)];
        }
        const int o = D::state_offset(k);
        const double d = s_c - x0[o + car::kS];
        const double v = std::max(x0[o + car::kV], 0.0);
        const double natural = d / std::max(v, p.init_min_speed_mps);
        if (d <= 0.0) {  // past it: it arrived -d/v ago
          prev = std::max(prev, natural);
          continue;
        }
        const double t = std::max(natural, prev + p.init_headway_s);
        prev = t;
        if (t <= natural) continue;  // its own pace keeps the order
        const double a =
            std::clamp(2.0 * (d - v * t) / (t * t), -p.init_accel_max_mps2, p.init_accel_max_mps2);
        accel[static_cast<std::size_t>(k)] = std::min(accel[static_cast<std::size_t>(k)], a);
        until_s[static_cast<std::size_t>(k)] = std::max(until_s[static_cast<std::size_t>(k)], s_c);
      }
    }
  }
  State x = x0;
  State x_next;
  for (int t = 0; t < T; ++t) {
    Control& ut = (*u)[static_cast<std::size_t>(t)];
    for (int i = 0; i < N; ++i) {
      const int ox = D::state_offset(i), ou = D::control_offset(i);
      const CarState xi = x.template segment<car::kStateDim>(ox);
      ut[ou + car::kDzeta] = lane_keeping_steer_rate(game_->bicycle(i), game_->cost_params(i), xi);
      double a = 0.0;
      if (fixed) {
        // A car stopped ahead: every free car starts braking (as the two-car merge does).
        a = 2 * t < T ? -p.init_accel_max_mps2 : 0.0;
      } else if (xi[car::kS] < until_s[static_cast<std::size_t>(i)]) {
        a = accel[static_cast<std::size_t>(i)];
      }
      // Not below standstill.
      a = std::max(a, -std::max(xi[car::kV], 0.0) / dt);
      ut[ou + car::kAccel] = a;
    }
    game_->step(t, x, ut, &x_next, nullptr);
    x = x_next;
  }
}

template <int N>
int OrderInitializer<N>::realised_order(const Trajectory<D>& trajectory) const {
  return table_->classify(trajectory.horizon(), [&](int k, int t) {
    return trajectory.x[static_cast<std::size_t>(t)][D::state_offset(k) + car::kS];
  });
}

template <int N>
int OrderInitializer<N>::classify(const Trajectory<D>& trajectory) const {
  const int m = realised_order(trajectory);
  if (m < 0) return -1;
  for (int z = 0; z < num_modes(); ++z) {
    if (orders_[static_cast<std::size_t>(z)] == m) return z;
  }
  return -1;
}

template <int N>
bool OrderInitializer<N>::matches(int z, const Trajectory<D>& trajectory) const {
  if (game_->fixed_mask() != 0) return true;
  const int m = orders_[static_cast<std::size_t>(std::clamp(z, 0, num_modes() - 1))];
  return m == kNeutralOrder || realised_order(trajectory) == m;
}

template <int N>
double OrderInitializer<N>::min_separation(const Trajectory<D>& trajectory) {
  double best = std::numeric_limits<double>::infinity();
  for (const State& x : trajectory.x) {
    for (int i = 0; i < N; ++i) {
      for (int j = i + 1; j < N; ++j) {
        const int oi = D::state_offset(i), oj = D::state_offset(j);
        best = std::min(best, std::hypot(x[oi + car::kPx] - x[oj + car::kPx],
                                         x[oi + car::kPy] - x[oj + car::kPy]));
      }
    }
  }
  return best;
}

template <int N>
bool OrderInitializer<N>::admissible(const Trajectory<D>& trajectory) const {
  return min_separation(trajectory) >= params_->contact_distance_m;
}

template <int N>
bool OrderInitializer<N>::same_equilibrium(const Trajectory<D>& a, const Trajectory<D>& b) const {
  if (a.x.size() != b.x.size()) return false;
  const double tol2 = params_->same_equilibrium_m * params_->same_equilibrium_m;
  for (std::size_t t = 0; t < a.x.size(); ++t) {
    for (int i = 0; i < N; ++i) {
      const int o = D::state_offset(i);
      const double dx = a.x[t][o + car::kPx] - b.x[t][o + car::kPx];
      const double dy = a.x[t][o + car::kPy] - b.x[t][o + car::kPy];
      if (dx * dx + dy * dy > tol2) return false;
    }
  }
  return true;
}

namespace car_problem_detail {

template <int N>
std::array<const Lane*, N> car_lanes(const CarsParams& p) {
  MPOG_THROW_UNLESS(p.cars.size() == static_cast<std::size_t>(N),
                    "a game of " << N << " cars got " << p.cars.size() << " cars");
  MPOG_THROW_UNLESS(p.costs.size() == static_cast<std::size_t>(N),
                    "a game of " << N << " cars got " << p.costs.size() << " costs");
  std::array<const Lane*, N> lanes{};
  for (int i = 0; i < N; ++i) {
    const int lane = p.cars[static_cast<std::size_t>(i)].lane;
    MPOG_THROW_UNLESS(lane >= 0 && static_cast<std::size_t>(lane) < p.lanes.size(),
                      "car " << i << ": lane " << lane << " outside [0, " << p.lanes.size() << ")");
    lanes[static_cast<std::size_t>(i)] = &p.lanes[static_cast<std::size_t>(lane)];
  }
  return lanes;
}

template <int N>
std::array<CarCostParams, N> car_costs(const CarsParams& p) {
  std::array<CarCostParams, N> costs{};
  for (int i = 0; i < N && static_cast<std::size_t>(i) < p.costs.size(); ++i) {
    costs[static_cast<std::size_t>(i)] = p.costs[static_cast<std::size_t>(i)];
  }
  return costs;
}

inline const CarsParams& checked(const CarsParams& p) {
  MPOG_THROW_UNLESS(std::isfinite(p.init_headway_s) && p.init_headway_s > 0,
                    "init_headway_s must be > 0, got " << p.init_headway_s);
  MPOG_THROW_UNLESS(std::isfinite(p.init_accel_max_mps2) && p.init_accel_max_mps2 > 0,
                    "init_accel_max_mps2 must be > 0, got " << p.init_accel_max_mps2);
  MPOG_THROW_UNLESS(std::isfinite(p.init_min_speed_mps) && p.init_min_speed_mps > 0,
                    "init_min_speed_mps must be > 0, got " << p.init_min_speed_mps);
  MPOG_THROW_UNLESS(std::isfinite(p.contact_distance_m) && p.contact_distance_m >= 0,
                    "contact_distance_m must be >= 0, got " << p.contact_distance_m);
  MPOG_THROW_UNLESS(std::isfinite(p.same_equilibrium_m) && p.same_equilibrium_m >= 0,
                    "same_equilibrium_m must be >= 0, got " << p.same_equilibrium_m);
  return p;
}

}  // namespace car_problem_detail

template <int N>
CarProblem<N>::CarProblem(const CarsParams& params, std::vector<int> orders)
    : params_(car_problem_detail::checked(params)),
      table_(ModeTable::enumerate(params_.conflicts, params_.cars,
                                  static_cast<int>(params_.lanes.size()))),
      game_(params_.game, car_problem_detail::car_lanes<N>(params_),
            car_problem_detail::car_costs<N>(params_)),
      initializer_(&table_, &game_, &params_,
                   orders.empty() ? all_orders(table_) : std::move(orders)) {}

template <int N>
typename CarProblem<N>::State CarProblem<N>::start(double v_mps) const {
  State x = State::Zero();
  for (int i = 0; i < N; ++i) {
    const GameCar& c = params_.cars[static_cast<std::size_t>(i)];
    x.template segment<car::kStateDim>(D::state_offset(i)) =
        car_state_on_lane(params_.lanes[static_cast<std::size_t>(c.lane)], c.s_m, 0.0, v_mps);
  }
  return x;
}

}  // namespace mpog
