#include "runtime/runtime.h"

#include <pthread.h>
#include <sched.h>
#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>

#include "runtime/config.h"
#include "runtime/log_format.h"

namespace mpog::runtime {

int64_t monotonic_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

int64_t stamp_clock_offset_ns() {
  static const int64_t offset = [] {
    const char* v = std::getenv("MPOG_CLOCK_OFFSET_NS");
    if (v == nullptr || *v == '\0') return int64_t{0};
    char* end = nullptr;
    errno = 0;
    const long long x = std::strtoll(v, &end, 10);
    if (errno != 0 || end == v || *end != '\0') {
      throw ConfigError(std::string("MPOG_CLOCK_OFFSET_NS = '") + v + "': not an integer");
    }
    return static_cast<int64_t>(x);
  }();
  return offset;
}

int64_t stamp_ns() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec + stamp_clock_offset_ns();
}

void setup_logging(const std::string& name, const std::string& level) {
  const spdlog::level::level_enum l = spdlog::level::from_str(level);
  // from_str maps anything unknown to "off": only accept "off" when it was asked for.
  if (l == spdlog::level::off && level != "off") {
    throw ConfigError("config key 'log.level' = '" + level +
                      "': not one of trace, debug, info, warn, error, critical, off");
  }
  spdlog::drop(name);  // a second call (tests) replaces the logger
  auto logger = spdlog::stderr_logger_mt(name);
  // Under systemd (stderr is the journal's stream): syslog priority prefixes, no timestamp.
  logger->set_formatter(make_log_formatter(journal_stream_is(STDERR_FILENO)));
  logger->set_level(l);
  logger->flush_on(spdlog::level::warn);
  spdlog::set_default_logger(logger);
}

namespace {
std::atomic<bool> g_shutdown{false};
extern "C" void on_signal(int) {
  g_shutdown.store(true);
}
}  // namespace

void install_shutdown_handlers() {
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;  // no SA_RESTART: blocking waits return EINTR and the loop checks the flag
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

bool shutdown_requested() {
  return g_shutdown.load();
}

void request_shutdown() {
  g_shutdown.store(true);
}

SystemdNotifier::SystemdNotifier() {
  const char* socket_path = std::getenv("NOTIFY_SOCKET");
  if (socket_path == nullptr || socket_path[0] == '\0') return;
  path_ = socket_path;
  if (path_.size() >= sizeof(sockaddr_un::sun_path)) return;
  fd_ = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  const char* usec = std::getenv("WATCHDOG_USEC");
  const char* pid = std::getenv("WATCHDOG_PID");
  const bool ours = pid == nullptr || std::atoll(pid) == static_cast<long long>(getpid());
  if (usec != nullptr && ours) watchdog_ns_ = std::atoll(usec) * 1000LL;
}

SystemdNotifier::~SystemdNotifier() {
  if (fd_ >= 0) close(fd_);
}

bool SystemdNotifier::send(const std::string& state) {
  return send(state.data(), state.size());
}

bool SystemdNotifier::send(const char* state, std::size_t size) {
  if (fd_ < 0) return false;
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::memcpy(addr.sun_path, path_.data(), path_.size());
  if (addr.sun_path[0] == '@') addr.sun_path[0] = '\0';  // abstract namespace
  const socklen_t len = static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + path_.size());
  const ssize_t n =
      sendto(fd_, state, size, MSG_NOSIGNAL, reinterpret_cast<const sockaddr*>(&addr), len);
  return n == static_cast<ssize_t>(size);
}

std::size_t format_loop_status(const LoopReport& r, char* buf, std::size_t size) {
  if (size == 0) return 0;
  const double target_hz = r.period_s > 0 ? 1.0 / r.period_s : 0.0;
  const int n = std::snprintf(
      buf, size,
      "STATUS=loop %.1f Hz (target %.1f Hz), deadline misses %llu of %llu ticks, compute p99 "
      "%.3f ms",
      r.rate_hz, target_hz, static_cast<unsigned long long>(r.deadline_misses),
      static_cast<unsigned long long>(r.ticks), r.compute_p99_s * 1e3);
  if (n < 0) return 0;
  return std::min(static_cast<std::size_t>(n), size - 1);
}

bool SystemdNotifier::loop_status(const LoopReport& report) {
  if (fd_ < 0) return false;
  char buf[kLoopStatusSize];
  const std::size_t n = format_loop_status(report, buf, sizeof(buf));
  return send(buf, n);
}

void SystemdNotifier::watchdog(int64_t now_ns) {
  if (fd_ < 0 || watchdog_ns_ <= 0) return;
  if (last_watchdog_ns_ != 0 && now_ns - last_watchdog_ns_ < watchdog_ns_ / 2) return;
  last_watchdog_ns_ = now_ns;
  static const std::string kWatchdog = "WATCHDOG=1";
  send(kWatchdog);
}

namespace {
std::string limit_text(int resource) {
  rlimit rl{};
  if (getrlimit(resource, &rl) != 0) return "unknown";
  if (rl.rlim_cur == RLIM_INFINITY) return "unlimited";
  return std::to_string(static_cast<unsigned long long>(rl.rlim_cur));
}
}  // namespace

bool set_thread_realtime(int priority) {
  if (priority == 0) return true;
  sched_param param{};
  param.sched_priority = priority;
  const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &param);
  if (rc == 0) {
    spdlog::info("loop thread: SCHED_FIFO priority {}", priority);
    return true;
  }
  // The errno's name as well as its text (EPERM: Operation not permitted), as the docs name it.
  const char* name = strerrorname_np(rc);
  spdlog::warn(
      "rt_priority {}: SCHED_FIFO not set for the loop thread ({}: {}; RLIMIT_RTPRIO is {}: "
      "LimitRTPRIO= in the unit, or CAP_SYS_NICE); running at normal priority",
      priority, name != nullptr ? name : "errno " + std::to_string(rc), std::strerror(rc),
      limit_text(RLIMIT_RTPRIO));
  return false;
}

bool lock_memory() {
  if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
    spdlog::info("memory locked (mlockall)");
    return true;
  }
  const int err = errno;
  spdlog::warn(
      "mlockall: {} (RLIMIT_MEMLOCK is {} bytes: LimitMEMLOCK= in the unit); memory not "
      "locked",
      std::strerror(err), limit_text(RLIMIT_MEMLOCK));
  return false;
}

bool RateLimiter::allow(int64_t now_ns, uint64_t* suppressed) {
  if (any_ && now_ns - last_ns_ < interval_ns_) {
    ++suppressed_;
    return false;
  }
  any_ = true;
  last_ns_ = now_ns;
  if (suppressed != nullptr) *suppressed = suppressed_;
  suppressed_ = 0;
  return true;
}

}  // namespace mpog::runtime
