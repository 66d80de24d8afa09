// The plant in closed loop with the real motor-controller client (hw/vesc_client.h):
//  - over a mem: bus with a manual clock (deterministic): the commanded speed and steering are
//    what the car does, the client's STATUS feedback says so, and the timeout stops the car;
//  - over the udp:// bus with the real-time runner (sim/plant_runner.h) in a thread, as
//    mpog-plant runs it: the speed follows, STATUS arrives at 50 Hz, the timeout engages;
//  - the runner's loop allocates nothing once running.
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

#include "common/clock.h"
#include "hw/can_bus.h"
#include "hw/vesc_client.h"
#include "runtime/runtime.h"
#include "sim/plant.h"
#include "sim/plant_runner.h"
#include "tests/support/alloc_counter.h"

namespace mpog::sim {
namespace {

constexpr uint8_t kId = 23;
constexpr int64_t kMs = 1000000;

PlantConfig one_car(TimeoutMode mode) {
  PlantConfig c;
  PlantCarConfig car;
  car.vesc.controller_id = kId;
  car.vesc.timeout_mode = mode;
  c.cars.push_back(car);
  return c;
}

// Moves every frame waiting on `from` into the plant's car 0.
void pump(hw::CanBus* from, Plant* plant, int64_t now_ns) {
  hw::CanFrame f;
  while (from->receive(&f, hw::CanBus::kNoWait) == hw::CanStatus::kOk) {
    plant->handle_frame(0, f, now_ns);
  }
}

TEST(PlantLoop, VescClientOverMemBusDrivesTheCarAndTheTimeoutStopsIt) {
  const std::string uri = "mem:plant-loop-" + std::to_string(::getpid());
  auto car_side = hw::open_can_bus(uri);
  auto plant_side = hw::open_can_bus(uri);
  ManualClock clock;
  hw::VescClientConfig cc;
  cc.controller_id = kId;
  hw::VescClient client(car_side.get(), cc, &clock);
  Plant plant(one_car(TimeoutMode::kBrake));
  hw::CanFrame out[VescEmulator::kMaxStatusFrames];

  auto run = [&](int64_t until_ns, bool command, double speed, double steer) {
    while (clock.now_ns() < until_ns) {
      const int64_t t = clock.now_ns();
      if (command && t % (20 * kMs) == 0) {  // the tracker's 50 Hz
        ASSERT_EQ(client.set_speed(speed), hw::CommandStatus::kSent);
        ASSERT_EQ(client.set_steering_angle(steer), hw::CommandStatus::kSent);
      }
      pump(plant_side.get(), &plant, t);
      clock.advance_ns(plant.step_ns());
      plant.advance_to(clock.now_ns());
      const int n = plant.vesc(0)->due_status(clock.now_ns(), out);
      for (int k = 0; k < n; ++k) {
        ASSERT_EQ(plant_side->send(out[k], hw::CanBus::kNoWait), hw::CanStatus::kOk);
      }
      client.poll();
    }
  };

  run(2000 * kMs, true, 1.2, 0.1);
  EXPECT_NEAR(plant.state(0)[car::kV], 1.2, 2e-3);
  // The servo carries 1/1000 of its range: 0.1 rad comes back within 1e-3 / 1.2135.
  EXPECT_NEAR(plant.state(0)[car::kZeta], 0.1, 1e-3);
  ASSERT_TRUE(client.feedback().has_status);
  EXPECT_NEAR(client.feedback().speed_mps, 1.2, 2e-3);  // STATUS ERPM through the client's gain
  EXPECT_TRUE(client.feedback().has_status_4);
  EXPECT_TRUE(client.feedback().has_status_5);
  EXPECT_GT(client.feedback().status_5.tachometer, 0);
  // STATUS, STATUS_4, STATUS_5 at 50 Hz: the sets due at 0 (sent after the first step), 20, ...,
  // 2000 ms.
  EXPECT_EQ(client.counters().status_frames, 3u * 101u);
  EXPECT_EQ(client.counters().malformed_frames, 0u);
  EXPECT_EQ(plant.vesc(0)->counters().malformed_frames, 0u);
  EXPECT_EQ(plant.vesc(0)->counters().motor_commands, 100u);

  // Silence: the timeout (500 ms) brakes the car to a stop; steering holds.
  run(2400 * kMs, false, 0, 0);
  EXPECT_FALSE(plant.vesc(0)->timed_out());
  run(3500 * kMs, false, 0, 0);
  EXPECT_TRUE(plant.vesc(0)->timed_out());
  EXPECT_EQ(plant.state(0)[car::kV], 0.0);
  EXPECT_EQ(client.feedback().speed_mps, 0.0);
  EXPECT_NEAR(plant.state(0)[car::kZeta], 0.1, 1e-3);
}

TEST(PlantLoop, RealTimeRunnerOverUdpBus) {
  const auto pid = static_cast<unsigned>(::getpid());
  const std::string uri = "udp://239." + std::to_string(100 + (pid >> 16) % 100) + "." +
                          std::to_string((pid >> 8) & 0xFF) + "." + std::to_string(pid & 0xFF) +
                          ":" + std::to_string(23000 + pid % 1000);
  PlantConfig config = one_car(TimeoutMode::kBrake);
  Plant plant(config, runtime::monotonic_ns());
  std::vector<PlantBus> buses(1);
  buses[0].bus = hw::open_can_bus(uri);
  buses[0].cars = {0};
  PlantRunnerOptions options;
  options.duration_s = 30.0;  // a bound; the test stops it
  PlantRunner runner(&plant, std::move(buses), options);
  std::atomic<bool> stop{false};
  std::atomic<int> states{0};
  std::vector<PlantEvent> events;
  events.reserve(16);
  PlantRunnerStats stats;
  std::thread loop([&] {
    stats = runner.run(
        stop, [&](int64_t) { states.fetch_add(1); },
        [&](const PlantEvent& e) {
          if (events.size() < 16) events.push_back(e);
        });
  });

  class Steady final : public Clock {
   public:
    int64_t now_ns() const override { return runtime::monotonic_ns(); }
  } clock;
  auto bus = hw::open_can_bus(uri);
  ASSERT_EQ(bus->set_filters(hw::vesc_feedback_filters(kId)), hw::CanStatus::kOk);
  hw::VescClientConfig cc;
  cc.controller_id = kId;
  hw::VescClient client(bus.get(), cc, &clock);
  // Command 1 m/s at 50 Hz until the STATUS says the car does it (bounded: 10 s, which also
  // covers a loaded machine).
  const auto t0 = std::chrono::steady_clock::now();
  bool reached = false;
  while (!reached && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(10)) {
    client.set_speed(1.0);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    client.poll();
    reached = client.feedback().has_status && std::fabs(client.feedback().speed_mps - 1.0) < 0.01;
  }
  EXPECT_TRUE(reached) << "STATUS speed " << client.feedback().speed_mps;
  // Silence: within 500 ms + braking (~0.3 s) the STATUS speed falls to zero.
  bool stopped = false;
  const auto t1 = std::chrono::steady_clock::now();
  while (!stopped && std::chrono::steady_clock::now() - t1 < std::chrono::seconds(10)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    client.poll();
    stopped = client.feedback().speed_mps == 0.0;
  }
  const double silent_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
  EXPECT_TRUE(stopped);
  EXPECT_GE(silent_s, 0.5);  // not before the timeout
  stop.store(true);
  loop.join();

  EXPECT_GT(stats.steps, 0u);
  EXPECT_GT(states.load(), 0);
  EXPECT_GT(stats.status_sent, 0u);
  EXPECT_EQ(stats.status_send_failures, 0u);
  EXPECT_EQ(stats.receive_errors, 0u);
  ASSERT_GE(events.size(), 2u);
  EXPECT_EQ(events[0].kind, PlantEventKind::kTimeoutCleared);
  EXPECT_EQ(events[1].kind, PlantEventKind::kTimeoutEngaged);
  EXPECT_EQ(plant.vesc(0)->counters().malformed_frames, 0u);
}

TEST(PlantLoop, RunnerLoopAllocatesNothingOnceRunning) {
  const std::string uri = "mem:plant-alloc-" + std::to_string(::getpid());
  auto client_side = hw::open_can_bus(uri);
  Plant plant(one_car(TimeoutMode::kCoast), runtime::monotonic_ns());
  std::vector<PlantBus> buses(1);
  buses[0].bus = hw::open_can_bus(uri);
  buses[0].cars = {0};
  PlantRunnerOptions options;
  options.duration_s = 0.6;
  PlantRunner runner(&plant, std::move(buses), options);
  hw::CanFrame rpm;
  ASSERT_TRUE(hw::vesc::encode_set_rpm(kId, 4614.0, &rpm));
  std::atomic<bool> stop{false};
  int samples = 0;
  long first = -1, last = -1;
  test::CountAllocations counter(test::AllocScope::kAllThreads);
  // The sink commands the VESC now and then (frames the loop then drains and applies) and reads
  // the allocation count; everything between its first and last call is the loop's own work.
  const PlantRunnerStats stats = runner.run(
      stop,
      [&](int64_t) {
        if (samples % 2 == 0) client_side->send(rpm, hw::CanBus::kNoWait);
        const long now = counter.new_calls();
        if (samples == 5) first = now;  // warm: a few periods in
        last = now;
        ++samples;
      },
      nullptr);
  ASSERT_GT(samples, 20);
  if (test::kCountAllocations) {
    EXPECT_EQ(last, first);
  }
  EXPECT_GT(stats.rx_frames, 10u);
  EXPECT_GT(stats.status_sent, 10u);
  EXPECT_GT(plant.vesc(0)->counters().motor_commands, 10u);
  if (!test::kCountAllocations) GTEST_SKIP() << "allocation counting is off under ASan";
}

// Two cars on one bus, held until each is sent a motor command: while held nothing moves and the
// plant's time stands; one car's commands do not release them, the second's does, once; the
// duration counts from the release; a hold that times out releases with the count of commanded
// cars.
TEST(PlantLoop, HoldsTheCarsUntilEveryCarOnABusIsCommanded) {
  for (const bool time_out : {false, true}) {
    SCOPED_TRACE(time_out ? "timed out" : "both commanded");
    const std::string uri =
        "mem:plant-hold-" + std::to_string(::getpid()) + (time_out ? "-t" : "-c");
    auto client_side = hw::open_can_bus(uri);
    PlantConfig config = one_car(TimeoutMode::kCoast);
    config.cars.push_back(config.cars[0]);
    config.cars[1].car_id = 1;
    config.cars[1].lane = 1;
    config.cars[1].vesc.controller_id = kId + 1;
    for (auto& c : config.cars) c.start_speed_mps = 1.0;
    const int64_t built = runtime::monotonic_ns();
    Plant plant(config, built);
    std::vector<PlantBus> buses(1);
    buses[0].bus = hw::open_can_bus(uri);
    buses[0].cars = {0, 1};
    PlantRunnerOptions options;
    options.duration_s = 0.3;
    options.hold_until_commanded = true;
    options.hold_timeout_s = time_out ? 0.4 : 30.0;
    PlantRunner runner(&plant, std::move(buses), options);
    EXPECT_EQ(runner.cars_on_buses(), 2);
    hw::CanFrame rpm0, rpm1;
    ASSERT_TRUE(hw::vesc::encode_set_rpm(kId, 4614.0, &rpm0));
    ASSERT_TRUE(hw::vesc::encode_set_rpm(kId + 1, 4614.0, &rpm1));
    const double s0 = plant.state(0)[car::kS], s1 = plant.state(1)[car::kS];
    std::atomic<bool> stop{false};
    int held_samples = 0, free_samples = 0, releases = 0;
    bool moved_while_held = false, time_moved_while_held = false;
    int64_t release_ns = -1;
    PlantRunnerStats at_release;
    const PlantRunnerStats stats = runner.run(
        stop,
        [&](int64_t) {
          if (runner.held()) {
            ++held_samples;
            moved_while_held |= plant.state(0)[car::kS] != s0 || plant.state(1)[car::kS] != s1;
            time_moved_while_held |= plant.time_ns() != built || plant.steps() != 0;
            if (held_samples >= 3) client_side->send(rpm0, hw::CanBus::kNoWait);
            if (held_samples >= 10 && !time_out) client_side->send(rpm1, hw::CanBus::kNoWait);
          } else {
            ++free_samples;
            client_side->send(rpm0, hw::CanBus::kNoWait);
            client_side->send(rpm1, hw::CanBus::kNoWait);
          }
        },
        nullptr,
        [&](int64_t now_ns, const PlantRunnerStats& s) {
          ++releases;
          release_ns = now_ns;
          at_release = s;
        });
    EXPECT_FALSE(runner.held());
    EXPECT_EQ(releases, 1);
    EXPECT_FALSE(moved_while_held);
    EXPECT_FALSE(time_moved_while_held);
    if (time_out) {
      // 0.4 s at 100 Hz: about 40 held samples, car 1 never commanded.
      EXPECT_GT(held_samples, 20);
      EXPECT_TRUE(at_release.hold_timed_out);
      EXPECT_EQ(at_release.cars_commanded_at_release, 1);
      EXPECT_GE(at_release.hold_s, 0.4);
    } else {
      EXPECT_EQ(held_samples, 10);  // car 1's first command comes with the 10th held sample
      EXPECT_FALSE(at_release.hold_timed_out);
      EXPECT_EQ(at_release.cars_commanded_at_release, 2);
      EXPECT_LT(at_release.hold_s, options.hold_timeout_s);
    }
    EXPECT_EQ(stats.hold_s, at_release.hold_s);
    // The plant's time starts at the release; the run lasts its duration from there.
    EXPECT_EQ(plant.start_ns(), release_ns);
    EXPECT_GE(stats.wall_s, options.duration_s);
    EXPECT_GT(free_samples, 20);
    EXPECT_GT(plant.state(0)[car::kS], s0);
    EXPECT_EQ(stats.state_samples, static_cast<uint64_t>(free_samples));
  }
}

TEST(PlantLoop, RestartAtMovesTheStartOnlyBeforeTheFirstStep) {
  Plant plant(one_car(TimeoutMode::kCoast), 1000);
  EXPECT_THROW(plant.restart_at(999), std::logic_error);
  plant.restart_at(5000);
  EXPECT_EQ(plant.start_ns(), 5000);
  EXPECT_EQ(plant.time_ns(), 5000);
  plant.step();
  EXPECT_THROW(plant.restart_at(plant.time_ns()), std::logic_error);
}

}  // namespace
}  // namespace mpog::sim
