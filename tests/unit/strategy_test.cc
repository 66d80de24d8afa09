// The strategies (common/strategy.h): the registry holds the built-ins at their enum ids, names
// round-trip, and each strategy's modes and weights are what the paper's methods are: MPOGames
// blends the valid modes by belief, ML follows the most likely, the single-mode ones their one
// mode.
#include "common/strategy.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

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

TEST(Strategy, ModesSolvedPerStrategyAndCar) {
  for (const Strategy s : {Strategy::kMpogames, Strategy::kMl}) {
    ASSERT_EQ(strategy_num_modes(s), 2);
    for (int car : {0, 1}) {
      EXPECT_EQ(strategy_mode_kind(s, car, 0), MergeModeKind::kCar0First);
      EXPECT_EQ(strategy_mode_kind(s, car, 1), MergeModeKind::kCar1First);
    }
  }
  EXPECT_EQ(strategy_num_modes(Strategy::kNoInf), 1);
  EXPECT_EQ(strategy_mode_kind(Strategy::kNoInf, 0, 0), MergeModeKind::kNeutral);
  EXPECT_EQ(strategy_mode_kind(Strategy::kYield, 0, 0), MergeModeKind::kCar1First);
  EXPECT_EQ(strategy_mode_kind(Strategy::kYield, 1, 0), MergeModeKind::kCar0First);
  EXPECT_EQ(strategy_mode_kind(Strategy::kNoYield, 0, 0), MergeModeKind::kCar0First);
  EXPECT_EQ(strategy_mode_kind(Strategy::kNoYield, 1, 0), MergeModeKind::kCar1First);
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
    w = strategy(s).weigh({1.0, 0.0}, first, 1);
    ASSERT_TRUE(w.ok);
    EXPECT_DOUBLE_EQ(w.weight[0], 1.0);
    EXPECT_EQ(w.mode_used, 0);
  }
  for (int s = 0; s < num_strategies(); ++s) {
    EXPECT_FALSE(strategy(static_cast<Strategy>(s)).weigh(p, none, 2).ok) << s;
  }
  // A blend whose valid modes all have probability 0 follows the first valid one (no NaN).
  w = strategy(Strategy::kMpogames).weigh({0.0, 0.0}, both, 2);
  ASSERT_TRUE(w.ok);
  EXPECT_TRUE(std::isfinite(w.weight[0]) && std::isfinite(w.weight[1]));
  EXPECT_DOUBLE_EQ(w.weight[0] + w.weight[1], 1.0);
}

}  // namespace
}  // namespace mpog
