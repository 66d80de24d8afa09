// Bayesian belief over the modes (docs/math.md section 4, the paper's eq. 15), in log space:
//   log b_{t+1}(z) = log b_t(z) + sum_{j != ego} log N(u_hat^j_t ; mu^{j,z}_t(x_t), Sigma^{j,z}_t)
//   + const
// with the other players' MaxEnt Gaussian policies of each mode, evaluated at the state the
// controls were applied from. Normalised by log-sum-exp; a step whose likelihoods all underflow
// (or are not finite) leaves the belief unchanged and is counted. Allocation-free.
#pragma once

#include <Eigen/Cholesky>
#include <array>
#include <cmath>
#include <cstdint>

#include "common/lq_game.h"

namespace mpog {

// log N(u; mu, Sigma) of one player's control under mode `mode` at (tau, x): the policy mean is
// (u_bar - P dx - alpha) restricted to the player, Sigma = (beta H^jj)^-1. Returns NaN when the
// time index is out of range or H^jj is not positive definite.
template <class D>
double policy_log_likelihood(const LqGameSolution<D>& mode, int player, int tau,
                             const typename D::State& x, const typename D::PlayerControl& u) {
  constexpr double kLog2Pi = 1.8378770664093454836;
  if (tau < 0 || tau >= mode.horizon) return std::numeric_limits<double>::quiet_NaN();
  const int o = D::control_offset(player);
  const typename D::State dx = x - mode.nominal.x[tau];
  typename D::PlayerControl mean =
      mode.nominal.u[tau].template segment<D::NUA>(o) - mode.alpha[tau].template segment<D::NUA>(o);
  mean.noalias() -= mode.P[tau].template middleRows<D::NUA>(o) * dx;
  // Precision beta H^jj; log det Sigma = -log det(beta H^jj).
  const typename D::PlayerControlMatrix precision =
      mode.beta * mode.H[tau].template block<D::NUA, D::NUA>(o, o);
  Eigen::LLT<typename D::PlayerControlMatrix> llt(precision);
  if (llt.info() != Eigen::Success) return std::numeric_limits<double>::quiet_NaN();
  const typename D::PlayerControl r = u - mean;
  const typename D::PlayerControl Lr = llt.matrixU() * r;  // r' P r = |U r|^2 with P = U'U
  double logdet_precision = 0.0;
  for (int k = 0; k < D::NUA; ++k) logdet_precision += 2.0 * std::log(llt.matrixL()(k, k));
  return -0.5 * Lr.squaredNorm() + 0.5 * logdet_precision - 0.5 * D::NUA * kLog2Pi;
}

// The evidence of every other player's controls for one mode: the sum over players j != ego (and
// not in skip_mask, bit j) of policy_log_likelihood(mode, j, tau, x, u^j), u^j the block of
// `controls` (the ego's own block is not read). Given the mode and the state, the players' MaxEnt
// policies are independent Gaussians, so for N players the likelihood of the joint mode is the
// product over the others (the paper's eq. 15 with more than one other agent). NaN when a term is.
template <class D>
double others_log_likelihood(const LqGameSolution<D>& mode, int ego, int tau,
                             const typename D::State& x, const typename D::Control& controls,
                             unsigned skip_mask = 0) {
  double sum = 0.0;
  for (int j = 0; j < D::N; ++j) {
    if (j == ego || ((skip_mask >> j) & 1u) != 0) continue;
    sum += policy_log_likelihood(
        mode, j, tau, x,
        typename D::PlayerControl(controls.template segment<D::NUA>(D::control_offset(j))));
  }
  return sum;
}

template <int kMaxModes>
class ModeBelief {
 public:
  ModeBelief() { reset_uniform(1); }

  int num_modes() const { return num_modes_; }
  double probability(int z) const { return prob_[z]; }
  double log_probability(int z) const { return log_b_[z]; }
  const double* probabilities() const { return prob_.data(); }
  // Steps whose likelihoods all underflowed or were not finite (the belief was kept).
  int64_t degenerate_updates() const { return degenerate_; }

  // Uniform over `num_modes` (1..kMaxModes).
  void reset_uniform(int num_modes) {
    num_modes_ = clamp_modes(num_modes);
    for (int z = 0; z < num_modes_; ++z) log_b_[z] = -std::log(static_cast<double>(num_modes_));
    refresh();
  }
  // From probabilities (need not be normalised; non-positive or non-finite entries get the
  // smallest representable weight rather than -inf so that the belief can always recover).
  void reset(const double* prior, int num_modes) {
    num_modes_ = clamp_modes(num_modes);
    for (int z = 0; z < num_modes_; ++z) {
      log_b_[z] = (prior[z] > 0 && std::isfinite(prior[z])) ? std::log(prior[z]) : kLogFloor;
    }
    normalise();
  }

  // Adds per-mode log-likelihoods. Returns false (belief unchanged, counted) when every entry is
  // non-finite or the sum underflows to -inf for all modes.
  bool update(const double* log_likelihood) {
    std::array<double, kMaxModes> next{};
    bool any = false;
    for (int z = 0; z < num_modes_; ++z) {
      const double l = log_likelihood[z];
      next[z] = std::isfinite(l) ? log_b_[z] + l : -INFINITY;
      any = any || std::isfinite(next[z]);
    }
    if (!any) {
      ++degenerate_;
      return false;
    }
    for (int z = 0; z < num_modes_; ++z) log_b_[z] = std::isfinite(next[z]) ? next[z] : kLogFloor;
    normalise();
    return true;
  }

 private:
  static constexpr double kLogFloor = -700.0;  // exp(-700) ~ 1e-304: representable, recoverable
  static int clamp_modes(int n) { return n < 1 ? 1 : (n > kMaxModes ? kMaxModes : n); }

  void normalise() {
    double m = -INFINITY;
    for (int z = 0; z < num_modes_; ++z) m = std::fmax(m, log_b_[z]);
    double s = 0.0;
    for (int z = 0; z < num_modes_; ++z) s += std::exp(log_b_[z] - m);
    const double lse = m + std::log(s);
    for (int z = 0; z < num_modes_; ++z) log_b_[z] = std::fmax(log_b_[z] - lse, kLogFloor);
    refresh();
  }
  void refresh() {
    double s = 0.0;
    for (int z = 0; z < num_modes_; ++z) s += (prob_[z] = std::exp(log_b_[z]));
    for (int z = 0; z < num_modes_; ++z) prob_[z] /= s;
  }

  int num_modes_ = 1;
  std::array<double, kMaxModes> log_b_{};
  std::array<double, kMaxModes> prob_{};
  int64_t degenerate_ = 0;
};

}  // namespace mpog
