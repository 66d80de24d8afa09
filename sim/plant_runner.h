// Runs a Plant (sim/plant.h) in real time against CAN buses: the loop of mpog-plant, without DDS.
//
// One thread. Absolute deadlines on CLOCK_MONOTONIC (the steady clock): the next integration step
// (1 / rate_hz) and the next state sample (1 / state_rate_hz). Between deadlines it sleeps in
// ppoll() on the buses' poll fds (clock_nanosleep(TIMER_ABSTIME) when no car has a bus), so a
// command is applied the moment it arrives, not at the next step. At each step it integrates, then
// sends every VESC's due STATUS / STATUS_4 / STATUS_5 frames on that car's bus; at each state
// deadline it calls the state sink (which reads Plant::output). Events go to the event sink as they
// happen. Frames are dispatched to every car on the bus they arrived on (each VESC keeps its own).
//
// With hold_until_commanded it first holds the cars at their starts: it drains the buses into the
// VESCs, sends their STATUS frames and calls the state sink at the state rate (held() true), but
// integrates nothing, until every car on a bus has received a motor command (its stack has
// planned: a tracker commands nothing before its first plan) or hold_timeout_s has passed; then
// the plant's time starts (Plant::restart_at) and the duration counts from there. The simulator
// (sim/merge_sim.h) holds its cars the same way, in simulated time: pump_held() and release().
//
// Allocation-free once running (the sinks are the caller's business).
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include "hw/can_bus.h"
#include "runtime/loop.h"
#include "sim/plant.h"

struct pollfd;  // <poll.h>

namespace mpog::sim {

struct PlantBus {
  std::unique_ptr<hw::CanBus> bus;
  std::vector<int> cars;  // indices into the plant's cars whose VESC sits on this bus
};

// How long a hold waits for every car's command before it starts the run anyway (mpog-plant's
// --wait-timeout-s default, the simulator's SimOptions::hold_timeout_s).
inline constexpr double kDefaultHoldTimeoutS = 10.0;

struct PlantRunnerOptions {
  double state_rate_hz = 100.0;
  double duration_s = 0.0;  // 0: until stop
  // Measurement aid: answer every motor command at once with one STATUS frame (besides the
  // periodic ones). A real VESC does not; off by default.
  bool status_on_command = false;
  int max_frames_per_wake = 256;  // per bus
  // Hold the cars at their starts until every car on a bus has been sent a motor command, at most
  // hold_timeout_s (0: no limit).
  bool hold_until_commanded = false;
  double hold_timeout_s = 0.0;
};

// Throws std::invalid_argument naming the bad value.
void validate(const PlantRunnerOptions& options);

struct PlantRunnerStats {
  double wall_s = 0.0;
  double process_cpu_s = 0.0;  // CLOCK_PROCESS_CPUTIME_ID over the run (every thread: DDS too)
  double loop_cpu_s = 0.0;     // CLOCK_THREAD_CPUTIME_ID of the loop thread
  uint64_t steps = 0;
  uint64_t state_samples = 0;
  uint64_t wakeups = 0;
  uint64_t rx_frames = 0;
  uint64_t receive_errors = 0;
  uint64_t status_sent = 0;  // frames handed to the buses
  uint64_t status_send_failures = 0;
  uint64_t command_replies = 0;  // status_on_command
  uint64_t late_steps = 0;       // steps that ran more than one step period after their deadline
  int64_t max_step_lateness_ns = 0;
  uint64_t events = 0;
  // hold_until_commanded: the time the cars were held (not in wall_s, steps, state_samples).
  double hold_s = 0.0;
  bool hold_timed_out = false;  // released by hold_timeout_s, not by every car's command
  int cars_commanded_at_release = 0;
};

class PlantRunner {
 public:
  // Called at the state rate with the steady-clock time of the sample.
  using StateSink = std::function<void(int64_t now_ns)>;
  using EventSink = std::function<void(const PlantEvent& event)>;
  // Called once when a hold ends, with the time of the release and the run's statistics so far
  // (hold_s, hold_timed_out, cars_commanded_at_release).
  using ReleaseSink = std::function<void(int64_t now_ns, const PlantRunnerStats& stats)>;

  // `plant` must outlive the runner; its time base must be CLOCK_MONOTONIC (construct it with
  // runtime::monotonic_ns()). Throws std::invalid_argument (options, a car index out of range, a
  // car on two buses, a bus car without a VESC).
  PlantRunner(Plant* plant, std::vector<PlantBus> buses, const PlantRunnerOptions& options);

  // One wake-up at now_ns, the loop's body: every bus drained (commands applied at now_ns), the
  // plant advanced by whole steps to now_ns with each VESC's due STATUS frames sent after them,
  // the events handed to `on_event`. run() calls it after each sleep; the simulator
  // (sim/merge_sim.h) at each simulated instant. Allocation-free (the sink aside).
  void pump(int64_t now_ns, PlantRunnerStats* stats, const EventSink& on_event);

  // One wake-up of the hold at now_ns: every bus drained into the VESCs (commands applied at
  // now_ns), their due STATUS frames sent, the events handed on; nothing integrates. True when
  // every car on a bus has been sent a motor command: the hold may end (release()). run() calls it
  // while it holds, the simulator at each simulated instant of its hold. Allocation-free.
  bool pump_held(int64_t now_ns, PlantRunnerStats* stats, const EventSink& on_event);
  // Ends the hold at now_ns: the plant's time starts there (Plant::restart_at), held() is false,
  // and `stats` gets hold_s (from `hold0_ns`, when the hold began), hold_timed_out (not every car
  // was commanded) and cars_commanded_at_release.
  void release(int64_t now_ns, int64_t hold0_ns, PlantRunnerStats* stats);

  // Runs until `stop` is set or the duration has passed (from the release, with a hold).
  PlantRunnerStats run(const std::atomic<bool>& stop, const StateSink& on_state,
                       const EventSink& on_event, const ReleaseSink& on_release = {});

  // True while the cars are held at their starts (the state sink marks their states): from the
  // construction with hold_until_commanded and a car on a bus, until release().
  bool held() const { return held_; }
  // Cars on a bus whose VESC has been sent a motor command, and cars on a bus.
  int cars_commanded() const;
  int cars_on_buses() const;

  const std::vector<PlantBus>& buses() const { return buses_; }
  // The dynamics loop's statistics in run(), as a service's loop (runtime/loop.h): a tick per
  // wake-up that integrates, from its step's deadline (so the wake-up latency counts) to the end of
  // that wake-up's work (the state sink included); a deadline miss when that end is past the next
  // step's deadline. The state sink may report() it (mpog-plant's STATUS=, the services' format).
  runtime::LoopStatistics& step_statistics() { return step_stats_; }
  // The bus index a car's VESC is on, or -1.
  int bus_of(int car) const { return bus_of_[static_cast<std::size_t>(car)]; }

 private:
  void drain(std::size_t b, int64_t now_ns, PlantRunnerStats* stats);
  void send_status(int64_t now_ns, PlantRunnerStats* stats);
  // The plant's pending events to `on_event` (counted in stats->events).
  void hand_events(PlantRunnerStats* stats, const EventSink& on_event);
  static void sleep_until(int64_t deadline, int64_t now_ns, std::vector<pollfd>* fds);

  Plant* plant_;
  std::vector<PlantBus> buses_;
  std::vector<int> bus_of_;
  PlantRunnerOptions options_;
  runtime::LoopStatistics step_stats_;
  bool held_ = false;
};

}  // namespace mpog::sim
