// Small POSIX helpers shared by the CAN bus backends (internal to hw/).
#pragma once

#include <cstdint>
#include <string>

#include "hw/can_bus.h"

namespace mpog::hw::internal {

// Owns a file descriptor; closes it on destruction.
class UniqueFd {
 public:
  UniqueFd() = default;
  explicit UniqueFd(int fd) : fd_(fd) {}
  ~UniqueFd();
  UniqueFd(UniqueFd&& other) noexcept : fd_(other.release()) {}
  UniqueFd& operator=(UniqueFd&& other) noexcept;
  UniqueFd(const UniqueFd&) = delete;
  UniqueFd& operator=(const UniqueFd&) = delete;

  int get() const { return fd_; }
  bool valid() const { return fd_ >= 0; }
  int release() {
    const int fd = fd_;
    fd_ = -1;
    return fd;
  }

 private:
  int fd_ = -1;
};

// Waits for `events` (POLLIN / POLLOUT) on fd until the deadline: 1 ready, 0 timed out, -1 failed
// (errno set). EINTR restarts the wait with the remaining time.
int wait_fd(int fd, short events, const CanDeadline& deadline);

// Sleeps until min(deadline, now + max_ns); false when the deadline had already passed.
bool sleep_until_at_most(const CanDeadline& deadline, int64_t max_ns);

int64_t realtime_now_ns();

// "EAFNOSUPPORT (Address family not supported by protocol)"-style text for an errno value.
std::string errno_text(int err);

// Requests `bytes` of receive buffer (SO_RCVBUFFORCE, then SO_RCVBUF); returns what the kernel
// reports afterwards (it doubles the request for bookkeeping), or -1.
int size_receive_buffer(int fd, int bytes);

}  // namespace mpog::hw::internal
