// Small POSIX helpers shared by the CAN bus backends (internal to hw/).
#pragma once

#include <poll.h>
#include <sys/types.h>

#include <atomic>
#include <cerrno>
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

// Back-off between retries while a transmit queue is full (ENOBUFS).
inline constexpr int64_t kEnobufsRetryNs = 200000;

// Sends one frame or datagram of `size` bytes through `write_once` (one non-blocking write/send
// returning its ssize_t result, errno set on -1), as both network backends do: EINTR retries;
// ENOBUFS (the queue is full; poll may still say POLLOUT) backs off and retries until the
// deadline; EAGAIN waits for POLLOUT. kOk when exactly `size` bytes went out, kTimeout at the
// deadline (counted in tx_drops), kError otherwise (counted in io_errors, a short write included).
template <class WriteOnce>
CanStatus write_with_retry(int fd, ssize_t size, const CanDeadline& deadline,
                           std::atomic<uint64_t>* tx_drops, std::atomic<uint64_t>* io_errors,
                           WriteOnce&& write_once) {
  for (;;) {
    const ssize_t n = write_once();
    if (n == size) return CanStatus::kOk;
    if (n >= 0) {
      io_errors->fetch_add(1, std::memory_order_relaxed);
      return CanStatus::kError;
    }
    if (errno == EINTR) continue;
    if (errno == ENOBUFS) {
      if (sleep_until_at_most(deadline, kEnobufsRetryNs)) continue;
      tx_drops->fetch_add(1, std::memory_order_relaxed);
      return CanStatus::kTimeout;
    }
    if (errno == EAGAIN || errno == EWOULDBLOCK) {
      const int rc = wait_fd(fd, POLLOUT, deadline);
      if (rc > 0) continue;
      if (rc == 0) {
        tx_drops->fetch_add(1, std::memory_order_relaxed);
        return CanStatus::kTimeout;
      }
    }
    io_errors->fetch_add(1, std::memory_order_relaxed);
    return CanStatus::kError;
  }
}

// "EAFNOSUPPORT (Address family not supported by protocol)"-style text for an errno value.
std::string errno_text(int err);

// Requests `bytes` of receive buffer (SO_RCVBUFFORCE, then SO_RCVBUF); returns what the kernel
// reports afterwards (it doubles the request for bookkeeping), or -1.
int size_receive_buffer(int fd, int bytes);

}  // namespace mpog::hw::internal
