// Time is passed in: the algorithm core never reads a clock of its own. Services inject a steady
// clock; tests inject a manual one.
#pragma once

#include <cstdint>

namespace mpog {

class Clock {
 public:
  virtual ~Clock() = default;
  virtual int64_t now_ns() const = 0;
};

// A clock the caller advances by hand.
class ManualClock final : public Clock {
 public:
  int64_t now_ns() const override { return now_ns_; }
  void set_ns(int64_t t) { now_ns_ = t; }
  void advance_ns(int64_t dt) { now_ns_ += dt; }

 private:
  int64_t now_ns_ = 0;
};

}  // namespace mpog
