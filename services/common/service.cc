#include "services/common/service.h"

#include <spdlog/spdlog.h>

#include <cstdio>
#include <exception>
#include <stdexcept>

#include "common/dds/participant.h"
#include "runtime/runtime.h"

namespace mpog::services {

using namespace runtime;  // NOLINT(google-build-using-namespace): the services are built on it

std::vector<ConfigKey> common_keys() {
  return {
      {"scenario", kDefaultScenario,
       "the scenario file: a NAME of deploy/scenarios/ (installed: <prefix>/share/mpog/scenarios; "
       "MPOG_SCENARIO_DIR overrides) or a PATH (docs/scenarios.md)"},
      {"log.level", "info", "trace, debug, info, warn, error, critical or off"},
      {"loop.report_period_s", "1.0",
       "how often the loop statistics are logged and refreshed in the published samples"},
      {"dds.domain", "-1",
       std::string("DDS domain 0..232 (-1: MPOG_DDS_DOMAIN, else ") + dds::kDefaultDomainIdText +
           ")"},
      {"dds.participant_profile", "",
       "participant profile of deploy/dds/mpog_qos.xml (empty: MPOG_DDS_PARTICIPANT_PROFILE, "
       "else loopback)"},
      {"dds.security.dir", "",
       "DDS Security: the PKI directory of deploy/security/make-pki.sh (empty: "
       "MPOG_DDS_SECURITY_DIR; both empty: no security); docs/operations.md"},
      {"dds.security.identity", "",
       "DDS Security: this participant's identity in that directory (empty: the service's own, "
       "e.g. car0-planner)"},
      {"rt_priority", "0",
       "SCHED_FIFO priority 1..99 of the loop thread only (0: off); a warning when not permitted"},
      {"mlockall", "false", "lock the process's memory (mlockall) before the loop"},
  };
}

namespace {
// The `scenario` key's file through `load` (a file that does not load: a ConfigError naming the
// key).
template <typename Setup>
Setup load_scenario_key(const Config& config, Setup (*load)(const std::string&)) {
  try {
    return load(config.get_string("scenario"));
  } catch (const ScenarioError& e) {
    config.fail("scenario", e.what());
  }
}
}  // namespace

MergeSetup load_service_scenario(const Config& config) {
  return load_scenario_key(config, &load_merge_setup);
}

CarsSetup load_service_cars(const Config& config) {
  return load_scenario_key(config, &load_cars_setup);
}

int service_car(const Config& config, int num_cars) {
  return static_cast<int>(config.get_int("car", 0, num_cars - 1));
}

namespace {
Strategy strategy_or(const Config& config, Strategy scenario_strategy) {
  const std::string name = config.get_string("strategy");
  if (name.empty()) return scenario_strategy;
  const std::optional<Strategy> s = parse_strategy(name);
  if (!s) config.fail("strategy", std::string("not one of ") + strategy_names());
  return *s;
}
}  // namespace

Strategy strategy_or_scenario(const Config& config, const MergeSetup& setup, int car) {
  return strategy_or(config, setup.strategy[static_cast<std::size_t>(car)]);
}

Strategy strategy_or_scenario(const Config& config, const CarsSetup& setup, int car) {
  return strategy_or(config, setup.strategy[static_cast<std::size_t>(car)]);
}

dds::ParticipantConfig participant_config(const Config& config, const std::string& name,
                                          const std::string& identity) {
  dds::ParticipantConfig pc;
  pc.domain_id = static_cast<int>(config.get_int("dds.domain", -1, 232));
  pc.participant_profile = config.get_string("dds.participant_profile");
  pc.name = name;
  pc.security_dir = config.get_string("dds.security.dir");
  const std::string named = config.get_string("dds.security.identity");
  pc.security_identity = named.empty() ? identity : named;
  return pc;
}

std::vector<ConfigKey> with_common_keys(std::vector<ConfigKey> more) {
  std::vector<ConfigKey> keys = std::move(more);
  for (ConfigKey& k : common_keys()) keys.push_back(std::move(k));
  return keys;
}

std::optional<int> start_service(Config* config, int argc, char** argv, const std::string& program,
                                 const std::string& summary) {
  try {
    config->parse_args(argc, argv);
    if (config->help_requested()) {
      std::fputs(config->help_text(program, summary).c_str(), stdout);
      return 0;
    }
    if (!config->version_text().empty()) {
      std::printf("%s\n", config->version_text().c_str());
      return 0;
    }
    if (config->completion_printed()) return 0;
    setup_logging(program, config->get_string("log.level"));
    config->get_double("loop.report_period_s", 0.05, 3600.0);
    config->get_int("dds.domain", -1, 232);
    config->get_int("rt_priority", 0, 99);
    config->get_bool("mlockall");
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "%s: %s\n", program.c_str(), e.what());
    return kConfigExitCode;
  }
  install_shutdown_handlers();
  return std::nullopt;
}

void apply_realtime(const Config& config) {
  if (config.get_bool("mlockall")) lock_memory();
  set_thread_realtime(static_cast<int>(config.get_int("rt_priority", 0, 99)));
}

int run_service(const Config& config, int (*run)(const Config&)) {
  try {
    return run(config);
  } catch (const ConfigError& e) {
    spdlog::error("{}", e.what());
    return kConfigExitCode;
  } catch (const std::invalid_argument& e) {
    spdlog::error("configuration: {}", e.what());
    return kConfigExitCode;
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
}

}  // namespace mpog::services
