// The MaxEnt feedback-Nash LQ game around a nominal trajectory (docs MATH.md section 3): one
// backward pass that linearises the dynamics, quadratises every player's own cost, and returns
// per step the Gaussian policies pi^i_t(u^i | x) = N(u_bar^i - P^i dx - alpha^i, (beta H^ii)^-1)
// and per player the quadratic value functions V^i_t(x) = 1/2 dx'Z dx + zeta'dx + c with the
// MaxEnt constants. Workspaces are sized at construction; solve() allocates nothing.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <array>
#include <cmath>
#include <vector>

#include "common/check.h"
#include "common/game.h"

namespace mpog {

enum class LqStatus {
  kOk,
  kSingular,    // the coupled gain system S is singular at some step
  kIndefinite,  // some H^ii is not positive definite: that Gaussian policy does not exist
  kNonFinite,   // a non-finite expansion (bad nominal)
  kInvalidInput,
};
const char* to_string(LqStatus status);

// Everything the inference and QMDP need from one mode.
template <class D>
struct LqGameSolution {
  using State = typename D::State;
  using Control = typename D::Control;
  int horizon = 0;
  double beta = 1.0;
  Trajectory<D> nominal;                                // x_bar_0..T, u_bar_0..T-1
  AlignedVector<Linearization<D>> lin;                  // A_t, B_t at the nominal
  AlignedVector<typename D::GainMatrix> P;              // stacked feedback gains
  AlignedVector<Control> alpha;                         // stacked feedforward terms
  AlignedVector<typename D::ControlMatrix> H;           // block-diagonal: H^ii per player
  AlignedVector<typename D::ControlMatrix> covariance;  // block-diagonal: (beta H^ii)^-1
  // Per player i: value function along the nominal, t = 0..T, and the cost expansion at t.
  std::array<AlignedVector<typename D::StateMatrix>, D::N> Z;
  std::array<AlignedVector<State>, D::N> zeta;
  std::array<std::vector<double>, D::N> c;
  std::array<AlignedVector<CostExpansion<D>>, D::N> cost;  // t = 0..T (T: terminal)

  LqGameSolution() = default;
  explicit LqGameSolution(int T)
      : horizon(T),
        nominal(T),
        lin(T),
        P(T, D::GainMatrix::Zero()),
        alpha(T, Control::Zero()),
        H(T, D::ControlMatrix::Zero()),
        covariance(T, D::ControlMatrix::Zero()) {
    for (int i = 0; i < D::N; ++i) {
      Z[i].assign(T + 1, D::StateMatrix::Zero());
      zeta[i].assign(T + 1, State::Zero());
      c[i].assign(T + 1, 0.0);
      cost[i].resize(T + 1);
    }
  }

  // Player i's MaxEnt value at x for time t: 1/2 dx'Z dx + zeta'dx + c, dx = x - x_bar_t.
  double value(int player, int t, const State& x) const {
    const State dx = x - nominal.x[t];
    return 0.5 * dx.dot(Z[player][t] * dx) + zeta[player][t].dot(dx) + c[player][t];
  }
  // Mean of the stacked policy at (t, x): u_bar - P dx - alpha.
  Control policy_mean(int t, const State& x) const {
    Control u = nominal.u[t] - alpha[t];
    u.noalias() -= P[t] * (x - nominal.x[t]);
    return u;
  }
};

template <class D>
class MaxEntLqGame {
 public:
  using State = typename D::State;
  using Control = typename D::Control;
  using SM = typename D::StateMatrix;
  using IM = typename D::InputMatrix;
  using GM = typename D::GainMatrix;
  using CM = typename D::ControlMatrix;
  using PM = typename D::PlayerControlMatrix;

