// The closed-loop merge: the paper's qualitative findings as properties of whole runs.
#include "sim/merge_sim.h"

#include <gtest/gtest.h>

namespace mpog {
namespace {

SimOptions options(Strategy ego, Strategy other, uint64_t seed = 3) {
  SimOptions o;
  o.strategy[0] = ego;
  o.strategy[1] = other;
  o.seed = seed;
  o.duration_s = 6.0;
  return o;
}

TEST(MergeSim, MpogamesMergesWithYieldAndNoYield) {
  for (const Strategy other : {Strategy::kYield, Strategy::kNoYield}) {
    const SimResult r = run_merge(options(Strategy::kMpogames, other));
    EXPECT_TRUE(r.success) << to_string(other) << " min dist " << r.min_dist_m;
    EXPECT_FALSE(r.collision);
    // It lets the yielder go second and the non-yielder first.
    EXPECT_EQ(r.merge_order, other == Strategy::kYield ? 1 : -1) << to_string(other);
    // And its belief ends on the mode the other car plays.
    EXPECT_GT(r.belief_final[other == Strategy::kYield ? 0 : 1], 0.9);
  }
}

TEST(MergeSim, NoYieldAgainstNoYieldFromTheSymmetricStartCollidesOrFreezes) {
  SimOptions o = options(Strategy::kNoYield, Strategy::kNoYield);
  o.randomize = false;
  const SimResult r = run_merge(o);
  EXPECT_FALSE(r.success);
  EXPECT_TRUE(r.collision || r.freeze);
}

TEST(MergeSim, DeterministicForASeed) {
  const SimResult a = run_merge(options(Strategy::kMpogames, Strategy::kMl, 11));
  const SimResult b = run_merge(options(Strategy::kMpogames, Strategy::kMl, 11));
  ASSERT_EQ(a.trace.size(), b.trace.size());
  for (size_t k = 0; k < a.trace.size(); ++k) {
    ASSERT_EQ(a.trace[k].x, b.trace[k].x) << "tick " << k;
    ASSERT_EQ(a.trace[k].accel_mps2[0], b.trace[k].accel_mps2[0]);
  }
  EXPECT_EQ(a.min_dist_m, b.min_dist_m);
}

TEST(MergeSim, BadOptionsNameTheValue) {
  SimOptions o;
  o.observation_latency_s = -0.01;
  try {
    validate(o);
    FAIL() << "negative latency accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("-0.01"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace mpog
