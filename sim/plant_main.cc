// mpog-plant: the mock plant. Simulates every car of the merge in real time — an emulated VESC on
// each CAN-driven car's bus, the kinematic bicycle at --rate-hz, scripted cars — and publishes
// every car's VehicleState over DDS like a motion-capture system. See --help and docs/plant.md.
#include <spdlog/spdlog.h>
#include <sys/resource.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "VehicleStateTopic.h"
#include "cli/app.h"
#include "common/dds/participant.h"
#include "common/dds/publisher.h"
#include "common/dds/security.h"
#include "common/dds/topics.h"
#include "common/merge_scenario.h"
#include "idl/convert.h"
#include "runtime/log_format.h"
#include "runtime/runtime.h"
#include "sim/plant.h"
#include "sim/plant_runner.h"

namespace mpog::sim {
namespace {

using cli::kExitFailure;
using cli::kExitOk;
using cli::kExitUsage;

constexpr const char* kDescription =
    "Simulates every car of a scenario in real time: per CAN-driven car an emulated VESC on that\n"
    "car's bus (its controller id), the kinematic bicycle integrated at --rate-hz, STATUS frames "
    "at\n"
    "--status-rate-hz; every car's VehicleState published over DDS (topic mpog/vehicle_state) at\n"
    "--state-rate-hz. Events (timeouts, merge-point passes, collisions) are logged. A car with no\n"
    "bus follows its --script/--profile (or holds its start speed, wheels straight).\n";

constexpr const char* kFooter =
    "Run it on the user-space bus (cannelloni UDP on loopback multicast, any machine):\n"
    "  build/bin/mpog-plant --car 0:udp://239.0.0.1:20000 --car 1:udp://239.0.0.1:20000 --stats\n"
    "  build/bin/mpog-can dump udp://239.0.0.1:20000 --decode-vesc     # watch it\n"
    "  build/bin/mpog-vesc-drive udp://239.0.0.1:20000 --id 0 --speed 1 --duration-s 3\n"
    "On kernel SocketCAN (a vcan where the kernel has it; tests/vcan/ boots one in qemu here):\n"
    "  ip link add dev vcan0 type vcan && ip link set vcan0 up\n"
    "  build/bin/mpog-plant --cars 1 --car 0:socketcan:vcan0 --vesc-id 0:23 --stats\n"
    "  candump -ta vcan0      # STATUS of VESC 23: 00000917 [8] ...\n"
    "\n"
    "DDS: domain from MPOG_DDS_DOMAIN (default @DOMAIN@), participant profile from\n"
    "MPOG_DDS_PARTICIPANT_PROFILE (default loopback); DDS Security when MPOG_DDS_SECURITY_DIR\n"
    "names a PKI directory (identity 'plant'; docs/operations.md). Exit codes: 0 done, 1 runtime\n"
    "failure (a bus or DDS could not be opened), 2 usage error (also bad DDS Security\n"
    "credentials).\n";

struct UsageError : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

std::atomic<bool> g_stop{false};
void on_signal(int) {
  g_stop.store(true);
}

double parse_double(const std::string& flag, const char* text) {
  if (text == nullptr) throw UsageError(flag + " needs a value");
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(text, &end);
  if (end == text || *end != '\0' || errno != 0 || !std::isfinite(v)) {
    throw UsageError(flag + ": not a finite number: '" + text + "'");
  }
  return v;
}

double parse_non_negative(const std::string& flag, const char* text) {
  const double v = parse_double(flag, text);
  if (v < 0.0) throw UsageError(flag + " must be >= 0, got '" + std::string(text) + "'");
  return v;
}

// "CAR:REST" (split at the first ':').
std::pair<int, std::string> parse_car_arg(const std::string& flag, const char* text) {
  if (text == nullptr) throw UsageError(flag + " needs CAR:VALUE");
  const std::string s = text;
  const auto colon = s.find(':');
  if (colon == std::string::npos || colon + 1 >= s.size()) {
    throw UsageError(flag + ": expected CAR:VALUE, got '" + s + "'");
  }
  const int car = static_cast<int>(cli::to_int(s.substr(0, colon), 0, PlantConfig::kMaxCars - 1));
  return {car, s.substr(colon + 1)};
}

struct Options {
  std::string scenario = kDefaultScenario;
  uint64_t seed = 0;  // jittered starts (0: as the scenario writes them)
  int cars = 0;       // 0: every car of the scenario
  std::map<int, std::string> bus_uri;
  std::map<int, int> vesc_id;
  std::map<int, SpeedProfile> script;
  double start_distance_m = NAN;  // NaN: the scenario's starts
  double start_speed_mps = NAN;
  double rate_hz = NAN;  // NaN: the scenario's rates
  double state_rate_hz = NAN;
  double status_rate_hz = 50.0;
  double duration_s = 0.0;
  double timeout_ms = NAN;                  // NaN: the scenario's [vehicle] vesc_timeout_s
  std::optional<TimeoutMode> timeout_mode;  // unset: brake when the scenario's current is > 0
  double brake_current_a = NAN;             // NaN: the scenario's vesc_timeout_brake_current_a
  double speed_tau_ms = 150.0;
  double servo_tau_ms = 50.0;
  bool stats = false;
  std::string trace;
  bool dds = true;
  int wait_readers = 0;        // hold the start until this many VehicleState readers matched
  bool wait_commands = false;  // ... and then until every car on a bus has a motor command
  double wait_timeout_s = sim::kDefaultHoldTimeoutS;
  bool status_on_command = false;
  bool print_cars = false;
  std::string log_level = "info";
};

// Parses the command line into *out. std::nullopt: run; otherwise the exit code (after --help,
// --version, --completion-words or a CLI11 usage error, printed). The values' own checks throw
// UsageError.
std::optional<int> parse_options(int argc, char** argv, Options* out) {
  Options& o = *out;
  auto app_ptr = cli::make_app("mpog-plant", kDescription);
  CLI::App& app = *app_ptr;
  app.footer(dds::with_default_domain(kFooter));
  cli::value(
      app, "--scenario", "NAME|PATH",
      "the scenario file (default merge2: deploy/scenarios/, docs/scenarios.md): lanes, the cars' "
      "lanes, starts and VESC ids, the rates and the vehicle (wheelbase, radius, VESC conversions)",
      [&](const std::string&, const char* next) { o.scenario = next; })
      ->group("Scenario and cars");
  cli::value(app, "--seed", "N",
             "the starts jittered by the scenario's amplitudes (default 0: none)",
             [&](const std::string&, const char* next) {
               o.seed = static_cast<uint64_t>(cli::to_int(next, 0, 1L << 62));
             })
      ->group("Scenario and cars");
  cli::value(app, "--cars", "N", "the scenario's cars 0..N-1 (default: every car of the scenario)",
             [&](const std::string&, const char* next) {
               o.cars = static_cast<int>(cli::to_int(next, 1, PlantConfig::kMaxCars));
             })
      ->group("Scenario and cars");
  cli::value(app, "--car", "CAR:URI",
             "car CAR's VESC is on bus URI: socketcan:IFACE | udp://GROUP:PORT | "
             "udp://LOCAL_IP:PORT/REMOTE_IP:PORT (point to point, as cannelloni's) | mem:NAME "
             "(repeatable; cars may share a bus with distinct ids)",
             [&](const std::string& a, const char* next) {
               const auto [car, uri] = parse_car_arg(a, next);
               if (o.bus_uri.count(car) != 0) {
                 throw UsageError("--car: car " + std::to_string(car) + " is given twice");
               }
               o.bus_uri[car] = uri;
             })
      ->group("Scenario and cars");
  cli::value(app, "--vesc-id", "CAR:ID",
             "that VESC's controller id, 0..254 (default: the scenario's)",
             [&](const std::string& a, const char* next) {
               const auto [car, id] = parse_car_arg(a, next);
               o.vesc_id[car] = static_cast<int>(cli::to_int(id, 0, 254));
             })
      ->group("Scenario and cars");
  const auto on_script = [&](const std::string& a, const char* next) {
    const auto [car, text] = parse_car_arg(a, next);
    try {
      o.script[car] = a == "--script" ? SpeedProfile::load(text) : SpeedProfile::parse(text);
    } catch (const std::invalid_argument& e) {
      throw UsageError(a + " " + std::to_string(car) + ": " + e.what());
    }
  };
  cli::value(app, "--script", "CAR:FILE",
             "car CAR (no bus) follows FILE: lines 'T_S,SPEED_MPS,STEER_RAD'", on_script)
      ->group("Scenario and cars");
  cli::value(app, "--profile", "CAR:PROFILE",
             "the same inline: 'T,V,S;T,V,S;...' (piecewise linear, held after)", on_script)
      ->group("Scenario and cars");
  cli::value(
      app, "--start-distance-m", "D",
      "every car starts D m before the merge point (default: the scenario's starts)",
      [&](const std::string& a, const char* next) { o.start_distance_m = parse_double(a, next); })
      ->group("Scenario and cars");
  cli::value(
      app, "--start-speed-mps", "V", "... at speed V (default: the scenario's)",
      [&](const std::string& a, const char* next) { o.start_speed_mps = parse_double(a, next); })
      ->group("Scenario and cars");
  cli::value(app, "--rate-hz", "R",
             "dynamics integration rate, >= 200 (default: the scenario's, 200)",
             [&](const std::string& a, const char* next) { o.rate_hz = parse_double(a, next); })
      ->group("Timing");
  cli::value(
      app, "--state-rate-hz", "R", "VehicleState publish rate (default: the scenario's, 100)",
      [&](const std::string& a, const char* next) { o.state_rate_hz = parse_double(a, next); })
      ->group("Timing");
  cli::value(app, "--status-rate-hz", "R",
             "VESC STATUS/STATUS_4/STATUS_5 rate, 0 = off (default 50)",
             [&](const std::string& a, const char* next) {
               o.status_rate_hz = parse_non_negative(a, next);
             })
      ->group("Timing");
  cli::value(
      app, "--duration-s", "S", "stop after S seconds (default 0: until SIGINT/SIGTERM)",
      [&](const std::string& a, const char* next) { o.duration_s = parse_non_negative(a, next); })
      ->group("Timing");
  cli::value(app, "--timeout-ms", "T",
             "no motor command for T ms -> timeout (default: the scenario's [vehicle] "
             "vesc_timeout_s, 200 ms)",
             [&](const std::string& a, const char* next) {
               o.timeout_ms = parse_double(a, next);
               if (o.timeout_ms <= 0.0)
                 throw UsageError("--timeout-ms must be > 0, got '" + std::string(next) + "'");
             })
      ->group("VESC model (docs/plant.md)");
  cli::value(app, "--timeout-mode", "M",
             "coast | brake (default: brake when the scenario's vesc_timeout_brake_current_a > 0); "
             "steering holds either way",
             [&](const std::string&, const char* next) {
               const std::string m = next;
               if (m == "coast") {
                 o.timeout_mode = TimeoutMode::kCoast;
               } else if (m == "brake") {
                 o.timeout_mode = TimeoutMode::kBrake;
               } else {
                 throw UsageError("--timeout-mode: expected coast or brake, got '" + m + "'");
               }
             })
      ->group("VESC model (docs/plant.md)");
  cli::value(app, "--brake-current-a", "A",
             "brake current of the brake mode (default: the scenario's, 10)",
             [&](const std::string& a, const char* next) {
               o.brake_current_a = parse_non_negative(a, next);
             })
      ->group("VESC model (docs/plant.md)");
  cli::value(
      app, "--speed-tau-ms", "T", "motor speed first-order lag (default 150)",
      [&](const std::string& a, const char* next) { o.speed_tau_ms = parse_double(a, next); })
      ->group("VESC model (docs/plant.md)");
  cli::value(
      app, "--servo-tau-ms", "T", "servo first-order lag (default 50)",
      [&](const std::string& a, const char* next) { o.servo_tau_ms = parse_double(a, next); })
      ->group("VESC model (docs/plant.md)");
  cli::flag(app, "--stats", "print loop statistics at exit (rates, CPU % of one core, frames)",
            [&] { o.stats = true; })
      ->group("Output");
  cli::value(app, "--trace", "FILE", "CSV of every car at the state rate",
             [&](const std::string&, const char* next) { o.trace = next; })
      ->group("Output");
  cli::flag(app, "--no-dds", "do not publish VehicleState (no DDS participant)", [&] {
    o.dds = false;
  })->group("Output");
  cli::value(app, "--wait-readers", "N",
             "hold the cars at their starts until N readers of VehicleState have matched (at most "
             "--wait-timeout-s, default 10; then a warning and the run starts anyway). Default 0: "
             "start at once. With DDS Security each reader is a handshake (deploy/launch.sh)",
             [&](const std::string&, const char* next) {
               o.wait_readers = static_cast<int>(cli::to_int(next, 0, 1000));
             })
      ->group("Output");
  cli::flag(app, "--wait-commands",
            "then hold the cars at their starts, publishing their states (flag kStateHeld), "
            "until every car on a bus has been sent a motor command, i.e. every car's stack has "
            "planned (within --wait-timeout-s of the start, both waits together; then a warning "
            "and the run starts anyway). The trace and --duration-s count from the release",
            [&] { o.wait_commands = true; })
      ->group("Output");
  cli::value(app, "--wait-timeout-s", "S",
             "the longest --wait-readers and --wait-commands wait together (default 10)",
             [&](const std::string& a, const char* next) {
               o.wait_timeout_s = parse_double(a, next);
               if (!(o.wait_timeout_s > 0.0)) throw UsageError("--wait-timeout-s must be > 0");
             })
      ->group("Output");
  cli::flag(app, "--status-on-command",
            "also answer each motor command at once with one STATUS frame (a measurement aid: "
            "mpog-vesc-drive --rtt; a real VESC does not)",
            [&] { o.status_on_command = true; })
      ->group("Output");
  cli::flag(app, "--print-cars",
            "print the cars this command line would run as one JSON line (scenario, num_cars, per "
            "car: lane, start, VESC id, strategy, bus) and exit 0, opening no bus and no DDS "
            "(deploy/launch.sh asks it)",
            [&] { o.print_cars = true; })
      ->group("Scenario and cars");
  cli::value(
      app, "--log-level", "L", "trace | debug | info | warn | error (default info)",
      [&](const std::string&, const char* next) {
        o.log_level = next;
        if (spdlog::level::from_str(o.log_level) == spdlog::level::off && o.log_level != "off") {
          throw UsageError("--log-level: unknown level '" + o.log_level + "'");
        }
      })
      ->group("Output");
  if (auto rc = cli::parse(app, argc, argv)) return rc;
  for (const auto& [car, uri] : o.bus_uri) {
    if (o.script.count(car) != 0) {
      throw UsageError("car " + std::to_string(car) + " has both a bus (--car) and a script");
    }
  }
  for (const auto& [car, id] : o.vesc_id) {
    if (o.bus_uri.count(car) == 0) {
      throw UsageError("--vesc-id " + std::to_string(car) + ":" + std::to_string(id) + ": car " +
                       std::to_string(car) + " has no bus (--car)");
    }
  }
  return std::nullopt;
}

// The number of cars the plant runs: --cars, or every car of the scenario; the cars named by
// --car and --script/--profile checked against it.
int num_plant_cars(const Options& o, const MergeSetup& setup) {
  const int scenario_cars = setup.num_cars();
  if (o.cars > scenario_cars) {
    throw UsageError("--cars " + std::to_string(o.cars) + ": the scenario " + setup.scenario.name +
                     " has " + std::to_string(scenario_cars) + " cars");
  }
  const int n = o.cars > 0 ? o.cars : scenario_cars;
  const std::string which =
      o.cars > 0 ? " (--cars)" : " (the scenario " + setup.scenario.name + "'s)";
  for (const auto& [car, uri] : o.bus_uri) {
    if (car >= n) {
      throw UsageError("--car " + std::to_string(car) + ": there are only " + std::to_string(n) +
                       " cars" + which);
    }
  }
  for (const auto& [car, profile] : o.script) {
    if (car >= n) {
      throw UsageError("script for car " + std::to_string(car) + ": there are only " +
                       std::to_string(n) + " cars" + which);
    }
  }
  return n;
}

PlantConfig make_config(const Options& o, const MergeSetup& setup) {
  PlantConfig c;
  c.road = setup.road;
  c.rate_hz = std::isnan(o.rate_hz) ? setup.scenario.rates.plant_hz : o.rate_hz;
  c.wheelbase_m = setup.scenario.vehicle.wheelbase_m;
  c.car_radius_m = setup.scenario.vehicle.radius_m;
  const std::vector<CarStart> starts = merge_starts(setup, o.seed);
  const int n = num_plant_cars(o, setup);
  for (int i = 0; i < n; ++i) {
    const CarStart& start = starts[static_cast<std::size_t>(i)];
    PlantCarConfig car;
    car.car_id = static_cast<uint8_t>(i);
    car.lane = start.lane;
    const double conflict_s = c.road.conflict_s_m[static_cast<std::size_t>(start.lane)];
    car.start_s_m = std::isnan(o.start_distance_m) ? start.s_m : conflict_s - o.start_distance_m;
    car.start_n_m = std::isnan(o.start_distance_m) ? start.n_m : 0.0;
    car.start_speed_mps = std::isnan(o.start_speed_mps) ? start.speed_mps : o.start_speed_mps;
    car.has_vesc = o.bus_uri.count(i) != 0;
    set_vesc(setup.scenario.vehicle, setup.scenario.cars[static_cast<std::size_t>(i)].vesc_id,
             &car.vesc);
    const auto id = o.vesc_id.find(i);
    if (id != o.vesc_id.end()) car.vesc.controller_id = static_cast<uint8_t>(id->second);
    car.vesc.status_rate_hz = o.status_rate_hz;
    set_vesc_timeout(setup.scenario.vehicle, &car.vesc);
    if (!std::isnan(o.timeout_ms)) {
      car.vesc.timeout = std::chrono::nanoseconds(std::llround(o.timeout_ms * 1e6));
    }
    if (!std::isnan(o.brake_current_a)) car.vesc.timeout_brake_current_a = o.brake_current_a;
    if (o.timeout_mode) car.vesc.timeout_mode = *o.timeout_mode;
    car.vesc.speed_time_constant_s = o.speed_tau_ms * 1e-3;
    car.vesc.servo_time_constant_s = o.servo_tau_ms * 1e-3;
    const auto s = o.script.find(i);
    if (s != o.script.end()) car.script = s->second;
    c.cars.push_back(car);
  }
  return c;
}

std::string json_string(const std::string& text) {
  std::string out = "\"";
  for (const char ch : text) {
    const auto u = static_cast<unsigned char>(ch);
    if (ch == '"' || ch == '\\') {
      out += '\\';
      out += ch;
    } else if (u < 0x20) {
      out += fmt::format("\\u{:04x}", static_cast<unsigned>(u));
    } else {
      out += ch;
    }
  }
  return out + "\"";
}

// --print-cars: the cars `config` runs, as one JSON line on stdout.
void print_cars(const Options& o, const MergeSetup& setup, const PlantConfig& config) {
  const Scenario& sc = setup.scenario;
  std::string j = fmt::format(
      "{{\"scenario\":{},\"source\":{},\"scenario_cars\":{},\"seed\":{},\"num_cars\":{},"
      "\"merge_s_m\":{},\"contact_distance_m\":{},\"cars\":[",
      json_string(sc.name), json_string(sc.source), setup.num_cars(), o.seed, config.cars.size(),
      config.road.conflict_s_m[0], config.contact_distance_m());
  for (std::size_t i = 0; i < config.cars.size(); ++i) {
    const PlantCarConfig& car = config.cars[i];
    const auto bus = o.bus_uri.find(static_cast<int>(i));
    j += fmt::format(
        "{}{{\"car\":{},\"lane\":{},\"lane_name\":{},\"start_s_m\":{},\"start_n_m\":{},"
        "\"start_speed_mps\":{},\"vesc_id\":{},\"speed_to_erpm_gain\":{},"
        "\"speed_to_erpm_offset\":{},\"speed_time_constant_s\":{},\"strategy\":{},\"bus\":{}}}",
        i == 0 ? "" : ",", static_cast<int>(car.car_id), car.lane,
        json_string(sc.lanes[static_cast<std::size_t>(car.lane)].name), car.start_s_m,
        car.start_n_m, car.start_speed_mps, static_cast<int>(car.vesc.controller_id),
        car.vesc.speed_to_erpm_gain, car.vesc.speed_to_erpm_offset, car.vesc.speed_time_constant_s,
        json_string(to_string(setup.strategy[i])),
        bus != o.bus_uri.end() ? json_string(bus->second)
                               : std::string(car.script.empty() ? "null" : "\"script\""));
  }
  j += "]}\n";
  std::fputs(j.c_str(), stdout);
  std::fflush(stdout);
}

// Logs the growth of a counter at most once per `period`.
struct RateLimitedCounter {
  uint64_t reported = 0;
  int64_t last_ns = 0;
  bool due(uint64_t value, int64_t now_ns, int64_t period_ns) {
    if (value == reported || now_ns - last_ns < period_ns) return false;
    last_ns = now_ns;
    return true;
  }
};

int run(const Options& o) {
  spdlog::set_level(spdlog::level::from_str(o.log_level));
  // Under systemd (mpog-plant@.service: stdout, where spdlog's default logger writes, is the
  // journal's stream): syslog priority prefixes and no timestamp, as the services' (log_format.h).
  if (runtime::journal_stream_is(STDOUT_FILENO)) {
    spdlog::default_logger()->set_formatter(runtime::make_log_formatter(true));
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);

  const MergeSetup setup = load_merge_setup(o.scenario);
  const PlantConfig config = make_config(o, setup);
  validate(config);  // std::invalid_argument -> usage error
  if (o.print_cars) {
    print_cars(o, setup, config);
    return kExitOk;
  }

  // Buses, one per distinct URI (cars may share one).
  std::vector<PlantBus> buses;
  std::map<std::string, std::size_t> by_uri;
  for (const auto& [car, uri] : o.bus_uri) {
    auto it = by_uri.find(uri);
    if (it == by_uri.end()) {
      PlantBus pb;
      pb.bus = hw::open_can_bus(uri);  // invalid_argument (scheme) or runtime_error (interface)
      it = by_uri.emplace(uri, buses.size()).first;
      buses.push_back(std::move(pb));
    }
    buses[it->second].cars.push_back(car);
  }

  const auto wait0 = std::chrono::steady_clock::now();  // --wait-timeout-s counts from here
  std::unique_ptr<dds::Participant> participant;
  std::unique_ptr<dds::Publisher<msg::VehicleState>> state_pub;
  if (o.dds) {
    dds::ParticipantConfig pc;
    pc.name = "mpog-plant";
    pc.security_identity = dds::kPlantIdentity;  // with MPOG_DDS_SECURITY_DIR (common/dds)
    participant = std::make_unique<dds::Participant>(pc);
    state_pub = std::make_unique<dds::Publisher<msg::VehicleState>>(
        *participant, dds::kVehicleStateTopic, dds::kStateProfile);
    if (o.wait_readers > 0) {
      const bool all = state_pub->wait_for_matched(
          o.wait_readers, std::chrono::nanoseconds(static_cast<int64_t>(o.wait_timeout_s * 1e9)));
      const double waited_s =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - wait0).count();
      const char* next =
          o.wait_commands ? "holding the cars for their stacks' commands" : "starting";
      if (all) {
        spdlog::info("{} VehicleState readers matched after {:.3f} s: {}", o.wait_readers, waited_s,
                     next);
      } else {
        spdlog::warn("{} of {} VehicleState readers matched within {} s: {} anyway",
                     state_pub->matched_count(), o.wait_readers, o.wait_timeout_s, next);
      }
    }
  }
  std::FILE* trace = nullptr;
  if (!o.trace.empty()) {
    trace = std::fopen(o.trace.c_str(), "w");
    if (trace == nullptr) {
      throw std::runtime_error("cannot write the trace file '" + o.trace +
                               "': " + std::strerror(errno));
    }
    std::fprintf(trace,
                 "t_s,car_id,px_m,py_m,heading_rad,speed_mps,steer_rad,s_m,erpm,servo,"
                 "timed_out,mode\n");
  }

