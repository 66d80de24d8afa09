#include "nodes/messages.h"

#include <Eigen/Core>
#include <cmath>

#include "common/check.h"

namespace mpog::nodes {

namespace {

using D = MergeDims;
constexpr int kNx = D::NX;
constexpr int kNu = D::NU;
constexpr int kNua = D::NUA;
constexpr int kN = D::N;
constexpr int kZUpper = kNx * (kNx + 1) / 2;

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

void size_game_modes(int num_modes, int horizon, GameModes* out) {
  const std::size_t T = static_cast<std::size_t>(horizon);
  MPOG_THROW_UNLESS(num_modes >= 1 && num_modes <= kMaxModes,
                    "num_modes must be in [1, " << kMaxModes << "], got " << num_modes);
  MPOG_THROW_UNLESS(horizon >= 1 && horizon <= kMaxHorizonSteps,
                    "horizon must be in [1, " << kMaxHorizonSteps << "], got " << horizon);
  out->num_modes = num_modes;
  for (int z = 0; z < num_modes; ++z) {
    ModeSolution& m = out->modes[static_cast<std::size_t>(z)];
    fit(&m.nominal_x, (T + 1) * kNx);
    fit(&m.nominal_u, T * kNu);
    fit(&m.gain_p, T * kNu * kNx);
    fit(&m.alpha, T * kNu);
    fit(&m.h_blocks, T * kN * kNua * kNua);
    fit(&m.ego_z, (T + 1) * kZUpper);
    fit(&m.ego_zeta, (T + 1) * kNx);
    fit(&m.ego_c, T + 1);
  }
  out->num_agents = kN;
  out->state_dim = kNx;
  out->control_dim = kNu;
  out->horizon_steps = static_cast<uint16_t>(horizon);
}

void to_mode_solution(const ModeResult<MergeDims>& r, int ego, ModeSolution* out) {
  const LqGameSolution<D>& s = r.lq;
  const int T = s.horizon;
  out->valid = r.valid;
  out->lq_status = static_cast<uint8_t>(r.lq_status);
  out->solve_status = static_cast<uint8_t>(r.report.status);
  out->label = static_cast<int8_t>(r.label);
  out->warm = r.warm;
  out->recovered = r.recovered;
  out->iterations = static_cast<uint32_t>(r.report.iterations);
  double* x = out->nominal_x.data();
  double* u = out->nominal_u.data();
  double* p = out->gain_p.data();
  double* a = out->alpha.data();
  double* h = out->h_blocks.data();
  double* z = out->ego_z.data();
  double* zeta = out->ego_zeta.data();
  double* c = out->ego_c.data();
  for (int t = 0; t <= T; ++t) {
    Eigen::Map<D::State>(x + t * kNx) = s.nominal.x[t];
    Eigen::Map<D::State>(zeta + t * kNx) = s.zeta[ego][t];
    c[t] = s.c[ego][t];
    const D::StateMatrix& Z = s.Z[ego][t];
    double* zt = z + t * kZUpper;
    for (int col = 0; col < kNx; ++col) {
      for (int row = 0; row <= col; ++row) *zt++ = Z(row, col);
    }
  }
  for (int t = 0; t < T; ++t) {
    Eigen::Map<D::Control>(u + t * kNu) = s.nominal.u[t];
    Eigen::Map<D::GainMatrix>(p + t * kNu * kNx) = s.P[t];
    Eigen::Map<D::Control>(a + t * kNu) = s.alpha[t];
    for (int i = 0; i < kN; ++i) {
      const int o = D::control_offset(i);
      Eigen::Map<D::PlayerControlMatrix>(h + (t * kN + i) * kNua * kNua) =
          s.H[t].block<kNua, kNua>(o, o);
    }
  }
  for (int i = 0; i < kN; ++i) out->initial_values[i] = s.value(i, 0, s.nominal.x[0]);
}

SampleCheck check_game_modes(const GameModes& m, const MergeGame& game, int ego, const char** why) {
  const char* dummy = nullptr;
  if (why == nullptr) why = &dummy;
  if (m.car_id != ego) {
    *why = "car_id";
    return SampleCheck::kUnknownCar;
  }
  const std::size_t T = static_cast<std::size_t>(game.horizon());
  if (m.num_agents != kN || m.state_dim != kNx || m.control_dim != kNu || m.horizon_steps != T) {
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
  if (m.fixed_agents >= (1u << kN) || (m.fixed_agents & (1u << ego)) != 0) {
    *why = "fixed_agents (an unknown car, or the ego itself)";
    return SampleCheck::kImpossible;
  }
  if (m.num_modes < 1 || m.num_modes > kMaxModes) {
    *why = "modes (count)";
    return SampleCheck::kImpossible;
  }
  for (int z = 0; z < m.num_modes; ++z) {
    const ModeSolution& s = m.modes[static_cast<std::size_t>(z)];
    if (s.nominal_x.size() != (T + 1) * kNx || s.nominal_u.size() != T * kNu ||
        s.gain_p.size() != T * kNu * kNx || s.alpha.size() != T * kNu ||
        s.h_blocks.size() != T * kN * kNua * kNua || s.ego_z.size() != (T + 1) * kZUpper ||
        s.ego_zeta.size() != (T + 1) * kNx || s.ego_c.size() != T + 1) {
      *why = "mode sequence sizes";
      return SampleCheck::kImpossible;
    }
    if (!s.valid) continue;  // an invalid mode is carried as such; its numbers are not used
    if (!finite(s.nominal_x) || !finite(s.nominal_u) || !finite(s.gain_p) || !finite(s.alpha) ||
        !finite(s.h_blocks) || !finite(s.ego_z) || !finite(s.ego_zeta) || !finite(s.ego_c) ||
        !std::isfinite(s.initial_values[0]) || !std::isfinite(s.initial_values[1])) {
      *why = "a mode's numbers";
      return SampleCheck::kNonFinite;
    }
  }
  *why = "";
  return SampleCheck::kOk;
}

void to_lq_solution(const ModeSolution& m, const MergeGame& game, int ego, double beta,
                    LqGameSolution<MergeDims>* out) {
  const int T = out->horizon;
  out->beta = beta;
  const double* x = m.nominal_x.data();
  const double* u = m.nominal_u.data();
  const double* p = m.gain_p.data();
  const double* a = m.alpha.data();
  const double* h = m.h_blocks.data();
  const double* z = m.ego_z.data();
  const double* zeta = m.ego_zeta.data();
  const double* c = m.ego_c.data();
  for (int t = 0; t <= T; ++t) {
    out->nominal.x[t] = Eigen::Map<const D::State>(x + t * kNx);
    for (int i = 0; i < kN; ++i) {
      out->Z[i][t].setZero();
      out->zeta[i][t].setZero();
      out->c[i][t] = 0.0;
    }
    out->zeta[ego][t] = Eigen::Map<const D::State>(zeta + t * kNx);
    out->c[ego][t] = c[t];
    D::StateMatrix& Z = out->Z[ego][t];
    const double* zt = z + t * kZUpper;
    for (int col = 0; col < kNx; ++col) {
      for (int row = 0; row <= col; ++row) {
        Z(row, col) = *zt;
        Z(col, row) = *zt;
        ++zt;
      }
    }
  }
  // Every agent's value at the nominal's start is its c at t = 0 (dx = 0 there).
  for (int i = 0; i < kN; ++i) {
    if (i != ego) out->c[i][0] = m.initial_values[i];
  }
  D::State scratch;
  for (int t = 0; t < T; ++t) {
    out->nominal.u[t] = Eigen::Map<const D::Control>(u + t * kNu);
    out->P[t] = Eigen::Map<const D::GainMatrix>(p + t * kNu * kNx);
    out->alpha[t] = Eigen::Map<const D::Control>(a + t * kNu);
    out->H[t].setZero();
    out->covariance[t].setZero();
    for (int i = 0; i < kN; ++i) {
      const int o = D::control_offset(i);
      const Eigen::Map<const D::PlayerControlMatrix> Hi(h + (t * kN + i) * kNua * kNua);
      out->H[t].block<kNua, kNua>(o, o) = Hi;
      out->covariance[t].block<kNua, kNua>(o, o) = (beta * Hi).inverse();
    }
    game.step(t, out->nominal.x[t], out->nominal.u[t], &scratch, &out->lin[t]);
    for (int i = 0; i < kN; ++i) {
      game.running_cost(i, t, out->nominal.x[t], out->nominal.u[t], &out->cost[i][t]);
    }
  }
  for (int i = 0; i < kN; ++i) game.terminal_cost(i, out->nominal.x[T], &out->cost[i][T]);
}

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
