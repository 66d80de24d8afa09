// A delay line: what a node issues at t is released at the first release call at or after
// t + delay, in the order it was issued. The one mechanism of the stack's processing and
// actuation latency (docs/study.md, "ML under latency"): the planner holds its EgoPlans back by
// its plan delay (PlannerNodeParams::plan_delay_s), the tracker its VESC commands by its command
// delay (TrackerParams::command_delay_s), on the clock the node is given, so the simulator and
// the services delay alike. A delay of 0 is no delay line at all (the nodes bypass it).
//
// Fixed capacity, sized at construction (capacity_for): push and pop never allocate. A push into a
// full line drops the item and counts it (overflows()); the nodes log that rate-limited.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <sstream>
#include <string>
#include <vector>

namespace mpog::nodes {

// The one rule for a delay (the planner's plan delay, the tracker's command delay): finite, >= 0
// and no longer than the game's horizon (T dt of the scenario), beyond which a plan is over
// before it is used. Empty when delay_s is allowed, else the reason naming the value.
inline std::string delay_error(const char* what, double delay_s, double horizon_s) {
  if (std::isfinite(delay_s) && delay_s >= 0 && delay_s <= horizon_s + 1e-12) return {};
  std::ostringstream o;
  o << what << " must be in [0, " << horizon_s * 1e3 << "] ms (0 to the game's horizon), got "
    << delay_s * 1e3 << " ms";
  return o.str();
}

template <typename T>
class DelayLine {
 public:
  DelayLine() = default;
  DelayLine(int64_t delay_ns, std::size_t capacity)
      : delay_ns_(delay_ns), items_(delay_ns > 0 ? capacity : 0) {}

  // Room for what a node issuing at rate_hz puts into a line of delay_s: twice the items one
  // delay holds (a loop that ticks late then catches up), plus a few.
  static std::size_t capacity_for(double delay_s, double rate_hz) {
    return static_cast<std::size_t>(std::ceil(2.0 * delay_s * rate_hz)) + 4;
  }

  bool enabled() const { return delay_ns_ > 0; }
  int64_t delay_ns() const { return delay_ns_; }
  std::size_t size() const { return size_; }
  std::size_t capacity() const { return items_.size(); }
  uint64_t overflows() const { return overflows_; }

  // Issues `item` at t_ns. False (the item dropped, counted) when the line is full.
  bool push(int64_t t_ns, const T& item) {
    if (size_ == items_.size()) {
      ++overflows_;
      return false;
    }
    Slot& s = items_[(head_ + size_) % items_.size()];
    s.due_ns = t_ns + delay_ns_;
    s.item = item;
    ++size_;
    return true;
  }

  // The oldest item due at now_ns (issued at or before now_ns - delay), copied to *out and
  // removed. False when none is due.
  bool pop_due(int64_t now_ns, T* out) {
    if (size_ == 0 || items_[head_].due_ns > now_ns) return false;
    *out = items_[head_].item;
    head_ = (head_ + 1) % items_.size();
    --size_;
    return true;
  }

 private:
  struct Slot {
    int64_t due_ns = 0;
    T item{};
  };
  int64_t delay_ns_ = 0;
  std::vector<Slot> items_;
  std::size_t head_ = 0;
  std::size_t size_ = 0;
  uint64_t overflows_ = 0;
};

}  // namespace mpog::nodes
