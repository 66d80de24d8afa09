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
#include <limits>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "cli/app.h"
#include "common/clock.h"
#include "hw/can_bus.h"
#include "hw/vesc_client.h"

namespace {

using mpog::cli::kExitFailure;
using mpog::cli::kExitOk;
using mpog::cli::kExitUsage;

constexpr const char* kDescription =
    "Commands one VESC over a CAN bus and reports what its STATUS feedback said. Drive: SET_RPM "
    "and servo at R Hz for D s, then W s of silence while reading STATUS. --rtt: COUNT SET_RPM -> "
    "next STATUS round trips, G ms apart; p50/p90/p99/max.";

class SteadyClock final : public mpog::Clock {
 public:
  int64_t now_ns() const override {
    return std::chrono::duration_cast<std::chrono::nanoseconds>(
               std::chrono::steady_clock::now().time_since_epoch())
        .count();
  }
};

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
  auto app = mpog::cli::make_app("mpog-vesc-drive", kDescription);
  std::string uri;
  long id = -1, rtt_count = 0;
  double speed = 0.0, steer = 0.0, duration_s = 2.0, rate_hz = 50.0, watch_s = 0.0, gap_ms = 1.0;
  app->add_option("uri", uri,
                  "the bus: socketcan:IFACE | udp://GROUP:PORT | "
                  "udp://LOCAL_IP:PORT/REMOTE_IP:PORT | mem:NAME")
      ->type_name("URI")
      ->required();
  using mpog::cli::to_double;
  using mpog::cli::value;
  value(*app, "--id", "N", "the VESC's controller id, 0 to 254 (required)",
        [&](const std::string&, const char* v) { id = mpog::cli::to_int(v, 0, 254); })
      ->required();
  value(*app, "--speed", "V", "the commanded speed in m/s (SET_RPM; default 0)",
        [&](const std::string&, const char* v) { speed = to_double(v); });
  value(*app, "--steer", "RAD", "the commanded steering angle (servo position; default 0)",
        [&](const std::string&, const char* v) { steer = to_double(v); });
  value(*app, "--duration-s", "D", "drive for D s (default 2)",
        [&](const std::string&, const char* v) { duration_s = to_double(v); });
  value(*app, "--rate-hz", "R", "command at R Hz (default 50)",
        [&](const std::string&, const char* v) {
          rate_hz = to_double(v);
          if (rate_hz <= 0) {
            throw CLI::ValidationError("--rate-hz must be > 0, got '" + std::string(v) + "'");
          }
        });
  value(*app, "--watch-s", "W", "then W s of silence while reading STATUS (default 0)",
        [&](const std::string&, const char* v) { watch_s = to_double(v); });
  value(*app, "--rtt", "COUNT", "COUNT SET_RPM -> next STATUS round trips instead of driving",
        [&](const std::string&, const char* v) {
          rtt_count = mpog::cli::to_int(v, 1, std::numeric_limits<int32_t>::max());
        });
  value(*app, "--rtt-gap-ms", "G", "the round trips G ms apart (default 1)",
        [&](const std::string&, const char* v) { gap_ms = to_double(v); });
  if (auto rc = mpog::cli::parse(*app, argc, argv)) return *rc;
  try {
    auto bus = mpog::hw::open_can_bus(uri);
    bus->set_filters(mpog::hw::vesc_feedback_filters(static_cast<uint8_t>(id)));
    SteadyClock clock;
    mpog::hw::VescClientConfig config;
    config.controller_id = static_cast<uint8_t>(id);
    mpog::hw::VescClient client(bus.get(), config, &clock);
    if (rtt_count > 0) return rtt(bus.get(), &client, rtt_count, gap_ms);
    return drive(bus.get(), &client, speed, steer, duration_s, rate_hz, watch_s);
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "mpog-vesc-drive: %s\n", e.what());
    return kExitUsage;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "mpog-vesc-drive: %s\n", e.what());
    return kExitFailure;
  }
}
