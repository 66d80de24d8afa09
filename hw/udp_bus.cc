// udp://GROUP:PORT — a user-space CAN bus for machines without kernel CAN: cannelloni v2 datagrams
// (hw/cannelloni.h) on loopback multicast. Each member has a receive socket bound to GROUP:PORT
// (SO_REUSEADDR + SO_REUSEPORT, so every member on the host gets every datagram) and a send socket
// bound to 127.0.0.1 on an ephemeral port (IP_MULTICAST_IF 127.0.0.1, IP_MULTICAST_LOOP on, TTL 0
// by default). A member drops datagrams whose source address:port is its own send socket: every
// member sees the others' frames and not its own. Malformed datagrams are counted and dropped.
//
// udp://LOCAL_IP:LOCAL_PORT/REMOTE_IP:REMOTE_PORT — the same bus as a point-to-point link, as the
// real cannelloni runs (cannelloni -L LOCAL_IP -l LOCAL_PORT -R REMOTE_IP -r REMOTE_PORT): one
// socket bound to the local endpoint that sends every frame to the remote endpoint (sendto, not
// connect: a peer that is not up yet costs nothing but the lost datagram, no ECONNREFUSED later)
// and accepts datagrams from the remote endpoint alone; one from any other source is counted as
// malformed and dropped.
//
// poll_fd() is an epoll instance watching the receive socket and an eventfd that is readable while
// frames of an already-read multi-frame datagram are pending, so poll() never misses them.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/epoll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <vector>

#include "hw/can_backends.h"
#include "hw/cannelloni.h"
#include "hw/posix_io.h"

namespace mpog::hw::internal {

namespace {

constexpr std::size_t kDatagramBuffer = 65536;
constexpr std::size_t kMaxEncodedFrame =
    cannelloni::kHeaderSize + cannelloni::kFrameHeaderSize + kCanMaxDlc;

std::string ipv4_text(uint32_t host_order) {
  in_addr a{};
  a.s_addr = htonl(host_order);
  char buf[INET_ADDRSTRLEN] = {};
  ::inet_ntop(AF_INET, &a, buf, sizeof(buf));
  return buf;
}

class UdpBus final : public CanBus {
 public:
  // Which datagrams are ours to read: every one but those from `source` (multicast: our own send
  // socket), or only those from `source` (a point-to-point link: the remote endpoint).
  enum class Accept : uint8_t { kAllButSource, kOnlySource };

  // tx_fd invalid: send on rx_fd. Frames go to `destination`.
  UdpBus(const std::string& uri, UniqueFd epoll_fd, UniqueFd rx_fd, UniqueFd tx_fd,
         UniqueFd pending_fd, Accept accept, sockaddr_in source, sockaddr_in destination)
      : CanBus(uri, uri, epoll_fd.get()),
        epoll_fd_(std::move(epoll_fd)),
        rx_fd_(std::move(rx_fd)),
        tx_fd_(std::move(tx_fd)),
        pending_fd_(std::move(pending_fd)),
        accept_(accept),
        source_(source),
        destination_(destination),
        buffer_(kDatagramBuffer),
        pending_(cannelloni::kMaxFramesPerDatagram) {}

 protected:
  CanStatus read_frame(CanFrame* frame, int64_t* stamp_ns, const CanDeadline& deadline) override {
    for (;;) {
      if (pop_pending(frame, stamp_ns)) return CanStatus::kOk;
      const int got = read_datagram();
      if (got < 0) return CanStatus::kError;
      if (got > 0) continue;
      const int rc = wait_fd(rx_fd_.get(), POLLIN, deadline);
      if (rc > 0) continue;
      if (rc == 0) {
        const int last = read_datagram();
        if (last < 0) return CanStatus::kError;
        return pop_pending(frame, stamp_ns) ? CanStatus::kOk : CanStatus::kTimeout;
      }
      count().io_errors.fetch_add(1, std::memory_order_relaxed);
      return CanStatus::kError;
    }
  }