  Plant plant(config, runtime::monotonic_ns());
  PlantRunnerOptions ro;
  const double state_rate_hz =
      std::isnan(o.state_rate_hz) ? setup.scenario.rates.state_hz : o.state_rate_hz;
  ro.state_rate_hz = state_rate_hz;
  ro.duration_s = o.duration_s;
  ro.status_on_command = o.status_on_command;
  ro.hold_until_commanded = o.wait_commands;
  if (o.wait_commands) {
    const double waited_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - wait0).count();
    ro.hold_timeout_s = std::max(1e-3, o.wait_timeout_s - waited_s);
  }
  PlantRunner runner(&plant, std::move(buses), ro);

  auto lane_name = [&](int lane) {
    return setup.scenario.lanes[static_cast<std::size_t>(lane)].name;
  };
  for (int i = 0; i < plant.num_cars(); ++i) {
    const int b = runner.bus_of(i);
    if (b >= 0) {
      spdlog::info("car {}: lane {} ({}), VESC id {} on {}", i, config.cars[i].lane,
                   lane_name(config.cars[i].lane), config.cars[i].vesc.controller_id,
                   runner.buses()[b].bus->uri());
    } else {
      spdlog::info("car {}: lane {} ({}), {}", i, config.cars[i].lane,
                   lane_name(config.cars[i].lane),
                   config.cars[i].script.empty() ? "no bus, holds its start speed" : "scripted");
    }
  }
  spdlog::info("scenario {} ({}), seed {}", setup.scenario.name, setup.scenario.source, o.seed);
  const VescEmulatorConfig& v0 = config.cars.front().vesc;
  spdlog::info("running: dynamics {} Hz, state {} Hz{}, STATUS {} Hz, timeout {} ms ({}{})",
               config.rate_hz, state_rate_hz, o.dds ? " over DDS" : " (no DDS)", o.status_rate_hz,
               static_cast<double>(v0.timeout.count()) * 1e-6, to_string(v0.timeout_mode),
               v0.timeout_mode == TimeoutMode::kBrake
                   ? fmt::format(" {} A", v0.timeout_brake_current_a)
                   : std::string());

