// runtime/ (what services and the plant share): config file + flags (errors name key, value and
// source; the services exit with code 2), loop statistics (percentiles, misses, rate from given
// times), the rate limiter, and systemd's notify protocol against a real AF_UNIX datagram socket.
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include "runtime/config.h"
#include "runtime/loop.h"
#include "runtime/runtime.h"

namespace mpog::runtime {
namespace {

Config MakeConfig() {
  return Config({{"car", "0", "car"},
                 {"rate_hz", "50", "rate"},
                 {"name", "x", "name"},
                 {"flag", "false", "a bool"}});
}

std::string TempFile(const std::string& text) {
  static int n = 0;
  const std::string path =
      "/tmp/mpog_cfg_" + std::to_string(getpid()) + "_" + std::to_string(n++) + ".conf";
  std::ofstream(path) << text;
  return path;
}

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(Config, FileThenFlagsOverrideInAnyOrder) {
  const std::string path = TempFile("# comment\ncar = 1\n\nrate_hz = 25   # trailing\n");
  Config c = MakeConfig();
  const char* argv[] = {"prog", "--rate-hz=100", "--config", path.c_str(), "--name", "abc"};
  c.parse_args(6, argv);
  EXPECT_EQ(c.get_int("car", 0, 1), 1);                     // from the file
  EXPECT_DOUBLE_EQ(c.get_double("rate_hz", 1, 1000), 100);  // the flag wins over the file
  EXPECT_EQ(c.get_string("name"), "abc");
  EXPECT_FALSE(c.get_bool("flag"));  // default
  EXPECT_FALSE(c.help_requested());
  std::remove(path.c_str());
}

TEST(Config, ErrorsNameKeyValueAndSource) {
  {
    Config c = MakeConfig();
    const char* argv[] = {"prog", "--rate_hz", "fast"};
    c.parse_args(3, argv);
    const std::string e = ErrorOf([&] { c.get_double("rate_hz", 1, 1000); });
    EXPECT_NE(e.find("'rate_hz' = 'fast'"), std::string::npos) << e;
    EXPECT_NE(e.find("flag --rate_hz"), std::string::npos) << e;
  }
  {
    Config c = MakeConfig();
    const char* argv[] = {"prog", "--car", "7"};
    c.parse_args(3, argv);
    const std::string e = ErrorOf([&] { c.get_int("car", 0, 1); });
    EXPECT_NE(e.find("'car' = '7'"), std::string::npos) << e;
    EXPECT_NE(e.find("out of range"), std::string::npos) << e;
  }
  {
    const std::string path = TempFile("car = 0\nspeed = 3\n");
    Config c = MakeConfig();
    const std::string e = ErrorOf([&] { c.load_file(path); });
    EXPECT_NE(e.find("unknown config key 'speed' = '3'"), std::string::npos) << e;
    EXPECT_NE(e.find(path + ":2"), std::string::npos) << e;
    std::remove(path.c_str());
  }
  {
    const std::string path = TempFile("car 0\n");
    Config c = MakeConfig();
    const std::string e = ErrorOf([&] { c.load_file(path); });
    EXPECT_NE(e.find("not key = value"), std::string::npos) << e;
    std::remove(path.c_str());
  }
  {
    Config c = MakeConfig();
    const char* argv[] = {"prog", "--flag", "maybe"};
    c.parse_args(3, argv);
    EXPECT_NE(ErrorOf([&] { c.get_bool("flag"); }).find("'flag' = 'maybe'"), std::string::npos);
    EXPECT_NE(ErrorOf([&] {
                c.get_choice("name", {"a", "b"});
              }).find("not one of a, b"),
              std::string::npos);
  }
  Config c = MakeConfig();
  EXPECT_NE(ErrorOf([&] {
              const char* argv[] = {"prog", "--config", "/nonexistent/x.conf"};
              c.parse_args(3, argv);
            }).find("/nonexistent/x.conf"),
            std::string::npos);
  const char* argv[] = {"prog", "--help", "--bogus"};
  c.parse_args(3, argv);
  EXPECT_TRUE(c.help_requested());
  EXPECT_NE(c.help_text("prog", "s").find("rate_hz = 50"), std::string::npos);
}

int ExitCodeOf(const std::string& cmd) {
  const int rc = std::system((cmd + " >/dev/null 2>&1").c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

TEST(Services, BadConfigExitsWithCode2AndHelpWithZero) {
  for (const char* bin : {MPOG_NE_FARM, MPOG_PLANNER, MPOG_TRACKER}) {
    const std::string b = bin;
    EXPECT_EQ(ExitCodeOf(b + " --help"), 0) << b;
    EXPECT_EQ(ExitCodeOf(b + " --no-such-key 1"), 2) << b;
    EXPECT_EQ(ExitCodeOf(b + " --car 5"), 2) << b;
    EXPECT_EQ(ExitCodeOf(b + " --log.level loud"), 2) << b;
  }
  EXPECT_EQ(ExitCodeOf(std::string(MPOG_PLANNER) + " --strategy fast"), 2);
  EXPECT_EQ(ExitCodeOf(std::string(MPOG_TRACKER) + " --can bogus:x"), 2);
  EXPECT_EQ(ExitCodeOf(std::string(MPOG_TRACKER) + " --plan_timeout_s nan"), 2);
}

TEST(LoopStatistics, PercentilesMissesAndRateFromGivenTimes) {
  LoopStatistics s(10'000'000, 1000);  // 10 ms period
  // 100 ticks, 10 ms apart, compute 1..100 us; ticks 10, 20, ... 100 finish after the deadline.
  for (int i = 1; i <= 100; ++i) {
    const int64_t start = int64_t{i} * 10'000'000;
    const int64_t deadline = start + (i % 10 == 0 ? 1 : 10'000'000);
    s.record(start, start + int64_t{i} * 1000, deadline);
  }
  LoopReport r;
  s.report(101 * 10'000'000LL, &r);
  EXPECT_EQ(r.ticks, 100u);
  EXPECT_EQ(r.deadline_misses, 10u);
  EXPECT_NEAR(r.compute_p50_s, 50.5e-6, 0.6e-6);
  EXPECT_NEAR(r.compute_p99_s, 99e-6, 1.1e-6);
  EXPECT_DOUBLE_EQ(r.compute_max_s, 100e-6);
  EXPECT_NEAR(r.rate_hz, 100.0, 1.1);  // 100 ticks over 1.0 s
  // A new window: totals carry on, window figures restart.
  s.record(102 * 10'000'000LL, 102 * 10'000'000LL + 5000, 103 * 10'000'000LL);
  s.report(103 * 10'000'000LL, &r);
  EXPECT_EQ(r.ticks, 101u);
  EXPECT_EQ(r.window_ticks, 1u);
  EXPECT_DOUBLE_EQ(r.compute_max_s, 5e-6);
}

TEST(LoopStatistics, PercentileOfKnownValues) {
  int64_t v[] = {9, 1, 8, 2, 7, 3, 6, 4, 5};
  EXPECT_EQ(percentile_in_place(v, 9, 0.5), 5);
  EXPECT_EQ(percentile_in_place(v, 9, 1.0), 9);
  EXPECT_EQ(percentile_in_place(v, 9, 0.0), 1);
  EXPECT_EQ(percentile_in_place(v, 0, 0.5), 0);
}

TEST(PeriodicLoop, TicksOnAbsoluteDeadlines) {
  // Not a timing test: only that consecutive ticks are exactly one period apart in nominal time.
  PeriodicLoop loop(1'000'000);
  int64_t prev = loop.wait_next();
  loop.end_tick();
  for (int i = 0; i < 5; ++i) {
    const int64_t t = loop.wait_next();
    if (t < 0) continue;
    EXPECT_EQ((t - prev) % 1'000'000, 0);
    EXPECT_GT(t, prev);
    loop.end_tick();
    prev = t;
  }
  EXPECT_EQ(loop.stats().ticks(), 6u);
}

TEST(RateLimiter, OnePerIntervalAndCountsTheRest) {
  RateLimiter r(std::chrono::seconds(1));
  uint64_t suppressed = 99;
  EXPECT_TRUE(r.allow(0, &suppressed));
  EXPECT_EQ(suppressed, 0u);
  EXPECT_FALSE(r.allow(1, nullptr));
  EXPECT_FALSE(r.allow(999'999'999, nullptr));
  EXPECT_TRUE(r.allow(1'000'000'000, &suppressed));
  EXPECT_EQ(suppressed, 2u);
}

TEST(SystemdNotifier, SendsReadyAndWatchdogToNotifySocket) {
  const std::string path = "/tmp/mpog_notify_" + std::to_string(getpid());
  ::unlink(path.c_str());
  const int fd = socket(AF_UNIX, SOCK_DGRAM, 0);
  ASSERT_GE(fd, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::snprintf(addr.sun_path, sizeof(addr.sun_path), "%s", path.c_str());
  ASSERT_EQ(bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)), 0);
  timeval tv{1, 0};
  setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
  setenv("NOTIFY_SOCKET", path.c_str(), 1);
  setenv("WATCHDOG_USEC", "100000", 1);  // 100 ms: WATCHDOG=1 at most every 50 ms
  unsetenv("WATCHDOG_PID");
  {
    SystemdNotifier n;
    ASSERT_TRUE(n.enabled());
    EXPECT_EQ(n.watchdog_interval_ns(), 100'000'000);
    EXPECT_TRUE(n.ready());
    n.watchdog(1'000'000'000);
    n.watchdog(1'010'000'000);  // too soon: not sent
    n.watchdog(1'060'000'000);
    char buf[64];
    std::string got;
    for (int i = 0; i < 3; ++i) {
      const ssize_t k = recv(fd, buf, sizeof(buf), 0);
      ASSERT_GT(k, 0);
      got += std::string(buf, static_cast<std::size_t>(k)) + ";";
    }
    EXPECT_EQ(got, "READY=1;WATCHDOG=1;WATCHDOG=1;");
    const int flags = MSG_DONTWAIT;
    EXPECT_LT(recv(fd, buf, sizeof(buf), flags), 0);  // nothing more
  }
  unsetenv("NOTIFY_SOCKET");
  unsetenv("WATCHDOG_USEC");
  SystemdNotifier off;
  EXPECT_FALSE(off.enabled());
  EXPECT_FALSE(off.ready());
  close(fd);
  ::unlink(path.c_str());
}

}  // namespace
}  // namespace mpog::runtime
