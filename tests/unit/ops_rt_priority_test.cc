// rt_priority as the services meet it (runtime::set_thread_realtime, what services::apply_realtime
// calls on the loop thread): each case in a forked child that first takes the identity the case
// names, then asks for SCHED_FIFO and reports the result, the thread's policy and the log line.
// - an unprivileged user (nobody, no capabilities, RLIMIT_RTPRIO 0): false, a warning naming the
//   priority, EPERM and the limit, and the thread still at SCHED_OTHER (the service runs on);
// - the same user with RLIMIT_RTPRIO 20 (LimitRTPRIO=): priority 10 set, 30 refused (EPERM);
// - the same user with CAP_SYS_NICE kept and no_new_privs (the units' User=mpog,
//   AmbientCapabilities=CAP_SYS_NICE, NoNewPrivileges=yes): priority 80 set;
// - root: priority 10 set (skipped, saying why, when this machine does not allow it).
// Dropping to nobody needs root; run as another user, the unprivileged case runs as that user when
// it lacks CAP_SYS_NICE, and the others are skipped.
#include <fcntl.h>
#include <grp.h>
#include <gtest/gtest.h>
#include <linux/capability.h>
#include <pthread.h>
#include <sched.h>
#include <spdlog/sinks/ostream_sink.h>
#include <spdlog/spdlog.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <memory>
#include <sstream>
#include <string>

#include "runtime/runtime.h"

namespace {

constexpr uid_t kNobodyUid = 65534;
constexpr gid_t kNogroupGid = 65534;
constexpr int kCapSysNice = 23;  // CAP_SYS_NICE in linux/capability.h

// The effective capability set of this process (/proc/self/status CapEff).
uint64_t effective_caps() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("CapEff:", 0) == 0) return std::stoull(line.substr(7), nullptr, 16);
  }
  return 0;
}

bool has_sys_nice() {
  return (effective_caps() >> kCapSysNice & 1U) != 0;
}

// The identities a case runs as.
enum class As { kRoot, kNobody, kNobodyWithSysNice };

// Takes identity `as` in this (child) process; rtprio: RLIMIT_RTPRIO to set first (-1: 0). False
// with *why when it cannot be taken here.
bool become(As as, int rtprio, std::string* why) {
  const rlim_t limit = rtprio < 0 ? 0 : static_cast<rlim_t>(rtprio);
  const rlimit rl{limit, limit};
  if (setrlimit(RLIMIT_RTPRIO, &rl) != 0 && geteuid() == 0) {
    *why = "setrlimit(RLIMIT_RTPRIO, " + std::to_string(limit) + "): " + std::strerror(errno) +
           " (raising the hard limit needs CAP_SYS_RESOURCE, which this machine's root lacks)";
    return false;
  }
  if (as == As::kRoot) {
    if (geteuid() != 0) *why = "not root";
    return geteuid() == 0;
  }
  if (geteuid() != 0) {
    // Not root: the unprivileged case as this user, when it is one.
    if (as == As::kNobodyWithSysNice) *why = "dropping to nobody with CAP_SYS_NICE needs root";
    if (as == As::kNobody && has_sys_nice()) *why = "this user has CAP_SYS_NICE";
    return why->empty();
  }
  const bool keep = as == As::kNobodyWithSysNice;
  if (keep && prctl(PR_SET_KEEPCAPS, 1, 0, 0, 0) != 0) {
    *why = "prctl(PR_SET_KEEPCAPS) failed";
    return false;
  }
  if (setgroups(0, nullptr) != 0 || setresgid(kNogroupGid, kNogroupGid, kNogroupGid) != 0 ||
      setresuid(kNobodyUid, kNobodyUid, kNobodyUid) != 0) {
    *why = "cannot become nobody";
    return false;
  }
  if (keep) {
    // The permitted set survived setresuid (KEEPCAPS); make CAP_SYS_NICE alone effective.
    __user_cap_header_struct header{_LINUX_CAPABILITY_VERSION_3, 0};
    __user_cap_data_struct data[2] = {};
    data[0].effective = data[0].permitted = data[0].inheritable = 1U << kCapSysNice;
    if (syscall(SYS_capset, &header, data) != 0) {
      *why = "capset(CAP_SYS_NICE) failed";
      return false;
    }
    if (prctl(PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0) != 0) {
      *why = "prctl(PR_SET_NO_NEW_PRIVS) failed";
      return false;
    }
  }
  if (has_sys_nice() != keep) {
    *why = "the capability set is not the case's";
    return false;
  }
  return true;
}

struct Outcome {
  bool skipped = false;
  std::string why;  // the skip's reason
  bool ok = false;  // set_thread_realtime's result
  int policy = -1;  // the thread's policy and priority afterwards
  int priority = -1;
  std::string log;
};

