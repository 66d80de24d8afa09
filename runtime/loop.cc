#include "runtime/loop.h"

#include <algorithm>
#include <cerrno>
#include <ctime>

#include "common/check.h"
#include "runtime/runtime.h"

namespace mpog::runtime {

int64_t percentile_in_place(int64_t* values, std::size_t n, double p) {
  if (n == 0) return 0;
  const std::size_t k =
      std::min(n - 1, static_cast<std::size_t>(p * static_cast<double>(n - 1) + 0.5));
  std::nth_element(values, values + k, values + n);
  return values[k];
}

LoopStatistics::LoopStatistics(int64_t period_ns, int window_capacity)
    : period_ns_(period_ns), compute_ns_(static_cast<std::size_t>(std::max(1, window_capacity))) {
  MPOG_THROW_UNLESS(period_ns > 0, "loop period must be > 0 ns, got " << period_ns);
  last_.period_s = static_cast<double>(period_ns) * 1e-9;
}

void LoopStatistics::record(int64_t start_ns, int64_t end_ns, int64_t deadline_ns) {
  if (window_start_ns_ < 0) window_start_ns_ = start_ns;
  ++ticks_;
  ++window_ticks_;
  if (end_ns > deadline_ns) ++misses_;
  if (count_ < compute_ns_.size()) compute_ns_[count_++] = end_ns - start_ns;
}

void LoopStatistics::report(int64_t now_ns, LoopReport* out) {
  LoopReport r;
  r.period_s = static_cast<double>(period_ns_) * 1e-9;
  r.ticks = ticks_;
  r.deadline_misses = misses_;
  r.window_ticks = window_ticks_;
  const double window_s =
      window_start_ns_ < 0 ? 0.0 : static_cast<double>(now_ns - window_start_ns_) * 1e-9;
  r.rate_hz = window_s > 0 ? static_cast<double>(window_ticks_) / window_s : 0.0;
  if (count_ > 0) {
    int64_t* v = compute_ns_.data();
    r.compute_max_s = static_cast<double>(*std::max_element(v, v + count_)) * 1e-9;
    r.compute_p99_s = static_cast<double>(percentile_in_place(v, count_, 0.99)) * 1e-9;
    r.compute_p50_s = static_cast<double>(percentile_in_place(v, count_, 0.50)) * 1e-9;
  }
  count_ = 0;
  window_ticks_ = 0;
  window_start_ns_ = now_ns;
  last_ = r;
  if (out != nullptr) *out = r;
}

PeriodicLoop::PeriodicLoop(int64_t period_ns)
    : period_ns_(period_ns),
      stats_(period_ns, static_cast<int>(std::min<int64_t>(
                            100000, 2 * (1000000000LL / std::max<int64_t>(1, period_ns)) + 16))) {}

int64_t PeriodicLoop::wait_next() {
  const int64_t now = monotonic_ns();
  if (next_ns_ < 0) next_ns_ = now;
  if (now > next_ns_ + period_ns_) {
    // Overran: the next deadline is the first one still ahead (phase kept).
    next_ns_ += ((now - next_ns_) / period_ns_) * period_ns_;
  }
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(next_ns_ / 1000000000LL);
  ts.tv_nsec = static_cast<long>(next_ns_ % 1000000000LL);
  const int rc = clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
  if (rc == EINTR) return -1;
  tick_start_ns_ = next_ns_;
  tick_deadline_ns_ = next_ns_ + period_ns_;
  next_ns_ += period_ns_;
  return tick_start_ns_;
}

void PeriodicLoop::end_tick() {
  // Compute time from the nominal start: it includes the wake-up latency, which is what the
  // deadline is about.
  stats_.record(tick_start_ns_, monotonic_ns(), tick_deadline_ns_);
}

}  // namespace mpog::runtime
