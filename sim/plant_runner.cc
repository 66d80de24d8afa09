#include "sim/plant_runner.h"

#include <poll.h>
#include <time.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <limits>
#include <utility>

#include "common/check.h"
#include "runtime/runtime.h"

namespace mpog::sim {

namespace {

int64_t clock_ns(clockid_t id) {
  timespec ts{};
  ::clock_gettime(id, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

// Two seconds of steps' compute times per statistics window (the plant reports every second).
int step_window_capacity(const Plant* plant) {
  if (plant == nullptr) return 1;
  return static_cast<int>(std::min<int64_t>(100000, 2 * (1000000000 / plant->step_ns()) + 16));
}

timespec to_timespec(int64_t ns) {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(ns / 1000000000);
  ts.tv_nsec = static_cast<long>(ns % 1000000000);
  return ts;
}

}  // namespace

void validate(const PlantRunnerOptions& o) {
  MPOG_THROW_UNLESS(
      std::isfinite(o.state_rate_hz) && o.state_rate_hz > 0.0 && o.state_rate_hz <= 10000.0,
      "state_rate_hz must be in (0, 10000], got " << o.state_rate_hz);
  MPOG_THROW_UNLESS(std::isfinite(o.duration_s) && o.duration_s >= 0.0,
                    "duration_s must be >= 0, got " << o.duration_s);
  MPOG_THROW_UNLESS(o.max_frames_per_wake > 0,
                    "max_frames_per_wake must be > 0, got " << o.max_frames_per_wake);
  MPOG_THROW_UNLESS(std::isfinite(o.hold_timeout_s) && o.hold_timeout_s >= 0.0,
                    "hold_timeout_s must be >= 0, got " << o.hold_timeout_s);
}

PlantRunner::PlantRunner(Plant* plant, std::vector<PlantBus> buses,
                         const PlantRunnerOptions& options)
    : plant_(plant),
      buses_(std::move(buses)),
      options_(options),
      step_stats_(plant != nullptr ? plant->step_ns() : 1, step_window_capacity(plant)) {
  MPOG_THROW_UNLESS(plant != nullptr, "PlantRunner needs a plant, got null");
  validate(options);
  bus_of_.assign(static_cast<std::size_t>(plant->num_cars()), -1);
  for (std::size_t b = 0; b < buses_.size(); ++b) {
    MPOG_THROW_UNLESS(buses_[b].bus != nullptr, "bus " << b << " is null");
    for (const int car : buses_[b].cars) {
      MPOG_THROW_UNLESS(car >= 0 && car < plant->num_cars(),
                        "car index " << car << " out of range (" << plant->num_cars() << " cars)");
      MPOG_THROW_UNLESS(plant->vesc(car) != nullptr,
                        "car " << car << " has no VESC but is on bus " << buses_[b].bus->uri());
      MPOG_THROW_UNLESS(bus_of_[static_cast<std::size_t>(car)] < 0,
                        "car " << car << " is on two buses");
      bus_of_[static_cast<std::size_t>(car)] = static_cast<int>(b);
    }
  }
  held_ = options_.hold_until_commanded && cars_on_buses() > 0;
}

void PlantRunner::drain(std::size_t b, int64_t now_ns, PlantRunnerStats* stats) {
  PlantBus& pb = buses_[b];
  for (int k = 0; k < options_.max_frames_per_wake; ++k) {
    hw::CanFrame frame;
    const hw::CanStatus s = pb.bus->receive(&frame, hw::CanBus::kNoWait);
    if (s == hw::CanStatus::kTimeout) return;
    if (s == hw::CanStatus::kError) {
      ++stats->receive_errors;
      return;
    }
    ++stats->rx_frames;
    for (const int car : pb.cars) {
      const auto r = plant_->handle_frame(car, frame, now_ns);
      if (!options_.status_on_command || r.outcome != FrameOutcome::kApplied) continue;
      // Only motor commands are answered (the servo command asks for no reply).
      const uint32_t packet = (frame.id & hw::kCanEffMask) >> 8;
      if (packet == static_cast<uint32_t>(hw::vesc::PacketId::kProcessShortBuffer)) continue;
      hw::CanFrame reply;
      if (plant_->vesc(car)->status_now(&reply)) {
        if (pb.bus->send(reply, hw::CanBus::kNoWait) == hw::CanStatus::kOk) {
          ++stats->command_replies;
        } else {
          ++stats->status_send_failures;
        }
      }
    }
  }
}

void PlantRunner::send_status(int64_t now_ns, PlantRunnerStats* stats) {
  hw::CanFrame frames[VescEmulator::kMaxStatusFrames];
  for (int car = 0; car < plant_->num_cars(); ++car) {
    const int b = bus_of_[static_cast<std::size_t>(car)];
    VescEmulator* vesc = plant_->vesc(car);
    if (vesc == nullptr) continue;
    const int n = vesc->due_status(now_ns, frames);
    if (b < 0) continue;  // a VESC without a bus (tests): its frames go nowhere
    for (int k = 0; k < n; ++k) {
      if (buses_[static_cast<std::size_t>(b)].bus->send(frames[k], hw::CanBus::kNoWait) ==
          hw::CanStatus::kOk) {
        ++stats->status_sent;
      } else {
        ++stats->status_send_failures;
      }
    }
  }
}

void PlantRunner::pump(int64_t now_ns, PlantRunnerStats* stats, const EventSink& on_event) {
  for (std::size_t b = 0; b < buses_.size(); ++b) drain(b, now_ns, stats);
  const int steps = plant_->advance_to(now_ns);
  if (steps > 0) {
    stats->steps += static_cast<uint64_t>(steps);
    send_status(plant_->time_ns(), stats);
  }
  hand_events(stats, on_event);
}

bool PlantRunner::pump_held(int64_t now_ns, PlantRunnerStats* stats, const EventSink& on_event) {
  for (std::size_t b = 0; b < buses_.size(); ++b) drain(b, now_ns, stats);
  send_status(now_ns, stats);
  hand_events(stats, on_event);
  return cars_commanded() == cars_on_buses();
}

void PlantRunner::release(int64_t now_ns, int64_t hold0_ns, PlantRunnerStats* stats) {
  const int commanded = cars_commanded();
  stats->hold_s = static_cast<double>(now_ns - hold0_ns) * 1e-9;
  stats->hold_timed_out = commanded < cars_on_buses();
  stats->cars_commanded_at_release = commanded;
  held_ = false;
  plant_->restart_at(now_ns);
}

void PlantRunner::hand_events(PlantRunnerStats* stats, const EventSink& on_event) {
  PlantEvent events[16];
  int n = 0;
  while ((n = plant_->take_events(events, 16)) > 0) {
    for (int k = 0; k < n; ++k) {
      ++stats->events;
      if (on_event) on_event(events[k]);
    }
  }
}

int PlantRunner::cars_on_buses() const {
  int n = 0;
  for (const int b : bus_of_) n += b >= 0 ? 1 : 0;
  return n;
}

int PlantRunner::cars_commanded() const {
  int n = 0;
  for (int car = 0; car < plant_->num_cars(); ++car) {
    if (bus_of_[static_cast<std::size_t>(car)] < 0) continue;
    if (plant_->vesc(car)->counters().motor_commands > 0) ++n;
  }
  return n;
}

// Until `deadline` (now_ns: the time already read) or a frame on a bus: ppoll() on the buses'
// fds, clock_nanosleep(TIMER_ABSTIME) when there are none. EINTR: the caller loops again.
void PlantRunner::sleep_until(int64_t deadline, int64_t now_ns, std::vector<pollfd>* fds) {
  if (deadline <= now_ns) return;
  if (fds->empty()) {
    const timespec ts = to_timespec(deadline);
    ::clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
  } else {
    const timespec ts = to_timespec(deadline - now_ns);
    ::ppoll(fds->data(), fds->size(), &ts, nullptr);
  }
}

PlantRunnerStats PlantRunner::run(const std::atomic<bool>& stop, const StateSink& on_state,
                                  const EventSink& on_event, const ReleaseSink& on_release) {
  PlantRunnerStats stats;
  std::vector<pollfd> fds(buses_.size());
  for (std::size_t b = 0; b < buses_.size(); ++b) {
    fds[b].fd = buses_[b].bus->poll_fd();
    fds[b].events = POLLIN;
  }
  const int64_t step_ns = plant_->step_ns();
  const auto state_period_ns = static_cast<int64_t>(std::llround(1e9 / options_.state_rate_hz));
  int64_t next_state = runtime::monotonic_ns();
  if (held_) {
    // The hold: commands reach the VESCs, STATUS frames go out, states are published (held()),
    // nothing moves.
    const int64_t hold0 = runtime::monotonic_ns();
    const int64_t hold_end =
        options_.hold_timeout_s > 0.0
            ? hold0 + static_cast<int64_t>(std::llround(options_.hold_timeout_s * 1e9))
            : std::numeric_limits<int64_t>::max();
    int64_t now = hold0;
    while (!stop.load(std::memory_order_relaxed)) {
      if (pump_held(now, &stats, on_event) || now >= hold_end) break;
      if (now >= next_state) {  // not counted in state_samples (the run's rate)
        if (on_state) on_state(now);
        next_state += state_period_ns;
        if (now >= next_state) next_state = now + state_period_ns;
      }
      sleep_until(std::min(next_state, hold_end), runtime::monotonic_ns(), &fds);
      ++stats.wakeups;
      now = runtime::monotonic_ns();
    }
    const int64_t release_ns = runtime::monotonic_ns();
    release(release_ns, hold0, &stats);
    next_state = release_ns;
    if (on_release && !stop.load(std::memory_order_relaxed)) on_release(release_ns, stats);
  }
  const int64_t wall0 = runtime::monotonic_ns();
  const int64_t cpu0 = clock_ns(CLOCK_PROCESS_CPUTIME_ID);
  const int64_t thread_cpu0 = clock_ns(CLOCK_THREAD_CPUTIME_ID);
  const int64_t end_ns = options_.duration_s > 0.0
                             ? wall0 + static_cast<int64_t>(std::llround(options_.duration_s * 1e9))
                             : std::numeric_limits<int64_t>::max();
  int64_t next_step = plant_->time_ns() + step_ns;
  int64_t now = wall0;

  while (!stop.load(std::memory_order_relaxed) && now < end_ns) {
    sleep_until(std::min(std::min(next_step, next_state), end_ns), now, &fds);
    ++stats.wakeups;
    now = runtime::monotonic_ns();
    const int64_t step_deadline = next_step;
    const bool stepping = now >= step_deadline;
    if (stepping) {
      const int64_t lateness = now - next_step;
      stats.max_step_lateness_ns = std::max(stats.max_step_lateness_ns, lateness);
      if (lateness > step_ns) ++stats.late_steps;
    }
    pump(now, &stats, on_event);
    next_step = plant_->time_ns() + step_ns;
    if (now >= next_state) {
      ++stats.state_samples;
      if (on_state) on_state(now);
      next_state += state_period_ns;
      if (now >= next_state) next_state = now + state_period_ns;  // after a stall: no burst
    }
    if (stepping)
      step_stats_.record(step_deadline, runtime::monotonic_ns(), step_deadline + step_ns);
  }
  const int64_t wall1 = runtime::monotonic_ns();
  stats.wall_s = static_cast<double>(wall1 - wall0) * 1e-9;
  stats.process_cpu_s = static_cast<double>(clock_ns(CLOCK_PROCESS_CPUTIME_ID) - cpu0) * 1e-9;
  stats.loop_cpu_s = static_cast<double>(clock_ns(CLOCK_THREAD_CPUTIME_ID) - thread_cpu0) * 1e-9;
  return stats;
}

}  // namespace mpog::sim
