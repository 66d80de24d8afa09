// mpog-planner --car K --strategy S: belief update and the strategy at 50 Hz from VehicleState and
// the car's GameModes; publishes EgoPlan and Belief (nodes/planner_node.h).
// docs/stack.md.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <exception>

#include "BeliefTopic.h"
#include "EgoPlanTopic.h"
#include "GameModesTopic.h"
#include "TrackerStatusTopic.h"
#include "VehicleStateTopic.h"
#include "common/dds/participant.h"
#include "common/dds/publisher.h"
#include "common/dds/security.h"
#include "common/dds/subscriber.h"
#include "common/dds/topics.h"
#include "idl/convert.h"
#include "nodes/setup.h"
#include "runtime/loop.h"
#include "runtime/runtime.h"
#include "services/common/service.h"

namespace {

using namespace mpog;
using namespace mpog::nodes;
using namespace mpog::runtime;
using namespace mpog::services;

template <int N>
int run_cars(const Config& c, const CarsSetup& setup) {
  const int car = service_car(c, N);
  PlannerNodeParams p = planner_params(setup, car);
  p.strategy = strategy_or_scenario(c, setup, car);
  p.inference = c.get_choice("inference", {"maxent", "naive"}) == "maxent" ? Inference::kMaxEnt
                                                                           : Inference::kNaive;
  p.plan_steps = static_cast<int>(c.get_int("plan_steps", 2, kMaxPlanPoints));
  p.stale_modes_s = c.get_double("stale_modes_s", 0.01, 60.0);
  // Processing latency (nodes/delay_line.h): 0 to the game's horizon.
  p.plan_delay_s =
      1e-3 * c.get_double("plan_delay_ms", 0.0, 1e3 * setup.scenario.horizon * setup.scenario.dt_s);
  const double rate_hz = setup.scenario.rates.planner_hz;
  const double report_s = c.get_double("loop.report_period_s", 0.05, 3600.0);

  const CarProblem<N> problem(setup.params);
  PlannerNode<N> node(&problem, p);

  dds::Participant participant(participant_config(c, "mpog-planner-" + std::to_string(p.car),
                                                  dds::car_identity(p.car, dds::kPlannerRole)));
  {
    dds::Subscriber<msg::VehicleState> states(participant, dds::kVehicleStateTopic,
                                              dds::kStateProfile);
    dds::Subscriber<msg::GameModes> modes(participant, dds::kGameModesTopic, dds::kModesProfile);
    // The trackers' statuses: a car its stack is not driving by its plan is no evidence.
    dds::Subscriber<msg::TrackerStatus> statuses(participant, dds::kTrackerStatusTopic,
                                                 dds::kTelemetryProfile);
    dds::Publisher<msg::EgoPlan> plan_pub(participant, dds::ego_plan_topic(p.car),
                                          dds::kPlanProfile);
    dds::Publisher<msg::Belief> belief_pub(participant, dds::kBeliefTopic, dds::kTelemetryProfile);
    PeriodicLoop loop(static_cast<int64_t>(1e9 / rate_hz));
    LoopReport report;
    nodes::VehicleState state;  // the DDS edge's core copies, made once
    nodes::GameModes modes_in;
    nodes::TrackerStatus status_in;
    msg::EgoPlan plan_msg;
    msg::Belief belief_msg;
    apply_realtime(c);  // this (the loop) thread only: DDS's threads exist and keep their policy
    SystemdNotifier notifier;
    notifier.ready();
    spdlog::info("car {} strategy {}, {} Hz, stale modes after {} s, plan delay {} ms", p.car,
                 to_string(p.strategy), rate_hz, p.stale_modes_s, p.plan_delay_s * 1e3);
    int64_t next_report = monotonic_ns() + static_cast<int64_t>(report_s * 1e9);
    uint8_t last_flags = 255;
    while (!shutdown_requested()) {
      if (loop.wait_next() < 0) continue;
      const int64_t now = monotonic_ns();
      const int64_t stamp = stamp_ns();  // what crosses processes is on the stamp clock
      states.take([&](const msg::VehicleState& st) {
        from_msg(st, &state);
        node.on_state(state, stamp);
      });
      modes.take([&](const msg::GameModes& m) {
        // Only ours: the topic is keyed by car and every farm publishes on it.
        if (m.car_id() != p.car) return;
        from_msg(m, &modes_in);
        node.on_modes(modes_in, stamp);
      });
      statuses.take([&](const msg::TrackerStatus& s) {
        if (s.car_id() == p.car) return;  // our own tracker's
        from_msg(s, &status_in);
        node.on_status(status_in, stamp);
      });
      if (node.tick(stamp)) {
        node.mutable_plan().loop = loop.stats().last();
        node.mutable_belief().loop = loop.stats().last();
        to_msg(node.plan(), &plan_msg);
        to_msg(node.belief(), &belief_msg);
        plan_pub.publish(plan_msg);
        belief_pub.publish(belief_msg);
        if (node.plan().flags != last_flags) {
          spdlog::info("plan flags {} (1 stale modes, 2 brake, 4 policy failed)",
                       static_cast<int>(node.plan().flags));
          last_flags = node.plan().flags;
        }
      }
      loop.end_tick();
      notifier.watchdog(now);
      if (now >= next_report) {
        loop.stats().report(now, &report);
        notifier.loop_status(report);  // STATUS=: systemctl status
        next_report = now + static_cast<int64_t>(report_s * 1e9);
        const auto& b = node.belief();
        spdlog::info(
            "loop {:.1f} Hz, misses {}/{}, compute p50 {:.3f} ms p99 {:.3f} ms max {:.3f} ms; "
            "modes {}, belief [{:.3f}], bad states {}, bad modes {}, failed LQ passes {}, "
            "no-evidence updates {}",
            report.rate_hz, report.deadline_misses, report.ticks, report.compute_p50_s * 1e3,
            report.compute_p99_s * 1e3, report.compute_max_s * 1e3, node.modes_received(),
            fmt::join(b.probability.begin(), b.probability.begin() + b.num_modes, ", "),
            node.bad_states(), node.bad_modes(), node.failed_passes(), b.no_evidence_updates);
      }
    }
    notifier.stopping();
    spdlog::info("stopping: {} ticks, {} deadline misses", loop.stats().ticks(),
                 loop.stats().deadline_misses());
  }
  return 0;
}

// The scenario's number of cars picks the game's (compiled for 2..kMaxPlayers).
int run(const Config& c) {
  const CarsSetup setup = load_service_cars(c);
  return with_num_cars(static_cast<int>(setup.params.cars.size()),
                       [&](auto cars) { return run_cars<decltype(cars)::value>(c, setup); });
}

}  // namespace

int main(int argc, char** argv) {
  Config config(with_common_keys({
      {"car", "0", "which car (0 to the scenario's cars - 1)"},
      {"strategy", "", "mpogames, ml, noinf, yield or noyield; empty: the scenario's"},
      {"inference", "maxent", "maxent (the modes' MaxEnt policies) or naive (positions)"},
      {"plan_steps", "20", "EgoPlan points at the game's dt (0.05 s): 20 = 1 s"},
      {"stale_modes_s", "0.5",
       "GameModes older than this: follow the last plan's tail, then brake"},
      {"plan_delay_ms", "0",
       "processing latency: each EgoPlan published this long after it was built, at the next "
       "tick from then (0 to the scenario's horizon T dt)"},
  }));
  if (auto code = start_service(&config, argc, argv, "mpog-planner",
                                "Belief over the modes and the chosen strategy; publishes "
                                "EgoPlan and Belief.")) {
    return *code;
  }
  return run_service(config, run);
}
