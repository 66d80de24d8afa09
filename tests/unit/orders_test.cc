// The modes of a game of N cars as passing orders (common/orders.h): the counts of the
// enumeration (interleavings of the lanes' queues at a merge, orders of entering an intersection
// box), the order within a lane kept, cars already past a point first, keys that name each mode
// and parse back, the classification of trajectories by when each car reaches each point, and
// each bad input with a message naming the value.
#include "common/orders.h"

#include <gtest/gtest.h>

#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace mpog {
namespace {

template <typename Fn>
void ExpectInvalidArgument(Fn&& fn, const std::string& needle) {
  try {
    fn();
    ADD_FAILURE() << "expected std::invalid_argument containing '" << needle << "'";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos)
        << "message '" << e.what() << "' does not contain '" << needle << "'";
  }
}

// A merge of lanes 0 and 1 at s = 7 on both.
GameConflict Merge() {
  return GameConflict{"merge", {0, 1}, {7.0, 7.0}};
}
// A box crossed by lanes 0, 1, 2 at s = 7 on each.
GameConflict Box(int lanes = 3) {
  GameConflict c{"box", {}, {}};
  for (int k = 0; k < lanes; ++k) {
    c.lanes.push_back(k);
    c.s_m.push_back(7.0);
  }
  return c;
}

TEST(Orders, CountsAreTheInterleavingsOfTheQueues) {
  // 1 + 1: the paper's merge.
  EXPECT_EQ(ModeTable::enumerate({Merge()}, {{0, 4.0}, {1, 3.5}}, 2).num_modes(), 2);
  // 2 + 1 (merge3): C(3, 1) = 3.
  EXPECT_EQ(ModeTable::enumerate({Merge()}, {{0, 4.0}, {1, 3.5}, {0, 2.5}}, 2).num_modes(), 3);
  // 2 + 2 (merge4): C(4, 2) = 6.
  EXPECT_EQ(
      ModeTable::enumerate({Merge()}, {{0, 4.0}, {1, 3.5}, {0, 2.5}, {1, 2.0}}, 2).num_modes(), 6);
  // 3 + 1: C(4, 1) = 4.
  EXPECT_EQ(
      ModeTable::enumerate({Merge()}, {{0, 4.0}, {1, 3.5}, {0, 2.5}, {0, 1.0}}, 2).num_modes(), 4);
  // Three approaches of one car each (intersection3): 3! = 6; four: 4! = 24.
  EXPECT_EQ(ModeTable::enumerate({Box()}, {{0, 3.5}, {1, 3.5}, {2, 3.5}}, 3).num_modes(), 6);
  EXPECT_EQ(ModeTable::enumerate({Box(4)}, {{0, 3.5}, {1, 3.5}, {2, 3.5}, {3, 3.5}}, 4).num_modes(),
            24);
  // Two cars on one approach and one on another of a three-lane box: C(3, 1) = 3.
  EXPECT_EQ(ModeTable::enumerate({Box()}, {{0, 3.5}, {0, 2.0}, {2, 3.5}}, 3).num_modes(), 3);
}

TEST(Orders, EveryModeIsDistinctAndKeepsEachLanesOrder) {
  // merge4: cars 0, 2 on lane 0 (0 ahead), cars 1, 3 on lane 1 (1 ahead).
  const ModeTable t = ModeTable::enumerate({Merge()}, {{0, 4.0}, {1, 3.5}, {0, 2.5}, {1, 2.0}}, 2);
  std::set<std::string> keys;
  for (int z = 0; z < t.num_modes(); ++z) {
    keys.insert(t.key(z));
    EXPECT_LT(t.rank(z, 0, 0), t.rank(z, 0, 2)) << t.key(z);
    EXPECT_LT(t.rank(z, 0, 1), t.rank(z, 0, 3)) << t.key(z);
    EXPECT_EQ(t.find(t.key(z)), z);
    EXPECT_EQ(t.find(t.mode(z)), z);
    EXPECT_EQ(t.find(t.parse(t.key(z))), z);
  }
  EXPECT_EQ(keys.size(), 6u);
  EXPECT_EQ(t.key(0), "merge:0<2<1<3");
  EXPECT_NE(t.find(std::string("merge:1<0<3<2")), -1);
  EXPECT_EQ(t.find(std::string("merge:2<0<1<3")), -1) << "car 2 cannot pass car 0 in its lane";
}

