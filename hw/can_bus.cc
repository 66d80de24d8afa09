#include "hw/can_bus.h"

#include <arpa/inet.h>

#include <cctype>
#include <stdexcept>

#include "common/check.h"
#include "hw/can_backends.h"

namespace mpog::hw {

const char* to_string(CanStatus status) {
  switch (status) {
    case CanStatus::kOk:
      return "ok";
    case CanStatus::kTimeout:
      return "timeout";
    case CanStatus::kError:
      return "error";
  }
  return "unknown";
}

CanDeadline CanDeadline::after(std::chrono::nanoseconds timeout) {
  CanDeadline d;
  if (timeout == CanBus::kForever) {
    d.forever = true;
    return d;
  }
  const auto now = std::chrono::steady_clock::now();
  if (timeout < std::chrono::nanoseconds::zero()) timeout = std::chrono::nanoseconds::zero();
  // Saturate instead of overflowing the time_point for very long finite timeouts.
  const auto headroom = std::chrono::steady_clock::time_point::max() - now;
  d.at = timeout >= headroom ? std::chrono::steady_clock::time_point::max() : now + timeout;
  return d;
}

CanBus::CanBus(std::string uri, std::string name, int poll_fd)
    : uri_(std::move(uri)), name_(std::move(name)), poll_fd_(poll_fd) {}

CanBus::~CanBus() = default;

CanStatus CanBus::apply_filters(const std::vector<CanFilter>& /*filters*/) {
  return CanStatus::kOk;
}

CanStatus CanBus::send(const CanFrame& frame, Timeout timeout) {
  if (!is_valid(frame)) {
    counters_.tx_invalid.fetch_add(1, std::memory_order_relaxed);
    return CanStatus::kError;
  }
  const CanStatus status = write_frame(frame, CanDeadline::after(timeout));
  if (status == CanStatus::kOk) counters_.tx_frames.fetch_add(1, std::memory_order_relaxed);
  return status;
}

CanStatus CanBus::receive(CanFrame* frame, Timeout timeout, int64_t* stamp_ns) {
  const CanDeadline deadline = CanDeadline::after(timeout);
  for (;;) {
    CanFrame f;
    int64_t stamp = 0;
    const CanStatus status = read_frame(&f, &stamp, deadline);
    if (status != CanStatus::kOk) return status;
    if (f.error()) {
      counters_.error_frames.fetch_add(1, std::memory_order_relaxed);
      bool bus_off = false;
      {
        std::lock_guard<std::mutex> lock(state_mutex_);
        bus_off = apply_error_frame(f, &state_);
      }
      if (bus_off) counters_.bus_off_events.fetch_add(1, std::memory_order_relaxed);
      if ((f.id & error_classes_ & kCanErrMask) == 0) continue;
    } else if (!filters_match(filters_, f.id)) {
      continue;
    }
    *frame = f;
    if (stamp_ns != nullptr) *stamp_ns = stamp;
    counters_.rx_frames.fetch_add(1, std::memory_order_relaxed);
    return CanStatus::kOk;
  }
}

CanStatus CanBus::set_filters(const std::vector<CanFilter>& filters) {
  constexpr std::size_t kMaxFilters = 512;  // CAN_RAW_FILTER_MAX
  MPOG_THROW_UNLESS(filters.size() <= kMaxFilters,
                    uri_ << ": at most " << kMaxFilters << " CAN filters, got " << filters.size());
  const CanStatus status = apply_filters(filters);
  if (status == CanStatus::kOk) filters_ = filters;
  return status;
}

void CanBus::set_error_filter(uint32_t error_classes) {
  error_classes_ = error_classes;
}

CanBusStats CanBus::stats() const {
  CanBusStats s;
  s.rx_frames = counters_.rx_frames.load(std::memory_order_relaxed);
  s.tx_frames = counters_.tx_frames.load(std::memory_order_relaxed);
  s.rx_drops = counters_.rx_drops.load(std::memory_order_relaxed);
  s.tx_drops = counters_.tx_drops.load(std::memory_order_relaxed);
  s.error_frames = counters_.error_frames.load(std::memory_order_relaxed);
  s.bus_off_events = counters_.bus_off_events.load(std::memory_order_relaxed);
  s.malformed = counters_.malformed.load(std::memory_order_relaxed);
  s.tx_invalid = counters_.tx_invalid.load(std::memory_order_relaxed);
  s.io_errors = counters_.io_errors.load(std::memory_order_relaxed);
  return s;
}

BusErrorState CanBus::bus_state() const {
  std::lock_guard<std::mutex> lock(state_mutex_);
  return state_;
}

namespace {

constexpr const char* kExpected =
    "expected socketcan:IFACE, udp://GROUP:PORT (e.g. udp://239.0.0.1:20000), "
    "udp://LOCAL_IP:LOCAL_PORT/REMOTE_IP:REMOTE_PORT or mem:NAME";

bool starts_with(const std::string& s, const char* prefix) {
  return s.rfind(prefix, 0) == 0;
}

[[noreturn]] void bad_uri(const std::string& uri, const std::string& why) {
  throw std::invalid_argument("bad CAN bus URI '" + uri + "': " + why);
}

struct Endpoint {
  std::string address;
  uint32_t ipv4 = 0;  // host byte order
  uint16_t port = 0;
};

// "A.B.C.D:PORT" of a udp:// URI; `form` names the part in the messages (e.g. "GROUP:PORT").
Endpoint parse_endpoint(const std::string& uri, const std::string& text, const char* form) {
  Endpoint e;
  const std::size_t colon = text.rfind(':');
  if (colon == std::string::npos) {
    bad_uri(uri, "'" + text + "': missing ':PORT' (" + form + ")");
  }
  e.address = text.substr(0, colon);
  const std::string port = text.substr(colon + 1);
  in_addr addr{};
  if (e.address.empty() || ::inet_pton(AF_INET, e.address.c_str(), &addr) != 1) {
    bad_uri(uri, "'" + e.address + "' is not an IPv4 address (" + form + ")");
  }
  e.ipv4 = ntohl(addr.s_addr);
  if (port.empty() || port.size() > 5) bad_uri(uri, "port '" + port + "' is not 1..65535");
  unsigned long value = 0;
  for (const char c : port) {
    if (!std::isdigit(static_cast<unsigned char>(c))) {
      bad_uri(uri, "port '" + port + "' is not 1..65535");
    }
    value = value * 10 + static_cast<unsigned long>(c - '0');
  }
  if (value < 1 || value > 65535) bad_uri(uri, "port '" + port + "' is not 1..65535");
  e.port = static_cast<uint16_t>(value);
  return e;
}

}  // namespace

CanUri parse_can_uri(const std::string& uri) {
  CanUri parsed;
  if (starts_with(uri, "socketcan:")) {
    parsed.scheme = CanUri::Scheme::kSocketCan;
    parsed.name = uri.substr(std::string("socketcan:").size());
    constexpr std::size_t kMaxIfaceName = 15;  // IFNAMSIZ - 1
    if (parsed.name.empty()) bad_uri(uri, "missing interface name (socketcan:IFACE)");
    if (parsed.name.size() > kMaxIfaceName) {
      bad_uri(uri, "interface name '" + parsed.name + "' is longer than 15 characters");
    }
    for (const char c : parsed.name) {
      if (c == '/' || c == ':' || std::isspace(static_cast<unsigned char>(c)) ||
          !std::isprint(static_cast<unsigned char>(c))) {
        bad_uri(uri, "interface name '" + parsed.name + "' has an invalid character (" +
                         std::string(kExpected) + ")");
      }
    }
    if (parsed.name == "." || parsed.name == "..") {
      bad_uri(uri, "invalid interface name '" + parsed.name + "'");
    }
    return parsed;
  }
  if (starts_with(uri, "udp://")) {
    parsed.scheme = CanUri::Scheme::kUdp;
    parsed.name = uri.substr(std::string("udp://").size());
    const std::size_t slash = parsed.name.find('/');
    if (slash == std::string::npos) {
      const Endpoint group = parse_endpoint(uri, parsed.name, "GROUP:PORT");
      if ((group.ipv4 >> 28) != 0xE) {
        bad_uri(uri,
                "'" + group.address +
                    "' is not a multicast group (224.0.0.0 to 239.255.255.255; a point-to-point "
                    "link is udp://LOCAL_IP:LOCAL_PORT/REMOTE_IP:REMOTE_PORT)");
      }
      parsed.group_ipv4 = group.ipv4;
      parsed.port = group.port;
      return parsed;
    }
    parsed.unicast = true;
    const Endpoint local = parse_endpoint(uri, parsed.name.substr(0, slash), "LOCAL_IP:LOCAL_PORT");
    const Endpoint remote =
        parse_endpoint(uri, parsed.name.substr(slash + 1), "REMOTE_IP:REMOTE_PORT");
    if ((local.ipv4 >> 28) >= 0xE) {
      bad_uri(uri, "local address '" + local.address + "' is not a unicast address");
    }
    if (remote.ipv4 == 0 || (remote.ipv4 >> 28) >= 0xE) {
      bad_uri(uri, "remote address '" + remote.address + "' is not a unicast address");
    }
    if (remote.ipv4 == local.ipv4 && remote.port == local.port) {
      bad_uri(uri, "the remote endpoint is the local one");
    }
    parsed.local_ipv4 = local.ipv4;
    parsed.port = local.port;
    parsed.remote_ipv4 = remote.ipv4;
    parsed.remote_port = remote.port;
    return parsed;
  }
  if (starts_with(uri, "mem:")) {
    parsed.scheme = CanUri::Scheme::kMem;
    parsed.name = uri.substr(std::string("mem:").size());
    if (parsed.name.empty()) bad_uri(uri, "missing bus name (mem:NAME)");
    return parsed;
  }
  throw std::invalid_argument("unknown CAN bus URI scheme in '" + uri + "': " + kExpected);
}

std::unique_ptr<CanBus> open_can_bus(const std::string& uri, const CanBusOptions& options) {
  MPOG_THROW_UNLESS(options.mem_queue_frames > 0,
                    "CanBusOptions.mem_queue_frames must be > 0, got " << options.mem_queue_frames);
  MPOG_THROW_UNLESS(
      options.udp_multicast_ttl >= 0 && options.udp_multicast_ttl <= 255,
      "CanBusOptions.udp_multicast_ttl must be 0..255, got " << options.udp_multicast_ttl);
  const CanUri parsed = parse_can_uri(uri);
  switch (parsed.scheme) {
    case CanUri::Scheme::kSocketCan:
      return internal::open_socketcan_bus(uri, parsed.name, options);
    case CanUri::Scheme::kUdp:
      if (parsed.unicast) return internal::open_udp_link(uri, parsed, options);
      return internal::open_udp_bus(uri, parsed.group_ipv4, parsed.port, options);
    case CanUri::Scheme::kMem:
      return internal::open_mem_bus(uri, parsed.name, options);
  }
  throw std::invalid_argument("unknown CAN bus URI scheme in '" + uri + "'");
}

}  // namespace mpog::hw
