// A potential game (docs/math.md section 2): player i's cost is its own "self" cost plus symmetric
// pairwise couplings, J^i = self^i + sum_{j != i} c(x^i, x^j). Then
//   P = sum_i self^i + sum_{i<j} c(x^i, x^j)
// is a potential: J^i - P does not depend on player i's variables, so every local minimiser of the
// optimal control problem P is a local (open-loop) Nash equilibrium of the game.
//
// Subclasses implement the self and coupling terms once; this class derives both views from them:
// the Game (each player's cost, for the MaxEnt LQ feedback game) and the Ocp (the potential, for
// iLQR and the NLopt backend). Every term *adds* into the expansion it is given (null: value only).
#pragma once

#include "common/game.h"

namespace mpog {

template <class D>
class PotentialGame : public Game<D> {
 public:
  // ---- to implement -------------------------------------------------------------------------
  virtual double self_running(int player, int t, const typename D::State& x,
                              const typename D::Control& u, CostExpansion<D>* add_to) const = 0;
  virtual double self_terminal(int player, const typename D::State& x,
                               CostExpansion<D>* add_to) const = 0;
  // Symmetric in (i, j); depends on states only. `terminal` is true at x_T.
  virtual double coupling(int i, int j, const typename D::State& x, bool terminal,
                          CostExpansion<D>* add_to) const = 0;
  virtual const typename D::Control& control_lower() const = 0;
  virtual const typename D::Control& control_upper() const = 0;

  // ---- the Game view: player i's own cost ----------------------------------------------------
  double running_cost(int player, int t, const typename D::State& x, const typename D::Control& u,
                      CostExpansion<D>* expansion) const final {
    if (expansion != nullptr) expansion->set_zero();
    double value = self_running(player, t, x, u, expansion);
    for (int j = 0; j < D::N; ++j) {
      if (j != player) value += coupling(player, j, x, false, expansion);
    }
    if (expansion != nullptr) expansion->value = value;
    return value;
  }
  double terminal_cost(int player, const typename D::State& x,
                       CostExpansion<D>* expansion) const final {
    if (expansion != nullptr) expansion->set_zero();
    double value = self_terminal(player, x, expansion);
    for (int j = 0; j < D::N; ++j) {
      if (j != player) value += coupling(player, j, x, true, expansion);
    }
    if (expansion != nullptr) expansion->value = value;
    return value;
  }

  // ---- the Ocp view: the potential ------------------------------------------------------------
  class Potential final : public Ocp<D> {
   public:
    explicit Potential(const PotentialGame* game) : game_(game) {}
    int horizon() const override { return game_->horizon(); }
    void step(int t, const typename D::State& x, const typename D::Control& u,
              typename D::State* x_next, Linearization<D>* lin) const override {
      game_->step(t, x, u, x_next, lin);
    }
    double running_cost(int t, const typename D::State& x, const typename D::Control& u,
                        CostExpansion<D>* expansion) const override {
      if (expansion != nullptr) expansion->set_zero();
      double value = 0.0;
      for (int i = 0; i < D::N; ++i) value += game_->self_running(i, t, x, u, expansion);
      for (int i = 0; i < D::N; ++i) {
        for (int j = i + 1; j < D::N; ++j) value += game_->coupling(i, j, x, false, expansion);
      }
      if (expansion != nullptr) expansion->value = value;
      return value;
    }
    double terminal_cost(const typename D::State& x, CostExpansion<D>* expansion) const override {
      if (expansion != nullptr) expansion->set_zero();
      double value = 0.0;
      for (int i = 0; i < D::N; ++i) value += game_->self_terminal(i, x, expansion);
      for (int i = 0; i < D::N; ++i) {
        for (int j = i + 1; j < D::N; ++j) value += game_->coupling(i, j, x, true, expansion);
      }
      if (expansion != nullptr) expansion->value = value;
      return value;
    }
    const typename D::Control& control_lower() const override { return game_->control_lower(); }
    const typename D::Control& control_upper() const override { return game_->control_upper(); }

   private:
    const PotentialGame* game_;
  };

  // The potential as an Ocp; valid while this game lives.
  const Potential& potential() const { return potential_; }

 protected:
  PotentialGame() : potential_(this) {}
  PotentialGame(const PotentialGame&) : potential_(this) {}
  PotentialGame& operator=(const PotentialGame&) { return *this; }

 private:
  Potential potential_;
};

// Total cost of one player along a trajectory (the Nash check uses it).
template <class D>
double player_cost(const Game<D>& game, int player, const Trajectory<D>& traj) {
  double J = 0.0;
  for (int t = 0; t < traj.horizon(); ++t)
    J += game.running_cost(player, t, traj.x[t], traj.u[t], nullptr);
  return J + game.terminal_cost(player, traj.x[traj.horizon()], nullptr);
}

template <class D>
double ocp_cost(const Ocp<D>& ocp, const Trajectory<D>& traj) {
  double J = 0.0;
  for (int t = 0; t < traj.horizon(); ++t) J += ocp.running_cost(t, traj.x[t], traj.u[t], nullptr);
  return J + ocp.terminal_cost(traj.x[traj.horizon()], nullptr);
}

}  // namespace mpog
