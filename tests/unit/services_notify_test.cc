// systemd's notify protocol from real service processes: mpog-tracker (on an in-process mem: CAN
// bus, DDS on loopback) and mpog-plant (--no-dds), started with NOTIFY_SOCKET pointing at this
// test's AF_UNIX datagram socket and WATCHDOG_USEC set, as systemd starts a Type=notify unit with
// WatchdogSec=. Each must send READY=1, then WATCHDOG=1 about every half WATCHDOG_USEC, and
// STOPPING=1 on SIGTERM (exit 0). Timing is asserted loosely: this is a behaviour test. The
// services also send STATUS= with their loop's rate and deadline misses at each statistics report
// (what systemctl status shows), and so does the plant, of its dynamics loop; mpog-monitor merge
// says what it waits for. Also: --rt_priority raises the tracker's loop thread only (Fast DDS's
// threads keep SCHED_OTHER).
#include <dirent.h>
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sched.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "tests/support/test_domain.h"

#ifndef MPOG_BIN_DIR
#error "MPOG_BIN_DIR: the directory of the built executables (tests/CMakeLists.txt)"
#endif

namespace {

using Clock = std::chrono::steady_clock;

struct Message {
  std::string text;
  double t_s;  // since the process started
};

class NotifySocket {
 public:
  NotifySocket() {
    path_ = "/tmp/mpog-notify-test-" + std::to_string(getpid()) + "-" + std::to_string(counter_++) +
            ".sock";
    unlink(path_.c_str());
    fd_ = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::strncpy(addr.sun_path, path_.c_str(), sizeof(addr.sun_path) - 1);
    EXPECT_EQ(bind(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)), 0)
        << std::strerror(errno);
    timeval tv{0, 50000};
    setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
  }
  ~NotifySocket() {
    close(fd_);
    unlink(path_.c_str());
  }
  const std::string& path() const { return path_; }
  // Collects datagrams until `until` (or STOPPING=1 when stop_on_stopping).
  void collect(Clock::time_point start, Clock::time_point until, std::vector<Message>* out,
               bool stop_on_stopping) {
    char buf[256];
    while (Clock::now() < until) {
      const ssize_t n = recv(fd_, buf, sizeof(buf), 0);
      if (n <= 0) continue;
      const double t = std::chrono::duration<double>(Clock::now() - start).count();
      out->push_back({std::string(buf, static_cast<std::size_t>(n)), t});
      if (stop_on_stopping && out->back().text == "STOPPING=1") return;
    }
  }

 private:
  static inline int counter_ = 0;
  std::string path_;
  int fd_ = -1;
};

pid_t spawn(const std::vector<std::string>& args, const std::vector<std::string>& env) {
  const pid_t pid = fork();
  if (pid == 0) {
    for (const std::string& e : env) putenv(const_cast<char*>(e.c_str()));
    std::vector<char*> argv;
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    const int null_fd = open("/dev/null", O_WRONLY);  // the services log to stderr
    dup2(null_fd, 2);
    execv(argv[0], argv.data());
    _exit(127);
  }
  return pid;
}

int wait_exit(pid_t pid) {
  int status = 0;
  for (int i = 0; i < 100; ++i) {  // up to 10 s
    if (waitpid(pid, &status, WNOHANG) == pid) return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    usleep(100000);
  }
  kill(pid, SIGKILL);
  waitpid(pid, &status, 0);
  return -2;
}

