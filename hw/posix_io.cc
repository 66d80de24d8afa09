#include "hw/posix_io.h"

#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <ctime>

namespace mpog::hw::internal {

UniqueFd::~UniqueFd() {
  if (fd_ >= 0) ::close(fd_);
}

UniqueFd& UniqueFd::operator=(UniqueFd&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = other.release();
  }
  return *this;
}

namespace {
timespec to_timespec(std::chrono::nanoseconds ns) {
  if (ns.count() < 0) ns = std::chrono::nanoseconds::zero();
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(ns.count() / 1000000000);
  ts.tv_nsec = static_cast<long>(ns.count() % 1000000000);
  return ts;
}
}  // namespace

int wait_fd(int fd, short events, const CanDeadline& deadline) {
  for (;;) {
    pollfd pfd{};
    pfd.fd = fd;
    pfd.events = events;
    int rc = 0;
    if (deadline.forever) {
      rc = ::ppoll(&pfd, 1, nullptr, nullptr);
    } else {
      const auto remaining = deadline.at - std::chrono::steady_clock::now();
      const timespec ts = to_timespec(remaining);
      rc = ::ppoll(&pfd, 1, &ts, nullptr);
    }
    if (rc > 0) return 1;
    if (rc == 0) return 0;
    if (errno != EINTR) return -1;
  }
}

bool sleep_until_at_most(const CanDeadline& deadline, int64_t max_ns) {
  std::chrono::nanoseconds wait{max_ns};
  if (!deadline.forever) {
    const auto remaining = deadline.at - std::chrono::steady_clock::now();
    if (remaining <= std::chrono::nanoseconds::zero()) return false;
    if (remaining < wait) wait = remaining;
  }
  timespec ts = to_timespec(wait);
  while (::nanosleep(&ts, &ts) != 0 && errno == EINTR) {
  }
  return true;
}

int64_t realtime_now_ns() {
  timespec ts{};
  ::clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

std::string errno_text(int err) {
  const char* name = nullptr;
  switch (err) {
    case EAFNOSUPPORT:
      name = "EAFNOSUPPORT";
      break;
    case ENODEV:
      name = "ENODEV";
      break;
    case ENXIO:
      name = "ENXIO";
      break;
    case EPERM:
      name = "EPERM";
      break;
    case EACCES:
      name = "EACCES";
      break;
    case EADDRINUSE:
      name = "EADDRINUSE";
      break;
    case ENETDOWN:
      name = "ENETDOWN";
      break;
    case ENOBUFS:
      name = "ENOBUFS";
      break;
    case EINVAL:
      name = "EINVAL";
      break;
    default:
      break;
  }
  std::string text = name != nullptr ? std::string(name) : "errno " + std::to_string(err);
  text += " (";
  text += std::strerror(err);
  text += ")";
  return text;
}

int size_receive_buffer(int fd, int bytes) {
  if (bytes > 0) {
    // SO_RCVBUFFORCE needs CAP_NET_ADMIN; without it, SO_RCVBUF is capped by rmem_max.
    if (::setsockopt(fd, SOL_SOCKET, SO_RCVBUFFORCE, &bytes, sizeof(bytes)) != 0) {
      ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &bytes, sizeof(bytes));
    }
  }
  int actual = 0;
  socklen_t len = sizeof(actual);
  if (::getsockopt(fd, SOL_SOCKET, SO_RCVBUF, &actual, &len) != 0) return -1;
  return actual;
}

}  // namespace mpog::hw::internal
