// One CAN bus interface with backends chosen by URI:
//
//   socketcan:IFACE     kernel SocketCAN (a vehicle's can0, or vcan0)
//   udp://GROUP:PORT    a user-space bus: cannelloni v2 datagrams on loopback multicast, e.g.
//                       udp://239.0.0.1:20000 (for machines without kernel CAN)
//   udp://LOCAL_IP:LOCAL_PORT/REMOTE_IP:REMOTE_PORT
//                       a point-to-point link in the same format, as the real cannelloni runs it
//                       (its -L/-l and -R/-r): bound to the local endpoint, sending to the remote
//                       one and accepting datagrams from it alone, e.g. a car's tracker in its own
//                       network namespace and the plant's VESC side in another
//   mem:NAME            in-process, for unit tests
//
// Every member of a bus sees the frames the other members send, never its own (as a SocketCAN
// socket with the default CAN_RAW_RECV_OWN_MSGS = 0). open_can_bus() throws; send() and receive()
// never throw: they return a CanStatus and count what went wrong in stats().
//
// Threads: one thread may send while another receives on the same CanBus; stats(), bus_state() and
// poll_fd() may be called from any thread. Set filters before receiving.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "hw/can_frame.h"

namespace mpog::hw {

enum class CanStatus : uint8_t {
  kOk,
  kTimeout,  // nothing received / the transmit queue stayed full until the timeout
  kError,    // the frame is invalid, or the system call failed (see stats())
};
const char* to_string(CanStatus status);

struct CanBusStats {
  uint64_t rx_frames = 0;       // frames returned by receive()
  uint64_t tx_frames = 0;       // frames handed to the bus by send()
  uint64_t rx_drops = 0;        // lost before receive() saw them (socket buffer / queue overflow)
  uint64_t tx_drops = 0;        // not sent: transmit queue full (ENOBUFS) until the timeout
  uint64_t error_frames = 0;    // error frames seen, delivered to the caller or not
  uint64_t bus_off_events = 0;  // error frames reporting bus-off
  uint64_t malformed = 0;       // datagrams / reads that were not a valid frame, dropped
  uint64_t tx_invalid = 0;      // frames send() refused (dlc > 8, id out of range)
  uint64_t io_errors = 0;       // other failed system calls
};

// Backend-independent options; the URI chooses the backend.
struct CanBusOptions {
  // Requested receive buffer (SO_RCVBUFFORCE, else SO_RCVBUF capped by net.core.rmem_max): the
  // ~200 KB default loses most of a 1000-frame burst.
  int receive_buffer_bytes = 4 << 20;
  // mem: frames queued per member before the oldest are dropped (counted in rx_drops).
  std::size_t mem_queue_frames = 4096;
  // udp: multicast TTL. 0 keeps datagrams on this host (loopback delivery still happens).
  int udp_multicast_ttl = 0;
};

// When a wait ends: never (`forever`), or at `at` on the steady clock.
struct CanDeadline {
  bool forever = false;
  std::chrono::steady_clock::time_point at{};
  // kForever (nanoseconds::max()) waits forever; a negative timeout is kNoWait.
  static CanDeadline after(std::chrono::nanoseconds timeout);
};

class CanBus {
 public:
  using Timeout = std::chrono::nanoseconds;
  static constexpr Timeout kNoWait = Timeout::zero();
  static constexpr Timeout kForever = Timeout::max();

  virtual ~CanBus();
  CanBus(const CanBus&) = delete;
  CanBus& operator=(const CanBus&) = delete;

  // Sends one frame, waiting at most `timeout` for room in the transmit queue (kNoWait: one try).
  CanStatus send(const CanFrame& frame, Timeout timeout);

  // Waits at most `timeout` (kNoWait: only what is already there) for a frame that passes the
  // filters. `stamp_ns`, if given, receives the kernel receive time (CLOCK_REALTIME ns, as
  // SO_TIMESTAMPNS and candump -ta) or, for mem, the time it was queued.
  CanStatus receive(CanFrame* frame, Timeout timeout, int64_t* stamp_ns = nullptr);

  // Kernel CAN_RAW_FILTER semantics (see filters_match); at most 512 filters (std::invalid_argument
  // beyond). The default passes every data frame; an empty list passes none.
  CanStatus set_filters(const std::vector<CanFilter>& filters);
  // Error classes (kCanErr* bits) whose error frames receive() returns. Every error frame is
  // counted and updates bus_state() whatever this mask; the default 0 returns none.
  void set_error_filter(uint32_t error_classes);

  // Readable when receive() may have a frame (it may still time out: a frame can be filtered out).
  int poll_fd() const { return poll_fd_; }

  CanBusStats stats() const;
  BusErrorState bus_state() const;
  const std::string& uri() const { return uri_; }
  // Short name for logs (the interface name for socketcan, else the URI).
  const std::string& name() const { return name_; }

 protected:
  using Deadline = CanDeadline;

  CanBus(std::string uri, std::string name, int poll_fd);

  // Backend hooks. read_frame returns any frame (data or error) addressed to this member, waiting
  // until the deadline (and trying at least once even when it has passed); write_frame sends one
  // valid frame. Both count their own drops and I/O errors through count().
  virtual CanStatus read_frame(CanFrame* frame, int64_t* stamp_ns, const Deadline& deadline) = 0;
  virtual CanStatus write_frame(const CanFrame& frame, const Deadline& deadline) = 0;
  // Installs the filters in the kernel where there is one (the base class filters again anyway).
  virtual CanStatus apply_filters(const std::vector<CanFilter>& filters);

  struct Counters {
    std::atomic<uint64_t> rx_frames{0}, tx_frames{0}, rx_drops{0}, tx_drops{0}, error_frames{0},
        bus_off_events{0}, malformed{0}, tx_invalid{0}, io_errors{0};
  };
  Counters& count() { return counters_; }
  const Counters& count() const { return counters_; }

 private:
  std::string uri_;
  std::string name_;
  int poll_fd_ = -1;
  Counters counters_;
  std::vector<CanFilter> filters_ = accept_all_filters();
  uint32_t error_classes_ = 0;
  mutable std::mutex state_mutex_;
  BusErrorState state_;
};

// Opens a bus by URI (see the top of this file). Throws std::invalid_argument naming the URI for an
// unknown scheme or bad syntax, std::runtime_error naming the interface when it cannot be opened
// (missing interface; "kernel has no CAN support" where socket(PF_CAN) fails with EAFNOSUPPORT).
std::unique_ptr<CanBus> open_can_bus(const std::string& uri, const CanBusOptions& options = {});

// The parsed form of a bus URI (exposed for tests and tools).
struct CanUri {
  enum class Scheme : uint8_t { kSocketCan, kUdp, kMem };
  Scheme scheme = Scheme::kMem;
  std::string name;          // socketcan: interface; mem: bus name; udp: what follows "udp://"
  bool unicast = false;      // udp: LOCAL/REMOTE (point to point) rather than a multicast group
  uint32_t group_ipv4 = 0;   // udp multicast: the group, host byte order
  uint16_t port = 0;         // udp: the group's port (multicast) or the local port (unicast)
  uint32_t local_ipv4 = 0;   // udp unicast: the address to bind (0.0.0.0: every local address)
  uint32_t remote_ipv4 = 0;  // udp unicast: the peer's address, host byte order
  uint16_t remote_port = 0;  // udp unicast: the peer's port
};
CanUri parse_can_uri(const std::string& uri);  // throws std::invalid_argument naming the URI

}  // namespace mpog::hw
