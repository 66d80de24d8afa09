// The unilateral-deviation Nash check the mode tests share (merge_modes_test, cars_test): for
// each player i, directions that move only i's controls — dense over the horizon, a window of
// five steps, or one coordinate of one step, normalised to unit max-norm — at several scales and
// both signs, clipped to the control bounds; no such deviation may lower i's own cost J^i by
// more than `slack_rel` (relative). Seeded (2000 + 10 * seed_base + i per player): repeatable.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <string>

#include "common/potential_game.h"

namespace mpog::test {

struct NashCheck {
  int checks = 0;
  double worst_rel = std::numeric_limits<double>::infinity();  // the smallest relative change
};

template <class D, class G>
NashCheck ExpectNoUnilateralDeviationLowersOwnCost(const G& game, const Trajectory<D>& nominal,
                                                   int seed_base, int directions,
                                                   const std::vector<double>& scales,
                                                   double slack_rel, const std::string& what) {
  NashCheck out;
  const int T = nominal.horizon();
  const typename D::Control& lo = game.control_lower();
  const typename D::Control& hi = game.control_upper();
  for (int i = 0; i < D::N; ++i) {
    const double J = player_cost(game, i, nominal);
    std::mt19937 rng(static_cast<unsigned>(seed_base + i));
    std::normal_distribution<double> gauss(0.0, 1.0);
    std::uniform_int_distribution<int> pick_t(0, T - 1);
    const int oc = D::control_offset(i);
    for (int dir = 0; dir < directions; ++dir) {
      AlignedVector<typename D::Control> d(static_cast<std::size_t>(T), D::Control::Zero());
      const int kind = dir % 3;
      const int t0 = pick_t(rng);
      for (int t = 0; t < T; ++t) {
        const bool on = kind == 0 || (kind == 1 && t >= t0 && t < t0 + 5) || (kind == 2 && t == t0);
        if (!on) continue;
        for (int k = 0; k < D::NUA; ++k) {
          if (kind == 2 && k != dir % D::NUA) continue;
          d[static_cast<std::size_t>(t)][oc + k] = gauss(rng);
        }
      }
      double dmax = 0.0;
      for (const auto& dt : d) dmax = std::max(dmax, dt.template lpNorm<Eigen::Infinity>());
      EXPECT_GT(dmax, 0.0);
      if (!(dmax > 0.0)) continue;
      for (const double scale : scales) {
        for (const double sign : {1.0, -1.0}) {
          Trajectory<D> dev(T);
          dev.x[0] = nominal.x[0];
          for (int t = 0; t < T; ++t) {
            const auto st = static_cast<std::size_t>(t);
            dev.u[st] = nominal.u[st] + (sign * scale / dmax) * d[st];
            dev.u[st] = dev.u[st].cwiseMax(lo).cwiseMin(hi);  // respect the control bounds
          }
          rollout(game, &dev);
          const double change = (player_cost(game, i, dev) - J) / std::abs(J);
          EXPECT_GE(change, -slack_rel) << what << " player " << i << " dir " << dir << " scale "
                                        << scale << " sign " << sign;
          out.worst_rel = std::min(out.worst_rel, change);
          ++out.checks;
        }
      }
    }
  }
  return out;
}

}  // namespace mpog::test
