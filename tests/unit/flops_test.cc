// bench/flops.h against a hand count (issue 17, section 3): the roofline's flop counts must not
// drift from the code they count. Each expected value is summed term by term from the products
// in common/lq_game.h (structured branch), common/ilqr.h (backward_pass, free_feedback) and
// common/bicycle.cc (Bicycle::step), 2 flops per multiply-add.
#include "bench/flops.h"

#include <gtest/gtest.h>

namespace mpog::flops {
namespace {

constexpr Dims kMerge{2, 8, 2, 1};  // the two-car merge, one step: NX = 16, NU = 4

TEST(Flops, ProductAndEliminationCounts) {
  EXPECT_EQ(product(16, 8, 8), 2048);
  EXPECT_EQ(product(16, 16, 1), 512);
  // K = 4, C = 21: pivots k = 0..3 with 3, 2, 1, 0 rows below:
  // forward 3 (1 + 6 + 42) + 2 (1 + 4 + 42) + 1 (1 + 2 + 42) = 147 + 94 + 45,
  // back 3 * 42 + 2 * 42 + 1 * 42 + 4 * 21 = 336.
  EXPECT_EQ(stacked_elimination(4, 21), 147 + 94 + 45 + 336);
  // Cholesky of 4 x 4 written out: rows of 1, 4, 9, 16; substitutions 2 * 16 * 16.
  EXPECT_EQ(ilqr_free_feedback(4, 16), 30 + 512);
}

TEST(Flops, MaxEntGamePassOfTheMergeMatchesAHandCount) {
  // Shared: the stacked elimination 622, d = -B alpha 2 * 16 * 4 = 128.
  const int64_t shared = 622 + 128;
  // Per player, stacking: B^ii'Z^i 2*2*8*16 = 512, S 2 * (2*2*8*2) = 128, Y_P 2 * (2*2*8*8) = 512,
  // Y_alpha 2*2*8 = 32.
  const int64_t stack = 512 + 128 + 512 + 32;
  // Per player, value: Z d 512, R alpha 32, A'zd 2 * 128, B'zd 2 * 32, P'Ra 128, Z A 2 * 2048,
  // Z B 2 * 512, (Z B) P 2048, B'(Z F) 2 * 512, 3 upper blocks of 1024 + 512, constant
  // 32 + 8 + 8 + 512 + 32 + 32, MaxEnt (one j != i) 256 + 64 + 16.
  const int64_t value = 512 + 32 + 256 + 64 + 128 + 4096 + 1024 + 2048 + 1024 + 3 * (1024 + 512) +
                        (32 + 8 + 8 + 512 + 32 + 32) + (256 + 64 + 16);
  // Per nonzero R^ij (one per player): R^ij P^j 2*2*2*16 = 128, 3 upper blocks of 2*8*2*8 = 256.
  const int64_t r_block = 128 + 3 * 256;
  EXPECT_EQ(shared + 2 * (stack + value) + 2 * r_block, 34414);
  EXPECT_EQ(lq_game_structured_step(kMerge), 34414);
  EXPECT_EQ(lq_game_structured_pass(kMerge), 34414);
  EXPECT_EQ(lq_game_structured_step(kMerge, 2), 34414);  // r_blocks = N explicitly
  EXPECT_EQ(lq_game_structured_step(kMerge, 1), 34414 - r_block);
  EXPECT_EQ(lq_game_structured_step(kMerge, -1, /*deterministic=*/true), 34414 - 2 * 336);
  Dims horizon = kMerge;
  horizon.T = 60;
  EXPECT_EQ(lq_game_structured_pass(horizon), 60 * 34414);  // linear in T
}

TEST(Flops, ScalarGamePassCountsEveryProductAsTwo) {
  // N = 1, one state, one control: each product is one multiply-add (2 flops). Shared: the
  // elimination's 3 divisions and d; stacking 4 products; value 9 + 2 (upper block) products and
  // 6 for the constant; one R block 2 products; no MaxEnt cross term.
  EXPECT_EQ(lq_game_structured_step(Dims{1, 1, 1, 1}), (3 + 2) + 8 + (18 + 4 + 12) + 4);
}

TEST(Flops, IlqrBackwardPassOfTheMergeMatchesAHandCount) {
  // B'Vxx 2 * (2*2*8*16) = 1024, Qux 2 * (2*4*8*8) = 1024, Quu 2 * (2*4*8*2) = 256, A'Vx 256,
  // B'Vx 64, Qxx 3 * (1024 + 1024), feedback substitutions 2 * 16 * 16 = 512, Quu k and two dots
  // 32 + 8 + 8, Vx 128 + 128, W 2 * 4 * 16 = 128, W'K 3 * (2*8*4*8) = 1536.
  const int64_t step = 1024 + 1024 + 256 + 256 + 64 + 6144 + 512 + 48 + 256 + 128 + 1536;
  EXPECT_EQ(step, 11248);
  EXPECT_EQ(ilqr_backward_step(kMerge), step);
  EXPECT_EQ(ilqr_backward_pass(Dims{2, 8, 2, 60}), 60 * step);
}

TEST(Flops, Rk4JacobiansOfTheBicycle) {
  // K2, K3, K4: 6x4 by 4x6 (288 each); D3, D4: 6x4 by 4x2 (96 each); per car.
  EXPECT_EQ(rk4_jacobian_step(6, 4, 6, 2), 3 * 288 + 2 * 96);
  EXPECT_EQ(rollout_jacobians(kMerge), 2 * 1056);
  EXPECT_EQ(rollout_jacobians(Dims{4, 8, 2, 60}), 60 * 4 * 1056);
}

}  // namespace
}  // namespace mpog::flops