  msg::VehicleState sample;  // created once: the generated constructor allocates
  std::vector<uint32_t> seq(static_cast<std::size_t>(plant.num_cars()), 0);
  uint64_t published = 0, publish_failures = 0;
  std::vector<RateLimitedCounter> malformed(static_cast<std::size_t>(plant.num_cars()));
  std::vector<RateLimitedCounter> rx_drops(runner.buses().size());
  constexpr int64_t kWarnPeriodNs = 1000000000;
  constexpr int64_t kStatusPeriodNs = 1000000000;

  // systemd's notify protocol (runtime/runtime.h): READY=1 once the publisher exists,
  // WATCHDOG=1 from the loop thread (every half WATCHDOG_USEC, checked at the state rate), and
  // every kStatusPeriodNs STATUS= with the dynamics loop's rate, deadline misses and compute p99
  // (the services' line: SystemdNotifier::loop_status).
  runtime::SystemdNotifier notifier;
  runtime::LoopReport loop_report;
  int64_t next_status_ns = 0;
  auto on_state = [&](int64_t now_ns) {
    notifier.watchdog(now_ns);
    if (now_ns >= next_status_ns) {
      if (next_status_ns != 0) {
        runner.step_statistics().report(now_ns, &loop_report);
        notifier.loop_status(loop_report);
      }
      next_status_ns = now_ns + kStatusPeriodNs;
    }
    const bool held = runner.held();
    const double t_s = static_cast<double>(now_ns - plant.start_ns()) * 1e-9;
    // One stamp for every car's sample of this instant, on the stamp clock (docs/stack.md, "Time").
    const int64_t stamp = runtime::stamp_ns();
    for (int i = 0; i < plant.num_cars(); ++i) {
      nodes::VehicleState out = plant.output(i);
      if (held) out.flags |= nodes::kStateHeld;
      if (state_pub) {
        out.stamp_ns = stamp;
        out.seq = seq[static_cast<std::size_t>(i)]++;
        msg::to_msg(out, &sample);
        if (state_pub->publish(sample)) {
          ++published;
        } else {
          ++publish_failures;
        }
      }
      const VescEmulator* v = plant.vesc(i);
      if (trace != nullptr && !held) {  // t = 0 at the release
        std::fprintf(trace, "%.4f,%u,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.0f,%.4f,%d,%s\n", t_s,
                     static_cast<unsigned>(out.car_id), out.px_m, out.py_m, out.heading_rad,
                     out.speed_mps, out.steer_rad, out.s_m, v ? v->erpm() : 0.0,
                     v ? v->servo() : 0.0, v && v->timed_out() ? 1 : 0,
                     v ? to_string(v->mode()) : "script");
      }
      if (v != nullptr) {
        const auto& c = v->counters();
        const uint64_t bad = c.malformed_frames + c.unsupported_commands;
        RateLimitedCounter& rl = malformed[static_cast<std::size_t>(i)];
        if (rl.due(bad, now_ns, kWarnPeriodNs)) {
          spdlog::warn(
              "car {} VESC {}: {} malformed/unsupported frames dropped ({} wrong length, "
              "{} unknown packet, {} unsupported; {} new)",
              i, v->config().controller_id, bad, c.wrong_length, c.unknown_packet,
              c.unsupported_commands, bad - rl.reported);
          rl.reported = bad;
        }
      }
    }
    for (std::size_t b = 0; b < runner.buses().size(); ++b) {
      const hw::CanBusStats s = runner.buses()[b].bus->stats();
      if (rx_drops[b].due(s.rx_drops + s.malformed, now_ns, kWarnPeriodNs)) {
        spdlog::warn("bus {}: {} frames lost before the plant read them, {} malformed datagrams",
                     runner.buses()[b].bus->name(), s.rx_drops, s.malformed);
        rx_drops[b].reported = s.rx_drops + s.malformed;
      }
    }
  };
  auto on_event = [&](const PlantEvent& e) {
    const double t_s = static_cast<double>(e.t_ns - plant.start_ns()) * 1e-9;
    switch (e.kind) {
      case PlantEventKind::kCollision:
        spdlog::warn("t={:.3f} s event {}: cars {} and {} (centre distance {:.3f} m)", t_s,
                     to_string(e.kind), e.car, e.other, e.value);
        break;
      case PlantEventKind::kCollisionCleared:
        spdlog::info("t={:.3f} s event {}: cars {} and {} (centre distance {:.3f} m)", t_s,
                     to_string(e.kind), e.car, e.other, e.value);
        break;
      default:
        spdlog::info("t={:.3f} s event {}: car {} (speed {:.3f} m/s)", t_s, to_string(e.kind),
                     e.car, e.value);
        break;
    }
  };

