// The paper's illustrative toy game (Section III; docs/math.md section 5, docs/toy.md): one step,
// two single integrators from x_0 = 0 (x_1 = x_0 + u),
//   J^1 = 1/2 u1^2 + (3/2)(x^1_1 - x^2_1)^2,
//   J^2 = 1/2 u2^2 + Phi2(x^2_1),  Phi2(x) = softmin((3/2)(x - 1)^2, (3/2)(x + 1)^2 + eps),
//   softmin(a, b) = -ln(e^-a + e^-b).
// P2 wants to reach -1 or +1 (eps > 0: a small preference for +1), P1 wants to track P2. It is not
// a potential game; its two local Nash equilibria (one per local minimum of J^2) are found by the
// generic iterative LQ game solver, and study_toy() runs the whole MPOGames chain on them.
#pragma once

#include <array>

#include "common/density1d.h"
#include "common/game.h"
#include "common/ilq_games.h"
#include "common/lq_game.h"
#include "common/qmdp.h"

namespace mpog {

using ToyDims = GameDims<2, 1, 1>;
using ToyState = ToyDims::State;
using ToyControl = ToyDims::Control;

// The solvers for the toy's dimensions are compiled once, in toy_game.cc.
extern template struct LqGameSolution<ToyDims>;
extern template class MaxEntLqGame<ToyDims>;
extern template class IterativeLqGameSolver<ToyDims>;
extern template EgoPolicy<ToyDims> qmdp_policy<ToyDims>(const LqGameSolution<ToyDims>* const*,
                                                        const double*, const int*, int,
                                                        const ToyState&, int, double);
extern template double value_sum<ToyDims>(const LqGameSolution<ToyDims>&, int, const ToyState&);

// The defaults the paper's printed numbers imply (docs/toy.md).
inline constexpr double kToyDefaultEps = 0.1;
inline constexpr double kToyDefaultBeta = 1.0;

// softmin(a, b) = -ln(e^-a + e^-b), computed stably. When `weight_a` is non-null it receives
// w_a = e^-a / (e^-a + e^-b) (and w_b = 1 - w_a), the weights of the derivatives.
double softmin(double a, double b, double* weight_a = nullptr);

class ToyGame final : public Game<ToyDims> {
 public:
  // Throws std::invalid_argument naming eps when it is not finite.
  explicit ToyGame(double eps = kToyDefaultEps);

  double eps() const { return eps_; }

  // Phi2(x) with its exact first and second derivatives (either pointer may be null).
  double phi2(double x, double* d1 = nullptr, double* d2 = nullptr) const;
  // The players' total costs as functions of the controls (x_0 = 0, so x_1 = u).
  double j1(double u1, double u2) const;
  double j2(double u2) const;

  // ---- Game<ToyDims> ---------------------------------------------------------------------------
  int horizon() const override { return 1; }
  void step(int t, const ToyState& x, const ToyControl& u, ToyState* x_next,
            Linearization<ToyDims>* lin) const override;
  double running_cost(int player, int t, const ToyState& x, const ToyControl& u,
                      CostExpansion<ToyDims>* expansion) const override;
  double terminal_cost(int player, const ToyState& x,
                       CostExpansion<ToyDims>* expansion) const override;

 private:
  double eps_;
};

// Everything about one local NE (mode) of the toy.
struct ToyMode {
  IterativeLqGameReport ne_report;  // the iterative LQ game solve from the mode's start
  double u1 = 0.0;                  // the NE controls
  double u2 = 0.0;
  LqStatus lq_status = LqStatus::kInvalidInput;  // the MaxEnt LQ game at the NE
  Gaussian1d pi1;                                // LQ MaxEnt policies N(u_bar - alpha, std)
  Gaussian1d pi2;
  double V1 = 0.0;  // LQ MaxEnt values c^i_0
  double V2 = 0.0;
};

struct ToyResult {
  double eps = kToyDefaultEps;
  double beta = kToyDefaultBeta;
  // Mode 0 starts from u = (0, +1) (P2 heads to +1), mode 1 from (0, -1).
  std::array<ToyMode, 2> modes;
  // The exact MaxEnt NE from the definitions: pi2 ∝ exp(-beta J^2) by quadrature (any beta) and
  // pi1 = N(3/4 E[u2], 1/(4 beta)).
  Gaussian1d exact_pi1;
  Gaussian1d exact_pi2;
  double exact_pi2_log_partition = 0.0;  // ln ∫ exp(-beta J^2(u)) du (normalises the density)
  // The Gaussian-mixture closed form E[u2] = 3/4 tanh(beta eps / 2), Var = 1/(4 beta) +
  // 9/16 sech^2(beta eps / 2): exp(-beta J^2) is that mixture only at beta = 1 (for other beta
  // it is the mixture of a softmin at temperature 1/beta, not of the paper's Phi2).
  Gaussian1d mixture_pi1;
  Gaussian1d mixture_pi2;
  // MPOGames: prior b0 ∝ exp(-beta sum_i V^{i,z}) and P1's QMDP policy at x_0 (tau = 0).
  std::array<double, 2> b0{};
  bool mpogames_ok = false;
  Gaussian1d mpogames_pi1;
};

// The whole chain with the generic library code (iterative LQ game, MaxEnt LQ game, prior, QMDP).
// Throws std::invalid_argument naming the value for a non-finite eps or beta <= 0 (or non-finite).
ToyResult study_toy(double eps = kToyDefaultEps, double beta = kToyDefaultBeta);

// The exact pi2 = exp(-beta J^2) / Z by trapezoidal quadrature on a grid fine and wide enough for
// ~1e-12 accuracy; writes ln Z when `log_partition` is non-null.
Gaussian1d toy_exact_pi2(const ToyGame& game, double beta, double* log_partition = nullptr);

// The same exact pi2 as probabilities on that grid (what toy_exact_pi2 integrates).
GridDensity1d toy_exact_pi2_grid(const ToyGame& game, double beta, double* log_partition = nullptr);

// The Gaussian-mixture closed form of pi2 (exact at beta = 1; see ToyResult).
Gaussian1d toy_mixture_pi2(double eps, double beta);

// Density of the exact pi2 at u from a study result.
double toy_exact_pi2_density(const ToyGame& game, const ToyResult& result, double u);

// How good the approximations are (docs/toy.md): at one (eps, beta), the LQ MaxEnt policies of
// each mode and MPOGames' policies against the exact MaxEnt NE. P1: the LQ pi1 of mode z and the
// QMDP policy against the exact N(3/4 E[u2], 1/(4 beta)) (closed-form KL); P2: the LQ pi2 of mode z
// and MPOGames' prediction of P2 (the b0-mixture of the LQ pi2) against the exact pi2 on the
// quadrature grid.
struct ToyApproxRow {
  double eps = kToyDefaultEps;
  double beta = kToyDefaultBeta;
  bool ok = false;  // both NE converged, both LQ games and QMDP succeeded
  std::array<double, 2> b0{};
  std::array<ApproxError, 2> lq_pi1{};
  std::array<ApproxError, 2> lq_pi2{};
  ApproxError mpogames_pi1;
  ApproxError mpogames_pi2;
};
// Throws std::invalid_argument as study_toy does.
ToyApproxRow toy_approximation(double eps, double beta);

}  // namespace mpog
