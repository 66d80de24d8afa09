// The exact MaxEnt feedback-Nash equilibrium of a two-player game in which each player drives one
// coordinate, x = (p1, p2), u = (u1, u2), x_{t+1} = x_t + dt u (the toy's and the 1-D merge's
// dims), by quadrature on a grid: the soft Bellman fixed point without any LQ approximation
// (docs/toy.md, "How good the approximations are"; docs/math.md section 3 for the definitions).
//
// Each player's control lives on the uniform grid u_k = c_i - w + k h, k = 0..n-1, h = 2w/(n-1).
// The states reachable from x0 then lie on a lattice, p_i = x0_i + dt (t (c_i - w) + j h),
// j = 0..t(n-1), so every integral below is a grid sum and no value is interpolated. Backwards
// from V^i_T = terminal cost, at every lattice state of every step t:
//   Q^i(u1, u2)    = c^i_t(x, u) + V^i_{t+1}(x + dt u)
//   Qbar^i(u_i)    = E_{u_j ~ pi^j}[Q^i(u_i, u_j)]                   (j the other player)
//   pi^i(u_i | x)  = exp(-beta Qbar^i(u_i)) / Z^i,  Z^i = sum_k h exp(-beta Qbar^i(u_k))
//   V^i_t(x)       = -(1/beta) ln Z^i        (= E_pi[Q^i] - H(pi^i)/beta)
// The stage's coupled pair (pi^1, pi^2) (a logit quantal-response equilibrium of the stage game)
// is found by damped simultaneous iteration p <- (1 - d) p + d softmax(-beta Qbar(p)). At small
// beta it is unique; at large beta a game with several local NE has several such fixed points
// (one near each mode) and which one the iteration reaches depends on its start. The start is an
// option, applied at every stage, so a solve follows one branch consistently over time: uniform
// policies (the branch connected to beta -> 0), or P1 at its grid's high end and P2 at its low end
// (the "player 1 ahead" branch), or the reverse, or (kSymmetric, for a game symmetric under
// swapping the players, from a symmetric x0) the symmetric branch: at the states with p1 = p2 the
// iteration runs in the symmetric subspace pi^1 = pi^2, where the symmetric equilibrium is found
// even where it is unstable under the two-policy iteration (at large beta it is: the policies
// slide to a mode), and every other state is solved once per mirror pair.
#pragma once

#include <array>
#include <vector>

#include "common/density1d.h"
#include "common/game.h"

namespace mpog {

using OneDimPairDims = GameDims<2, 1, 1>;

enum class StageStart {
  kUniform,      // both policies uniform
  kFirstAhead,   // P1 a point mass at its grid's high end, P2 at its low end
  kSecondAhead,  // the reverse
  kSymmetric     // the symmetric branch (see above)
};

struct SoftBellmanOptions {
  double beta = 1.0;
  double dt = 1.0;                           // the game's step (checked against Game::step)
  std::array<double, 2> u_center{0.0, 0.0};  // c_i
  double u_half_width = 3.0;                 // w
  int points = 41;                           // n >= 2 per player
  int max_iterations = 2000;                 // per stage fixed point
  double damping =
      0.5;  // in (0, 1]: p <- (1 - d) p + d softmax (adapted in the symmetric subspace: see .cc)
  double tolerance = 1e-12;                 // max |softmax(-beta Qbar) - p| at the fixed point
  StageStart start = StageStart::kUniform;  // where every stage's iteration starts
};

struct SoftBellmanReport {
  bool converged = false;     // every stage's fixed point to tolerance
  int states = 0;             // lattice states solved, t = 0..T-1 (kSymmetric: one per mirror pair)
  int unconverged = 0;        // of them, stages that hit max_iterations
  int max_iterations = 0;     // the most any stage took
  double max_residual = 0.0;  // the largest stage residual
};

class SoftBellmanGrid {
 public:
  using D = OneDimPairDims;
  using State = D::State;
  using Control = D::Control;

  // Throws std::invalid_argument naming the value: a null game, beta <= 0, dt <= 0, points < 2,
  // u_half_width <= 0, a damping outside (0, 1], max_iterations < 1, tolerance <= 0, more lattice
  // states at T than kMaxStates or more policy entries (states at T - 1 times n) than
  // kMaxPolicyEntries (each is a double per player).
  SoftBellmanGrid(const Game<D>* game, const SoftBellmanOptions& options);

  static constexpr long kMaxStates = 4'000'000;
  static constexpr long kMaxPolicyEntries = 20'000'000;

  // Solves from x0. Throws std::invalid_argument when the game's step is not x + dt u, or for
  // kSymmetric when x0, the grid or the game is not symmetric under the swap.
  SoftBellmanReport solve(const State& x0);

  const SoftBellmanOptions& options() const { return options_; }
  int horizon() const { return horizon_; }
  double grid_step() const { return h_; }
  double control(int player, int k) const;
  int lattice_size(int t) const { return t * (options_.points - 1) + 1; }
  State state(int t, int j1, int j2) const;
  double value(int player, int t, int j1, int j2) const;
  GridDensity1d policy(int player, int t, int j1, int j2) const;

 private:
  // The stage fixed point at one state from the given start; returns the iterations used and
  // writes the residual. q[i] holds Q^i as n x n (row k1, column k2).
  // `symmetric`: one policy for both players (q[1] must be q[0] transposed).
  int solve_stage(const std::array<std::vector<double>, 2>& q,
                  std::array<std::vector<double>, 2>* p, double* residual,
                  std::array<double, 2>* values, bool symmetric) const;
  long index(int t, int j1, int j2) const { return static_cast<long>(j1) * lattice_size(t) + j2; }

  const Game<D>* game_;
  SoftBellmanOptions options_;
  int horizon_ = 0;
  double h_ = 0.0;
  State x0_ = State::Zero();
  // Per step t = 0..T: values [player][state]; t = 0..T-1: policies [player][state * n + k].
  std::vector<std::array<std::vector<double>, 2>> values_;
  std::vector<std::array<std::vector<double>, 2>> policies_;
};

}  // namespace mpog
