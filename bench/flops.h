// Flop counts of the solvers' passes from the game's dimensions (issue 17, section 3 "Roofline"),
// for the benchmarks' GFLOPs counters and the roofline in docs/core.md.
//
// Convention: a multiply-add is 2 flops, so a product of an (m x k) by a (k x n) matrix is
// 2 m k n, a matrix-vector product 2 m k, a dot product of length n 2 n; a division or a square
// root is 1. Counted: every matrix-matrix, matrix-vector and dot product the code performs (the
// zero blocks it skips are not counted) and the multiply-adds of the small eliminations written
// out in the code. Not counted (each O(NX^2) or O(NUA^3) per player and step, a few per cent at
// most): element-wise additions, scalings and symmetrisations, transposes and copies, the
// finiteness sums and zero tests, norms, logarithms, the NUA x NUA Eigen::LLT of each H^ii and
// its inverse, and the box QP's projected-Newton iterations (data-dependent).
//
// The counts follow the code as it is (common/lq_game.h, common/ilqr.h, common/bicycle.cc at the
// commit that added this file): a change to a pass's products must change its count here, and
// tests/unit/flops_test.cc pins the counts to a hand count.
#pragma once

#include <cstdint>

#include "common/bicycle.h"

namespace mpog::flops {

// N players, each with NXA states and NUA controls; horizon T (steps).
struct Dims {
  int64_t N = 0, NXA = 0, NUA = 0, T = 0;
  constexpr int64_t NX() const { return N * NXA; }
  constexpr int64_t NU() const { return N * NUA; }
  // Upper (and diagonal) NXA x NXA blocks of an NX x NX symmetric matrix.
  constexpr int64_t upper_blocks() const { return N * (N + 1) / 2; }
};

// (m x k) * (k x n).
constexpr int64_t product(int64_t m, int64_t k, int64_t n) {
  return 2 * m * k * n;
}

// MaxEntLqGame's solve_stacked: Gaussian elimination with partial pivoting of the K x K system S
// on a K x C augmented right-hand side (C = NX + 1 + NU: [Y_P Y_alpha I]). Forward: for each
// pivot k and row r below it, one division and (K - 1 - k) + C multiply-adds; back substitution:
// for each row, (K - 1 - k) row updates of C multiply-adds and C divisions.
constexpr int64_t stacked_elimination(int64_t K, int64_t C) {
  int64_t f = 0;
  for (int64_t k = 0; k < K; ++k) {
    const int64_t below = K - 1 - k;
    f += below * (1 + 2 * below + 2 * C);  // forward elimination
    f += below * 2 * C + C;                // back substitution and the division of row k
  }
  return f;
}

// One step of MaxEntLqGame::solve's structured branch (decoupled dynamics, block-diagonal
// control Hessians) with the MaxEnt constant unless `deterministic`. `r_blocks`: the nonzero
// diagonal NUA x NUA blocks R^ij of the players' control Hessians, summed over the players (-1:
// N, each player's cost of its own controls only; the pass skips the zero ones). Shared by the
// players: the stacked solve and d = -B alpha (B taken dense). Per player i, stacking S, Y_P,
// Y_alpha: B^ii' Z^i (player i's NXA rows), its products with each B^jj and A^jj, and B^ii' zeta^i.
// Per player i, the value: Z d (twice: zeta and the constant), R alpha, A'zd and B'zd by blocks, P'
// Ra, Z A and Z B by blocks, (Z B) P (the rank-NU update), B'(Z F) by blocks, per upper block A^II'
// (Z F)_IJ and (P_I)'(B'Z F)_J, per nonzero R^ij: R^ij P^j and the upper blocks of P^j' (R^ij P^j),
// the constant's dot products, and for each j != i: B^jj' Z^i_jj B^jj and H^ij Sigma^j.
constexpr int64_t lq_game_structured_step(const Dims& d, int64_t r_blocks = -1,
                                          bool deterministic = false) {
  const int64_t n = d.NXA, m = d.NUA, N = d.N, NX = d.NX(), NU = d.NU(), U = d.upper_blocks();
  if (r_blocks < 0) r_blocks = N;
  int64_t shared = stacked_elimination(NU, NX + 1 + NU) + product(NX, NU, 1);
  int64_t stack = product(m, n, NX)                             // BiZ = B^ii' Z^i rows
                  + N * product(m, n, m)                        // S rows: BiZ B by blocks
                  + N * product(m, n, n)                        // Y_P rows: BiZ A by blocks
                  + product(m, n, 1);                           // Y_alpha: B^ii' zeta^i
  int64_t value = product(NX, NX, 1)                            // zd = zeta + Z d
                  + product(NU, NU, 1)                          // Ra = R alpha - r
                  + N * product(n, n, 1)                        // A' zd by blocks
                  + N * product(m, n, 1)                        // B' zd by blocks
                  + product(NX, NU, 1)                          // P' Ra
                  + N * product(NX, n, n)                       // Z A by blocks
                  + N * product(NX, n, m)                       // Z B by blocks
                  + product(NX, NU, NX)                         // ZF -= (Z B) P
                  + N * product(m, n, NX)                       // B'(Z F) by blocks
                  + U * (product(n, n, n) + product(n, NU, n))  // A^II'(ZF)_IJ - P_I'(BZF)_J
                  + product(NU, NU, 1) + 2 * NU + 2 * NU        // alpha.(R alpha), r.alpha
                  + product(NX, NX, 1) + 2 * NX + 2 * NX;       // d.(Z d), zeta.d
  if (!deterministic) {
    value += (N - 1) * (product(m, n, n) + product(m, n, m) + product(m, m, m));  // H^ij Sigma^j
  }
  const int64_t per_r_block = product(m, m, NX) + U * product(n, m, n);  // P^j' R^ij P^j
  return shared + N * (stack + value) + r_blocks * per_r_block;
}
// T steps, each with `r_blocks` as above.
constexpr int64_t lq_game_structured_pass(const Dims& d, int64_t r_blocks = -1,
                                          bool deterministic = false) {
  return d.T * lq_game_structured_step(d, r_blocks, deterministic);
}

// IlqrSolver's free_feedback on K free controls when it factorises (some control clamped, so
// the box QP's factor of the whole Quu is not the one it needs): the Cholesky factorisation written
// out (sum over rows a of (a+1)^2 multiply-adds, divisions and square roots) and the forward and
// back substitutions on the K x NX right-hand side (K^2 NX each, divisions included).
constexpr int64_t ilqr_free_feedback(int64_t K, int64_t NX) {
  return K * (K + 1) * (2 * K + 1) / 6 + 2 * K * K * NX;
}

// One step of IlqrSolver::backward_pass with every control free: B'Vxx by blocks, Qux = (B'Vxx) A
// and Quu = (B'Vxx) B by blocks, A'Vx and B'Vx, the upper blocks of A'(Vxx A) (both products on
// each block), the feedback solve on the box QP's Cholesky factor (its substitutions only: the
// factorisation is the box QP's, which is not counted), Quu k and the two dot products for dV, the
// value gradient's K'(Quu k + Qu) and Qux' k, W = Qux - mu K and the upper blocks of W'K.
constexpr int64_t ilqr_backward_step(const Dims& d) {
  const int64_t n = d.NXA, m = d.NUA, N = d.N, NX = d.NX(), NU = d.NU();
  return N * product(m, n, NX)                      // B'Vxx
         + N * product(NU, n, n)                    // Qux = (B'Vxx) A
         + N * product(NU, n, m)                    // Quu = (B'Vxx) B
         + N * product(n, n, 1)                     // Qx = A'Vx
         + N * product(m, n, 1)                     // Qu = B'Vx
         + d.upper_blocks() * 2 * product(n, n, n)  // Qxx upper blocks: Vxx_IJ A^JJ, A^II' (.)
         + 2 * NU * NU * NX                         // K: the substitutions
         + product(NU, NU, 1) + 2 * NU + 2 * NU     // Quu k, k.Qu, k.Quu_k
         + product(NX, NU, 1) + product(NX, NU, 1)  // Vx
         + 2 * NU * NX                              // W = Qux - mu K
         + d.upper_blocks() * product(n, NU, n);    // Vxx += W'K, upper blocks
}
constexpr int64_t ilqr_backward_pass(const Dims& d) {
  return d.T * ilqr_backward_step(d);
}

// Bicycle::step's RK4 chain rule for one car, on the stage Jacobians' nonzero block (rows x cols,
// `shared` states both, nua controls; docs/core.md "Lane and vehicle model"): K2, K3, K4 add
// F_s K (rows x shared by shared x cols) and the input parts D3, D4 add F_s D (rows x shared by
// shared x nua); D2 = c F_2 G is a copy of two columns.
constexpr int64_t rk4_jacobian_step(int64_t rows, int64_t shared, int64_t cols, int64_t nua) {
  return 3 * product(rows, shared, cols) + 2 * product(rows, shared, nua);
}
// One rollout that linearises (T steps, every car), with the bicycle's block.
constexpr int64_t rollout_jacobians(const Dims& d) {
  return d.T * d.N *
         rk4_jacobian_step(Bicycle::kJacobianBlock, Bicycle::kJacobianShared,
                           Bicycle::kJacobianBlock, d.NUA);
}

}  // namespace mpog::flops
