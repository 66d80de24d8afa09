// QMDP over the modes and the prior belief (docs/math.md section 4).
//
// For each mode z, with dx = x - x_bar^z_tau (tau = the mode's time index now) and the other
// players at their mode-z policy means, the ego's Q-function is quadratic in its own control:
//   Q^z(u) = 1/2 (u - u_bar^z)' H_z (u - u_bar^z) + G_z' (u - u_bar^z) + const,
//   H_z = R^11 + B^1' Z^1_{tau+1} B^1,
//   G_z = r^11 + B^1' (zeta^1_{tau+1} + Z^1_{tau+1} (A dx + sum_{j != 1} B^j du^j)).
// The QMDP control minimises sum_z b_z Q^z(u):
//   u* = (sum_z b_z H_z)^-1 sum_z b_z (H_z u_bar^z - G_z),  policy N(u*, (beta sum_z b_z H_z)^-1);
// with a one-hot belief it is exactly that mode's policy.
#pragma once

#include <Eigen/Cholesky>
#include <cmath>

#include "common/lq_game.h"

namespace mpog {

template <class D>
struct EgoPolicy {
  bool ok = false;  // false: the blended Hessian is not positive definite or an input is bad
  typename D::PlayerControl mean = D::PlayerControl::Zero();
  typename D::PlayerControlMatrix covariance = D::PlayerControlMatrix::Zero();
};

// One mode's quadratic Q-function of the ego's control at (tau, x): fills H and (H u_bar - G).
template <class D>
bool ego_q_function(const LqGameSolution<D>& mode, int ego, int tau, const typename D::State& x,
                    typename D::PlayerControlMatrix* H, typename D::PlayerControl* Hu_minus_G) {
  if (tau < 0 || tau >= mode.horizon) return false;
  const int oe = D::control_offset(ego);
  const typename D::State dx = x - mode.nominal.x[tau];
  // The other players at their mode-z policy means: du^j = -P^j dx - alpha^j.
  typename D::Control du = -mode.alpha[tau];
  du.noalias() -= mode.P[tau] * dx;
  const auto& A = mode.lin[tau].A;
  const auto& B = mode.lin[tau].B;
  typename D::State next = A * dx;
  for (int j = 0; j < D::N; ++j) {
    if (j == ego) continue;
    const int oj = D::control_offset(j);
    next.noalias() += B.template middleCols<D::NUA>(oj) * du.template segment<D::NUA>(oj);
  }
  const auto& Z = mode.Z[ego][tau + 1];
  const auto& zeta = mode.zeta[ego][tau + 1];
  const auto Be = B.template middleCols<D::NUA>(oe);
  const typename D::State w = zeta + Z * next;
  const typename D::PlayerControl G =
      mode.cost[ego][tau].r.template segment<D::NUA>(oe) + Be.transpose() * w;
  *H = mode.H[tau].template block<D::NUA, D::NUA>(oe, oe);
  *Hu_minus_G = (*H) * mode.nominal.u[tau].template segment<D::NUA>(oe) - G;
  return true;
}

// QMDP over `num_modes` modes with belief b (summing to 1) at mode time indices tau[z].
// Modes with zero belief are skipped. Allocation-free.
template <class D>
EgoPolicy<D> qmdp_policy(const LqGameSolution<D>* const* modes, const double* belief,
                         const int* tau, int num_modes, const typename D::State& x, int ego,
                         double beta) {
  EgoPolicy<D> out;
  typename D::PlayerControlMatrix Hsum = D::PlayerControlMatrix::Zero();
  typename D::PlayerControl gsum = D::PlayerControl::Zero();
  double total = 0.0;
  for (int z = 0; z < num_modes; ++z) {
    if (!(belief[z] > 0.0)) continue;
    typename D::PlayerControlMatrix H;
    typename D::PlayerControl g;
    if (!ego_q_function(*modes[z], ego, tau[z], x, &H, &g)) return out;
    Hsum += belief[z] * H;
    gsum += belief[z] * g;
    total += belief[z];
  }
  if (!(total > 0.0) || !(beta > 0.0)) return out;
  Eigen::LLT<typename D::PlayerControlMatrix> llt(Hsum);
  if (llt.info() != Eigen::Success) return out;
  out.mean = llt.solve(gsum);
  out.covariance = llt.solve(D::PlayerControlMatrix::Identity()) / beta;
  out.ok = out.mean.allFinite() && out.covariance.allFinite();
  return out;
}

// The prior over modes: b_0(z) ∝ exp(-beta sum_i V^{i,z}(x_0)), a softmax computed stably.
// `value_sums[z]` is sum_i V^{i,z}(x_0). Writes `num_modes` probabilities to `prior`.
inline void prior_from_values(const double* value_sums, int num_modes, double beta, double* prior) {
  double best = INFINITY;
  for (int z = 0; z < num_modes; ++z) best = std::fmin(best, value_sums[z]);
  double total = 0.0;
  for (int z = 0; z < num_modes; ++z) {
    prior[z] = std::exp(-beta * (value_sums[z] - best));
    total += prior[z];
  }
  for (int z = 0; z < num_modes; ++z) prior[z] /= total;
}

// Sum over players of V^{i}(x) at time t for one mode.
template <class D>
double value_sum(const LqGameSolution<D>& mode, int t, const typename D::State& x) {
  double v = 0.0;
  for (int i = 0; i < D::N; ++i) v += mode.value(i, t, x);
  return v;
}

}  // namespace mpog