  CanStatus write_frame(const CanFrame& frame, const CanDeadline& deadline) override {
    uint8_t packet[kMaxEncodedFrame];
    const std::size_t size = cannelloni::encode(&frame, 1, seq_no_, packet, sizeof(packet));
    if (size == 0) {
      count().tx_invalid.fetch_add(1, std::memory_order_relaxed);
      return CanStatus::kError;
    }
    const int fd = tx_fd_.valid() ? tx_fd_.get() : rx_fd_.get();
    const CanStatus status = write_with_retry(
        fd, static_cast<ssize_t>(size), deadline, &count().tx_drops, &count().io_errors, [&] {
          return ::sendto(fd, packet, size, MSG_DONTWAIT,
                          reinterpret_cast<const sockaddr*>(&destination_), sizeof(destination_));
        });
    if (status == CanStatus::kOk) ++seq_no_;
    return status;
  }

 private:
  bool pop_pending(CanFrame* frame, int64_t* stamp_ns) {
    if (pending_next_ >= pending_count_) return false;
    *frame = pending_[pending_next_++];
    *stamp_ns = pending_stamp_ns_;
    if (pending_next_ == pending_count_) set_pending_signal(false);
    return true;
  }

  void set_pending_signal(bool on) {
    if (on == pending_signalled_) return;
    if (on) {
      const uint64_t one = 1;
      if (::write(pending_fd_.get(), &one, sizeof(one)) < 0) {
        count().io_errors.fetch_add(1, std::memory_order_relaxed);
      }
    } else {
      uint64_t value = 0;
      if (::read(pending_fd_.get(), &value, sizeof(value)) < 0 && errno != EAGAIN) {
        count().io_errors.fetch_add(1, std::memory_order_relaxed);
      }
    }
    pending_signalled_ = on;
  }

  // Reads and parses one datagram into pending_. 1: a datagram was consumed (it may have held no
  // frame for us: own, malformed, empty); 0: nothing queued; -1: the read failed (counted).
  int read_datagram() {
    for (;;) {
      sockaddr_in src{};
      iovec iov{buffer_.data(), buffer_.size()};
      alignas(cmsghdr) char control[CMSG_SPACE(sizeof(timespec)) + CMSG_SPACE(sizeof(uint32_t))];
      msghdr msg{};
      msg.msg_name = &src;
      msg.msg_namelen = sizeof(src);
      msg.msg_iov = &iov;
      msg.msg_iovlen = 1;
      msg.msg_control = control;
      msg.msg_controllen = sizeof(control);
      const ssize_t n = ::recvmsg(rx_fd_.get(), &msg, MSG_DONTWAIT);
      if (n < 0) {
        if (errno == EINTR) continue;
        if (errno == EAGAIN || errno == EWOULDBLOCK) return 0;
        count().io_errors.fetch_add(1, std::memory_order_relaxed);
        return -1;
      }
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
          if (dropped != last_kernel_drops_) {
            count().rx_drops.fetch_add(static_cast<uint32_t>(dropped - last_kernel_drops_),
                                       std::memory_order_relaxed);
            last_kernel_drops_ = dropped;
          }
        }
      }
      const bool from_source = msg.msg_namelen >= sizeof(sockaddr_in) &&
                               src.sin_family == AF_INET && src.sin_port == source_.sin_port &&
                               src.sin_addr.s_addr == source_.sin_addr.s_addr;
      if (accept_ == Accept::kAllButSource && from_source) {
        return 1;  // our own datagram, looped back by the kernel
      }
      if (accept_ == Accept::kOnlySource && !from_source) {
        count().malformed.fetch_add(1, std::memory_order_relaxed);  // not our link's peer
        return 1;
      }
      if ((msg.msg_flags & MSG_TRUNC) != 0) {
        count().malformed.fetch_add(1, std::memory_order_relaxed);
        return 1;
      }
      const cannelloni::ParseResult parsed = cannelloni::parse(
          buffer_.data(), static_cast<std::size_t>(n), pending_.data(), pending_.size());
      if (parsed.status != cannelloni::ParseStatus::kOk) {
        count().malformed.fetch_add(1, std::memory_order_relaxed);
        return 1;
      }
      pending_count_ = parsed.frames;
      pending_next_ = 0;
      pending_stamp_ns_ = stamp != 0 ? stamp : realtime_now_ns();
      set_pending_signal(pending_count_ > 1);
      return 1;
    }
  }

