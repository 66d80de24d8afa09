// mpog-vesc-drive: commands one VESC through the real motor-controller client (hw/vesc_client.h)
// over any CAN bus URI, and reports what the STATUS feedback said. For tests and measurements
// against mpog-plant (or a real VESC).
//
//   mpog-vesc-drive URI --id N [--speed V] [--steer RAD] [--duration-s D] [--rate-hz R]
//                   [--watch-s W]
//   mpog-vesc-drive URI --id N --rtt COUNT [--rtt-gap-ms G]
//
// Drive: sends SET_RPM (from --speed) and the servo position (from --steer) at --rate-hz for
// --duration-s, then stays silent for --watch-s while still reading STATUS (the timeout should stop
// the car), and prints one summary line per phase. Round trip (--rtt): COUNT times, sends one
// SET_RPM and waits (at most 100 ms) for the next STATUS from that controller; prints p50, p90,
// p99 and max in microseconds. Against mpog-plant run it with --status-on-command and
// --status-rate-hz 0 so that the STATUS that arrives is the answer to that command.
#include <poll.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "common/clock.h"
#include "hw/can_bus.h"
#include "hw/vesc_client.h"

namespace {

constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;
constexpr int kExitUsage = 2;

constexpr const char* kUsage =
    "usage: mpog-vesc-drive URI --id N [--speed V] [--steer RAD] [--duration-s D] [--rate-hz R]\n"
    "                       [--watch-s W]\n"
    "       mpog-vesc-drive URI --id N --rtt COUNT [--rtt-gap-ms G]\n"
    "URI: socketcan:IFACE | udp://GROUP:PORT | udp://LOCAL_IP:PORT/REMOTE_IP:PORT | mem:NAME.\n"
    "Drive: SET_RPM and servo at R Hz\n"
    "(default 50) for D s (default 2), then W s (default 0) of silence while reading STATUS.\n"
    "--rtt: COUNT SET_RPM -> next STATUS round trips, G ms apart (default 1); p50/p90/p99/max.\n";

struct UsageError : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

class SteadyClock final : public mpog::Clock {
 public:
  int64_t now_ns() const override {
    return std::chrono::duration_cast<std::chrono::nanoseconds>(
               std::chrono::steady_clock::now().time_since_epoch())
        .count();
  }
};

double number(const std::string& flag, const char* text) {
  if (text == nullptr) throw UsageError(flag + " needs a value");
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(text, &end);
  if (end == text || *end != '\0' || errno != 0 || !std::isfinite(v)) {
    throw UsageError(flag + ": not a finite number: '" + std::string(text) + "'");
  }
  return v;
}

struct Phase {
  uint64_t status = 0;
  double last_speed_mps = 0.0;
  double max_speed_mps = -INFINITY;
  double min_speed_mps = INFINITY;
};

// Reads STATUS until `until`, waiting on the bus fd.
void read_until(mpog::hw::VescClient* client, mpog::hw::CanBus* bus,
                std::chrono::steady_clock::time_point until, Phase* phase) {
  while (true) {
    const auto now = std::chrono::steady_clock::now();
    if (now >= until) return;
    pollfd p{bus->poll_fd(), POLLIN, 0};
    const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(until - now).count();
    ::poll(&p, 1, static_cast<int>(std::max<int64_t>(1, ms)));
    const uint64_t before = client->counters().status_frames;
    client->poll();
    if (client->counters().status_frames != before && client->feedback().has_status) {
      const double v = client->feedback().speed_mps;
      phase->last_speed_mps = v;
      phase->max_speed_mps = std::max(phase->max_speed_mps, v);
      phase->min_speed_mps = std::min(phase->min_speed_mps, v);
    }
    phase->status = client->counters().status_frames;
  }
}

int drive(mpog::hw::CanBus* bus, mpog::hw::VescClient* client, double speed, double steer,
          double duration_s, double rate_hz, double watch_s) {
  Phase commanding;
  const auto period = std::chrono::nanoseconds(std::llround(1e9 / rate_hz));
  const auto start = std::chrono::steady_clock::now();
  const auto end = start + std::chrono::nanoseconds(std::llround(duration_s * 1e9));
  auto next = start;
  uint64_t failures = 0;
  while (next < end) {
    if (client->set_speed(speed) != mpog::hw::CommandStatus::kSent) ++failures;
    if (client->set_steering_angle(steer) != mpog::hw::CommandStatus::kSent) ++failures;
    next += period;
    read_until(client, bus, std::min(next, end), &commanding);
  }
  std::printf(
      "drive: commands %llu, send failures %llu, status %llu, last_speed_mps %.3f, "
      "max_speed_mps %.3f\n",
      static_cast<unsigned long long>(client->counters().commands_sent),
      static_cast<unsigned long long>(failures), static_cast<unsigned long long>(commanding.status),
      commanding.last_speed_mps, commanding.max_speed_mps);
  if (watch_s > 0.0) {
    Phase silent;
    const uint64_t status_before = client->counters().status_frames;
    read_until(
        client, bus,
        std::chrono::steady_clock::now() + std::chrono::nanoseconds(std::llround(watch_s * 1e9)),
        &silent);
    std::printf("silent: status %llu, last_speed_mps %.3f, min_speed_mps %.3f\n",
                static_cast<unsigned long long>(silent.status - status_before),
                silent.last_speed_mps, silent.min_speed_mps);
  }
  std::fflush(stdout);
  return commanding.status > 0 ? kExitOk : kExitFailure;
}

int rtt(mpog::hw::CanBus* bus, mpog::hw::VescClient* client, long count, double gap_ms) {
  std::vector<double> us;
  us.reserve(static_cast<std::size_t>(count));
  long lost = 0;
  client->poll();  // drop anything already queued
  for (long k = 0; k < count; ++k) {
    const double speed = (k % 2 == 0) ? 0.5 : 0.6;
    const uint64_t before = client->counters().status_frames;
    const auto t0 = std::chrono::steady_clock::now();
    if (client->set_speed(speed) != mpog::hw::CommandStatus::kSent) {
      ++lost;
      continue;
    }
    const auto deadline = t0 + std::chrono::milliseconds(100);
    bool got = false;
    while (!got && std::chrono::steady_clock::now() < deadline) {
      pollfd p{bus->poll_fd(), POLLIN, 0};
      ::poll(&p, 1, 100);
      client->poll(1);
      got = client->counters().status_frames != before;
    }
    const auto t1 = std::chrono::steady_clock::now();
    if (got) {
      us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    } else {
      ++lost;
    }
    client->poll();
    std::this_thread::sleep_for(std::chrono::microseconds(std::llround(gap_ms * 1000)));
  }
  if (us.empty()) {
    std::printf("rtt: replies 0/%ld\n", count);
    return kExitFailure;
  }
  std::sort(us.begin(), us.end());
  auto q = [&](double p) {
    const auto i = static_cast<std::size_t>(std::ceil(p * static_cast<double>(us.size()))) - 1;
    return us[std::min(i, us.size() - 1)];
  };
  std::printf("rtt: replies %zu/%ld, p50 %.1f us, p90 %.1f us, p99 %.1f us, max %.1f us\n",
              us.size(), count, q(0.50), q(0.90), q(0.99), us.back());
  std::fflush(stdout);
  return lost == 0 ? kExitOk : kExitFailure;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc >= 2 && (std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0)) {
    std::printf("%s", kUsage);
    return kExitOk;
  }
  try {
    if (argc < 2) throw UsageError("missing the bus URI");
    const std::string uri = argv[1];
    long id = -1, rtt_count = 0;
    double speed = 0.0, steer = 0.0, duration_s = 2.0, rate_hz = 50.0, watch_s = 0.0, gap_ms = 1.0;
    for (int i = 2; i < argc; ++i) {
      const std::string a = argv[i];
      const char* v = i + 1 < argc ? argv[++i] : nullptr;
      if (a == "--id") {
        const double d = number(a, v);
        if (d < 0 || d > 254 || d != std::floor(d)) {
          throw UsageError("--id must be an integer in [0, 254], got '" + std::string(v) + "'");
        }
        id = static_cast<long>(d);
      } else if (a == "--speed") {
        speed = number(a, v);
      } else if (a == "--steer") {
        steer = number(a, v);
      } else if (a == "--duration-s") {
        duration_s = number(a, v);
      } else if (a == "--rate-hz") {
        rate_hz = number(a, v);
        if (rate_hz <= 0) throw UsageError("--rate-hz must be > 0, got '" + std::string(v) + "'");
      } else if (a == "--watch-s") {
        watch_s = number(a, v);
      } else if (a == "--rtt") {
        const double d = number(a, v);
        if (d < 1 || d != std::floor(d)) {
          throw UsageError("--rtt must be a positive integer, got '" + std::string(v) + "'");
        }
        rtt_count = static_cast<long>(d);
      } else if (a == "--rtt-gap-ms") {
        gap_ms = number(a, v);
      } else {
        throw UsageError("unknown option '" + a + "'");
      }
    }
    if (id < 0) throw UsageError("--id is required");
    auto bus = mpog::hw::open_can_bus(uri);
    bus->set_filters(mpog::hw::vesc_feedback_filters(static_cast<uint8_t>(id)));
    SteadyClock clock;
    mpog::hw::VescClientConfig config;
    config.controller_id = static_cast<uint8_t>(id);
    mpog::hw::VescClient client(bus.get(), config, &clock);
    if (rtt_count > 0) return rtt(bus.get(), &client, rtt_count, gap_ms);
    return drive(bus.get(), &client, speed, steer, duration_s, rate_hz, watch_s);
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "mpog-vesc-drive: %s\n%s", e.what(), kUsage);
    return kExitUsage;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "mpog-vesc-drive: %s\n", e.what());
    return kExitFailure;
  }
}
