// The single-equilibrium strategies: one mode, no inference. noinf starts it neutral (both cars
// hold their speed: it lands in whichever basin is nearer), yield biased to the other car going
// first, noyield biased to this car going first.
#include "common/strategy.h"

namespace mpog {
namespace {

enum class Bias { kNeutral, kYield, kGoFirst };

class SingleMode final : public MergeStrategy {
 public:
  SingleMode(const char* name, const char* summary, Bias bias)
      : name_(name), summary_(summary), bias_(bias) {}
  const char* name() const override { return name_; }
  const char* summary() const override { return summary_; }
  std::vector<int> orders(const ModeTable& table, int car) const override {
    switch (bias_) {
      case Bias::kNeutral:
        return {kNeutralOrder};
      case Bias::kYield:
        return {table.place_car(car, false)};
      case Bias::kGoFirst:
        return {table.place_car(car, true)};
    }
    return {kNeutralOrder};
  }
  ModeWeights weigh(const std::array<double, kMaxModes>& /*p*/,
                    const std::array<bool, kMaxModes>& v, int n) const override {
    return one_hot(n >= 1 && v[0] ? 0 : -1);
  }

 private:
  const char* name_;
  const char* summary_;
  Bias bias_;
};

}  // namespace

const MergeStrategy& noinf_strategy() {
  static const SingleMode s("noinf", "one equilibrium from a neutral start", Bias::kNeutral);
  return s;
}

const MergeStrategy& yield_strategy() {
  static const SingleMode s("yield", "one equilibrium, started yielding", Bias::kYield);
  return s;
}

const MergeStrategy& noyield_strategy() {
  static const SingleMode s("noyield", "one equilibrium, started going first", Bias::kGoFirst);
  return s;
}

}  // namespace mpog
