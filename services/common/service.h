// The start of every service main: the common config keys, --help, config errors (exit code 2,
// naming the key and value), logging and the shutdown handlers.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "common/car_setup.h"
#include "common/dds/participant.h"
#include "common/merge_scenario.h"
#include "runtime/config.h"

namespace mpog::services {

using runtime::Config;
using runtime::ConfigError;
using runtime::ConfigKey;
using runtime::kConfigExitCode;

// Keys every service accepts: scenario, log.level, loop.report_period_s, dds.domain,
// dds.participant_profile, dds.security.dir, dds.security.identity, rt_priority, mlockall.
std::vector<ConfigKey> common_keys();
// The scenario named by the `scenario` key, loaded (a file that does not load is a ConfigError
// naming the key, the file, its line, key and value: exit code 2).
MergeSetup load_service_scenario(const Config& config);
// The same scenario as a game of N cars (the farm's and the planner's; common/car_setup.h).
CarsSetup load_service_cars(const Config& config);
// The `car` key, checked against the scenario's cars (a ConfigError naming the range).
int service_car(const Config& config, int num_cars);
// The `strategy` key's strategy, or the scenario's for `car` when the key is empty.
Strategy strategy_or_scenario(const Config& config, const MergeSetup& setup, int car);
Strategy strategy_or_scenario(const Config& config, const CarsSetup& setup, int car);

// The service's DDS participant from the common keys dds.domain, dds.participant_profile,
// dds.security.dir and dds.security.identity (empty: `identity`, the service's own identity,
// e.g. dds::car_identity(car, dds::kPlannerRole)), announced as `name`.
dds::ParticipantConfig participant_config(const Config& config, const std::string& name,
                                          const std::string& identity);

// Appends `more` to the common keys.
std::vector<ConfigKey> with_common_keys(std::vector<ConfigKey> more);

// Parses argv into *config; on --help prints the help to stdout and returns 0; on a ConfigError
// prints it to stderr and returns kConfigExitCode; otherwise sets up logging (named `program`) and
// the SIGINT/SIGTERM handlers and returns nullopt (carry on).
std::optional<int> start_service(Config* config, int argc, char** argv, const std::string& program,
                                 const std::string& summary);

// Runs a service's body and maps what escapes it to the exit code: a ConfigError or a
// std::invalid_argument (a bad value found while building the node) is logged and gives
// kConfigExitCode, any other exception is logged and gives 1.
int run_service(const Config& config, int (*run)(const Config&));

// The loop thread's real-time setup from rt_priority and mlockall (runtime.h): call on the loop
// thread once the DDS entities exist, before the loop. Failures are warnings, never fatal.
void apply_realtime(const Config& config);

}  // namespace mpog::services
