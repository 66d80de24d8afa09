// The MaxEnt feedback-Nash LQ game around a nominal trajectory (docs/math.md section 3): one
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

#include "common/block_ops.h"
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
  // Whether a step whose dynamics are decoupled (A, B block diagonal over the players) and whose
  // players' control Hessians are block diagonal takes the structured pass, which multiplies
  // only the nonzero blocks (on by default; both passes compute the same quantities, see
  // docs/core.md). Off: every step takes the dense pass.
  void set_exploit_structure(bool on) { exploit_structure_ = on; }
  bool exploit_structure() const { return exploit_structure_; }

  // Fills `out` (sized for the game's horizon) around the nominal. `deterministic` skips the
  // MaxEnt constants (the plain feedback-Nash game, as iLQGames uses it). `lin`, when given (T
  // steps), is the dynamics' linearisation along the nominal (what Dynamics::step returns there,
  // e.g. IlqrSolver::solution_linearization): taken instead of recomputed. Allocation-free.
  LqStatus solve(const Trajectory<D>& nominal, LqGameSolution<D>* out, bool deterministic = false,
                 const AlignedVector<Linearization<D>>* lin = nullptr) const;

 private:
  static constexpr double kPi = 3.14159265358979323846;
  static constexpr double kSingularRcond = 1e-13;
  // Whether every coefficient is finite: a sum is non-finite exactly when some term is (NaN and
  // infinities propagate; only a sum of finite terms beyond 1e308 would be a false alarm), and it
  // vectorises, where allFinite() compares coefficient by coefficient.
  template <class M>
  static bool all_finite(const Eigen::MatrixBase<M>& m) {
    return std::isfinite(m.sum());
  }
  static bool finite(const CostExpansion<D>& e) {
    return std::isfinite(e.value + e.q.sum() + e.Q.sum() + e.r.sum() + e.R.sum());
  }
  // Solves S [P alpha] = [Y_P Y_alpha] by Gaussian elimination with partial pivoting on the
  // row-major augmented matrix [Y_P Y_alpha I] (fixed sizes: no blocking, no packing), which also
  // gives S^-1 and so the exact reciprocal condition number 1 / (|S|_1 |S^-1|_1). False when S is
  // singular to kSingularRcond.
  static bool solve_stacked(const CM& S, const GM& YP, const Control& Ya, GM* P, Control* alpha) {
    constexpr int kCols = D::NX + 1 + D::NU;
    Eigen::Matrix<double, D::NU, D::NU, Eigen::RowMajor> L = S;
    Eigen::Matrix<double, D::NU, kCols, Eigen::RowMajor> M;
    M.template leftCols<D::NX>() = YP;
    M.col(D::NX) = Ya;
    M.template rightCols<D::NU>().setIdentity();
    for (int k = 0; k < D::NU; ++k) {
      int p = k;
      for (int r = k + 1; r < D::NU; ++r) {
        if (std::abs(L(r, k)) > std::abs(L(p, k))) p = r;
      }
      if (!(L(p, k) != 0.0)) return false;
      if (p != k) {
        L.row(k).swap(L.row(p));
        M.row(k).swap(M.row(p));
      }
      for (int r = k + 1; r < D::NU; ++r) {
        const double f = L(r, k) / L(k, k);
        if (f == 0.0) continue;
        for (int c = k + 1; c < D::NU; ++c) L(r, c) -= f * L(k, c);
        M.row(r) -= f * M.row(k);
      }
    }
    for (int k = D::NU - 1; k >= 0; --k) {
      for (int c = k + 1; c < D::NU; ++c) M.row(k) -= L(k, c) * M.row(c);
      M.row(k) /= L(k, k);
    }
    const double norm_s = S.cwiseAbs().colwise().sum().maxCoeff();
    const double norm_inv = M.template rightCols<D::NU>().cwiseAbs().colwise().sum().maxCoeff();
    if (!(1.0 / (norm_s * norm_inv) > kSingularRcond)) return false;
    *P = M.template leftCols<D::NX>();
    *alpha = M.col(D::NX);
    return true;
  }
  // True when every player's R^i has zero blocks off the players' diagonal.
  static bool block_diagonal(const CM& R) {
    for (int j = 0; j < D::N; ++j) {
      for (int k = 0; k < D::N; ++k) {
        if (j != k && !R.template block<D::NUA, D::NUA>(D::control_offset(j), D::control_offset(k))
                           .isZero(0.0)) {
          return false;
        }
      }
    }
    return true;
  }
  const Game<D>* game_;
  double beta_;
  bool exploit_structure_ = true;
};