// Runs set_thread_realtime(priority) in a child that became `as` (with RLIMIT_RTPRIO rtprio).
Outcome run_case(As as, int rtprio, int priority) {
  int fds[2];
  EXPECT_EQ(pipe(fds), 0);
  const pid_t pid = fork();
  if (pid == 0) {
    close(fds[0]);
    std::ostringstream report;
    std::string why;
    if (!become(as, rtprio, &why)) {
      report << "skip " << why;
    } else {
      auto log = std::make_shared<std::ostringstream>();
      auto sink = std::make_shared<spdlog::sinks::ostream_sink_mt>(*log);
      auto logger = std::make_shared<spdlog::logger>("rt_test", sink);
      logger->set_pattern("[%l] %v");
      spdlog::set_default_logger(logger);
      const bool ok = mpog::runtime::set_thread_realtime(priority);
      int policy = -1;
      sched_param param{};
      pthread_getschedparam(pthread_self(), &policy, &param);
      report << "ran " << (ok ? 1 : 0) << " " << policy << " " << param.sched_priority << "\n"
             << log->str();
    }
    const std::string text = report.str();
    const ssize_t n = write(fds[1], text.data(), text.size());
    _exit(n == static_cast<ssize_t>(text.size()) ? 0 : 1);
  }
  close(fds[1]);
  std::string text;
  char buf[512];
  ssize_t n;
  while ((n = read(fds[0], buf, sizeof(buf))) > 0) text.append(buf, static_cast<std::size_t>(n));
  close(fds[0]);
  int status = 0;
  EXPECT_EQ(waitpid(pid, &status, 0), pid);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "child status " << status;
  Outcome o;
  std::istringstream in(text);
  std::string kind;
  in >> kind;
  if (kind == "skip") {
    o.skipped = true;
    std::getline(in, o.why);
    return o;
  }
  EXPECT_EQ(kind, "ran") << text;
  int ok = 0;
  in >> ok >> o.policy >> o.priority;
  o.ok = ok != 0;
  std::string rest;
  std::getline(in, rest);  // the end of the first line
  std::ostringstream log;
  log << in.rdbuf();
  o.log = log.str();
  return o;
}

TEST(RtPriority, UnprivilegedGetsEpermWarningAndRunsOnAtNormalPriority) {
  const Outcome o = run_case(As::kNobody, -1, 10);
  if (o.skipped) GTEST_SKIP() << o.why;
  EXPECT_FALSE(o.ok);
  EXPECT_EQ(o.policy, SCHED_OTHER);
  EXPECT_EQ(o.priority, 0);
  EXPECT_NE(o.log.find("[warning] rt_priority 10: SCHED_FIFO not set"), std::string::npos) << o.log;
  EXPECT_NE(o.log.find("EPERM: Operation not permitted"), std::string::npos) << o.log;
  EXPECT_NE(o.log.find("RLIMIT_RTPRIO is 0"), std::string::npos) << o.log;
  EXPECT_NE(o.log.find("running at normal priority"), std::string::npos) << o.log;
}

TEST(RtPriority, UnprivilegedWithinRlimitRtprioIsSetAboveItRefused) {
  if (geteuid() != 0) GTEST_SKIP() << "raising RLIMIT_RTPRIO's hard limit needs root";
  const Outcome within = run_case(As::kNobody, 20, 10);
  if (within.skipped) GTEST_SKIP() << within.why;
  EXPECT_TRUE(within.ok) << within.log;
  EXPECT_EQ(within.policy, SCHED_FIFO);
  EXPECT_EQ(within.priority, 10);
  EXPECT_NE(within.log.find("[info] loop thread: SCHED_FIFO priority 10"), std::string::npos)
      << within.log;
  const Outcome above = run_case(As::kNobody, 20, 30);
  EXPECT_FALSE(above.ok);
  EXPECT_EQ(above.policy, SCHED_OTHER);
  EXPECT_NE(above.log.find("rt_priority 30"), std::string::npos) << above.log;
  EXPECT_NE(above.log.find("EPERM"), std::string::npos) << above.log;
  EXPECT_NE(above.log.find("RLIMIT_RTPRIO is 20"), std::string::npos) << above.log;
}

TEST(RtPriority, TheUnitsUserWithCapSysNiceAloneIsSet) {
  const Outcome o = run_case(As::kNobodyWithSysNice, -1, 80);
  if (o.skipped) GTEST_SKIP() << o.why;
  EXPECT_TRUE(o.ok) << o.log;
  EXPECT_EQ(o.policy, SCHED_FIFO);
  EXPECT_EQ(o.priority, 80);
}

TEST(RtPriority, RootIsSet) {
  const Outcome o = run_case(As::kRoot, -1, 10);
  if (o.skipped) GTEST_SKIP() << o.why;
  if (!o.ok && o.log.find("EPERM") != std::string::npos) {
    GTEST_SKIP() << "SCHED_FIFO is not allowed to root on this machine: " << o.log;
  }
  EXPECT_TRUE(o.ok) << o.log;
  EXPECT_EQ(o.policy, SCHED_FIFO);
  EXPECT_EQ(o.priority, 10);
}

TEST(RtPriority, ZeroIsOffAndLogsNothing) {
  const Outcome o = run_case(As::kNobody, -1, 0);
  if (o.skipped) GTEST_SKIP() << o.why;
  EXPECT_TRUE(o.ok);
  EXPECT_EQ(o.policy, SCHED_OTHER);
  EXPECT_EQ(o.log, "");
}

}  // namespace
