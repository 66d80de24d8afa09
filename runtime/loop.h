// The services' periodic loop: absolute deadlines on CLOCK_MONOTONIC (clock_nanosleep with
// TIMER_ABSTIME, so compute time does not drift the rate), and its statistics (rate achieved,
// deadline misses, compute time p50/p99/max per report window). Allocation-free after
// construction.
#pragma once

#include <cstdint>
#include <vector>

namespace mpog::runtime {

struct LoopReport {
  double period_s = 0.0;
  double rate_hz = 0.0;  // over the window
  uint64_t ticks = 0;    // totals since start
  uint64_t deadline_misses = 0;
  double compute_p50_s = 0.0;  // over the window
  double compute_p99_s = 0.0;
  double compute_max_s = 0.0;
  uint64_t window_ticks = 0;
};

// Statistics of a loop however it is driven (a PeriodicLoop, or an event-driven one that records
// its own deadlines).
class LoopStatistics {
 public:
  // `window_capacity`: compute times kept per window (more are counted but not in percentiles).
  LoopStatistics(int64_t period_ns, int window_capacity);

  // One tick that started at start_ns and finished at end_ns; a miss when end_ns > deadline_ns.
  void record(int64_t start_ns, int64_t end_ns, int64_t deadline_ns);
  // Closes the window at now_ns: fills *out (totals and the window's figures) and starts a new
  // window.
  void report(int64_t now_ns, LoopReport* out);
  // The last report (what services publish between reports).
  const LoopReport& last() const { return last_; }
  uint64_t ticks() const { return ticks_; }
  uint64_t deadline_misses() const { return misses_; }

 private:
  int64_t period_ns_;
  std::vector<int64_t> compute_ns_;
  std::size_t count_ = 0;
  uint64_t window_ticks_ = 0;
  int64_t window_start_ns_ = -1;
  uint64_t ticks_ = 0;
  uint64_t misses_ = 0;
  LoopReport last_;
};

// p in [0, 1] of values[0..n) by nth_element (reorders them). 0 for n == 0.
int64_t percentile_in_place(int64_t* values, std::size_t n, double p);

class PeriodicLoop {
 public:
  explicit PeriodicLoop(int64_t period_ns);

  // Sleeps until the next deadline (absolute); returns its time (the tick's nominal start), or -1
  // when the sleep was interrupted by a signal (check the shutdown flag, then call again). A tick
  // that overran its period skips the deadlines already past (no burst of catch-up ticks).
  int64_t wait_next();
  // Ends the current tick: records its compute time and whether it finished before its deadline
  // (the next tick's start).
  void end_tick();

  int64_t period_ns() const { return period_ns_; }
  LoopStatistics& stats() { return stats_; }

 private:
  int64_t period_ns_;
  int64_t next_ns_ = -1;
  int64_t tick_start_ns_ = 0;
  int64_t tick_deadline_ns_ = 0;
  LoopStatistics stats_;
};

}  // namespace mpog::runtime