// Runs the command for run_s with WATCHDOG_USEC = 2 * half_interval_s, then SIGTERM.
void expect_notify_protocol(const std::vector<std::string>& args, double half_interval_s,
                            double run_s) {
  NotifySocket sock;
  const std::string notify = "NOTIFY_SOCKET=" + sock.path();
  const std::string usec =
      "WATCHDOG_USEC=" + std::to_string(static_cast<long long>(2 * half_interval_s * 1e6));
  const std::string domain = "MPOG_DDS_DOMAIN=" + std::to_string(mpog::test::TestDomain());
  const Clock::time_point start = Clock::now();
  const pid_t pid = spawn(args, {notify, usec, domain});
  ASSERT_GT(pid, 0);
  std::vector<Message> messages;
  sock.collect(
      start,
      start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(run_s)),
      &messages, false);
  kill(pid, SIGTERM);
  sock.collect(start, Clock::now() + std::chrono::seconds(5), &messages, true);
  EXPECT_EQ(wait_exit(pid), 0) << args[0];

  ASSERT_FALSE(messages.empty()) << args[0] << " sent nothing to NOTIFY_SOCKET";
  EXPECT_EQ(messages.front().text, "READY=1");
  EXPECT_EQ(messages.back().text, "STOPPING=1");
  std::vector<double> times;
  for (const Message& m : messages) {
    if (m.text == "WATCHDOG=1") {
      times.push_back(m.t_s);
    } else if (m.text.rfind("STATUS=", 0) != 0) {  // STATUS=: expect_loop_status
      EXPECT_TRUE(m.text == "READY=1" || m.text == "STOPPING=1") << m.text;
    }
  }
  const double ready_s = messages.front().t_s;
  // From READY to SIGTERM a keep-alive every half interval: count and spacing within a factor.
  const double expected = (run_s - ready_s) / half_interval_s;
  EXPECT_GE(static_cast<double>(times.size()), 0.6 * expected) << "READY at " << ready_s << " s";
  EXPECT_LE(static_cast<double>(times.size()), 1.3 * expected + 2);
  // Gaps as this process receives them: a late wake-up of the receiver shortens the next gap, so
  // single gaps are checked loosely and the mean closely (the sender never sends earlier than
  // half the interval after the previous keep-alive).
  ASSERT_GE(times.size(), 3u);
  for (std::size_t i = 1; i < times.size(); ++i) {
    const double gap = times[i] - times[i - 1];
    EXPECT_GE(gap, 0.4 * half_interval_s) << "WATCHDOG=1 " << i << " came too early";
    EXPECT_LE(gap, 3.0 * half_interval_s) << "WATCHDOG=1 " << i << " came too late";
  }
  const double mean_gap = (times.back() - times.front()) / static_cast<double>(times.size() - 1);
  EXPECT_GE(mean_gap, 0.95 * half_interval_s);
  EXPECT_LE(mean_gap, 1.6 * half_interval_s);
}

TEST(SystemdNotify, TrackerSendsReadyThenWatchdogAtHalfTheInterval) {
  expect_notify_protocol({std::string(MPOG_BIN_DIR) + "/mpog-tracker", "--car", "0", "--can",
                          "mem:notify-test", "--log.level", "warn"},
                         0.1, 2.5);
}

TEST(SystemdNotify, PlantWithoutDdsSendsReadyThenWatchdog) {
  expect_notify_protocol(
      {std::string(MPOG_BIN_DIR) + "/mpog-plant", "--no-dds", "--log-level", "warn"}, 0.15, 2.5);
}