  UniqueFd epoll_fd_;
  UniqueFd rx_fd_;
  UniqueFd tx_fd_;
  UniqueFd pending_fd_;
  Accept accept_;
  sockaddr_in source_{};
  sockaddr_in destination_{};
  std::vector<uint8_t> buffer_;    // one datagram, allocated once
  std::vector<CanFrame> pending_;  // its frames
  std::size_t pending_count_ = 0;
  std::size_t pending_next_ = 0;
  int64_t pending_stamp_ns_ = 0;
  bool pending_signalled_ = false;
  uint32_t last_kernel_drops_ = 0;
  uint8_t seq_no_ = 0;
};

[[noreturn]] void fail(const std::string& uri, const std::string& what, int err) {
  throw std::runtime_error("cannot open the user-space CAN bus " + uri + ": " + what +
                           " failed: " + errno_text(err));
}

sockaddr_in ipv4_endpoint(uint32_t host_order, uint16_t port) {
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(host_order);
  a.sin_port = htons(port);
  return a;
}

// The receive socket's options both forms share: kernel receive stamps, drop counts, the buffer.
void set_receive_options(const std::string& uri, int fd, const CanBusOptions& options);

// An epoll instance watching `rx` and the pending-frames eventfd (see the top of this file).
UniqueFd watch(const std::string& uri, int rx, int pending);

void set_int(const std::string& uri, int fd, int level, int name, int value, const char* what) {
  if (::setsockopt(fd, level, name, &value, sizeof(value)) != 0) fail(uri, what, errno);
}

}  // namespace

std::unique_ptr<CanBus> open_udp_bus(const std::string& uri, uint32_t group_ipv4, uint16_t port,
                                     const CanBusOptions& options) {
  in_addr loopback{};
  loopback.s_addr = htonl(INADDR_LOOPBACK);
  sockaddr_in group{};
  group.sin_family = AF_INET;
  group.sin_addr.s_addr = htonl(group_ipv4);
  group.sin_port = htons(port);

  // Receive socket: bound to the group address (not INADDR_ANY), so other groups on this port stay
  // out; joined on the loopback interface.
  UniqueFd rx(::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0));
  if (!rx.valid()) fail(uri, "socket(AF_INET, SOCK_DGRAM)", errno);
  set_int(uri, rx.get(), SOL_SOCKET, SO_REUSEADDR, 1, "SO_REUSEADDR");
  set_int(uri, rx.get(), SOL_SOCKET, SO_REUSEPORT, 1, "SO_REUSEPORT");
  set_receive_options(uri, rx.get(), options);
  if (::bind(rx.get(), reinterpret_cast<const sockaddr*>(&group), sizeof(group)) != 0) {
    fail(uri, "bind to " + ipv4_text(group_ipv4) + ":" + std::to_string(port), errno);
  }
  ip_mreq membership{};
  membership.imr_multiaddr = group.sin_addr;
  membership.imr_interface = loopback;
  if (::setsockopt(rx.get(), IPPROTO_IP, IP_ADD_MEMBERSHIP, &membership, sizeof(membership)) != 0) {
    fail(uri, "joining multicast group " + ipv4_text(group_ipv4), errno);
  }
  set_int(uri, rx.get(), IPPROTO_IP, IP_MULTICAST_ALL, 0, "IP_MULTICAST_ALL");

  // Send socket: its own ephemeral port on 127.0.0.1 tells our datagrams from the others'.
  UniqueFd tx(::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0));
  if (!tx.valid()) fail(uri, "socket(AF_INET, SOCK_DGRAM)", errno);
  sockaddr_in local{};
  local.sin_family = AF_INET;
  local.sin_addr = loopback;
  local.sin_port = 0;
  if (::bind(tx.get(), reinterpret_cast<const sockaddr*>(&local), sizeof(local)) != 0) {
    fail(uri, "bind to 127.0.0.1 (loopback)", errno);
  }
  socklen_t local_len = sizeof(local);
  if (::getsockname(tx.get(), reinterpret_cast<sockaddr*>(&local), &local_len) != 0) {
    fail(uri, "getsockname", errno);
  }
  if (::setsockopt(tx.get(), IPPROTO_IP, IP_MULTICAST_IF, &loopback, sizeof(loopback)) != 0) {
    fail(uri, "IP_MULTICAST_IF 127.0.0.1", errno);
  }
  set_int(uri, tx.get(), IPPROTO_IP, IP_MULTICAST_LOOP, 1, "IP_MULTICAST_LOOP");
  set_int(uri, tx.get(), IPPROTO_IP, IP_MULTICAST_TTL, options.udp_multicast_ttl,
          "IP_MULTICAST_TTL");
  if (::connect(tx.get(), reinterpret_cast<const sockaddr*>(&group), sizeof(group)) != 0) {
    fail(uri, "connect to " + ipv4_text(group_ipv4) + ":" + std::to_string(port), errno);
  }

  UniqueFd pending(::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC));
  if (!pending.valid()) fail(uri, "eventfd", errno);
  UniqueFd epoll = watch(uri, rx.get(), pending.get());
  return std::make_unique<UdpBus>(uri, std::move(epoll), std::move(rx), std::move(tx),
                                  std::move(pending), UdpBus::Accept::kAllButSource, local, group);
}