template <class D>
LqStatus MaxEntLqGame<D>::solve(const Trajectory<D>& nominal, LqGameSolution<D>* out,
                                bool deterministic,
                                const AlignedVector<Linearization<D>>* lin) const {
  const int T = game_->horizon();
  if (nominal.horizon() != T || out->horizon != T) return LqStatus::kInvalidInput;
  if (lin != nullptr && static_cast<int>(lin->size()) != T) return LqStatus::kInvalidInput;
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
    if (lin != nullptr) {
      out->lin[t] = (*lin)[t];
    } else {
      game_->step(t, nominal.x[t], nominal.u[t], &scratch, &out->lin[t]);
    }
    const SM& A = out->lin[t].A;
    const IM& B = out->lin[t].B;
    if (!all_finite(A) || !all_finite(B)) return LqStatus::kNonFinite;
    for (int i = 0; i < D::N; ++i) {
      game_->running_cost(i, t, nominal.x[t], nominal.u[t], &out->cost[i][t]);
      if (!finite(out->cost[i][t])) return LqStatus::kNonFinite;
    }
    // The structured pass: decoupled dynamics (B^i = B's column block i is nonzero only in
    // player i's rows) and block-diagonal control Hessians. It forms the same quantities as the
    // dense one, multiplying only the nonzero blocks.
    bool blocks = exploit_structure_ && blockdiag::is_decoupled<D>(A, B);
    for (int i = 0; blocks && i < D::N; ++i) blocks = block_diagonal(out->cost[i][t].R);
    // Stacked system S [P] = [Y_P], S [alpha] = [Y_alpha]; row block i uses player i's value.
    CM S;
    GM YP;
    Control Ya;
    for (int i = 0; i < D::N; ++i) {
      const int oi = D::control_offset(i);
      const SM& Zi = out->Z[i][t + 1];
      const State& zi = out->zeta[i][t + 1];
      Eigen::Matrix<double, D::NUA, D::NX> BiZ;
      if (blocks) {
        // B^i' Z^i = B^ii' (player i's rows of Z^i); then its products with A and B by blocks.
        const int si = D::state_offset(i);
        const Eigen::Matrix<double, D::NUA, D::NXA> Biit =
            B.template block<D::NXA, D::NUA>(si, oi).transpose();
        BiZ.noalias() = Biit.lazyProduct(Zi.template middleRows<D::NXA>(si));
        auto S_rows = S.template middleRows<D::NUA>(oi);
        blockdiag::mul_B<D>(BiZ, B, S_rows);
        auto YP_rows = YP.template middleRows<D::NUA>(oi);
        blockdiag::mul_A<D>(BiZ, A, YP_rows);
        Ya.template segment<D::NUA>(oi).noalias() = Biit * zi.template segment<D::NXA>(si);
      } else {
        const auto Bi = B.template middleCols<D::NUA>(oi);
        const Eigen::Matrix<double, D::NUA, D::NX> Bit = Bi.transpose();
        BiZ.noalias() = Bit.lazyProduct(Zi);
        S.template middleRows<D::NUA>(oi).noalias() = BiZ.lazyProduct(B);
        YP.template middleRows<D::NUA>(oi).noalias() = BiZ.lazyProduct(A);
        Ya.template segment<D::NUA>(oi).noalias() = Bi.transpose() * zi;
      }
      S.template block<D::NUA, D::NUA>(oi, oi) +=
          out->cost[i][t].R.template block<D::NUA, D::NUA>(oi, oi);
      Ya.template segment<D::NUA>(oi) += out->cost[i][t].r.template segment<D::NUA>(oi);
    }
    GM& P = out->P[t];
    Control& alpha = out->alpha[t];
    if (!solve_stacked(S, YP, Ya, &P, &alpha)) return LqStatus::kSingular;

    // The closed loop F = A - B P (the dense pass forms it; the structured one applies A and
    // B P by blocks instead).
    SM F, Ft;
    if (!blocks) {
      F = A;
      F.noalias() -= B.lazyProduct(P);
      Ft = F.transpose();  // column-major left operand for the lazy products below
    }
    const typename D::InputMatrix Pt = P.transpose();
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
      // The inverse in closed form for the small fixed-size block (Eigen's for sizes up to 4; the
      // Cholesky solve against the identity went through the general blocked triangular solve).
      Sigma.template block<D::NUA, D::NUA>(oi, oi) = Hii.inverse() / beta_;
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
      Control Ra = e.R * alpha - e.r;  // R^i is block-diagonal over players (separable costs)
      SM& Z = out->Z[i][t];
      if (blocks) {
        // F'zd = A'zd - P'(B'zd).
        blockdiag::mul_At<D>(A, zd, zeta);
        Control Bzd;
        blockdiag::mul_Bt<D>(B, zd, Bzd);
        Ra -= Bzd;
        zeta += e.q;
        zeta.noalias() += Pt * Ra;
        // Z F = Z A - (Z B) P, and F'(Z F) = A'(Z F) - P'(B'(Z F)).
        SM ZF;
        blockdiag::mul_A<D>(Zn, A, ZF);
        IM ZB;
        blockdiag::mul_B<D>(Zn, B, ZB);
        ZF.noalias() -= ZB.lazyProduct(P);
        GM BZF;
        blockdiag::mul_Bt<D>(B, ZF, BZF);
        // Z is symmetric: the blocks on and above the diagonal, A^II' (Z F)_IJ - (P_I)'(B'Z F)_J,
        // then the mirror.
        for (int I = 0; I < D::N; ++I) {
          const int sI = D::state_offset(I);
          const Eigen::Matrix<double, D::NXA, D::NXA> AIt =
              A.template block<D::NXA, D::NXA>(sI, sI).transpose();
          const Eigen::Matrix<double, D::NXA, D::NU> PIt =
              P.template middleCols<D::NXA>(sI).transpose();
          for (int J = I; J < D::N; ++J) {
            const int sJ = D::state_offset(J);
            auto ZIJ = Z.template block<D::NXA, D::NXA>(sI, sJ);
            ZIJ.noalias() = AIt.lazyProduct(ZF.template block<D::NXA, D::NXA>(sI, sJ));
            ZIJ.noalias() -= PIt.lazyProduct(BZF.template middleCols<D::NXA>(sJ));
          }
        }
        Z += e.Q;
        // + sum_j P^j' R^ij P^j over the nonzero blocks R^ij (player i's own, for a cost that
        // depends on its own controls only).
        for (int j = 0; j < D::N; ++j) {
          const int oj = D::control_offset(j);
          const PM Rij = e.R.template block<D::NUA, D::NUA>(oj, oj);
          if (Rij.isZero(0.0)) continue;
          Eigen::Matrix<double, D::NUA, D::NX> RPj;
          RPj.noalias() = Rij * P.template middleRows<D::NUA>(oj);
          const Eigen::Matrix<double, D::NX, D::NUA> Pjt =
              P.template middleRows<D::NUA>(oj).transpose();
          for (int I = 0; I < D::N; ++I) {
            const int sI = D::state_offset(I);
            for (int J = I; J < D::N; ++J) {
              const int sJ = D::state_offset(J);
              Z.template block<D::NXA, D::NXA>(sI, sJ).noalias() +=
                  Pjt.template middleRows<D::NXA>(sI).lazyProduct(
                      RPj.template middleCols<D::NXA>(sJ));
            }
          }
        }
        // The mirror, and the diagonal blocks made exactly symmetric.
        blockdiag::mirror_upper_blocks<D>(Z);
      } else {
        zeta.noalias() = Ft * zd;
        zeta += e.q;
        zeta.noalias() += P.transpose() * Ra;
        // Z <- F'Z F + Q + sum_j P^j' R^ij P^j
        SM ZF;
        ZF.noalias() = Zn.lazyProduct(F);
        Z.noalias() = Ft.lazyProduct(ZF);
        Z += e.Q;
        GM RP;
        RP.noalias() = e.R.lazyProduct(P);
        Z.noalias() += Pt.lazyProduct(RP);
        Z = 0.5 * (Z + Z.transpose()).eval();
      }
      // Constant: nominal cost, the deterministic terms at dx = 0, and the MaxEnt terms.
      double c = out->c[i][t + 1] + e.value;
      c += 0.5 * alpha.dot(e.R * alpha) - e.r.dot(alpha);
      // 1/2 d'Zn d + zn'd with Zn d = zd - zn (no second product).
      c += 0.5 * (d.dot(zd) + zn.dot(d));
      if (!deterministic) {
        c += half_logdet[i] / beta_;
        // + 1/2 sum_{j != i} tr(H^ij Sigma^j), H^ij = R^ij + B^j' Z^i B^j.
        for (int j = 0; j < D::N; ++j) {
          if (j == i) continue;
          const int oj = D::control_offset(j);
          PM Hij;
          if (blocks) {
            const int sj = D::state_offset(j);
            const auto Bjj = B.template block<D::NXA, D::NUA>(sj, oj);
            Hij.noalias() = Bjj.transpose() * Zn.template block<D::NXA, D::NXA>(sj, sj) * Bjj;
          } else {
            const auto Bj = B.template middleCols<D::NUA>(oj);
            Hij.noalias() = Bj.transpose() * Zn * Bj;
          }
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