// STATUS= from a loop: at every statistics report, the rate over the window against the target,
// deadline misses and ticks so far, compute p99. A service reports every --loop.report_period_s
// (0.25 s here, over 2.5 s), the plant every second (over run_ms).
void expect_loop_status(const std::vector<std::string>& args, double target_hz, bool service = true,
                        int run_ms = 2500) {
  NotifySocket sock;
  const std::string notify = "NOTIFY_SOCKET=" + sock.path();
  const std::string domain = "MPOG_DDS_DOMAIN=" + std::to_string(mpog::test::TestDomain());
  const Clock::time_point start = Clock::now();
  std::vector<std::string> with_period = args;
  if (service) {
    with_period.insert(with_period.end(),
                       {"--loop.report_period_s", "0.25", "--log.level", "warn"});
  }
  const pid_t pid = spawn(with_period, {notify, "WATCHDOG_USEC=1000000", domain});
  ASSERT_GT(pid, 0);
  std::vector<Message> messages;
  sock.collect(start, start + std::chrono::milliseconds(run_ms), &messages, false);
  kill(pid, SIGTERM);
  sock.collect(start, Clock::now() + std::chrono::seconds(5), &messages, true);
  EXPECT_EQ(wait_exit(pid), 0) << args[0];
  std::vector<const Message*> statuses;
  double ready_s = -1;
  for (const Message& m : messages) {
    if (m.text == "READY=1" && ready_s < 0) ready_s = m.t_s;
    if (m.text.rfind("STATUS=", 0) == 0) statuses.push_back(&m);
  }
  ASSERT_GE(ready_s, 0) << args[0] << ": no READY=1";
  // About one per report period from READY to SIGTERM (at least 3 of them).
  ASSERT_GE(statuses.size(), 3u) << args[0] << ": STATUS= messages after READY at " << ready_s;
  unsigned long long last_ticks = 0;
  for (const Message* m : statuses) {
    EXPECT_GT(m->t_s, ready_s) << m->text;
    // "STATUS=loop R Hz (target T Hz), deadline misses M of K ticks, compute p99 P ms", whole
    // (parsed by sscanf: std::regex trips GCC 12's -Wmaybe-uninitialized under the sanitizer
    // preset's -O1).
    double rate = 0, target = 0, p99 = 0;
    unsigned long long misses = 0, ticks = 0;
    int consumed = -1;
    const int fields = std::sscanf(
        m->text.c_str(),
        "STATUS=loop %lf Hz (target %lf Hz), deadline misses %llu of %llu ticks, compute p99 "
        "%lf ms%n",
        &rate, &target, &misses, &ticks, &p99, &consumed);
    ASSERT_TRUE(fields == 5 && consumed == static_cast<int>(m->text.size())) << m->text;
    EXPECT_GE(p99, 0.0) << m->text;
    EXPECT_NEAR(target, target_hz, 0.05) << m->text;
    EXPECT_GT(rate, 0.2 * target_hz) << m->text;
    EXPECT_LT(rate, 1.2 * target_hz) << m->text;
    EXPECT_LE(misses, ticks) << m->text;
    EXPECT_GT(ticks, last_ticks) << m->text;  // totals since the start grow
    last_ticks = ticks;
  }
}

TEST(SystemdNotify, TrackerSendsLoopStatus) {
  // merge2's tracker rate: 100 Hz (per state; without states its fallback timer at 1.5 periods).
  expect_loop_status(
      {std::string(MPOG_BIN_DIR) + "/mpog-tracker", "--car", "0", "--can", "mem:status-test"},
      100.0);
}

TEST(SystemdNotify, PlannerSendsLoopStatus) {
  expect_loop_status({std::string(MPOG_BIN_DIR) + "/mpog-planner", "--car", "0"}, 50.0);
}

TEST(SystemdNotify, PlantSendsLoopStatus) {
  // The plant's dynamics loop (--rate-hz, the scenario's 200 Hz), reported every second: through
  // the services' one STATUS= line (SystemdNotifier::loop_status).
  expect_loop_status({std::string(MPOG_BIN_DIR) + "/mpog-plant", "--no-dds", "--log-level", "warn"},
                     200.0, false, 4500);
}

TEST(SystemdNotify, MonitorSendsMergeStatus) {
  // mpog-monitor merge with no plant in its domain: READY=1, then about every second a STATUS=
  // saying what it waits for, until start_timeout_s ends it (exit 1).
  NotifySocket sock;
  const std::string notify = "NOTIFY_SOCKET=" + sock.path();
  const std::string domain = "MPOG_DDS_DOMAIN=" + std::to_string(mpog::test::TestDomain());
  const Clock::time_point start = Clock::now();
  const pid_t pid = spawn({std::string(MPOG_BIN_DIR) + "/mpog-monitor", "merge",
                           "--start_timeout_s", "2.5", "--log.level", "critical"},
                          {notify, domain});
  ASSERT_GT(pid, 0);
  std::vector<Message> messages;
  sock.collect(start, start + std::chrono::milliseconds(4000), &messages, false);
  EXPECT_EQ(wait_exit(pid), 1);
  ASSERT_FALSE(messages.empty());
  EXPECT_EQ(messages.front().text, "READY=1");
  int waiting = 0;
  for (const Message& m : messages) {
    if (m.text.rfind("STATUS=", 0) != 0) continue;
    EXPECT_EQ(m.text.rfind("STATUS=merge: waiting for a VehicleState of each of the 2 cars (", 0),
              0u)
        << m.text;
    EXPECT_NE(m.text.find("of start_timeout_s 2.5 s)"), std::string::npos) << m.text;
    ++waiting;
  }
  EXPECT_GE(waiting, 2);
  EXPECT_LE(waiting, 4);
}

