// ML: both equilibria solved and inferred like MPOGames, but the car follows the most likely one
// alone (the policy switches when the belief crosses).
#include "common/strategy.h"

namespace mpog {
namespace {

class MostLikely final : public MergeStrategy {
 public:
  const char* name() const override { return "ml"; }
  const char* summary() const override { return "the most likely equilibrium's policy"; }
  std::vector<int> orders(const ModeTable& table, int /*car*/) const override {
    return all_orders(table);
  }
  ModeWeights weigh(const std::array<double, kMaxModes>& p, const std::array<bool, kMaxModes>& v,
                    int n) const override {
    return one_hot(most_likely_valid(p, v, n));
  }
};

}  // namespace

const MergeStrategy& ml_strategy() {
  static const MostLikely s;
  return s;
}

}  // namespace mpog