  auto on_release = [&](int64_t, const PlantRunnerStats& s) {
    if (s.hold_timed_out) {
      spdlog::warn(
          "{} of {} cars were sent a motor command within --wait-timeout-s {} s (held "
          "{:.3f} s): starting anyway",
          s.cars_commanded_at_release, runner.cars_on_buses(), o.wait_timeout_s, s.hold_s);
    } else {
      spdlog::info("every car's stack commanded after {:.3f} s held: starting", s.hold_s);
    }
  };

  notifier.ready();
  if (o.wait_commands) {
    spdlog::info("holding {} cars at their starts until each is sent a motor command",
                 runner.cars_on_buses());
  }
  const PlantRunnerStats st = runner.run(g_stop, on_state, on_event, on_release);
  notifier.stopping();
  if (trace != nullptr) std::fclose(trace);
  spdlog::info("stopped after {:.2f} s ({} collisions)", st.wall_s, plant.collisions());

  if (o.stats) {
    rusage ru{};
    ::getrusage(RUSAGE_SELF, &ru);
    const double ru_cpu_s = static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
                            static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec) * 1e-6;
    const double wall = st.wall_s > 0 ? st.wall_s : 1e-9;
    if (o.wait_commands) {
      std::printf("hold: %.3f s, %d of %d cars commanded at the release%s\n", st.hold_s,
                  st.cars_commanded_at_release, runner.cars_on_buses(),
                  st.hold_timed_out ? " (timed out)" : "");
    }
    std::printf(
        "plant: wall %.3f s, steps %llu (%.1f Hz), state samples %llu (%.1f Hz), "
        "wakeups %llu\n",
        st.wall_s, static_cast<unsigned long long>(st.steps), static_cast<double>(st.steps) / wall,
        static_cast<unsigned long long>(st.state_samples),
        static_cast<double>(st.state_samples) / wall, static_cast<unsigned long long>(st.wakeups));
    std::printf(
        "cpu: %.3f s = %.2f%% of one core (loop thread %.2f%%; whole process life by "
        "getrusage %.3f s)\n",
        st.process_cpu_s, 100.0 * st.process_cpu_s / wall, 100.0 * st.loop_cpu_s / wall, ru_cpu_s);
    std::printf("timing: late steps %llu, max step lateness %.3f ms\n",
                static_cast<unsigned long long>(st.late_steps), st.max_step_lateness_ns * 1e-6);
    std::printf(
        "can: rx %llu, status sent %llu, send failures %llu, command replies %llu, "
        "receive errors %llu\n",
        static_cast<unsigned long long>(st.rx_frames),
        static_cast<unsigned long long>(st.status_sent),
        static_cast<unsigned long long>(st.status_send_failures),
        static_cast<unsigned long long>(st.command_replies),
        static_cast<unsigned long long>(st.receive_errors));
    for (int i = 0; i < plant.num_cars(); ++i) {
      const nodes::VehicleState out = plant.output(i);
      const VescEmulator* v = plant.vesc(i);
      if (v == nullptr) {
        std::printf("car %d: scripted, speed %.3f m/s, s %.3f m\n", i, out.speed_mps, out.s_m);
        continue;
      }
      const auto& c = v->counters();
      std::printf(
          "car %d: VESC %u, status frames %llu (%.1f Hz per packet), motor commands %llu, "
          "servo commands %llu, malformed %llu (wrong length %llu, unknown packet %llu), "
          "unsupported %llu, ignored %llu, timeouts %llu, speed %.3f m/s, s %.3f m\n",
          i, static_cast<unsigned>(v->config().controller_id),
          static_cast<unsigned long long>(c.status_frames),
          static_cast<double>(c.status_frames) / 3.0 / wall,
          static_cast<unsigned long long>(c.motor_commands),
          static_cast<unsigned long long>(c.servo_commands),
          static_cast<unsigned long long>(c.malformed_frames),
          static_cast<unsigned long long>(c.wrong_length),
          static_cast<unsigned long long>(c.unknown_packet),
          static_cast<unsigned long long>(c.unsupported_commands),
          static_cast<unsigned long long>(c.ignored_frames),
          static_cast<unsigned long long>(c.timeouts), out.speed_mps, out.s_m);
    }
    for (const PlantBus& pb : runner.buses()) {
      const hw::CanBusStats s = pb.bus->stats();
      std::printf(
          "bus %s: rx %llu, tx %llu, rx drops %llu, tx drops %llu, malformed %llu, "
          "io errors %llu\n",
          pb.bus->uri().c_str(), static_cast<unsigned long long>(s.rx_frames),
          static_cast<unsigned long long>(s.tx_frames), static_cast<unsigned long long>(s.rx_drops),
          static_cast<unsigned long long>(s.tx_drops), static_cast<unsigned long long>(s.malformed),
          static_cast<unsigned long long>(s.io_errors));
    }
    std::printf(
        "dds: %s, published %llu, failed %llu; events %llu (dropped %llu), "
        "collisions %llu\n",
        o.dds ? "on" : "off", static_cast<unsigned long long>(published),
        static_cast<unsigned long long>(publish_failures),
        static_cast<unsigned long long>(st.events),
        static_cast<unsigned long long>(plant.events_dropped()),
        static_cast<unsigned long long>(plant.collisions()));
    std::fflush(stdout);
  }
  state_pub.reset();
  participant.reset();
  return kExitOk;
}

}  // namespace
}  // namespace mpog::sim

int main(int argc, char** argv) {
  try {
    mpog::sim::Options o;
    if (auto rc = mpog::sim::parse_options(argc, argv, &o)) return *rc;
    return mpog::sim::run(o);
  } catch (const mpog::ScenarioError& e) {  // a scenario file that does not load
    std::fprintf(stderr, "mpog-plant: %s\n", e.what());
    return mpog::kScenarioErrorExitCode;
  } catch (const std::invalid_argument& e) {  // usage, configuration and bus URI errors
    std::fprintf(stderr, "mpog-plant: %s\n(try --help)\n", e.what());
    return mpog::sim::kExitUsage;
  } catch (const std::exception& e) {  // a bus or DDS that cannot be opened
    std::fprintf(stderr, "mpog-plant: %s\n", e.what());
    return mpog::sim::kExitFailure;
  }
}