  // Throws std::invalid_argument for beta <= 0 (or non-finite) or a null game.
  MaxEntLqGame(const Game<D>* game, double beta) : game_(game), beta_(beta) {
    MPOG_THROW_UNLESS(game != nullptr, "the LQ game needs a game");
    MPOG_THROW_UNLESS(std::isfinite(beta) && beta > 0, "beta must be > 0, got " << beta);
    MPOG_THROW_UNLESS(game->horizon() > 0, "horizon must be > 0, got " << game->horizon());
  }
  double beta() const { return beta_; }
  const Game<D>& game() const { return *game_; }

  // Fills `out` (sized for the game's horizon) around the nominal. `deterministic` skips the
  // MaxEnt constants (the plain feedback-Nash game, as iLQGames uses it). Allocation-free.
  LqStatus solve(const Trajectory<D>& nominal, LqGameSolution<D>* out,
                 bool deterministic = false) const;

 private:
  static constexpr double kPi = 3.14159265358979323846;
  static constexpr double kSingularRcond = 1e-13;
  static bool finite(const CostExpansion<D>& e) {
    return std::isfinite(e.value) && e.q.allFinite() && e.Q.allFinite() && e.r.allFinite() &&
           e.R.allFinite();
  }
  const Game<D>* game_;
  double beta_;
};

template <class D>
LqStatus MaxEntLqGame<D>::solve(const Trajectory<D>& nominal, LqGameSolution<D>* out,
                                bool deterministic) const {
  const int T = game_->horizon();
  if (nominal.horizon() != T || out->horizon != T) return LqStatus::kInvalidInput;
  out->beta = beta_;
  for (int t = 0; t <= T; ++t) out->nominal.x[t] = nominal.x[t];
  for (int t = 0; t < T; ++t) out->nominal.u[t] = nominal.u[t];

  // Terminal values: the quadratised Phi^i.
  for (int i = 0; i < D::N; ++i) {
    CostExpansion<D>& e = out->cost[i][T];
    game_->terminal_cost(i, nominal.x[T], &e);
    if (!finite(e)) return LqStatus::kNonFinite;
    out->Z[i][T] = e.Q;
    out->zeta[i][T] = e.q;
    out->c[i][T] = e.value;
  }
  LqStatus status = LqStatus::kOk;
  State scratch;
  for (int t = T - 1; t >= 0; --t) {
    game_->step(t, nominal.x[t], nominal.u[t], &scratch, &out->lin[t]);
    const SM& A = out->lin[t].A;
    const IM& B = out->lin[t].B;
    if (!A.allFinite() || !B.allFinite()) return LqStatus::kNonFinite;
    for (int i = 0; i < D::N; ++i) {
      game_->running_cost(i, t, nominal.x[t], nominal.u[t], &out->cost[i][t]);
      if (!finite(out->cost[i][t])) return LqStatus::kNonFinite;
    }
    // Stacked system S [P] = [Y_P], S [alpha] = [Y_alpha]; row block i uses player i's value.
    CM S;
    GM YP;
    Control Ya;
    for (int i = 0; i < D::N; ++i) {
      const int oi = D::control_offset(i);
      const SM& Zi = out->Z[i][t + 1];
      const State& zi = out->zeta[i][t + 1];
      const auto Bi = B.template middleCols<D::NUA>(oi);
      const Eigen::Matrix<double, D::NUA, D::NX> Bit = Bi.transpose();
      Eigen::Matrix<double, D::NUA, D::NX> BiZ;
      BiZ.noalias() = Bit.lazyProduct(Zi);
      S.template middleRows<D::NUA>(oi).noalias() = BiZ.lazyProduct(B);
      S.template block<D::NUA, D::NUA>(oi, oi) +=
          out->cost[i][t].R.template block<D::NUA, D::NUA>(oi, oi);
      YP.template middleRows<D::NUA>(oi).noalias() = BiZ.lazyProduct(A);
      Ya.template segment<D::NUA>(oi).noalias() = Bi.transpose() * zi;
      Ya.template segment<D::NUA>(oi) += out->cost[i][t].r.template segment<D::NUA>(oi);
    }
    Eigen::PartialPivLU<CM> lu(S);
    if (!(lu.rcond() > kSingularRcond)) {
      return LqStatus::kSingular;
    }
    GM& P = out->P[t];
    Control& alpha = out->alpha[t];
    P.noalias() = lu.solve(YP);
    alpha.noalias() = lu.solve(Ya);

    SM F = A;
    F.noalias() -= B.lazyProduct(P);
    const SM Ft = F.transpose();  // column-major left operand for the lazy products below
    State d;
    d.noalias() = -B * alpha;

    // Policies: H^ii = R^ii + B^i' Z^i B^i (the diagonal block of S), Sigma^i = (beta H^ii)^-1.
    CM& H = out->H[t];
    CM& Sigma = out->covariance[t];
    H.setZero();
    Sigma.setZero();
    std::array<double, D::N> half_logdet{};
    for (int i = 0; i < D::N; ++i) {
      const int oi = D::control_offset(i);
      const PM Hii = S.template block<D::NUA, D::NUA>(oi, oi);
      H.template block<D::NUA, D::NUA>(oi, oi) = Hii;
      Eigen::LLT<PM> llt(Hii);
      if (llt.info() != Eigen::Success) {
        status = LqStatus::kIndefinite;
        half_logdet[i] = 0.0;
        continue;
      }
      Sigma.template block<D::NUA, D::NUA>(oi, oi) = llt.solve(PM::Identity()) / beta_;
      // 1/2 ln det(beta H / (2 pi)) from the Cholesky factor.
      double logdet = 0.0;
      for (int k = 0; k < D::NUA; ++k) logdet += 2.0 * std::log(llt.matrixL()(k, k));
      half_logdet[i] = 0.5 * (logdet + D::NUA * std::log(beta_ / (2.0 * kPi)));
    }

    for (int i = 0; i < D::N; ++i) {
      const CostExpansion<D>& e = out->cost[i][t];
      const SM& Zn = out->Z[i][t + 1];
      const State& zn = out->zeta[i][t + 1];
      // zeta <- F'(zeta + Z d) + q + sum_j P^j'(R^ij alpha^j - r^ij)
      State zd = zn;
      zd.noalias() += Zn * d;
      State& zeta = out->zeta[i][t];
      zeta.noalias() = Ft * zd;
      zeta += e.q;
      Control Ra = e.R * alpha - e.r;  // R^i is block-diagonal over players (separable costs)
      zeta.noalias() += P.transpose() * Ra;
      // Z <- F'Z F + Q + sum_j P^j' R^ij P^j
      SM ZF;
      ZF.noalias() = Zn.lazyProduct(F);
      SM& Z = out->Z[i][t];
      Z.noalias() = Ft.lazyProduct(ZF);
      Z += e.Q;
      GM RP;
      RP.noalias() = e.R.lazyProduct(P);
      const typename D::InputMatrix Pt = P.transpose();
      Z.noalias() += Pt.lazyProduct(RP);
      Z = 0.5 * (Z + Z.transpose()).eval();
      // Constant: nominal cost, the deterministic terms at dx = 0, and the MaxEnt terms.
      double c = out->c[i][t + 1] + e.value;
      c += 0.5 * alpha.dot(e.R * alpha) - e.r.dot(alpha);
      c += 0.5 * d.dot(Zn * d) + zn.dot(d);
      if (!deterministic) {
        c += half_logdet[i] / beta_;
        // + 1/2 sum_{j != i} tr(H^ij Sigma^j), H^ij = R^ij + B^j' Z^i B^j.
        for (int j = 0; j < D::N; ++j) {
          if (j == i) continue;
          const int oj = D::control_offset(j);
          const auto Bj = B.template middleCols<D::NUA>(oj);
          PM Hij;
          Hij.noalias() = Bj.transpose() * Zn * Bj;
          Hij += e.R.template block<D::NUA, D::NUA>(oj, oj);
          c += 0.5 * (Hij * Sigma.template block<D::NUA, D::NUA>(oj, oj)).trace();
        }
      }
      out->c[i][t] = c;
    }
  }
  return status;
}

}  // namespace mpog
