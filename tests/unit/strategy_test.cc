// The strategies (common/strategy.h): the registry holds the built-ins at their enum ids, names
// round-trip, and each strategy's modes and weights are what the paper's methods are: MPOGames
// blends the valid modes by belief, ML follows the most likely, the single-mode ones their one
// mode.
#include "common/strategy.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

namespace mpog {
namespace {

TEST(Strategy, RegistryNamesTheBuiltInsAtTheirIds) {
  ASSERT_EQ(num_strategies(), 5);
  const std::pair<Strategy, const char*> builtins[] = {{Strategy::kMpogames, "mpogames"},
                                                       {Strategy::kMl, "ml"},
                                                       {Strategy::kNoInf, "noinf"},
                                                       {Strategy::kYield, "yield"},
                                                       {Strategy::kNoYield, "noyield"}};
  for (const auto& [id, name] : builtins) {
    EXPECT_STREQ(to_string(id), name);
    EXPECT_STREQ(strategy(id).name(), name);
    ASSERT_TRUE(parse_strategy(name).has_value());
    EXPECT_EQ(*parse_strategy(name), id);
  }
  EXPECT_FALSE(parse_strategy("bogus").has_value());
  EXPECT_STREQ(strategy_names(), "mpogames, ml, noinf, yield, noyield");
  EXPECT_THROW(strategy(static_cast<Strategy>(num_strategies())), std::invalid_argument);
}

TEST(Strategy, WeightsBlendFollowOrFail) {
  const std::array<double, kMaxModes> p = {0.3, 0.7};
  const std::array<bool, kMaxModes> both = {true, true};
  const std::array<bool, kMaxModes> first = {true, false};
  const std::array<bool, kMaxModes> none = {false, false};
  ModeWeights w = strategy(Strategy::kMpogames).weigh(p, both, 2);
  ASSERT_TRUE(w.ok);
  EXPECT_DOUBLE_EQ(w.weight[0], 0.3);
  EXPECT_DOUBLE_EQ(w.weight[1], 0.7);
  EXPECT_EQ(w.mode_used, 1);
  w = strategy(Strategy::kMpogames).weigh(p, first, 2);  // the invalid mode gets nothing
  ASSERT_TRUE(w.ok);
  EXPECT_DOUBLE_EQ(w.weight[0], 1.0);
  EXPECT_DOUBLE_EQ(w.weight[1], 0.0);
  EXPECT_EQ(w.mode_used, 0);
  w = strategy(Strategy::kMl).weigh(p, both, 2);
  ASSERT_TRUE(w.ok);
  EXPECT_DOUBLE_EQ(w.weight[0], 0.0);
  EXPECT_DOUBLE_EQ(w.weight[1], 1.0);
  EXPECT_EQ(w.mode_used, 1);
  for (const Strategy s : {Strategy::kNoInf, Strategy::kYield, Strategy::kNoYield}) {
    w = strategy(s).weigh({1.0}, first, 1);
    ASSERT_TRUE(w.ok);
    EXPECT_DOUBLE_EQ(w.weight[0], 1.0);
    EXPECT_EQ(w.mode_used, 0);
  }
  for (int s = 0; s < num_strategies(); ++s) {
    EXPECT_FALSE(strategy(static_cast<Strategy>(s)).weigh(p, none, 2).ok) << s;
  }
  // A blend whose valid modes all have probability 0 follows the first valid one (no NaN).
  w = strategy(Strategy::kMpogames).weigh({}, both, 2);
  ASSERT_TRUE(w.ok);
  EXPECT_TRUE(std::isfinite(w.weight[0]) && std::isfinite(w.weight[1]));
  EXPECT_DOUBLE_EQ(w.weight[0] + w.weight[1], 1.0);
}

// In a game of N cars each strategy names the passing orders its car's farm solves: mpogames
// and ml every order of the table, noinf a neutral start, yield the order in which the car goes
// as late as its lane allows and noyield as early, the others in their natural order.
TEST(Strategy, OrdersOfAGameOfNCars) {
  // merge3: cars 0 (ahead) and 2 on lane 0, car 1 on lane 1, the merge at s = 7.
  const ModeTable t = ModeTable::enumerate({GameConflict{"merge", {0, 1}, {7.0, 7.0}}},
                                           {{0, 4.0}, {1, 3.5}, {0, 2.5}}, 2);
  ASSERT_EQ(t.num_modes(), 3);
  for (const Strategy s : {Strategy::kMpogames, Strategy::kMl}) {
    EXPECT_EQ(strategy(s).orders(t, 1), (std::vector<int>{0, 1, 2}));
  }
  EXPECT_EQ(strategy(Strategy::kNoInf).orders(t, 0), (std::vector<int>{kNeutralOrder}));
  auto key = [&](Strategy s, int car) { return t.key(strategy(s).orders(t, car).at(0)); };
  EXPECT_EQ(key(Strategy::kYield, 1), "merge:0<2<1");
  EXPECT_EQ(key(Strategy::kNoYield, 1), "merge:1<0<2");
  EXPECT_EQ(key(Strategy::kYield, 0), "merge:1<0<2") << "car 2 behind it keeps its place";
  EXPECT_EQ(key(Strategy::kNoYield, 0), "merge:0<1<2") << "then car 1, nearer than car 2";
  EXPECT_EQ(key(Strategy::kYield, 2), "merge:0<1<2");
  EXPECT_EQ(key(Strategy::kNoYield, 2), "merge:0<2<1") << "car 0 ahead of it keeps its place";
  // Three approaches at equal distances: the others by car index.
  const ModeTable box = ModeTable::enumerate({GameConflict{"box", {0, 1, 2}, {7, 7, 7}}},
                                             {{0, 3.5}, {1, 3.5}, {2, 3.5}}, 3);
  EXPECT_EQ(box.key(strategy(Strategy::kYield).orders(box, 0).at(0)), "box:1<2<0");
  EXPECT_EQ(box.key(strategy(Strategy::kNoYield).orders(box, 2).at(0)), "box:2<0<1");
  // The two-car merge (the paper's): mpogames and ml solve both orders (mode 0: car 0 first),
  // yield is the other car first and noyield its own car first, for either car.
  const ModeTable two =
      ModeTable::enumerate({GameConflict{"merge", {0, 1}, {7.0, 7.0}}}, {{0, 4.0}, {1, 4.0}}, 2);
  ASSERT_EQ(two.key(0), "merge:0<1");
  for (const Strategy s : {Strategy::kMpogames, Strategy::kMl}) {
    for (int car : {0, 1}) EXPECT_EQ(strategy(s).orders(two, car), (std::vector<int>{0, 1}));
  }
  EXPECT_EQ(strategy(Strategy::kYield).orders(two, 0), (std::vector<int>{1}));
  EXPECT_EQ(strategy(Strategy::kYield).orders(two, 1), (std::vector<int>{0}));
  EXPECT_EQ(strategy(Strategy::kNoYield).orders(two, 0), (std::vector<int>{0}));
  EXPECT_EQ(strategy(Strategy::kNoYield).orders(two, 1), (std::vector<int>{1}));
}

}  // namespace
}  // namespace mpog
