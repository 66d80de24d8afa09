// mpog-tracker --car K --can URI: tracks the car's EgoPlan with its own VehicleState and drives
// its VESC over CAN (nodes/tracker_node.h); publishes TrackerStatus. Event-driven: a
// tick per new own state (lowest state-to-command latency), and a fallback tick when none came
// for 1.5 periods (the watchdog keeps running without states). A deadline miss is a tick that
// ended more than one period after what triggered it. docs/stack.md.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <exception>

#include "EgoPlanTopic.h"
#include "TrackerStatusTopic.h"
#include "VehicleStateTopic.h"
#include "common/dds/participant.h"
#include "common/dds/publisher.h"
#include "common/dds/security.h"
#include "common/dds/subscriber.h"
#include "common/dds/topics.h"
#include "hw/can_bus.h"
#include "hw/vesc_client.h"
#include "idl/convert.h"
#include "nodes/setup.h"
#include "runtime/runtime.h"
#include "services/common/service.h"

namespace {

// The explicit resume command: SIGUSR1 (systemctl kill -s SIGUSR1 mpog-tracker@K). The handler
// only sets a flag; the loop hands it to the node.
std::atomic<bool> g_resume{false};
void on_resume_signal(int) {
  g_resume.store(true);
}

using namespace mpog;
using namespace mpog::nodes;
using namespace mpog::runtime;
using namespace mpog::services;

int run(const Config& c) {
  const MergeSetup setup = load_service_scenario(c);
  const int car = service_car(c, setup.num_cars());
  // The vehicle (wheelbase, steering limit, VESC id and conversions) is the scenario's.
  TrackerParams p = tracker_params(setup, car);
  p.lookahead_s = c.get_double("lookahead_s", 0.01, 5.0);
  p.min_lookahead_m = c.get_double("min_lookahead_m", 0.01, 10.0);
  p.speed_lead_s = c.get_double("speed_lead_s", 0.0, 1.0);
  p.plan_timeout_s = c.get_double("plan_timeout_s", 0.001, 10.0);
  p.state_timeout_s = c.get_double("state_timeout_s", 0.001, 10.0);
  p.brake_decel_mps2 = c.get_double("brake_decel_mps2", 0.1, 20.0);
  p.max_speed_mps = c.get_double("max_speed_mps", 0.1, kMaxPlausibleSpeedMps);
  p.resume_fresh_plans = static_cast<int>(c.get_int("resume_fresh_plans", 1, 1000));
  p.max_clock_skew_s = c.get_double("max_clock_skew_s", 0.0, 1.0);
  // Actuation latency (nodes/delay_line.h): 0 to the game's horizon.
  p.command_delay_s = 1e-3 * c.get_double("command_delay_ms", 0.0, 1e3 * p.horizon_s);
  const double rate_hz = setup.scenario.rates.state_hz;  // the fallback tick's
  hw::VescClientConfig v = vesc_client_config(setup, car);
  if (c.get_int("vesc.controller_id", -1, 254) >= 0) {
    v.controller_id = static_cast<uint8_t>(c.get_int("vesc.controller_id", 0, 254));
  }
  const std::string uri = c.get_string("can");
  const double report_s = c.get_double("loop.report_period_s", 0.05, 3600.0);

  MonotonicClock clock;     // the VESC's feedback freshness: local
  const StampClock stamps;  // the node's: stamps and ages of samples that cross processes
  std::unique_ptr<hw::CanBus> bus;
  try {
    bus = hw::open_can_bus(uri);
  } catch (const std::invalid_argument& e) {
    c.fail("can", e.what());
  }
  bus->set_filters(hw::vesc_feedback_filters(v.controller_id));
  hw::VescClient vesc(bus.get(), v, &clock);
  TrackerNode node(p, &vesc, &stamps);

  dds::Participant participant(participant_config(c, "mpog-tracker-" + std::to_string(p.car),
                                                  dds::car_identity(p.car, dds::kTrackerRole)));
  {
    dds::Subscriber<msg::VehicleState> states(participant, dds::kVehicleStateTopic,
                                              dds::kStateProfile);
    dds::Subscriber<msg::EgoPlan> plans(participant, dds::ego_plan_topic(p.car), dds::kPlanProfile);
    dds::Publisher<msg::TrackerStatus> status_pub(participant, dds::kTrackerStatusTopic,
                                                  dds::kTelemetryProfile);
    // The other cars' trackers: a car its own tracker is stopping is an obstacle for ours.
    dds::Subscriber<msg::TrackerStatus> peers(participant, dds::kTrackerStatusTopic,
                                              dds::kTelemetryProfile);
    const int64_t period_ns = static_cast<int64_t>(1e9 / rate_hz);
    const int64_t fallback_ns = period_ns * 3 / 2;
    LoopStatistics stats(period_ns, static_cast<int>(4 * rate_hz * report_s) + 16);
    LoopReport report;
    nodes::VehicleState state;  // the DDS edge's core copies, made once
    nodes::EgoPlan plan_in;
    nodes::TrackerStatus peer_in;
    msg::TrackerStatus status_msg;
    std::signal(SIGUSR1, on_resume_signal);
    apply_realtime(c);  // this (the loop) thread only: DDS's threads exist and keep their policy
    SystemdNotifier notifier;
    notifier.ready();
    spdlog::info("car {} on {} (VESC id {}), {} Hz, plan timeout {} s", p.car, bus->name(),
                 v.controller_id, rate_hz, p.plan_timeout_s);
    int64_t last_tick = monotonic_ns();
    int64_t next_report = last_tick + static_cast<int64_t>(report_s * 1e9);
    uint8_t last_wd = 255;
    while (!shutdown_requested()) {
      const int64_t now = monotonic_ns();
      const int64_t wait_ns = std::max<int64_t>(0, last_tick + fallback_ns - now);
      states.wait(std::chrono::nanoseconds(wait_ns));
      bool fresh = false;
      states.take([&](const msg::VehicleState& s) {
        from_msg(s, &state);
        fresh = node.on_state(state) || fresh;
      });
      plans.take([&](const msg::EgoPlan& plan) {
        from_msg(plan, &plan_in);
        const WriterId writer = plans.last_writer();
        node.on_plan(plan_in, &writer);
      });
      peers.take([&](const msg::TrackerStatus& s) {
        if (s.car_id() == p.car) return;  // our own, echoed by the keyed topic
        from_msg(s, &peer_in);
        node.on_peer_status(peer_in);
      });
      const int64_t t = monotonic_ns();
      if (!fresh && t < last_tick + fallback_ns) continue;
      if (g_resume.exchange(false)) {
        spdlog::info("resume command (SIGUSR1)");
        node.request_resume();
      }
      node.tick();
      const hw::CanBusStats cs = bus->stats();
      nodes::TrackerStatus& st = node.mutable_status();
      st.can_rx_frames = cs.rx_frames;
      st.can_tx_frames = cs.tx_frames;
      st.can_errors = cs.tx_drops + cs.io_errors + cs.error_frames + cs.malformed;
      st.loop = stats.last();
      to_msg(st, &status_msg);
      status_pub.publish(status_msg);
      const int64_t end = monotonic_ns();
      // Deadline: one period after what triggered the tick (a new state, or the fallback timer).
      stats.record(t, end, t + period_ns);
      last_tick = t;
      notifier.watchdog(end);
      if (st.watchdog != last_wd) {
        spdlog::info("watchdog: {}", static_cast<int>(st.watchdog));
        last_wd = st.watchdog;
      }
      if (end >= next_report) {
        stats.report(end, &report);
        notifier.loop_status(report);  // STATUS=: systemctl status
        next_report = end + static_cast<int64_t>(report_s * 1e9);
        spdlog::info(
            "loop {:.1f} Hz, misses {}/{}, compute p50 {:.3f} ms p99 {:.3f} ms max {:.3f} ms; "
            "state->CAN {:.3f} ms; commands {}, bad states {}, bad plans {}, watchdog {}",
            report.rate_hz, report.deadline_misses, report.ticks, report.compute_p50_s * 1e3,
            report.compute_p99_s * 1e3, report.compute_max_s * 1e3,
            static_cast<double>(st.state_to_command_ns) * 1e-6, st.commands_sent, st.bad_states,
            st.bad_plans, static_cast<int>(st.watchdog));
      }
    }
    notifier.stopping();
    // Leave the car stopped: one last zero-speed command.
    vesc.set_speed(0.0);
    spdlog::info("stopping: {} ticks, {} deadline misses", stats.ticks(), stats.deadline_misses());
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Config config(with_common_keys({
      {"car", "0", "which car (0 to the scenario's cars - 1)"},
      {"can", "udp://239.0.0.1:20000",
       "CAN bus URI: socketcan:IFACE, udp://GROUP:PORT, udp://LOCAL_IP:PORT/REMOTE_IP:PORT, "
       "mem:NAME"},
      {"lookahead_s", "0.3", "pure pursuit target: the plan's point this far ahead in time"},
      {"min_lookahead_m", "0.3", "... and at least this far from the car"},
      {"speed_lead_s", "0.15",
       "speed command: the plan's speed this far ahead (the motor's speed lag)"},
      {"plan_timeout_s", "0.2", "watchdog: a plan older than this stops the car"},
      {"state_timeout_s", "0.1", "no own VehicleState for this long stops the car"},
      {"brake_decel_mps2", "2.5", "deceleration of the stop ramp"},
      {"max_speed_mps", "3.5", "speed command limit"},
      {"resume_fresh_plans", "10",
       "a latched watchdog stop resumes after this many consecutive fresh plans"},
      {"max_clock_skew_s", "0.05",
       "the largest offset between this tracker's clock and a sender's that staleness checks "
       "tolerate (samples stamped further ahead are counted and warned about)"},
      {"command_delay_ms", "0",
       "actuation latency: each VESC command sent this long after it was decided (0 to the "
       "scenario's horizon T dt)"},
      {"vesc.controller_id", "-1", "the car's VESC CAN id (-1: the scenario's vesc_id)"},
  }));
  if (auto code = start_service(&config, argc, argv, "mpog-tracker",
                                "Tracks the car's EgoPlan and drives its VESC over CAN.")) {
    return *code;
  }
  return run_service(config, run);
}