TEST(Orders, TheTwoCarMergeKeepsItsModeIndices) {
  // Mode 0 = car 0 first (kEgoFirst), mode 1 = car 1 first (kOtherFirst), as common/merge.h.
  const ModeTable t = ModeTable::enumerate({Merge()}, {{0, 1.0}, {1, 1.0}}, 2);
  ASSERT_EQ(t.num_modes(), 2);
  EXPECT_EQ(t.key(0), "merge:0<1");
  EXPECT_EQ(t.key(1), "merge:1<0");
}

TEST(Orders, CarsPastAPointPassFirstAndAreNotInterleaved) {
  // Car 1 is past the merge (s 7.5 > 7): only cars 0 and 2 of lane 0 remain, in their order.
  const ModeTable t = ModeTable::enumerate({Merge()}, {{0, 4.0}, {1, 7.5}, {0, 2.5}}, 2);
  ASSERT_EQ(t.num_modes(), 1);
  EXPECT_EQ(t.key(0), "merge:1<0<2");
}

TEST(Orders, ConflictsMultiplyAndAConflictNoCarPassesOrdersNothing) {
  const GameConflict a{"a", {0, 1}, {5.0, 5.0}};
  const GameConflict b{"b", {2, 3}, {5.0, 5.0}};
  const GameConflict idle{"idle", {4, 5}, {5.0, 5.0}};
  const ModeTable t =
      ModeTable::enumerate({a, idle, b}, {{0, 1.0}, {1, 1.0}, {2, 1.0}, {3, 1.0}}, 6);
  EXPECT_EQ(t.num_conflicts(), 2);
  EXPECT_EQ(t.num_modes(), 4);
  EXPECT_EQ(t.key(0), "a:0<1 b:2<3");
  EXPECT_EQ(t.key(3), "a:1<0 b:3<2");
  EXPECT_EQ(t.find(t.parse("b:3<2 a:0<1")), 1);
}

TEST(Orders, ClassifyOrdersByWhenEachCarReachesThePoint) {
  const ModeTable t = ModeTable::enumerate({Merge()}, {{0, 4.0}, {1, 3.5}, {0, 2.5}}, 2);
  // Car 0 reaches s = 7 at t = 3, car 1 at 5, car 2 never (ends at 6.5): 0 < 1 < 2.
  const std::vector<std::vector<double>> s = {
      {4, 5, 6, 7, 8, 9, 10}, {3.5, 4, 5, 6, 6.5, 7, 8}, {2.5, 3.5, 4.5, 5, 5.5, 6, 6.5}};
  auto at = [&](int car, int k) {
    return s[static_cast<std::size_t>(car)][static_cast<std::size_t>(k)];
  };
  EXPECT_EQ(t.key(t.classify(6, at)), "merge:0<1<2");
  // Car 1 first when it gets there between steps 2 and 3 (interpolated) before car 0's step 3.
  const std::vector<std::vector<double>> s2 = {
      {4, 5, 6, 7, 8, 9, 10}, {3.5, 5, 6.9, 8, 9, 10, 11}, {2.5, 3.5, 4.5, 5, 5.5, 6, 6.5}};
  auto at2 = [&](int car, int k) {
    return s2[static_cast<std::size_t>(car)][static_cast<std::size_t>(k)];
  };
  EXPECT_EQ(t.key(t.classify(6, at2)), "merge:1<0<2");
  // Nobody reaches it: nearest first (0 ends at 6.0, 1 at 5.8, 2 at 5.0).
  const std::vector<std::vector<double>> s3 = {{4, 6.0}, {3.5, 5.8}, {2.5, 5.0}};
  auto at3 = [&](int car, int k) {
    return s3[static_cast<std::size_t>(car)][static_cast<std::size_t>(k)];
  };
  EXPECT_EQ(t.key(t.classify(1, at3)), "merge:0<1<2");
  // Car 2 ahead of car 0 in their lane: no mode.
  const std::vector<std::vector<double>> s4 = {{4, 5.0}, {3.5, 5.8}, {2.5, 7.5}};
  auto at4 = [&](int car, int k) {
    return s4[static_cast<std::size_t>(car)][static_cast<std::size_t>(k)];
  };
  EXPECT_EQ(t.classify(1, at4), -1);
}

