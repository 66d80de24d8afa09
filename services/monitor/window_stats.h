// Mean, min, max and standard deviation of the last `capacity` values (mpog-monitor hz: the
// inter-arrival times; delay: now - stamp). No DDS.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

namespace mpog::services {

struct WindowSummary {
  std::size_t count = 0;
  double mean = 0.0;
  double min = 0.0;
  double max = 0.0;
  double std_dev = 0.0;  // population standard deviation
};

class WindowStats {
 public:
  explicit WindowStats(std::size_t capacity) : values_(capacity) {
    if (capacity < 1) throw std::invalid_argument("window must hold at least 1 value, got 0");
  }
  void add(double v) {
    values_[next_] = v;
    next_ = (next_ + 1) % values_.size();
    count_ = std::min(count_ + 1, values_.size());
  }
  std::size_t count() const { return count_; }
  WindowSummary summary() const {
    WindowSummary s;
    s.count = count_;
    if (count_ == 0) return s;
    double sum = 0.0;
    s.min = values_[0];
    s.max = values_[0];
    for (std::size_t i = 0; i < count_; ++i) {
      sum += values_[i];
      s.min = std::min(s.min, values_[i]);
      s.max = std::max(s.max, values_[i]);
    }
    s.mean = sum / static_cast<double>(count_);
    double sq = 0.0;
    for (std::size_t i = 0; i < count_; ++i) sq += (values_[i] - s.mean) * (values_[i] - s.mean);
    s.std_dev = std::sqrt(sq / static_cast<double>(count_));
    return s;
  }

 private:
  std::vector<double> values_;
  std::size_t next_ = 0;
  std::size_t count_ = 0;
};

}  // namespace mpog::services
