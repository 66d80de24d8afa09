// socketcan:IFACE — a raw CAN socket (kernel Documentation/networking/can.rst): non-blocking with
// poll, CAN_RAW_FILTER, CAN_RAW_ERR_FILTER (every error class: counted, bus-off tracked),
// SO_TIMESTAMPNS receive stamps, SO_RXQ_OVFL drop counts, a sized SO_RCVBUF. ENOBUFS (transmit
// queue full) is retried until the timeout, then counted as a drop.
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

#include "hw/can_backends.h"
#include "hw/posix_io.h"

namespace mpog::hw::internal {

namespace {

class SocketCanBus final : public CanBus {
 public:
  SocketCanBus(const std::string& uri, const std::string& iface, UniqueFd fd)
      : CanBus(uri, iface, fd.get()), fd_(std::move(fd)) {}

 protected:
  CanStatus read_frame(CanFrame* frame, int64_t* stamp_ns, const CanDeadline& deadline) override {
    for (;;) {
      const int got = read_one(frame, stamp_ns);
      if (got != 0) return got > 0 ? CanStatus::kOk : CanStatus::kError;
      const int rc = wait_fd(fd_.get(), POLLIN, deadline);
      if (rc > 0) continue;
      if (rc == 0) {
        // One last try: a frame may have arrived as the wait ended.
        const int last = read_one(frame, stamp_ns);
        if (last != 0) return last > 0 ? CanStatus::kOk : CanStatus::kError;
        return CanStatus::kTimeout;
      }
      count().io_errors.fetch_add(1, std::memory_order_relaxed);
      return CanStatus::kError;
    }
  }

  CanStatus write_frame(const CanFrame& frame, const CanDeadline& deadline) override {
    struct can_frame cf {};
    to_linux(frame, &cf);
    return write_with_retry(fd_.get(), static_cast<ssize_t>(sizeof(cf)), deadline,
                            &count().tx_drops, &count().io_errors,
                            [&] { return ::write(fd_.get(), &cf, sizeof(cf)); });
  }

  CanStatus apply_filters(const std::vector<CanFilter>& filters) override {
    std::vector<can_filter> kernel(filters.size());
    for (std::size_t i = 0; i < filters.size(); ++i) {
      kernel[i].can_id = filters[i].id;
      kernel[i].can_mask = filters[i].mask;
    }
    const socklen_t size = static_cast<socklen_t>(kernel.size() * sizeof(can_filter));
    if (::setsockopt(fd_.get(), SOL_CAN_RAW, CAN_RAW_FILTER,
                     kernel.empty() ? nullptr : kernel.data(), size) != 0) {
      count().io_errors.fetch_add(1, std::memory_order_relaxed);
      return CanStatus::kError;
    }
    return CanStatus::kOk;
  }

 private:
  // 1: a frame; 0: nothing queued; -1: the read failed (counted).
  int read_one(CanFrame* frame, int64_t* stamp_ns) {
    for (;;) {
      struct can_frame cf {};
      iovec iov{&cf, sizeof(cf)};
      alignas(cmsghdr) char control[CMSG_SPACE(sizeof(timespec)) + CMSG_SPACE(sizeof(uint32_t))];
      msghdr msg{};
      msg.msg_iov = &iov;
      msg.msg_iovlen = 1;
      msg.msg_control = control;
      msg.msg_controllen = sizeof(control);
      const ssize_t n = ::recvmsg(fd_.get(), &msg, MSG_DONTWAIT);
      if (n < 0) {
        if (errno == EINTR) continue;
        if (errno == EAGAIN || errno == EWOULDBLOCK) return 0;
        count().io_errors.fetch_add(1, std::memory_order_relaxed);
        return -1;
      }
      if (accept(cf, n, msg, frame, stamp_ns)) return 1;
    }
  }

  // Checks the read, takes the timestamp and the kernel's drop counter.
  bool accept(const struct can_frame& cf, ssize_t n, msghdr& msg, CanFrame* frame,
              int64_t* stamp_ns) {
    int64_t stamp = 0;
    for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
      if (c->cmsg_level != SOL_SOCKET) continue;
      if (c->cmsg_type == SCM_TIMESTAMPNS && c->cmsg_len >= CMSG_LEN(sizeof(timespec))) {
        timespec ts{};
        std::memcpy(&ts, CMSG_DATA(c), sizeof(ts));
        stamp = static_cast<int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
      } else if (c->cmsg_type == SO_RXQ_OVFL && c->cmsg_len >= CMSG_LEN(sizeof(uint32_t))) {
        uint32_t dropped = 0;
        std::memcpy(&dropped, CMSG_DATA(c), sizeof(dropped));
        // The kernel reports the socket's cumulative count; keep the difference.
        if (dropped != last_kernel_drops_) {
          count().rx_drops.fetch_add(static_cast<uint32_t>(dropped - last_kernel_drops_),
                                     std::memory_order_relaxed);
          last_kernel_drops_ = dropped;
        }
      }
    }
    if (n != static_cast<ssize_t>(CAN_MTU) || (msg.msg_flags & MSG_TRUNC) != 0) {
      count().malformed.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    *frame = from_linux(cf);
    *stamp_ns = stamp != 0 ? stamp : realtime_now_ns();
    return true;
  }

  UniqueFd fd_;
  uint32_t last_kernel_drops_ = 0;
};

}  // namespace

std::unique_ptr<CanBus> open_socketcan_bus(const std::string& uri, const std::string& iface,
                                           const CanBusOptions& options) {
  UniqueFd fd(::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW));
  if (!fd.valid()) {
    const int err = errno;
    if (err == EAFNOSUPPORT) {
      throw std::runtime_error(
          "cannot open CAN interface '" + iface + "' (" + uri +
          "): kernel has no CAN support (socket(PF_CAN) failed with EAFNOSUPPORT); on this machine "
          "use the user-space bus udp://GROUP:PORT, or a guest kernel with vcan");
    }
    throw std::runtime_error("cannot open CAN interface '" + iface + "' (" + uri +
                             "): socket(PF_CAN) failed: " + errno_text(err));
  }
  const unsigned index = ::if_nametoindex(iface.c_str());
  if (index == 0) {
    const int err = errno;
    throw std::runtime_error("CAN interface '" + iface + "' not found (" + uri +
                             "): " + errno_text(err) + "; create it with e.g. 'ip link add dev " +
                             iface + " type vcan'");
  }
  // Every error class reaches us (counted, bus state tracked); the base class decides which the
  // caller sees.
  const can_err_mask_t err_mask = CAN_ERR_MASK;
  const int on = 1;
  if (::setsockopt(fd.get(), SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof(err_mask)) != 0 ||
      ::setsockopt(fd.get(), SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof(on)) != 0 ||
      ::setsockopt(fd.get(), SOL_SOCKET, SO_RXQ_OVFL, &on, sizeof(on)) != 0) {
    throw std::runtime_error("cannot configure CAN interface '" + iface + "' (" + uri +
                             "): setsockopt failed: " + errno_text(errno));
  }
  size_receive_buffer(fd.get(), options.receive_buffer_bytes);
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = static_cast<int>(index);
  if (::bind(fd.get(), reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0) {
    const int err = errno;
    const std::string hint = err == ENODEV ? " (is it a CAN interface?)" : "";
    throw std::runtime_error("cannot bind to CAN interface '" + iface + "' (" + uri +
                             "): " + errno_text(err) + hint);
  }
  return std::make_unique<SocketCanBus>(uri, iface, std::move(fd));
}

}  // namespace mpog::hw::internal
