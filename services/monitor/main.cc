// mpog-monitor: records a merge from the topics (VehicleState, Belief, EgoPlan, GameModes,
// TrackerStatus) and prints its outcome as one JSON object with mpog-sim merge --json's fields,
// plus the stack's statistics (nodes/merge_recorder.h), for the scenario's 2 to kMaxPlayers cars.
// Ends after duration_s from the first joint state (a state of every car), end_after_merged_s
// after every car merged, or on SIGINT/SIGTERM. That is `mpog-monitor merge [--key value ...]`,
// also without the word (the launcher's invocation). `mpog-monitor list | echo | hz | delay`
// watch the topics live (services/monitor/inspect.h); `mpog-monitor record | play` record them to
// an MCAP file and replay it (services/monitor/record.h); `mpog-monitor serve` serves them to a
// browser and to Foxglove (services/monitor/serve.h); `mpog-monitor claim-domain -- CMD` runs CMD
// in a DDS domain of its own (services/monitor/claim.h).
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <exception>
#include <memory>
#include <vector>

#include "BeliefTopic.h"
#include "EgoPlanTopic.h"
#include "GameModesTopic.h"
#include "TrackerStatusTopic.h"
#include "VehicleStateTopic.h"
#include "cli/app.h"
#include "common/dds/participant.h"
#include "common/dds/security.h"
#include "common/dds/subscriber.h"
#include "common/dds/topics.h"
#include "idl/convert.h"
#include "nodes/merge_recorder.h"
#include "runtime/runtime.h"
#include "services/common/service.h"
#include "services/monitor/claim.h"
#include "services/monitor/inspect.h"
#include "services/monitor/record.h"
#include "services/monitor/serve.h"

