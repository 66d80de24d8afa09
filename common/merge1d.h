// A short-horizon two-car one-dimensional merge game (issue 13 part 5; docs/toy.md, "The 1-D
// merge"): where the LQ MaxEnt NE of each mode and MPOGames' mixture can be compared with the
// exact MaxEnt NE (common/soft_bellman.h). Each car i drives its lane's arc length p_i (m, the
// merge point at 0) at the speed it chooses, x_{t+1} = x_t + dt u. Player i's cost:
//   sum_{t<T} 1/2 r (u_i - v_ref)^2  +  sum_{t=1..T} phi(x_t)  +  sum_{t=1..T} 1/2 k (d_i - g)^2,
//   phi(x) = w exp(-d^2 / (2 sigma^2)) exp(-s^2 / (2 l^2)),  d = p1 - p2,  s = (p1 + p2) / 2,
// with d_1 = d, d_2 = -d. phi is the collision cost of the merged lane, gated to a zone of length
// ~l around the merge point (l = inf: everywhere); both cars pay it. Its two local NE are the two
// passing orders. The quadratic coupling (k, g: each car wants to lead by g) is off by default:
// with w = 0 and k > 0 the game is LQ, so its LQ MaxEnt NE is exact (the solver's test oracle).
#pragma once

#include <array>
#include <limits>

#include "common/density1d.h"
#include "common/game.h"
#include "common/ilq_games.h"
#include "common/lq_game.h"
#include "common/soft_bellman.h"

namespace mpog {

using Merge1dDims = OneDimPairDims;

struct Merge1dParams {
  int horizon = 3;
  double dt = 0.5;                          // s
  double v_ref = 1.0;                       // m/s, both cars' preferred speed
  double r = 1.0;                           // speed-tracking weight
  double w = 4.0;                           // collision cost's height
  double sigma = 0.5;                       // its width in the gap d (m)
  double zone = 1.0;                        // the merge zone's length scale l (m); inf: no gate
  double k = 0.0;                           // quadratic coupling (the LQ test game)
  double g = 0.0;                           // the lead each car wants under the coupling (m)
  std::array<double, 2> start{-1.0, -1.0};  // p_i at t = 0 (m)
};

class Merge1dGame final : public Game<Merge1dDims> {
 public:
  // Throws std::invalid_argument naming the value: horizon < 1, dt, r, sigma or zone <= 0, w or
  // k < 0, or anything non-finite (zone may be +inf).
  explicit Merge1dGame(const Merge1dParams& params);
  const Merge1dParams& params() const { return params_; }

  // The state cost player i pays at x (t >= 1): phi plus the coupling, with gradient and Hessian.
  double state_cost(int player, const Merge1dDims::State& x, Merge1dDims::State* grad,
                    Merge1dDims::StateMatrix* hess) const;

  int horizon() const override { return params_.horizon; }
  void step(int t, const Merge1dDims::State& x, const Merge1dDims::Control& u,
            Merge1dDims::State* x_next, Linearization<Merge1dDims>* lin) const override;
  double running_cost(int player, int t, const Merge1dDims::State& x, const Merge1dDims::Control& u,
                      CostExpansion<Merge1dDims>* expansion) const override;
  double terminal_cost(int player, const Merge1dDims::State& x,
                       CostExpansion<Merge1dDims>* expansion) const override;

 private:
  Merge1dParams params_;
};

struct Merge1dMode {
  IterativeLqGameReport ne_report;
  double lead = 0.0;  // p1_T - p2_T along the NE (> 0: car 1 passes first)
  LqStatus lq_status = LqStatus::kInvalidInput;
  // Converged, its LQ game solved, and its passing order the mode's (mode 0: lead > 0).
  bool valid = false;
  std::array<Gaussian1d, 2> pi{};  // the LQ MaxEnt policies at x0
  std::array<double, 2> V{};       // the LQ MaxEnt values c^i_0
};

struct Merge1dGrid {
  int points = 41;          // per player
  double half_width = 0.0;  // of the control grid around v_ref; 0: 1.5 + 6 / sqrt(beta r)
};

// One branch of the exact MaxEnt NE (common/soft_bellman.h), at x0.
struct Merge1dExact {
  StageStart start = StageStart::kUniform;
  SoftBellmanReport report;
  std::array<GridDensity1d, 2> pi;
  std::array<Gaussian1d, 2> moments{};
  std::array<double, 2> V{};
};

struct Merge1dStudy {
  Merge1dParams params;
  double beta = 1.0;
  // Mode 0 starts the iterative LQ game from car 1 faster (u = v_ref +- 0.5), mode 1 the reverse.
  std::array<Merge1dMode, 2> modes;
  std::array<double, 2> b0{};  // MPOGames' prior over the valid modes (0 for an invalid one)
  bool mpogames_ok = false;
  Gaussian1d mpogames_pi1;  // car 1's (the ego's) QMDP policy at x0
  // The exact MaxEnt NE from the three stage starts: [0] the hedging branch: symmetric from a
  // symmetric start (kSymmetric), else uniform (the branch connected to beta -> 0); [1] car 1
  // ahead (mode 0's branch), [2] car 2 ahead (mode 1's).
  double grid_step = 0.0;
  std::array<Merge1dExact, 3> exact;
  bool exact_unique = false;  // all three branches agree at x0 (max |dp| <= kSameBranch)
  static constexpr double kSameBranch = 1e-6;
  // Errors, per player i, signed approximation - exact: LQ mode z against the uniform branch
  // (lq_vs_uniform[z][i]) and against its own branch z + 1 (lq_vs_branch[z][i]); MPOGames against
  // branch 0 (i = 0: the QMDP policy; i = 1: the b0-mixture of the modes' LQ policies of
  // car 2, what MPOGames predicts for the other car). Zero for an invalid mode.
  std::array<std::array<ApproxError, 2>, 2> lq_vs_uniform{};
  std::array<std::array<ApproxError, 2>, 2> lq_vs_branch{};
  std::array<ApproxError, 2> mpogames_vs_uniform{};
};

// The whole chain: the two NE by the iterative LQ game, the MaxEnt LQ game at each, MPOGames' prior
// and QMDP, the exact MaxEnt NE and the errors. Throws std::invalid_argument naming the value for
// bad parameters, beta <= 0 or a grid of < 2 points.
Merge1dStudy study_merge1d(const Merge1dParams& params, double beta,
                           const Merge1dGrid& grid = Merge1dGrid());

}  // namespace mpog
