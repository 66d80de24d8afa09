// What every service process needs around its node: spdlog setup, SIGINT/SIGTERM turned into a
// shutdown flag, systemd's notify protocol, a rate limiter for logs on the real-time path, and the
// steady clock (CLOCK_MONOTONIC) the stack stamps samples with.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <string>

#include "common/clock.h"
#include "runtime/loop.h"

namespace mpog::runtime {

// Two clocks (docs/stack.md, "Time"):
// - CLOCK_MONOTONIC for what stays in one process: loop deadlines, statistics, receive times.
// - The stamp clock for every stamp that crosses processes (the topics' stamp_ns fields): the
//   declared clock domain is CLOCK_REALTIME (UTC, nanoseconds), the one clock that separate
//   computers can agree on (chrony / PTP to within the declared maximum skew, max_clock_skew_s).
//   MPOG_CLOCK_OFFSET_NS (an integer, default 0) shifts this process's stamp clock: a test's way
//   to put two processes' clocks apart on one machine.
int64_t monotonic_ns();
int64_t stamp_ns();
// The offset MPOG_CLOCK_OFFSET_NS gave (read once; a value that does not parse is an error).
int64_t stamp_clock_offset_ns();

class MonotonicClock final : public Clock {
 public:
  int64_t now_ns() const override { return monotonic_ns(); }
};

class StampClock final : public Clock {
 public:
  int64_t now_ns() const override { return stamp_ns(); }
};

// Sets spdlog's default logger to stderr with `name` in every line and `level` (trace, debug,
// info, warn, error, critical, off). Throws ConfigError for an unknown level. Under systemd
// (JOURNAL_STREAM names stderr) the lines carry syslog priority prefixes and no timestamp of their
// own (runtime/log_format.h). A second call with the same name replaces the logger.
void setup_logging(const std::string& name, const std::string& level);

// Installs SIGINT and SIGTERM handlers that set a flag (and nothing else). Idempotent.
void install_shutdown_handlers();
bool shutdown_requested();
// For tests and for a main that decides to stop by itself.
void request_shutdown();

// systemd's notify protocol (sd_notify(3)) over a plain AF_UNIX datagram socket: inactive unless
// NOTIFY_SOCKET is set (a path, or '@' for the abstract namespace). WATCHDOG_USEC (with
// WATCHDOG_PID absent or ours) sets the keep-alive interval; watchdog() sends WATCHDOG=1 at most
// every half interval. loop_status() sends STATUS= with a loop's figures (systemctl status shows
// the last one).
class SystemdNotifier {
 public:
  SystemdNotifier();  // reads the environment
  ~SystemdNotifier();
  SystemdNotifier(const SystemdNotifier&) = delete;
  SystemdNotifier& operator=(const SystemdNotifier&) = delete;

  bool enabled() const { return fd_ >= 0; }
  bool send(const std::string& state);  // false when disabled or the send failed
  bool send(const char* state, std::size_t size);
  bool ready() { return send("READY=1"); }
  bool stopping() { return send("STOPPING=1"); }
  // Call every loop tick: sends WATCHDOG=1 when due (no-op without WATCHDOG_USEC).
  void watchdog(int64_t now_ns);
  int64_t watchdog_interval_ns() const { return watchdog_ns_; }
  // STATUS= with the report's rate, deadline misses and compute p99 (format_loop_status); call it
  // with each LoopStatistics::report. No allocation. False when disabled or the send failed.
  bool loop_status(const LoopReport& report);

 private:
  int fd_ = -1;
  std::string path_;
  int64_t watchdog_ns_ = 0;
  int64_t last_watchdog_ns_ = 0;
};

// The STATUS= line of a loop report, e.g. "STATUS=loop 49.8 Hz (target 50.0 Hz), deadline misses 3
// of 1234 ticks, compute p99 1.234 ms" (rate and p99 over the report's window, misses and ticks
// since the start), into buf (NUL-terminated, cut to size - 1). Returns its length.
constexpr std::size_t kLoopStatusSize = 160;
std::size_t format_loop_status(const LoopReport& report, char* buf, std::size_t size);

// Real-time scheduling of the calling thread only (pthread_setschedparam on pthread_self()), so a
// service raises its loop thread and DDS's threads keep their policy. Call it after the DDS
// entities exist: threads created later by the calling thread would inherit SCHED_FIFO.
// priority 0: nothing (true). 1..99: SCHED_FIFO at that priority; when not permitted (EPERM: no
// CAP_SYS_NICE and RLIMIT_RTPRIO below it; systemd's LimitRTPRIO= sets that limit) it logs a
// warning naming the limit and returns false; the service carries on at normal priority.
bool set_thread_realtime(int priority);
// mlockall(MCL_CURRENT | MCL_FUTURE): no page faults on the real-time path. On failure (EPERM,
// ENOMEM: RLIMIT_MEMLOCK, systemd's LimitMEMLOCK=) logs a warning and returns false.
bool lock_memory();

// At most one event per interval passes; the ones in between are counted and reported with the
// next one that passes (so a log line can say "and N more").
class RateLimiter {
 public:
  explicit RateLimiter(std::chrono::nanoseconds interval) : interval_ns_(interval.count()) {}
  // True when this event should be logged; *suppressed receives how many were not since the last.
  bool allow(int64_t now_ns, uint64_t* suppressed);

 private:
  int64_t interval_ns_;
  int64_t last_ns_ = 0;
  bool any_ = false;
  uint64_t suppressed_ = 0;
};

}  // namespace mpog::runtime
