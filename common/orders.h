// The modes of a game of N cars as passing orders (issue 12, docs/core.md "Games of N cars"): at
// each conflict point, the order in which the cars that pass it get there. At a merge that is an
// interleaving of the lanes' queues (the order within a lane is fixed: a car does not overtake the
// car ahead in its own lane); at an intersection box crossed by several lanes, the order of
// entering the box, again an interleaving of the approaches' queues. A mode is one order at every
// conflict; the table of modes is the product over the conflicts, enumerated once from the cars'
// starts, so each mode keeps its index and its key ("merge:0<2<1") from solve to solve.
//
// Counts: two queues of a and b cars interleave in C(a+b, a) ways (2+1: 3, 2+2: 6); k approaches
// of one car each cross a box in k! orders (3: 6).
//
// Cars already past a conflict at the start are not interleaved: they pass first, furthest ahead
// first. Orders at different conflicts are not checked against each other (a scenario with two
// conflicts in sequence along a shared lane could list orders the cars cannot realise; their
// modes then fail to converge in their order and are reported invalid by the solver).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "common/limits.h"

namespace mpog {

// One conflict point as the game sees it: the lanes that pass it and its arclength on each.
struct GameConflict {
  std::string name;
  std::vector<int> lanes;   // indices into the game's lanes (2 or more, distinct)
  std::vector<double> s_m;  // the point's arclength on each of those lanes
};

// One car of the game: its lane and its arclength at the start the modes are enumerated from.
struct GameCar {
  int lane = 0;
  double s_m = 0.0;
};

// The cars that pass one conflict point (cars on none of its lanes do not).
struct ConflictCars {
  int num_cars = 0;
  std::array<int, kMaxPlayers> car{};     // game car indices, in car order
  std::array<double, kMaxPlayers> s_m{};  // the point's arclength on car[k]'s lane
};

// One mode: the order in which the cars pass each conflict point.
struct PassingOrder {
  // order[c][r]: the car passing conflict c r-th (r < the conflict's num_cars).
  std::array<std::array<int8_t, kMaxPlayers>, kMaxConflicts> order{};
};

// A mode that is no entry of the table: every car holds its speed from the start (the
// single-NE methods' start, common/car_problem.h), whatever order that reaches.
inline constexpr int kNeutralOrder = -1;

class ModeTable {
 public:
  ModeTable() = default;

  // Every combination of passing orders (see the header). Throws std::invalid_argument naming
  // the value for: no car or more than kMaxPlayers cars, more than kMaxConflicts conflicts, a
  // car's or a conflict's lane outside [0, num_lanes), a conflict with fewer than 2 lanes, a lane
  // named twice or lanes and s_m of different lengths, a non-finite arclength, and more orders
  // than kMaxModes (the modes cannot all be solved).
  static ModeTable enumerate(const std::vector<GameConflict>& conflicts,
                             const std::vector<GameCar>& cars, int num_lanes);

  int num_cars() const { return num_cars_; }
  int num_conflicts() const { return static_cast<int>(conflicts_.size()); }
  int num_modes() const { return static_cast<int>(modes_.size()); }
  const ConflictCars& conflict(int c) const { return conflicts_[static_cast<std::size_t>(c)]; }
  const std::string& conflict_name(int c) const { return names_[static_cast<std::size_t>(c)]; }
  const PassingOrder& mode(int z) const { return modes_[static_cast<std::size_t>(z)]; }
  // "merge:0<2<1", conflicts joined by " " in conflict order. Unique per mode.
  const std::string& key(int z) const { return keys_[static_cast<std::size_t>(z)]; }
  // The mode with this order (or key), or -1.
  int find(const PassingOrder& order) const;
  int find(const std::string& key) const;
  // Parses a key as key() writes it. Throws std::invalid_argument naming the value for an
  // unknown conflict, an unknown car, a car that does not pass that conflict, a car missing or
  // named twice, or a conflict left out.
  PassingOrder parse(const std::string& key) const;
  std::string format(const PassingOrder& order) const;
  // Car `car`'s place (0 = first) at conflict c in mode z, or -1 when it does not pass c.
  int rank(int z, int c, int car) const;
  // The mode in which `car` passes as early (first = true) or as late as its lane allows at every
  // point it passes (the least, or greatest, sum of its places), the others in their natural
  // order (by distance to each point at the start, then by car index) as far as that allows:
  // the single mode of the strategies that go first (noyield) or yield (yield).
  int place_car(int car, bool first) const;

  // The mode a trajectory realises, or -1 when its order is in no mode (a car overtook the car
  // ahead in its lane). `s_of(car, t)` is car's arclength at step t = 0..horizon. At each
  // conflict the cars are ordered by when they reach it: the step at which s crosses the point
  // (interpolated linearly); cars past it at t = 0 first, furthest first; cars that have not
  // reached it by the horizon's end last, nearest first. Allocation-free.
  template <class ArcLength>
  int classify(int horizon, ArcLength&& s_of) const {
    PassingOrder order;
    for (int c = 0; c < num_conflicts(); ++c) {
      const ConflictCars& cc = conflict(c);
      std::array<double, kMaxPlayers> when{};
      std::array<int, kMaxPlayers> idx{};
      for (int k = 0; k < cc.num_cars; ++k) {
        when[static_cast<std::size_t>(k)] =
            reach_time(horizon, cc.s_m[static_cast<std::size_t>(k)], [&](int t) {
              return static_cast<double>(s_of(cc.car[static_cast<std::size_t>(k)], t));
            });
        idx[static_cast<std::size_t>(k)] = k;
      }
      // Insertion sort, stable (ties keep car order) and allocation-free.
      for (int a = 1; a < cc.num_cars; ++a) {
        const int moving = idx[static_cast<std::size_t>(a)];
        int b = a;
        while (b > 0 && when[static_cast<std::size_t>(moving)] <
                            when[static_cast<std::size_t>(idx[static_cast<std::size_t>(b - 1)])]) {
          idx[static_cast<std::size_t>(b)] = idx[static_cast<std::size_t>(b - 1)];
          --b;
        }
        idx[static_cast<std::size_t>(b)] = moving;
      }
      for (int r = 0; r < cc.num_cars; ++r) {
        order.order[static_cast<std::size_t>(c)][static_cast<std::size_t>(r)] =
            static_cast<int8_t>(cc.car[static_cast<std::size_t>(idx[static_cast<std::size_t>(r)])]);
      }
    }
    return find(order);
  }

  // When a car reaches arclength s_c (see classify): t in [0, horizon] when it crosses it within
  // the horizon; -(progress) - 1 (< 0) when already past at t = 0; horizon + 1 + remaining
  // distance when it has not reached it by the end.
  template <class ArcLength>
  static double reach_time(int horizon, double s_c, ArcLength&& s_at) {
    const double s0 = s_at(0);
    if (s0 >= s_c) return -(s0 - s_c) - 1.0;
    double prev = s0;
    for (int t = 1; t <= horizon; ++t) {
      const double s = s_at(t);
      if (s >= s_c) return (t - 1) + (s_c - prev) / std::max(s - prev, 1e-12);
      prev = s;
    }
    return horizon + 1.0 + (s_c - prev);
  }

 private:
  int num_cars_ = 0;
  std::vector<double> start_s_;  // each car's arclength at the start
  std::vector<ConflictCars> conflicts_;
  std::vector<std::string> names_;
  std::vector<PassingOrder> modes_;
  std::vector<std::string> keys_;
};

// Every entry of the table, in order (the strategies and problems that solve every mode).
std::vector<int> all_orders(const ModeTable& table);

}  // namespace mpog
