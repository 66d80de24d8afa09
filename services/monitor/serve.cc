#include "services/monitor/serve.h"

#include <spdlog/spdlog.h>
#include <sys/stat.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "cli/app.h"
#include "common/car_setup.h"
#include "common/dds/participant.h"
#include "common/dds/raw_topic.h"
#include "common/dds/topics.h"
#include "common/merge_scenario.h"
#include "common/scenario.h"
#include "runtime/runtime.h"
#include "services/monitor/args.h"
#include "services/monitor/foxglove_server.h"
#include "services/monitor/stack_topics.h"

namespace mpog::services {

using namespace runtime;  // NOLINT(google-build-using-namespace): the services are built on it
namespace {

using cli::kExitFailure;
using cli::kExitOk;
using cli::kExitUsage;
constexpr int kDefaultPort = 8765;  // Foxglove's default for a WebSocket connection
constexpr const char* kSceneTopic = "mpog/scene";

constexpr const char* kHelp =
    "Serves the running stack over the Foxglove WebSocket protocol (foxglove.websocket.v1) on "
    "ws://ADDR:P and the live page at http://ADDR:P/. Channels: every topic of the stack (cdr, "
    "omgidl schemas) and mpog/scene (the lanes and cars of the scenario). A client slower than "
    "the stack loses messages beyond its queue, counted. Stops on SIGINT/SIGTERM or after D s.";
constexpr const char* kExitText =
    "Exit: 0 stopped; 1 the port cannot be listened on (in use), the page is missing; 2 usage.\n";

struct Options {
  int port = kDefaultPort;
  std::string bind = "127.0.0.1";
  std::string web_dir;
  std::string scenario = kDefaultScenario;
  double duration_s = 0.0;
  std::size_t max_client_queue_bytes = 8u << 20;
  int domain = -1;
  std::string profile;
};

// Parses argv (argv[0] is "serve") into *o. std::nullopt: run; otherwise the exit code (--help,
// --version, --completion-words, a usage error: printed).
std::optional<int> parse(int argc, char** argv, Options* o) {
  auto app = cli::make_app("mpog-monitor serve", kHelp);
  app->footer(kExitText);
  cli::value(*app, "--port", "P",
             "the TCP port (default 8765, Foxglove's; 0: any free port, logged)",
             [&](const std::string&, const char* next) {
               o->port = static_cast<int>(cli::to_int(next, 0, 65535));
             });
  cli::value(*app, "--bind", "ADDR", "the IPv4 address to listen on (default 127.0.0.1)",
             [&](const std::string&, const char* next) { o->bind = next; });
  cli::value(*app, "--web", "DIR",
             "the page's directory (default: MPOG_WEB_DIR, else <bin>/../share/mpog/web)",
             [&](const std::string&, const char* next) { o->web_dir = next; });
  cli::value(*app, "--scenario", "NAME|PATH",
             "the scenario whose lanes and cars mpog/scene carries (default merge2)",
             [&](const std::string&, const char* next) { o->scenario = next; });
  cli::value(
      *app, "--duration-s", "D", "stop after D s (default 0: until SIGINT/SIGTERM)",
      [&](const std::string& a, const char* next) { o->duration_s = parse_seconds(a, next); });
  cli::value(*app, "--max-client-queue-mb", "M",
             "each client's queue, 1..4096 MiB (default 8); what does not fit is dropped, counted",
             [&](const std::string&, const char* next) {
               o->max_client_queue_bytes = static_cast<std::size_t>(cli::to_int(next, 1, 4096))
                                           << 20;
             });
  add_dds_options(*app, &o->domain, &o->profile);
  return cli::parse(*app, argc, argv);
}

bool is_file(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

// $MPOG_WEB_DIR, else <the executable's directory>/../share/mpog/web: the build tree
// (build/bin -> build/share/mpog/web, where the build puts the bundle) and an install alike.
std::string default_web_dir() {
  if (const char* env = std::getenv("MPOG_WEB_DIR"); env != nullptr && *env != '\0') return env;
  return executable_share_dir() + "/web";
}

// The scene the page draws under the cars: mpog/scene's one message.
std::string scene_json(const CarsSetup& setup) {
  const Scenario& s = setup.scenario;
  using nlohmann::json;
  json lanes = json::array();
  for (const ScenarioLane& l : s.lanes) {
    json pts = json::array();
    for (const Lane::Point& p : l.points) pts.push_back({p.x_m, p.y_m});
    lanes.push_back({{"name", l.name}, {"width_m", l.width_m}, {"points", pts}});
  }
  json conflicts = json::array();
  for (const ScenarioConflict& c : s.conflicts) {
    conflicts.push_back({{"name", c.name}, {"x_m", c.x_m}, {"y_m", c.y_m}});
  }
  json cars = json::array();
  for (const ScenarioCar& c : s.cars) {
    cars.push_back({{"id", c.id}, {"lane", c.lane}, {"strategy", c.strategy}});
  }
  // Mode z's passing order is ModeSolution.order, an entry of this table ("merge:0<1").
  json orders = order_keys(setup.params);
  return json{
      {"scenario", s.name},
      {"orders", orders},
      {"lanes", lanes},
      {"conflicts", conflicts},
      {"cars", cars},
      {"vehicle", {{"radius_m", s.vehicle.radius_m}, {"wheelbase_m", s.vehicle.wheelbase_m}}}}
      .dump();
}

constexpr const char* kSceneSchema =
    R"({"type":"object","properties":{"scenario":{"type":"string"},)"
    R"("lanes":{"type":"array","items":{"type":"object","properties":{"name":{"type":"string"},)"
    R"("width_m":{"type":"number"},"points":{"type":"array","items":{"type":"array",)"
    R"("items":{"type":"number"}}}}}},"conflicts":{"type":"array"},"cars":{"type":"array"},)"
    R"("vehicle":{"type":"object"}}})";

int serve(const Options& o) {
  const CarsSetup setup = load_cars_setup(o.scenario);  // ScenarioError: exit 2
  const Scenario& scenario = setup.scenario;
  const std::string web_dir = o.web_dir.empty() ? default_web_dir() : o.web_dir;
  for (const char* f : {"index.html", "app.js"}) {
    if (!is_file(web_dir + "/" + f)) {
      std::fprintf(stderr,
                   "mpog-monitor serve: the page's %s is missing in %s (the build makes it from "
                   "services/monitor/web with the npm packages deploy/install-deps.sh installs; "
                   "or give --web DIR)\n",
                   f, web_dir.c_str());
      return kExitFailure;
    }
  }
  // Channel k + 1 is stack_topics()[k]; the scene comes last.
  std::vector<foxglove::Channel> channels;
  const auto& topics = stack_topics();
  for (std::size_t k = 0; k < topics.size(); ++k) {
    channels.push_back({static_cast<uint32_t>(k + 1), topics[k].name, kMessageEncoding,
                        topics[k].type_name, topics[k].idl, kSchemaEncoding});
  }
  const auto scene_channel = static_cast<uint32_t>(topics.size() + 1);
  channels.push_back(
      {scene_channel, kSceneTopic, "json", "mpog.Scene", kSceneSchema, "jsonschema"});

  dds::ParticipantConfig pc;
  pc.domain_id = o.domain;
  pc.participant_profile = o.profile;
  pc.name = "mpog-monitor-serve";
  auto participant = std::make_unique<dds::Participant>(pc);

  foxglove::ServerOptions so;
  so.bind = o.bind;
  so.port = o.port;
  so.web_dir = web_dir;
  so.name = "mpog-monitor serve (" + scenario.name + ", DDS domain " +
            std::to_string(participant->domain_id()) + ")";
  so.max_client_queue_bytes = o.max_client_queue_bytes;
  std::unique_ptr<foxglove::Server> server;
  try {
    server = std::make_unique<foxglove::Server>(so, channels);
  } catch (const foxglove::ServerError& e) {
    std::fprintf(stderr, "mpog-monitor serve: %s\n", e.what());
    return kExitFailure;
  }
  const std::string scene = scene_json(setup);
  server->set_latched(scene_channel, static_cast<uint64_t>(stamp_ns()),
                      std::vector<uint8_t>(scene.begin(), scene.end()));
  // Stdout, flushed: scripts wait for this line (and read the port from it with --port 0).
  std::printf(
      "mpog-monitor serve: listening on http://%s:%d/ (ws, %s; %zu channels; DDS domain %d)\n",
      o.bind.c_str(), server->port(), foxglove::kSubprotocol, channels.size(),
      participant->domain_id());
  std::fflush(stdout);

  struct Track {
    const TopicSpec* spec;
    uint32_t channel;
    uint64_t bad = 0;
    std::unique_ptr<dds::RawChecker> check;
    std::unique_ptr<dds::RawSubscriber> reader;
  };
  std::vector<Track> tracks;
  for (std::size_t k = 0; k < topics.size(); ++k) {
    const TopicSpec& t = topics[k];
    tracks.push_back({&t, static_cast<uint32_t>(k + 1), 0,
                      std::make_unique<dds::RawChecker>(t.create()),
                      std::make_unique<dds::RawSubscriber>(*participant, t.name, t.create(),
                                                           dds::kRecordProfile)});
  }
  RateLimiter bad_log(std::chrono::seconds(1));
  RateLimiter drop_log(std::chrono::seconds(5));
  dds::RawSample sample;
  uint64_t forwarded = 0;
  uint64_t dropped_seen = 0;
  const int64_t begin = monotonic_ns();
  while (!shutdown_requested()) {
    // This thread, not a DDS thread, hands the samples to the server, whose publish() only queues.
    tracks.front().reader->wait(std::chrono::milliseconds(2));
    for (Track& t : tracks) {
      while (t.reader->take(&sample)) {
        if (!t.check->decodes(sample.cdr)) {
          ++t.bad;
          uint64_t suppressed = 0;
          if (bad_log.allow(monotonic_ns(), &suppressed)) {
            spdlog::warn(
                "{}: dropped a sample of {} bytes that does not decode as {} ({} dropped on this "
                "topic; {} more warnings suppressed)",
                t.spec->name, sample.cdr.size(), t.spec->type_name, t.bad, suppressed);
          }
          continue;
        }
        server->publish(t.channel, static_cast<uint64_t>(stamp_ns()), sample.cdr.data(),
                        sample.cdr.size());
        ++forwarded;
      }
    }
    const foxglove::ServerStats st = server->stats();
    if (st.messages_dropped > dropped_seen) {
      uint64_t suppressed = 0;
      if (drop_log.allow(monotonic_ns(), &suppressed)) {
        spdlog::warn("{} messages dropped for slow clients so far (each client's queue: {} MiB)",
                     st.messages_dropped, o.max_client_queue_bytes >> 20);
      }
      dropped_seen = st.messages_dropped;
    }
    if (o.duration_s > 0 && static_cast<double>(monotonic_ns() - begin) * 1e-9 >= o.duration_s) {
      break;
    }
  }
  const foxglove::ServerStats st = server->stats();
  uint64_t bad = 0;
  for (const Track& t : tracks) bad += t.bad;
  tracks.clear();  // the readers before the participant
  server.reset();
  std::fprintf(stderr,
               "mpog-monitor serve: %llu samples forwarded, %llu bad samples dropped; %llu "
               "connection(s), %llu messages sent, %llu dropped for slow clients, %llu client "
               "messages refused\n",
               static_cast<unsigned long long>(forwarded), static_cast<unsigned long long>(bad),
               static_cast<unsigned long long>(st.connections),
               static_cast<unsigned long long>(st.messages_sent),
               static_cast<unsigned long long>(st.messages_dropped),
               static_cast<unsigned long long>(st.bad_client_messages));
  return kExitOk;
}

}  // namespace

bool is_serve_command(const char* name) {
  return std::strcmp(name, kServeCommand) == 0;
}

int run_serve(int argc, char** argv) {
  try {
    Options o;
    if (auto rc = parse(argc, argv, &o)) return *rc;
    install_shutdown_handlers();
    return serve(o);
  } catch (const UsageError& e) {
    std::fprintf(stderr, "mpog-monitor: %s\n(try mpog-monitor serve --help)\n", e.what());
    return kExitUsage;
  } catch (const ScenarioError& e) {
    std::fprintf(stderr, "mpog-monitor serve: --scenario: %s\n", e.what());
    return kScenarioErrorExitCode;
  } catch (const std::invalid_argument& e) {  // --bind, DDS configuration (profile, domain)
    std::fprintf(stderr, "mpog-monitor serve: %s\n", e.what());
    return kExitUsage;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "mpog-monitor serve: %s\n", e.what());
    return kExitFailure;
  }
}

}  // namespace mpog::services
