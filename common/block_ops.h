// Products with the Jacobians of decoupled dynamics. Every game here has players whose dynamics do
// not depend on each other (docs/math.md section 2), so A = blockdiag(A^1..A^N) with NXA x NXA
// blocks and B = blockdiag(B^1..B^N) with NXA x NUA blocks. Multiplying by the blocks instead of
// the full matrices is N times less work, and with lazy (coefficient-based) products on fixed
// sizes Eigen emits tight vectorised code with no GEMM packing.
#pragma once

#include <Eigen/Core>

namespace mpog::blockdiag {

// out = M * A   (M: R x NX)
template <class D, class M, class Out>
void mul_A(const Eigen::MatrixBase<M>& m, const typename D::StateMatrix& A,
           Eigen::MatrixBase<Out>& out) {
  for (int i = 0; i < D::N; ++i) {
    const int o = D::state_offset(i);
    out.template middleCols<D::NXA>(o).noalias() =
        m.template middleCols<D::NXA>(o).lazyProduct(A.template block<D::NXA, D::NXA>(o, o));
  }
}

// out = A' * M   (M: NX x C)
template <class D, class M, class Out>
void mul_At(const typename D::StateMatrix& A, const Eigen::MatrixBase<M>& m,
            Eigen::MatrixBase<Out>& out) {
  for (int i = 0; i < D::N; ++i) {
    const int o = D::state_offset(i);
    // A transposed copy of the block keeps the lazy product's left operand column-major.
    const Eigen::Matrix<double, D::NXA, D::NXA> At =
        A.template block<D::NXA, D::NXA>(o, o).transpose();
    out.template middleRows<D::NXA>(o).noalias() = At.lazyProduct(m.template middleRows<D::NXA>(o));
  }
}

// out = M * B   (M: R x NX, out: R x NU)
template <class D, class M, class Out>
void mul_B(const Eigen::MatrixBase<M>& m, const typename D::InputMatrix& B,
           Eigen::MatrixBase<Out>& out) {
  for (int i = 0; i < D::N; ++i) {
    const int ox = D::state_offset(i), ou = D::control_offset(i);
    out.template middleCols<D::NUA>(ou).noalias() =
        m.template middleCols<D::NXA>(ox).lazyProduct(B.template block<D::NXA, D::NUA>(ox, ou));
  }
}

// out = B' * M   (M: NX x C, out: NU x C)
template <class D, class M, class Out>
void mul_Bt(const typename D::InputMatrix& B, const Eigen::MatrixBase<M>& m,
            Eigen::MatrixBase<Out>& out) {
  for (int i = 0; i < D::N; ++i) {
    const int ox = D::state_offset(i), ou = D::control_offset(i);
    const Eigen::Matrix<double, D::NUA, D::NXA> Bt =
        B.template block<D::NXA, D::NUA>(ox, ou).transpose();
    out.template middleRows<D::NUA>(ou).noalias() =
        Bt.lazyProduct(m.template middleRows<D::NXA>(ox));
  }
}

// Makes M (NX x NX) symmetric from its NXA x NXA blocks on and above the diagonal: each diagonal
// block (B + B')/2, each block below the diagonal the transpose of its mirror image.
template <class D>
void mirror_upper_blocks(typename D::StateMatrix& m) {
  for (int i = 0; i < D::N; ++i) {
    const int oi = D::state_offset(i);
    auto mii = m.template block<D::NXA, D::NXA>(oi, oi);
    mii = 0.5 * (mii + mii.transpose()).eval();
    for (int j = i + 1; j < D::N; ++j) {
      const int oj = D::state_offset(j);
      m.template block<D::NXA, D::NXA>(oj, oi) =
          m.template block<D::NXA, D::NXA>(oi, oj).transpose();
    }
  }
}

// True when A and B have the block-diagonal structure the functions above assume.
template <class D>
bool is_decoupled(const typename D::StateMatrix& A, const typename D::InputMatrix& B) {
  for (int i = 0; i < D::N; ++i) {
    for (int j = 0; j < D::N; ++j) {
      if (i == j) continue;
      if (!A.template block<D::NXA, D::NXA>(D::state_offset(i), D::state_offset(j)).isZero(0.0))
        return false;
      if (!B.template block<D::NXA, D::NUA>(D::state_offset(i), D::control_offset(j)).isZero(0.0))
        return false;
    }
  }
  return true;
}

}  // namespace mpog::blockdiag
