// Core types of an N-player discrete-time dynamic game with joint state x (NX) and joint control
// u (NU), each player owning a contiguous block of NXA states and NUA controls. Fixed sizes at
// compile time keep the hot paths allocation-free and fast (per-player 8x8, 8x2 blocks in the
// merge).
//
// Two problem views share the dynamics:
//  - Game<D>: every player's own cost (what the MaxEnt LQ feedback game needs);
//  - Ocp<D>:  one cost and control bounds (the potential of a potential game, solved by
//  iLQR/NLopt).
// Costs are state-control separable (no cross terms), which holds for every cost in this project.
#pragma once

#include <Eigen/Core>
#include <vector>

namespace mpog {

template <int kPlayers, int kStatesPerPlayer, int kControlsPerPlayer>
struct GameDims {
  static constexpr int N = kPlayers;
  static constexpr int NXA = kStatesPerPlayer;
  static constexpr int NUA = kControlsPerPlayer;
  static constexpr int NX = kPlayers * kStatesPerPlayer;
  static constexpr int NU = kPlayers * kControlsPerPlayer;
  static_assert(kPlayers >= 1 && kStatesPerPlayer >= 1 && kControlsPerPlayer >= 1);

  using State = Eigen::Matrix<double, NX, 1>;
  using Control = Eigen::Matrix<double, NU, 1>;
  using StateMatrix = Eigen::Matrix<double, NX, NX>;    // A, Q, Z
  using InputMatrix = Eigen::Matrix<double, NX, NU>;    // B
  using GainMatrix = Eigen::Matrix<double, NU, NX>;     // P, K
  using ControlMatrix = Eigen::Matrix<double, NU, NU>;  // R, S, covariance
  using PlayerControl = Eigen::Matrix<double, NUA, 1>;
  using PlayerControlMatrix = Eigen::Matrix<double, NUA, NUA>;
  using PlayerState = Eigen::Matrix<double, NXA, 1>;

  static constexpr int state_offset(int player) { return player * NXA; }
  static constexpr int control_offset(int player) { return player * NUA; }
};

// Aligned std::vector of a fixed-size Eigen type.
template <class T>
using AlignedVector = std::vector<T, Eigen::aligned_allocator<T>>;

// Linearised dynamics at one step: dx' = A dx + B du.
template <class D>
struct Linearization {
  typename D::StateMatrix A = D::StateMatrix::Zero();
  typename D::InputMatrix B = D::InputMatrix::Zero();
};

// Value, gradient and Hessian of one scalar cost term at (x, u). Terminal costs leave r, R zero.
template <class D>
struct CostExpansion {
  double value = 0.0;
  typename D::State q = D::State::Zero();
  typename D::StateMatrix Q = D::StateMatrix::Zero();
  typename D::Control r = D::Control::Zero();
  typename D::ControlMatrix R = D::ControlMatrix::Zero();

  void set_zero() {
    value = 0.0;
    q.setZero();
    Q.setZero();
    r.setZero();
    R.setZero();
  }
};

// Discrete dynamics x_{t+1} = f_t(x_t, u_t) with analytic Jacobians.
template <class D>
class Dynamics {
 public:
  virtual ~Dynamics() = default;
  // Writes x_next; when `lin` is non-null also the Jacobians at (x, u). Allocation-free.
  virtual void step(int t, const typename D::State& x, const typename D::Control& u,
                    typename D::State* x_next, Linearization<D>* lin) const = 0;
};

// Every player's own cost J^i = Phi^i(x_T) + sum_t l^i_t(x_t, u_t).
template <class D>
class Game : public Dynamics<D> {
 public:
  virtual int horizon() const = 0;  // T: controls u_0..u_{T-1}, states x_0..x_T
  virtual double running_cost(int player, int t, const typename D::State& x,
                              const typename D::Control& u, CostExpansion<D>* expansion) const = 0;
  virtual double terminal_cost(int player, const typename D::State& x,
                               CostExpansion<D>* expansion) const = 0;
};

// One optimal control problem: min_U Phi(x_T) + sum_t l_t(x_t, u_t), lower <= u_t <= upper.
// Passing a null expansion asks for the value only (line searches).
template <class D>
class Ocp : public Dynamics<D> {
 public:
  virtual int horizon() const = 0;
  virtual double running_cost(int t, const typename D::State& x, const typename D::Control& u,
                              CostExpansion<D>* expansion) const = 0;
  virtual double terminal_cost(const typename D::State& x, CostExpansion<D>* expansion) const = 0;
  virtual const typename D::Control& control_lower() const = 0;
  virtual const typename D::Control& control_upper() const = 0;
};

// A state and control trajectory: x_0..x_T and u_0..u_{T-1}.
template <class D>
struct Trajectory {
  AlignedVector<typename D::State> x;
  AlignedVector<typename D::Control> u;

  Trajectory() = default;
  explicit Trajectory(int horizon)
      : x(static_cast<size_t>(horizon + 1), D::State::Zero()),
        u(static_cast<size_t>(horizon), D::Control::Zero()) {}
  int horizon() const { return static_cast<int>(u.size()); }
};

// Rolls controls out from trajectory->x[0] through `dynamics`. Allocation-free.
template <class D>
void rollout(const Dynamics<D>& dynamics, Trajectory<D>* trajectory) {
  for (int t = 0; t < trajectory->horizon(); ++t) {
    dynamics.step(t, trajectory->x[t], trajectory->u[t], &trajectory->x[t + 1], nullptr);
  }
}

// Shifts a trajectory `steps` forward in time (the warm start of a receding horizon): the controls
// move up, the last control is repeated for the freed tail, and x[0] becomes the old x[steps]
// (callers then overwrite x[0] with the measured state and roll out).
template <class D>
void shift_trajectory(int steps, Trajectory<D>* trajectory) {
  const int T = trajectory->horizon();
  if (steps <= 0 || T == 0) return;
  if (steps > T) steps = T;
  for (int t = 0; t + steps < T; ++t) trajectory->u[t] = trajectory->u[t + steps];
  const typename D::Control last = trajectory->u[T - 1];
  for (int t = T - steps; t < T; ++t) trajectory->u[t] = last;
  for (int t = 0; t + steps <= T; ++t) trajectory->x[t] = trajectory->x[t + steps];
}

}  // namespace mpog
