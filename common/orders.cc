#include "common/orders.h"

#include <sstream>

#include "common/check.h"

namespace mpog {

namespace {

using Order = std::array<int8_t, kMaxPlayers>;

// Every interleaving of the queues (each front first), appended to *out.
void interleave(std::vector<std::vector<int>>* queues, std::vector<std::size_t>* heads,
                Order* prefix, int length, int total, std::vector<Order>* out) {
  if (length == total) {
    out->push_back(*prefix);
    return;
  }
  for (std::size_t q = 0; q < queues->size(); ++q) {
    if ((*heads)[q] == (*queues)[q].size()) continue;
    (*prefix)[static_cast<std::size_t>(length)] = static_cast<int8_t>((*queues)[q][(*heads)[q]]);
    ++(*heads)[q];
    interleave(queues, heads, prefix, length + 1, total, out);
    --(*heads)[q];
  }
}

}  // namespace

ModeTable ModeTable::enumerate(const std::vector<GameConflict>& conflicts,
                               const std::vector<GameCar>& cars, int num_lanes) {
  const int n = static_cast<int>(cars.size());
  MPOG_THROW_UNLESS(n >= 1 && n <= kMaxPlayers,
                    n << " cars: this build plays games of 1 to " << kMaxPlayers << " cars");
  MPOG_THROW_UNLESS(conflicts.size() <= static_cast<std::size_t>(kMaxConflicts),
                    conflicts.size()
                        << " conflict points: this build orders cars at most at " << kMaxConflicts);
  for (int k = 0; k < n; ++k) {
    const GameCar& car = cars[static_cast<std::size_t>(k)];
    MPOG_THROW_UNLESS(car.lane >= 0 && car.lane < num_lanes,
                      "car " << k << ": lane " << car.lane << " outside [0, " << num_lanes << ")");
    MPOG_THROW_UNLESS(std::isfinite(car.s_m),
                      "car " << k << ": start arclength " << car.s_m << " is not finite");
  }
  ModeTable table;
  table.num_cars_ = n;
  for (const GameCar& car : cars) table.start_s_.push_back(car.s_m);
  std::vector<std::vector<Order>> per_conflict;
  std::size_t count = 1;
  for (const GameConflict& gc : conflicts) {
    MPOG_THROW_UNLESS(gc.lanes.size() >= 2, "conflict \""
                                                << gc.name << "\": " << gc.lanes.size()
                                                << " lane(s); a conflict joins 2 or more");
    MPOG_THROW_UNLESS(gc.lanes.size() == gc.s_m.size(),
                      "conflict \"" << gc.name << "\": " << gc.lanes.size() << " lanes but "
                                    << gc.s_m.size() << " arclengths");
    for (std::size_t a = 0; a < gc.lanes.size(); ++a) {
      MPOG_THROW_UNLESS(gc.lanes[a] >= 0 && gc.lanes[a] < num_lanes,
                        "conflict \"" << gc.name << "\": lane " << gc.lanes[a] << " outside [0, "
                                      << num_lanes << ")");
      MPOG_THROW_UNLESS(std::isfinite(gc.s_m[a]), "conflict \"" << gc.name << "\": arclength "
                                                                << gc.s_m[a] << " is not finite");
      for (std::size_t b = 0; b < a; ++b) {
        MPOG_THROW_UNLESS(gc.lanes[a] != gc.lanes[b],
                          "conflict \"" << gc.name << "\": lane " << gc.lanes[a] << " named twice");
      }
    }
    // The cars that pass it, those already past it, and each lane's queue (front first).
    ConflictCars cc;
    std::vector<std::pair<double, int>> past;  // (progress, car)
    std::vector<std::vector<int>> queues(gc.lanes.size());
    for (int k = 0; k < n; ++k) {
      const GameCar& car = cars[static_cast<std::size_t>(k)];
      const auto it = std::find(gc.lanes.begin(), gc.lanes.end(), car.lane);
      if (it == gc.lanes.end()) continue;
      const std::size_t lane_slot = static_cast<std::size_t>(it - gc.lanes.begin());
      const double s_c = gc.s_m[lane_slot];
      cc.car[static_cast<std::size_t>(cc.num_cars)] = k;
      cc.s_m[static_cast<std::size_t>(cc.num_cars)] = s_c;
      ++cc.num_cars;
      if (car.s_m >= s_c) {
        past.emplace_back(car.s_m - s_c, k);
      } else {
        queues[lane_slot].push_back(k);
      }
    }
    if (cc.num_cars == 0) continue;  // a conflict no car passes orders nothing
    std::stable_sort(past.begin(), past.end(),
                     [](const auto& a, const auto& b) { return a.first > b.first; });
    for (std::vector<int>& q : queues) {
      std::stable_sort(q.begin(), q.end(), [&](int a, int b) {
        return cars[static_cast<std::size_t>(a)].s_m > cars[static_cast<std::size_t>(b)].s_m;
      });
    }
    Order prefix{};
    prefix.fill(-1);
    int length = 0;
    for (const auto& p : past)
      prefix[static_cast<std::size_t>(length++)] = static_cast<int8_t>(p.second);
    std::vector<std::size_t> heads(queues.size(), 0);
    std::vector<Order> orders;
    interleave(&queues, &heads, &prefix, length, cc.num_cars, &orders);
    count *= orders.size();
    MPOG_THROW_UNLESS(count <= static_cast<std::size_t>(kMaxModes),
                      "the cars' passing orders at the conflict points make "
                          << count << (count == orders.size() ? "" : " or more")
                          << " modes; this build solves at most " << kMaxModes
                          << " (the modes cannot be enumerated)");
    table.conflicts_.push_back(cc);
    table.names_.push_back(gc.name);
    per_conflict.push_back(std::move(orders));
  }
  // The product, the first conflict's order varying slowest.
  const std::size_t nc = per_conflict.size();
  for (std::size_t m = 0; m < count; ++m) {
    PassingOrder mode;
    for (auto& o : mode.order) o.fill(-1);
    std::size_t rest = m;
    for (std::size_t c = nc; c-- > 0;) {
      const std::size_t size = per_conflict[c].size();
      mode.order[c] = per_conflict[c][rest % size];
      rest /= size;
    }
    table.modes_.push_back(mode);
    table.keys_.push_back(table.format(mode));
  }
  return table;
}

int ModeTable::find(const PassingOrder& order) const {
  for (std::size_t z = 0; z < modes_.size(); ++z) {
    bool same = true;
    for (int c = 0; c < num_conflicts() && same; ++c) {
      for (int r = 0; r < conflict(c).num_cars; ++r) {
        same = same && modes_[z].order[static_cast<std::size_t>(c)][static_cast<std::size_t>(r)] ==
                           order.order[static_cast<std::size_t>(c)][static_cast<std::size_t>(r)];
      }
    }
    if (same) return static_cast<int>(z);
  }
  return -1;
}

int ModeTable::find(const std::string& key) const {
  for (std::size_t z = 0; z < keys_.size(); ++z) {
    if (keys_[z] == key) return static_cast<int>(z);
  }
  return -1;
}

std::string ModeTable::format(const PassingOrder& order) const {
  std::ostringstream out;
  for (int c = 0; c < num_conflicts(); ++c) {
    if (c > 0) out << ' ';
    out << conflict_name(c) << ':';
    for (int r = 0; r < conflict(c).num_cars; ++r) {
      if (r > 0) out << '<';
      out << static_cast<int>(
          order.order[static_cast<std::size_t>(c)][static_cast<std::size_t>(r)]);
    }
  }
  return out.str();
}

PassingOrder ModeTable::parse(const std::string& key) const {
  PassingOrder order;
  for (auto& o : order.order) o.fill(-1);
  std::vector<bool> seen_conflict(conflicts_.size(), false);
  std::istringstream words(key);
  std::string word;
  while (words >> word) {
    const std::size_t colon = word.find(':');
    MPOG_THROW_UNLESS(colon != std::string::npos, "order \"" << word << "\" in \"" << key
                                                             << "\": expected CONFLICT:CAR<CAR...");
    const std::string name = word.substr(0, colon);
    int c = -1;
    for (int k = 0; k < num_conflicts(); ++k) {
      if (conflict_name(k) == name) c = k;
    }
    MPOG_THROW_UNLESS(c >= 0, "order \"" << word << "\": unknown conflict \"" << name << "\"");
    MPOG_THROW_UNLESS(!seen_conflict[static_cast<std::size_t>(c)],
                      "order \"" << key << "\": conflict \"" << name << "\" named twice");
    seen_conflict[static_cast<std::size_t>(c)] = true;
    const ConflictCars& cc = conflict(c);
    std::array<bool, kMaxPlayers> placed{};
    int r = 0;
    std::istringstream cars(word.substr(colon + 1));
    std::string item;
    while (std::getline(cars, item, '<')) {
      std::size_t used = 0;
      int car = -1;
      try {
        car = std::stoi(item, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      MPOG_THROW_UNLESS(used == item.size() && !item.empty() && car >= 0 && car < num_cars_,
                        "order \"" << word << "\": unknown car \"" << item << "\" (cars 0.."
                                   << num_cars_ - 1 << ")");
      int slot = -1;
      for (int k = 0; k < cc.num_cars; ++k) {
        if (cc.car[static_cast<std::size_t>(k)] == car) slot = k;
      }
      MPOG_THROW_UNLESS(slot >= 0, "order \"" << word << "\": car " << car
                                              << " does not pass conflict \"" << name << "\"");
      MPOG_THROW_UNLESS(!placed[static_cast<std::size_t>(slot)],
                        "order \"" << word << "\": car " << car << " named twice");
      placed[static_cast<std::size_t>(slot)] = true;
      order.order[static_cast<std::size_t>(c)][static_cast<std::size_t>(r++)] =
          static_cast<int8_t>(car);
    }
    MPOG_THROW_UNLESS(r == cc.num_cars, "order \"" << word << "\": " << r << " of the "
                                                   << cc.num_cars << " cars passing \"" << name
                                                   << "\" named");
  }
  for (int c = 0; c < num_conflicts(); ++c) {
    MPOG_THROW_UNLESS(
        seen_conflict[static_cast<std::size_t>(c)],
        "order \"" << key << "\": no order for conflict \"" << conflict_name(c) << "\"");
  }
  return order;
}

int ModeTable::rank(int z, int c, int car) const {
  const ConflictCars& cc = conflict(c);
  for (int r = 0; r < cc.num_cars; ++r) {
    if (mode(z).order[static_cast<std::size_t>(c)][static_cast<std::size_t>(r)] == car) return r;
  }
  return -1;
}

std::vector<int> all_orders(const ModeTable& table) {
  std::vector<int> orders;
  for (int z = 0; z < table.num_modes(); ++z) orders.push_back(z);
  return orders;
}

int ModeTable::place_car(int car, bool first) const {
  int best = -1;
  long best_key[2] = {0, 0};
  for (int z = 0; z < num_modes(); ++z) {
    long places = 0, inversions = 0;
    for (int c = 0; c < num_conflicts(); ++c) {
      const ConflictCars& cc = conflict(c);
      const int r = rank(z, c, car);
      if (r >= 0) places += first ? r : -r;
      // The others' inversions against their natural order (nearer the point first).
      for (int a = 0; a < cc.num_cars; ++a) {
        for (int b = a + 1; b < cc.num_cars; ++b) {
          const int ka = mode(z).order[static_cast<std::size_t>(c)][static_cast<std::size_t>(a)];
          const int kb = mode(z).order[static_cast<std::size_t>(c)][static_cast<std::size_t>(b)];
          if (ka == car || kb == car) continue;
          auto distance = [&](int k) {
            for (int j = 0; j < cc.num_cars; ++j) {
              if (cc.car[static_cast<std::size_t>(j)] == k) {
                return cc.s_m[static_cast<std::size_t>(j)] - start_s_[static_cast<std::size_t>(k)];
              }
            }
            return 0.0;
          };
          const double da = distance(ka), db = distance(kb);
          if (da > db || (da == db && ka > kb)) ++inversions;
        }
      }
    }
    if (best < 0 || places < best_key[0] || (places == best_key[0] && inversions < best_key[1])) {
      best = z;
      best_key[0] = places;
      best_key[1] = inversions;
    }
  }
  return best;
}

}  // namespace mpog
