// MPOGames (the paper's method): both equilibria solved, QMDP over the belief. Mode z = who goes
// first (car 0 first at 0); the weights are the belief over the valid modes.
#include "common/strategy.h"

namespace mpog {
namespace {

class Mpogames final : public MergeStrategy {
 public:
  const char* name() const override { return "mpogames"; }
  const char* summary() const override { return "QMDP over the belief in both equilibria"; }
  std::vector<int> orders(const ModeTable& table, int /*car*/) const override {
    return all_orders(table);
  }
  ModeWeights weigh(const std::array<double, kMaxModes>& p, const std::array<bool, kMaxModes>& v,
                    int n) const override {
    return belief_weights(p, v, n);
  }
};

}  // namespace

const MergeStrategy& mpogames_strategy() {
  static const Mpogames s;
  return s;
}

}  // namespace mpog