namespace {

using namespace mpog;
using namespace mpog::nodes;
using namespace mpog::runtime;
using namespace mpog::services;

// The default command's name (also without the word).
constexpr const char* kMergeCommand = "merge";

int run(const Config& c) {
  const MergeSetup setup = load_service_scenario(c);
  RecorderParams p;
  p.num_cars = setup.num_cars();
  p.order_keys = order_keys(cars_setup(setup.scenario).params);
  p.car_radius_m = setup.scenario.vehicle.radius_m;
  p.oscillation_rate_hz = setup.scenario.rates.planner_hz;  // as mpog-sim samples it
  p.freeze_speed_mps = c.get_double("freeze_speed_mps", 0.0, 10.0);
  p.merged_margin_m = c.get_double("merged_margin_m", 0.0, 100.0);
  const double duration_s = c.get_double("duration_s", 0.1, 3600.0);
  const double after_merged_s = c.get_double("end_after_merged_s", 0.0, 3600.0);
  const double start_timeout_s = c.get_double("start_timeout_s", 0.1, 3600.0);
  const double state_silence_s = c.get_double("state_silence_s", 0.05, 3600.0);
  double wall_timeout_s = c.get_double("wall_timeout_s", 0.0, 86400.0);
  if (wall_timeout_s == 0.0) wall_timeout_s = start_timeout_s + duration_s + 10.0;
  const std::string out_path = c.get_string("out");

  MergeRecorder monitor(setup.road, p);
  dds::Participant participant(participant_config(c, "mpog-monitor", dds::kMonitorIdentity));
  int rc = 0;
  {
    dds::Subscriber<msg::VehicleState> states(participant, dds::kVehicleStateTopic,
                                              dds::kStateProfile);
    dds::Subscriber<msg::Belief> beliefs(participant, dds::kBeliefTopic, dds::kTelemetryProfile);
    // EgoPlan: a topic per car (common/dds/topics.h).
    std::vector<std::unique_ptr<dds::Subscriber<msg::EgoPlan>>> plans;
    for (int car = 0; car < p.num_cars; ++car) {
      plans.push_back(std::make_unique<dds::Subscriber<msg::EgoPlan>>(
          participant, dds::ego_plan_topic(car), dds::kPlanProfile));
    }
    dds::Subscriber<msg::GameModes> modes(participant, dds::kGameModesTopic, dds::kModesProfile);
    dds::Subscriber<msg::TrackerStatus> trackers(participant, dds::kTrackerStatusTopic,
                                                 dds::kTelemetryProfile);
    // The DDS edge's core copies, made once.
    nodes::VehicleState state;
    nodes::Belief belief;
    nodes::EgoPlan plan;
    nodes::GameModes game_modes;
    nodes::TrackerStatus tracker;
    SystemdNotifier notifier;
    notifier.ready();
    const int64_t begin = monotonic_ns();
    int64_t merged_at = -1;
    int64_t last_state_at = -1;
    // STATUS= every second (systemctl status, under a unit of its own): what the recording waits
    // for, or how far it is. The monitor's loop waits on samples, it keeps no deadlines.
    int64_t next_status = begin;
    auto send_status = [&](int64_t now) {
      if (!notifier.enabled() || now < next_status) return;
      next_status = now + 1000000000LL;
      notifier.send(
          monitor.started()
              ? fmt::format("STATUS=merge: recording {:.1f} s of {} s, {}", monitor.elapsed_s(),
                            duration_s,
                            monitor.all_merged() ? "every car merged" : "not every car merged yet")
              : fmt::format("STATUS=merge: waiting for a VehicleState of each of the {} "
                            "cars ({:.1f} s of start_timeout_s {} s)",
                            p.num_cars, static_cast<double>(now - begin) * 1e-9, start_timeout_s));
    };
    while (!shutdown_requested()) {
      states.wait(std::chrono::milliseconds(5));
      states.take([&](const msg::VehicleState& s) {
        from_msg(s, &state);
        monitor.on_state(state);
        last_state_at = monotonic_ns();
      });
      beliefs.take([&](const msg::Belief& b) {
        from_msg(b, &belief);
        monitor.on_belief(belief);
      });
      for (auto& car_plans : plans) {
        car_plans->take([&](const msg::EgoPlan& q) {
          from_msg(q, &plan);
          monitor.on_plan(plan);
        });
      }
      modes.take([&](const msg::GameModes& m) {
        from_msg(m, &game_modes);
        monitor.on_modes(game_modes);
      });
      trackers.take([&](const msg::TrackerStatus& t) {
        from_msg(t, &tracker);
        monitor.on_tracker_status(tracker);
      });
      const int64_t now = monotonic_ns();
      send_status(now);
      // The monitor's own limits, so that whoever waits for it always gets an answer: wall time
      // (whatever the samples say) and, once the run has started, the states going silent (the
      // plant, or the network to it, died).
      if (static_cast<double>(now - begin) * 1e-9 > wall_timeout_s) {
        spdlog::error("the run did not end within wall_timeout_s = {} s", wall_timeout_s);
        monitor.set_end_reason("wall_timeout");
        rc = 1;
        break;
      }
      if (monitor.started() && static_cast<double>(now - last_state_at) * 1e-9 > state_silence_s) {
        spdlog::error("no VehicleState for {} s (state_silence_s): the plant stopped publishing",
                      state_silence_s);
        monitor.set_end_reason("state_silence");
        rc = 1;
        break;
      }
      if (!monitor.started()) {
        if (static_cast<double>(now - begin) * 1e-9 > start_timeout_s) {
          spdlog::error("no VehicleState of every car within {} s", start_timeout_s);
          monitor.set_end_reason("start_timeout");
          rc = 1;
          break;
        }
        continue;
      }
      if (monitor.elapsed_s() >= duration_s) break;
      if (monitor.all_merged()) {
        if (merged_at < 0) merged_at = now;
        if (static_cast<double>(now - merged_at) * 1e-9 >= after_merged_s) break;
      }
    }
  }
  const std::string json = monitor.json();
  if (out_path.empty()) {
    std::printf("%s\n", json.c_str());
  } else {
    std::FILE* f = std::fopen(out_path.c_str(), "w");
    if (f == nullptr) {
      spdlog::error("cannot write {}", out_path);
      return 1;
    }
    std::fprintf(f, "%s\n", json.c_str());
    std::fclose(f);
  }
  return rc;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc >= 2 && std::strcmp(argv[1], mpog::cli::kCompletionOption) == 0) {
    // `mpog-monitor <TAB>` (deploy/completion/mpog.bash): the commands, then (start_service
    // below prints them) the merge's options.
    std::puts(kMergeCommand);
    for (const char* c : mpog::services::kInspectCommands) std::puts(c);
    for (const char* c : mpog::services::kRecordCommands) std::puts(c);
    std::puts(mpog::services::kServeCommand);
    std::puts(mpog::services::kClaimDomainCommand);
  }
  if (argc >= 2 && mpog::services::is_inspect_command(argv[1])) {
    return mpog::services::run_inspect(argc - 1, argv + 1);
  }
  if (argc >= 2 && mpog::services::is_record_command(argv[1])) {
    return mpog::services::run_record_command(argc - 1, argv + 1);
  }
  if (argc >= 2 && mpog::services::is_serve_command(argv[1])) {
    return mpog::services::run_serve(argc - 1, argv + 1);
  }
  if (argc >= 2 && mpog::services::is_claim_domain_command(argv[1])) {
    return mpog::services::run_claim_domain(argc - 1, argv + 1);
  }
  if (argc >= 2 && std::strcmp(argv[1], kMergeCommand) == 0) {
    // `merge` is the default command: drop the word and parse the rest as before.
    argv[1] = argv[0];
    ++argv;
    --argc;
  }
  Config config(with_common_keys({
      {"duration_s", "12", "stop this long after the first joint state"},
      {"end_after_merged_s", "0.5", "stop this long after every car merged"},
      {"start_timeout_s", "30", "fail (exit 1) when no state of every car arrives by then"},
      {"state_silence_s", "2", "fail (exit 1) when the states stop this long after the start"},
      {"wall_timeout_s", "0",
       "fail (exit 1) after this much wall time whatever the samples do (0: start_timeout_s + "
       "duration_s + 10)"},
      {"freeze_speed_mps", "0.1", "freeze: a car slower than this before the merge point"},
      {"merged_margin_m", "0.5", "merged: this far past the merge point"},
      {"out", "", "write the JSON here (empty: stdout)"},
  }));
  if (auto code =
          start_service(&config, argc, argv, "mpog-monitor",
                        "Records a merge from the topics; prints its outcome as JSON. (Also: "
                        "mpog-monitor list | echo | hz | delay | record | play | serve | "
                        "claim-domain --help.)")) {
    return *code;
  }
  return run_service(config, run);
}
