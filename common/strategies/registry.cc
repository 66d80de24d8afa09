// The strategies, in id order (Strategy in common/strategy.h names the built-ins by these
// positions). One line per strategy: X(function returning it), defined in its own file here.
#include <sstream>
#include <stdexcept>
#include <string>

#include "common/strategy.h"

#define MPOG_STRATEGIES(X) \
  X(mpogames_strategy)     \
  X(ml_strategy)           \
  X(noinf_strategy)        \
  X(yield_strategy)        \
  X(noyield_strategy)

namespace mpog {

#define MPOG_DECLARE(f) const MergeStrategy& f();
MPOG_STRATEGIES(MPOG_DECLARE)
#undef MPOG_DECLARE

namespace {

struct Registry {
  std::vector<const MergeStrategy*> all;
  std::string names;
  Registry() {
#define MPOG_REGISTER(f) all.push_back(&f());
    MPOG_STRATEGIES(MPOG_REGISTER)
#undef MPOG_REGISTER
    for (std::size_t i = 0; i < all.size(); ++i)
      names += (i ? ", " : "") + std::string(all[i]->name());
  }
};

const Registry& registry() {
  static const Registry r;
  return r;
}

}  // namespace

int num_strategies() {
  return static_cast<int>(registry().all.size());
}

const MergeStrategy& strategy(Strategy id) {
  const auto i = static_cast<std::size_t>(id);
  if (i >= registry().all.size()) {
    std::ostringstream m;
    m << "unknown strategy id " << i << " (" << registry().all.size() << " registered)";
    throw std::invalid_argument(m.str());
  }
  return *registry().all[i];
}

const char* to_string(Strategy s) {
  const auto i = static_cast<std::size_t>(s);
  return i < registry().all.size() ? registry().all[i]->name() : "unknown";
}

std::optional<Strategy> parse_strategy(const std::string& name) {
  const auto& all = registry().all;
  for (std::size_t i = 0; i < all.size(); ++i) {
    if (name == all[i]->name()) return static_cast<Strategy>(i);
  }
  return std::nullopt;
}

const char* strategy_names() {
  return registry().names.c_str();
}

int most_likely_valid(const std::array<double, kMaxModes>& probability,
                      const std::array<bool, kMaxModes>& valid, int num_modes) {
  int best = -1;
  for (int z = 0; z < num_modes; ++z) {
    const auto k = static_cast<std::size_t>(z);
    if (valid[k] && (best < 0 || probability[k] > probability[static_cast<std::size_t>(best)])) {
      best = z;
    }
  }
  return best;
}

ModeWeights belief_weights(const std::array<double, kMaxModes>& probability,
                           const std::array<bool, kMaxModes>& valid, int num_modes) {
  ModeWeights w;
  w.mode_used = most_likely_valid(probability, valid, num_modes);
  if (w.mode_used < 0) return w;
  double total = 0.0;
  for (int z = 0; z < num_modes; ++z) {
    const auto k = static_cast<std::size_t>(z);
    w.weight[k] = valid[k] ? probability[k] : 0.0;
    total += w.weight[k];
  }
  if (!(total > 0)) return one_hot(w.mode_used);  // every valid mode at probability 0
  for (double& x : w.weight) x /= total;
  w.ok = true;
  return w;
}

ModeWeights one_hot(int mode) {
  ModeWeights w;
  if (mode < 0) return w;
  w.weight[static_cast<std::size_t>(mode)] = 1.0;
  w.mode_used = mode;
  w.ok = true;
  return w;
}

}  // namespace mpog