std::unique_ptr<CanBus> open_udp_link(const std::string& uri, const CanUri& endpoints,
                                      const CanBusOptions& options) {
  const sockaddr_in local = ipv4_endpoint(endpoints.local_ipv4, endpoints.port);
  const sockaddr_in remote = ipv4_endpoint(endpoints.remote_ipv4, endpoints.remote_port);
  UniqueFd fd(::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0));
  if (!fd.valid()) fail(uri, "socket(AF_INET, SOCK_DGRAM)", errno);
  set_receive_options(uri, fd.get(), options);
  if (::bind(fd.get(), reinterpret_cast<const sockaddr*>(&local), sizeof(local)) != 0) {
    fail(uri,
         "bind to " + ipv4_text(endpoints.local_ipv4) + ":" + std::to_string(endpoints.port) +
             " (the local endpoint; is the address on an interface of this host, the port free?)",
         errno);
  }
  UniqueFd pending(::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC));
  if (!pending.valid()) fail(uri, "eventfd", errno);
  UniqueFd epoll = watch(uri, fd.get(), pending.get());
  return std::make_unique<UdpBus>(uri, std::move(epoll), std::move(fd), UniqueFd(),
                                  std::move(pending), UdpBus::Accept::kOnlySource, remote, remote);
}

namespace {

void set_receive_options(const std::string& uri, int fd, const CanBusOptions& options) {
  set_int(uri, fd, SOL_SOCKET, SO_TIMESTAMPNS, 1, "SO_TIMESTAMPNS");
  set_int(uri, fd, SOL_SOCKET, SO_RXQ_OVFL, 1, "SO_RXQ_OVFL");
  size_receive_buffer(fd, options.receive_buffer_bytes);
}

UniqueFd watch(const std::string& uri, int rx, int pending) {
  UniqueFd epoll(::epoll_create1(EPOLL_CLOEXEC));
  if (!epoll.valid()) fail(uri, "epoll_create1", errno);
  for (const int fd : {rx, pending}) {
    epoll_event ev{};
    ev.events = EPOLLIN;
    ev.data.fd = fd;
    if (::epoll_ctl(epoll.get(), EPOLL_CTL_ADD, fd, &ev) != 0) fail(uri, "epoll_ctl", errno);
  }
  return epoll;
}

}  // namespace

}  // namespace mpog::hw::internal