TEST(SystemdNotify, NoWatchdogForAnotherPid) {
  // WATCHDOG_PID names another process: READY=1 still, but no keep-alives (sd_notify(3)).
  NotifySocket sock;
  const std::string notify = "NOTIFY_SOCKET=" + sock.path();
  const Clock::time_point start = Clock::now();
  const pid_t pid =
      spawn({std::string(MPOG_BIN_DIR) + "/mpog-plant", "--no-dds", "--log-level", "warn"},
            {notify, "WATCHDOG_USEC=100000", "WATCHDOG_PID=1"});
  std::vector<Message> messages;
  sock.collect(start, start + std::chrono::milliseconds(1200), &messages, false);
  kill(pid, SIGTERM);
  EXPECT_EQ(wait_exit(pid), 0);
  ASSERT_FALSE(messages.empty());
  EXPECT_EQ(messages.front().text, "READY=1");
  for (const Message& m : messages) EXPECT_NE(m.text, "WATCHDOG=1");
}

TEST(Realtime, TrackerRaisesOnlyItsLoopThread) {
  // --rt_priority: SCHED_FIFO on the loop thread (the main thread here), DDS's threads untouched.
  NotifySocket sock;
  const std::string notify = "NOTIFY_SOCKET=" + sock.path();
  const std::string domain = "MPOG_DDS_DOMAIN=" + std::to_string(mpog::test::TestDomain());
  const Clock::time_point start = Clock::now();
  const pid_t pid = spawn({std::string(MPOG_BIN_DIR) + "/mpog-tracker", "--car", "0", "--can",
                           "mem:rt-test", "--rt_priority", "5", "--log.level", "warn"},
                          {notify, domain});
  std::vector<Message> messages;
  sock.collect(start, start + std::chrono::milliseconds(1500), &messages, false);
  ASSERT_FALSE(messages.empty());
  EXPECT_EQ(messages.front().text, "READY=1");  // raised just before READY
  // Whether this machine permits SCHED_FIFO 5 to us (root, CAP_SYS_NICE or RLIMIT_RTPRIO >= 5).
  bool permitted = false;
  std::thread probe([&] {
    sched_param param{};
    param.sched_priority = 5;
    permitted = pthread_setschedparam(pthread_self(), SCHED_FIFO, &param) == 0;
  });
  probe.join();
  int fifo_others = 0;
  int others = 0;
  int main_policy = -1;
  const std::string task_dir = "/proc/" + std::to_string(pid) + "/task";
  DIR* dir = opendir(task_dir.c_str());
  ASSERT_NE(dir, nullptr);
  while (dirent* e = readdir(dir)) {
    if (e->d_name[0] == '.') continue;
    const pid_t tid = static_cast<pid_t>(std::atoi(e->d_name));
    const int policy = sched_getscheduler(tid);
    if (tid == pid) {
      main_policy = policy;
    } else {
      ++others;
      fifo_others += policy == SCHED_FIFO ? 1 : 0;
    }
  }
  closedir(dir);
  kill(pid, SIGTERM);
  EXPECT_EQ(wait_exit(pid), 0);
  EXPECT_EQ(main_policy, permitted ? SCHED_FIFO : SCHED_OTHER);
  EXPECT_GE(others, 1);  // Fast DDS's threads
  EXPECT_EQ(fifo_others, 0) << "a thread other than the loop thread runs SCHED_FIFO";
}

}  // namespace