TEST(Orders, ReachTimeIsInterpolatedAndOrdersThoseAlreadyPastAndThoseShort) {
  auto line = [](int t) { return 1.0 + 0.5 * t; };  // s = 1 + 0.5 t
  EXPECT_DOUBLE_EQ(ModeTable::reach_time(10, 2.25, line), 2.5);
  EXPECT_LT(ModeTable::reach_time(10, 0.5, line), 0.0);
  EXPECT_LT(ModeTable::reach_time(10, 0.0, line), ModeTable::reach_time(10, 0.5, line))
      << "further past is earlier";
  EXPECT_GT(ModeTable::reach_time(4, 3.5, line), 4.0);
  EXPECT_LT(ModeTable::reach_time(4, 3.5, line), ModeTable::reach_time(4, 4.0, line));
}

TEST(Orders, BadInputNamesTheValue) {
  ExpectInvalidArgument([] { ModeTable::enumerate({Merge()}, {}, 2); }, "0 cars");
  ExpectInvalidArgument(
      [] {
        ModeTable::enumerate({Merge()}, {{0, 1}, {1, 1}, {0, 3}, {1, 3}, {0, 5}}, 2);
      },
      "5 cars: this build plays games of 1 to 4 cars");
  ExpectInvalidArgument([] { ModeTable::enumerate({Merge()}, {{2, 1.0}}, 2); }, "car 0: lane 2");
  ExpectInvalidArgument(
      [] {
        ModeTable::enumerate({GameConflict{"m", {0}, {7.0}}}, {{0, 1.0}}, 2);
      },
      "conflict \"m\": 1 lane(s)");
  ExpectInvalidArgument(
      [] {
        ModeTable::enumerate({GameConflict{"m", {0, 0}, {7.0, 7.0}}}, {{0, 1.0}}, 2);
      },
      "lane 0 named twice");
  ExpectInvalidArgument(
      [] {
        ModeTable::enumerate({GameConflict{"m", {0, 3}, {7.0, 7.0}}}, {{0, 1.0}}, 2);
      },
      "conflict \"m\": lane 3 outside [0, 2)");
  ExpectInvalidArgument(
      [] {
        ModeTable::enumerate({GameConflict{"m", {0, 1}, {7.0}}}, {{0, 1.0}}, 2);
      },
      "2 lanes but 1 arclengths");
  // A box of four approaches (24 orders) and a merge of two of its lanes beyond it (2): 48.
  ExpectInvalidArgument(
      [] {
        ModeTable::enumerate({Box(4), GameConflict{"c", {0, 1}, {9, 9}}},
                             {{0, 1}, {1, 1}, {2, 1}, {3, 1}}, 4);
      },
      "make 48 or more modes; this build solves at most 24");
  ExpectInvalidArgument(
      [] {
        std::vector<GameConflict> five(5, Merge());
        ModeTable::enumerate(five, {{0, 1.0}}, 2);
      },
      "5 conflict points");

  const ModeTable t = ModeTable::enumerate({Merge()}, {{0, 4.0}, {1, 3.5}, {0, 2.5}}, 2);
  ExpectInvalidArgument([&] { t.parse("merge:0<1<7"); }, "unknown car \"7\"");
  ExpectInvalidArgument([&] { t.parse("merge:0<1<x"); }, "unknown car \"x\"");
  ExpectInvalidArgument([&] { t.parse("fork:0<1<2"); }, "unknown conflict \"fork\"");
  ExpectInvalidArgument([&] { t.parse("merge:0<1<1"); }, "car 1 named twice");
  ExpectInvalidArgument([&] { t.parse("merge:0<1"); }, "2 of the 3 cars");
  ExpectInvalidArgument([&] { t.parse(""); }, "no order for conflict \"merge\"");
  ExpectInvalidArgument([&] { t.parse("merge"); }, "expected CONFLICT:CAR<CAR");
  const ModeTable two = ModeTable::enumerate({Merge(), GameConflict{"x", {2, 3}, {1, 1}}},
                                             {{0, 0.0}, {1, 0.0}, {2, 0.0}}, 4);
  ExpectInvalidArgument([&] { two.parse("merge:0<1 x:2<0"); },
                        "car 0 does not pass conflict \"x\"");
}

}  // namespace
}  // namespace mpog
