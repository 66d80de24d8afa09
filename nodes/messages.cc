#include "nodes/messages.h"

#include <Eigen/Core>
#include <cmath>

#include "common/check.h"

namespace mpog::nodes {

namespace {

bool finite(const std::vector<double>& v) {
  for (double d : v) {
    if (!std::isfinite(d)) return false;
  }
  return true;
}

void fit(std::vector<double>* v, std::size_t n) {
  if (v->size() != n) v->resize(n);
}

}  // namespace

const char* to_string(SampleCheck c) {
  switch (c) {
    case SampleCheck::kOk:
      return "ok";
    case SampleCheck::kUnknownCar:
      return "unknown car";
    case SampleCheck::kNonFinite:
      return "non-finite value";
    case SampleCheck::kImpossible:
      return "impossible value";
  }
  return "unknown";
}

SampleCheck check_vehicle_state(const VehicleState& s, int num_cars) {
  if (s.car_id >= num_cars) return SampleCheck::kUnknownCar;
  const double v[] = {s.px_m,           s.py_m,       s.heading_rad, s.speed_mps, s.steer_rad,
                      s.yaw_rate_radps, s.accel_mps2, s.s_m,         s.n_m,       s.xi_rad};
  for (double d : v) {
    if (!std::isfinite(d)) return SampleCheck::kNonFinite;
  }
  if (std::abs(s.speed_mps) > kMaxPlausibleSpeedMps) return SampleCheck::kImpossible;
  if (std::abs(s.steer_rad) > kMaxPlausibleSteerRad) return SampleCheck::kImpossible;
  if (s.stamp_ns <= 0) return SampleCheck::kImpossible;
  return SampleCheck::kOk;
}

CarState to_car_state(const VehicleState& s) {
  CarState x;
  x[car::kPx] = s.px_m;
  x[car::kPy] = s.py_m;
  x[car::kV] = s.speed_mps;
  x[car::kTheta] = s.heading_rad;
  x[car::kZeta] = s.steer_rad;
  const bool lane = s.lane_id != kNoLane;
  x[car::kS] = lane ? s.s_m : NAN;
  x[car::kN] = lane ? s.n_m : 0.0;
  x[car::kXi] = lane ? s.xi_rad : 0.0;
  return x;
}

void to_vehicle_state(const CarState& x, int car, int64_t stamp_ns, uint32_t seq,
                      VehicleState* out) {
  out->car_id = static_cast<uint8_t>(car);
  out->stamp_ns = stamp_ns;
  out->seq = seq;
  out->px_m = x[car::kPx];
  out->py_m = x[car::kPy];
  out->heading_rad = x[car::kTheta];
  out->speed_mps = x[car::kV];
  out->steer_rad = x[car::kZeta];
  out->lane_id = static_cast<uint8_t>(car);
  out->s_m = x[car::kS];
  out->n_m = x[car::kN];
  out->xi_rad = x[car::kXi];
}

void size_game_modes(int num_modes, int num_agents, int horizon, GameModes* out) {
  MPOG_THROW_UNLESS(num_modes >= 1 && num_modes <= kMaxModes,
                    "num_modes must be in [1, " << kMaxModes << "], got " << num_modes);
  MPOG_THROW_UNLESS(num_agents >= 2 && num_agents <= kMaxPlayers,
                    "num_agents must be in [2, " << kMaxPlayers << "], got " << num_agents);
  MPOG_THROW_UNLESS(horizon >= 1 && horizon <= kMaxHorizonSteps,
                    "horizon must be in [1, " << kMaxHorizonSteps << "], got " << horizon);
  const std::size_t T = static_cast<std::size_t>(horizon);
  const int nx = num_agents * car::kStateDim, nu = num_agents * car::kControlDim;
  out->num_modes = num_modes;
  for (int z = 0; z < num_modes; ++z) {
    ModeSolution& m = out->modes[static_cast<std::size_t>(z)];
    fit(&m.nominal_x, (T + 1) * static_cast<std::size_t>(nx));
    fit(&m.nominal_u, T * static_cast<std::size_t>(nu));
  }
  out->num_agents = static_cast<uint8_t>(num_agents);
  out->state_dim = static_cast<uint8_t>(nx);
  out->control_dim = static_cast<uint8_t>(nu);
  out->horizon_steps = static_cast<uint16_t>(horizon);
}

template <int N>
void to_mode_solution(const ModeResult<CarDims<N>>& r, int order, ModeSolution* out) {
  using D = CarDims<N>;
  const LqGameSolution<D>& s = r.lq;
  const int T = s.horizon;
  out->valid = r.valid;
  out->lq_status = static_cast<uint8_t>(r.lq_status);
  out->solve_status = static_cast<uint8_t>(r.report.status);
  out->order = static_cast<int8_t>(order);
  out->label = static_cast<int8_t>(r.label);
  out->warm = r.warm;
  out->recovered = r.recovered;
  out->iterations = static_cast<uint32_t>(r.report.iterations);
  double* x = out->nominal_x.data();
  double* u = out->nominal_u.data();
  for (int t = 0; t <= T; ++t) Eigen::Map<typename D::State>(x + t * D::NX) = s.nominal.x[t];
  for (int t = 0; t < T; ++t) Eigen::Map<typename D::Control>(u + t * D::NU) = s.nominal.u[t];
}

template <int N>
SampleCheck check_game_modes(const GameModes& m, const CarGame<N>& game, int ego,
                             const char** why) {
  using D = CarDims<N>;
  const char* dummy = nullptr;
  if (why == nullptr) why = &dummy;
  if (m.car_id != ego) {
    *why = "car_id";
    return SampleCheck::kUnknownCar;
  }
  const std::size_t T = static_cast<std::size_t>(game.horizon());
  if (m.num_agents != N || m.state_dim != D::NX || m.control_dim != D::NU || m.horizon_steps != T) {
    *why = "dimensions (num_agents, state_dim, control_dim, horizon_steps)";
    return SampleCheck::kImpossible;
  }
  if (!std::isfinite(m.dt_s) || std::abs(m.dt_s - game.params().bicycle.dt_s) > 1e-12) {
    *why = "dt_s";
    return SampleCheck::kImpossible;
  }
  if (!std::isfinite(m.beta) || !(m.beta > 0)) {
    *why = "beta";
    return SampleCheck::kImpossible;
  }
  if (m.fixed_agents >= (1u << N) || (m.fixed_agents & (1u << ego)) != 0) {
    *why = "fixed_agents (an unknown car, or the ego itself)";
    return SampleCheck::kImpossible;
  }
  if (m.num_modes < 1 || m.num_modes > kMaxModes) {
    *why = "modes (count)";
    return SampleCheck::kImpossible;
  }
  for (int z = 0; z < m.num_modes; ++z) {
    const ModeSolution& s = m.modes[static_cast<std::size_t>(z)];
    if (s.nominal_x.size() != (T + 1) * D::NX || s.nominal_u.size() != T * D::NU) {
      *why = "mode sequence sizes";
      return SampleCheck::kImpossible;
    }
    if (!s.valid) continue;  // an invalid mode is carried as such; its numbers are not used
    if (!finite(s.nominal_x) || !finite(s.nominal_u)) {
      *why = "a mode's numbers";
      return SampleCheck::kNonFinite;
    }
  }
  *why = "";
  return SampleCheck::kOk;
}

template <int N>
LqStatus to_lq_solution(const ModeSolution& m, const CarGame<N>& game, double beta,
                        LqGameSolution<CarDims<N>>* out) {
  using D = CarDims<N>;
  const int T = out->horizon;
  const double* x = m.nominal_x.data();
  const double* u = m.nominal_u.data();
  for (int t = 0; t <= T; ++t)
    out->nominal.x[t] = Eigen::Map<const typename D::State>(x + t * D::NX);
  for (int t = 0; t < T; ++t)
    out->nominal.u[t] = Eigen::Map<const typename D::Control>(u + t * D::NU);
  // The pass reads the nominal before it writes its own copy of it: `out->nominal` may be both.
  const MaxEntLqGame<D> lq(&game, beta);
  return lq.solve(out->nominal, out);
}

#define MPOG_NODES_MESSAGES(n)                                                          \
  template void to_mode_solution<n>(const ModeResult<CarDims<n>>&, int, ModeSolution*); \
  template SampleCheck check_game_modes<n>(const GameModes&, const CarGame<n>&, int,    \
                                           const char**);                               \
  template LqStatus to_lq_solution<n>(const ModeSolution&, const CarGame<n>&, double,   \
                                      LqGameSolution<CarDims<n>>*);
MPOG_NODES_MESSAGES(2)
MPOG_NODES_MESSAGES(3)
MPOG_NODES_MESSAGES(4)
#undef MPOG_NODES_MESSAGES

SampleCheck check_plan(const EgoPlan& p, int car, const char** why) {
  const char* dummy = nullptr;
  if (why == nullptr) why = &dummy;
  if (p.car_id != car) {
    *why = "car_id";
    return SampleCheck::kUnknownCar;
  }
  if (!std::isfinite(p.dt_s) || !(p.dt_s > 0) || p.dt_s > 1.0) {
    *why = "dt_s";
    return SampleCheck::kImpossible;
  }
  if (p.num_points < 1) {
    *why = "points (empty)";
    return SampleCheck::kImpossible;
  }
  if (p.num_points > kMaxPlanPoints) {
    *why = "points (more than kMaxPlanPoints)";
    return SampleCheck::kImpossible;
  }
  for (int k = 0; k < p.num_points; ++k) {
    const PlanPoint& q = p.points[static_cast<std::size_t>(k)];
    const double v[] = {
        q.px_m, q.py_m, q.heading_rad, q.speed_mps, q.steer_rad, q.steer_rate_radps, q.accel_mps2};
    for (double d : v) {
      if (!std::isfinite(d)) {
        *why = "a point's numbers";
        return SampleCheck::kNonFinite;
      }
    }
    if (q.speed_mps < -0.5 || q.speed_mps > kMaxPlausibleSpeedMps ||
        std::abs(q.steer_rad) > kMaxPlausibleSteerRad) {
      *why = "a point's speed or steering";
      return SampleCheck::kImpossible;
    }
  }
  if (p.stamp_ns <= 0 || p.start_stamp_ns <= 0) {
    *why = "stamps";
    return SampleCheck::kImpossible;
  }
  *why = "";
  return SampleCheck::kOk;
}

}  // namespace mpog::nodes
