// mpog-ne-farm --car K: solves car K's modes at 10 Hz from the latest VehicleStates on the core's
// thread pool and publishes GameModes (nodes/farm_node.h). docs/stack.md.
#include <spdlog/spdlog.h>

#include <exception>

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
  FarmParams p = farm_params(setup, car);
  p.strategy = strategy_or_scenario(c, setup, car);
  if (c.get_double("base_age_s", -1.0, 1.0) >= 0) p.base_age_s = c.get_double("base_age_s", 0, 1);
  p.fix_stopped_cars = c.get_bool("fix_stopped_cars");
  p.spread_first_solves = c.get_bool("spread_first_solves");
  p.first_solve_iterations_per_tick =
      static_cast<int>(c.get_int("first_solve_iterations_per_tick", 0, 100000));
  p.tick_iterations = static_cast<int>(c.get_int("tick_iterations", 0, 100000));
  p.status_timeout_s = c.get_double("status_timeout_s", 0.01, 10.0);
  const int threads = static_cast<int>(c.get_int("threads", 1, 16));
  const double rate_hz = setup.scenario.rates.farm_hz;
  const double report_s = c.get_double("loop.report_period_s", 0.05, 3600.0);

  const CarProblem<N> problem(setup.params);
  ThreadPool pool(threads);
  FarmNode<N> node(&problem, p, &pool);
  MonotonicClock clock;

  dds::Participant participant(participant_config(c, "mpog-ne-farm-" + std::to_string(p.car),
                                                  dds::car_identity(p.car, dds::kFarmRole)));
  {
    dds::Subscriber<msg::VehicleState> states(participant, dds::kVehicleStateTopic,
                                              dds::kStateProfile);
    dds::Publisher<msg::GameModes> modes_pub(participant, dds::kGameModesTopic, dds::kModesProfile);
    // The other cars' trackers: a car its own stack is stopping is solved as a fixed obstacle.
    dds::Subscriber<msg::TrackerStatus> peers(participant, dds::kTrackerStatusTopic,
                                              dds::kTelemetryProfile);
    PeriodicLoop loop(static_cast<int64_t>(1e9 / rate_hz));
    LoopReport report;
    nodes::VehicleState state;  // the DDS edge's core copies, made once
    nodes::TrackerStatus peer_in;
    msg::GameModes modes_msg;
    apply_realtime(c);  // this (the loop) thread only: DDS's threads exist and keep their policy
    SystemdNotifier notifier;
    notifier.ready();
    spdlog::info("car {} strategy {} ({} modes), {} Hz, {} threads", p.car, to_string(p.strategy),
                 node.solver().num_modes(), rate_hz, threads);
    int64_t next_report = monotonic_ns() + static_cast<int64_t>(report_s * 1e9);
    uint64_t published = 0, invalid = 0;
    while (!shutdown_requested()) {
      if (loop.wait_next() < 0) continue;
      const int64_t now = monotonic_ns();
      const int64_t stamp = stamp_ns();  // what crosses processes is on the stamp clock
      states.take([&](const msg::VehicleState& st) {
        from_msg(st, &state);
        node.on_state(state, stamp);
      });
      peers.take([&](const msg::TrackerStatus& st) {
        from_msg(st, &peer_in);
        node.on_status(peer_in, stamp);
      });
      if (node.tick(stamp, clock)) {
        node.mutable_modes().loop = loop.stats().last();
        to_msg(node.modes(), &modes_msg);
        if (modes_pub.publish(modes_msg)) ++published;
        for (int z = 0; z < node.modes().num_modes; ++z) {
          invalid += node.modes().modes[static_cast<std::size_t>(z)].valid ? 0 : 1;
        }
      }
      loop.end_tick();
      notifier.watchdog(now);
      if (now >= next_report) {
        loop.stats().report(now, &report);
        notifier.loop_status(report);  // STATUS=: systemctl status
        next_report = now + static_cast<int64_t>(report_s * 1e9);
        spdlog::info(
            "loop {:.1f} Hz, misses {}/{}, solve p50 {:.3f} ms p99 {:.3f} ms max {:.3f} ms; "
            "published {}, invalid modes {}, bad states {}",
            report.rate_hz, report.deadline_misses, report.ticks, report.compute_p50_s * 1e3,
            report.compute_p99_s * 1e3, report.compute_max_s * 1e3, published, invalid,
            node.bad_states());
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
      {"car", "0", "which car's game (0 to the scenario's cars - 1)"},
      {"strategy", "",
       "the car's strategy (decides which modes: mpogames/ml solve every passing order); "
       "empty: the scenario's"},
      {"threads", "1", "thread-pool size for the modes' solves"},
      {"fix_stopped_cars", FarmParams{}.fix_stopped_cars ? "true" : "false",
       "solve a car its own stack is stopping (its TrackerStatus), or whose tracker is silent, as "
       "a fixed obstacle braking to a standstill (false: a player, as in the paper)"},
      {"spread_first_solves", FarmParams{}.spread_first_solves ? "true" : "false",
       "spread each mode's first (cold) solve over ticks at the iterations-per-solve cap and "
       "publish once every mode has its first solution (false: the whole first solve in one "
       "tick)"},
      {"first_solve_iterations_per_tick",
       fmt::format("{}", FarmParams{}.first_solve_iterations_per_tick),
       "with spread_first_solves: the iLQR iterations all modes' spread first solves get together "
       "in one tick (0: no limit beyond the per-solve cap of each)"},
      {"tick_iterations", fmt::format("{}", FarmParams{}.tick_iterations),
       "the iLQR iterations of one tick over every mode's warm solve, re-solve and retry "
       "(0: no budget; else at least the number of modes)"},
      {"status_timeout_s", fmt::format("{}", FarmParams{}.status_timeout_s),
       "a car whose TrackerStatus is older than this (after a first one) counts as stopped"},
      {"base_age_s", "-1",
       "solve from the joint state this much older than the newest (-1: one planner period of "
       "the scenario)"},
  }));
  if (auto code = start_service(&config, argc, argv, "mpog-ne-farm",
                                "Solves the car's local Nash equilibria (modes); publishes "
                                "GameModes.")) {
    return *code;
  }
  return run_service(config, run);
}
