#include "services/monitor/inspect.h"

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "cli/app.h"
#include "common/dds/participant.h"
#include "common/dds/security.h"
#include "common/dds/subscriber.h"
#include "common/dds/topics.h"
#include "common/limits.h"
#include "runtime/runtime.h"
#include "services/monitor/args.h"
#include "services/monitor/topic_json.h"
#include "services/monitor/window_stats.h"

namespace mpog::services {

using namespace runtime;  // NOLINT(google-build-using-namespace): the services are built on it
namespace {

constexpr int kExitOk = 0;
constexpr int kExitNothing = 1;
constexpr int kExitUsage = 2;
constexpr int64_t kNsPerS = 1000000000LL;
// How long without a sample (or an endpoint, for list) before saying that nothing is there yet.
constexpr int64_t kQuietNoticeNs = kNsPerS;

// The description of each command's --help (the options describe themselves).
std::string command_help(const std::string& command) {
  if (command == "list") {
    return "Every topic discovery announces (topic, type, writers, readers, each endpoint's "
           "participant and QoS); printed W s (default 1) after the first endpoint is seen.";
  }
  if (command == "echo") return "Each sample of TOPIC as one JSON line.";
  if (command == "hz") {
    return "Per second, the arrival rate over the last N inter-arrival times (default 100) and "
           "their min/max/std.";
  }
  return "Per second, now minus the samples' stamp_ns over the last N samples. Stamps are the "
         "stack's stamp clock (CLOCK_REALTIME): across hosts the figure includes their clocks' "
         "offset.";
}
constexpr const char* kExitText =
    "Exit: 0 done, 1 nothing discovered or no sample within --timeout-s, 2 usage.\n"
    "(Also: mpog-monitor merge [merge options], mpog-monitor record | play --help.)\n";

struct Options {
  std::string command;
  std::string topic;
  int domain = -1;
  std::string profile;
  double timeout_s = 0.0;
  double duration_s = 0.0;
  double wait_s = 1.0;
  int car = -1;
  int window = 100;
  long count = 0;
  bool json = false;
};

// Parses argv (argv[0] is the command) into *out. std::nullopt: run; otherwise the exit code
// (--help, --version, --completion-words, a CLI11 usage error, printed). Checks throw UsageError.
std::optional<int> parse(int argc, char** argv, Options* out) {
  Options& o = *out;
  o.command = argv[0];
  auto app = cli::make_app("mpog-monitor " + o.command, command_help(o.command));
  app->footer(kExitText);
  add_dds_options(*app, &o.domain, &o.profile);
  cli::value(*app, "--timeout-s", "T",
             "give up (exit 1) when nothing is discovered / no sample arrives within T s (default "
             "0: wait until SIGINT/SIGTERM)",
             [&](const std::string& a, const char* next) { o.timeout_s = parse_seconds(a, next); })
      ->group("Common options");
  cli::value(*app, "--duration-s", "D", "stop (exit 0) after D s (default 0: no limit)",
             [&](const std::string& a, const char* next) { o.duration_s = parse_seconds(a, next); })
      ->group("Common options");
  cli::value(*app, "--wait-s", "W", "list: print W s (default 1) after the first endpoint is seen",
             [&](const std::string& a, const char* next) { o.wait_s = parse_seconds(a, next); });
  cli::value(*app, "--car", "K", "only samples of car K (0..31)",
             [&](const std::string&, const char* next) {
               o.car = static_cast<int>(cli::to_int(next, 0, kMaxCars - 1));
             });
  cli::value(*app, "--window", "N",
             "hz, delay: over the last N inter-arrival times / samples (default 100)",
             [&](const std::string&, const char* next) {
               o.window = static_cast<int>(cli::to_int(next, 2, 100000));
             });
  cli::value(
      *app, "--count", "N", "stop after N samples (echo) or N reports (hz, delay)",
      [&](const std::string&, const char* next) { o.count = cli::to_int(next, 1, 1000000000L); });
  cli::flag(*app, "--json", "JSON output (list, hz, delay)", [&] { o.json = true; });
  if (o.command != "list") {
    app->add_option("topic", o.topic, "the topic (mpog/vehicle_state, ...)")->type_name("TOPIC");
  }
  if (auto rc = cli::parse(*app, argc, argv)) return *rc;
  if (o.command != "list" && o.topic.empty()) {
    throw UsageError(o.command + " needs a TOPIC");
  }
  return std::nullopt;
}

std::unique_ptr<dds::Participant> make_participant(const Options& o) {
  dds::ParticipantConfig pc;
  pc.domain_id = o.domain;
  pc.participant_profile = o.profile;
  pc.name = "mpog-monitor-" + o.command;  // apart from the merge recorder ("mpog-monitor")
  pc.discovery = true;
  pc.security_identity = dds::kMonitorIdentity;  // with MPOG_DDS_SECURITY_DIR: read only
  return std::make_unique<dds::Participant>(pc);
}

// " up to T s" or " (Ctrl-C to stop)".
std::string until_text(double timeout_s) {
  if (timeout_s <= 0) return " (Ctrl-C to stop)";
  char buf[48];
  std::snprintf(buf, sizeof(buf), " up to %g s", timeout_s);
  return buf;
}

double s_since(int64_t from_ns, int64_t now_ns) {
  return static_cast<double>(now_ns - from_ns) * 1e-9;
}

std::string qos_text(const dds::DiscoveredEndpoint& e) {
  std::string s = e.reliable ? "reliable" : "best_effort";
  s += e.transient_local ? " transient_local" : " volatile";
  if (e.deadline_ns >= 0) {
    char buf[48];
    std::snprintf(buf, sizeof(buf), " deadline %.3g ms", static_cast<double>(e.deadline_ns) * 1e-6);
    s += buf;
  }
  return s;
}

void print_list(const dds::DiscoverySnapshot& snap, int domain, bool json) {
  struct TopicRow {
    std::string type;
    int writers = 0;
    int readers = 0;
    std::vector<const dds::DiscoveredEndpoint*> endpoints;
  };
  std::map<std::string, TopicRow> topics;
  for (const dds::DiscoveredEndpoint& e : snap.endpoints) {
    TopicRow& row = topics[e.topic];
    if (row.type.empty()) row.type = e.type;
    (e.writer ? row.writers : row.readers)++;
    row.endpoints.push_back(&e);
  }
  if (json) {
    std::string out = "{\"domain\":" + std::to_string(domain) + ",\"participants\":[";
    for (std::size_t i = 0; i < snap.participants.size(); ++i) {
      out += (i > 0 ? "," : "") + json_string(snap.participants[i]);
    }
    out += "],\"topics\":[";
    bool first = true;
    for (const auto& [name, row] : topics) {
      out += first ? "" : ",";
      first = false;
      out += "{\"topic\":" + json_string(name) + ",\"type\":" + json_string(row.type) +
             ",\"writers\":" + std::to_string(row.writers) +
             ",\"readers\":" + std::to_string(row.readers) + ",\"endpoints\":[";
      for (std::size_t i = 0; i < row.endpoints.size(); ++i) {
        const dds::DiscoveredEndpoint& e = *row.endpoints[i];
        out += std::string(i > 0 ? "," : "") + "{\"kind\":\"" + (e.writer ? "writer" : "reader") +
               "\",\"participant\":" + json_string(e.participant) +
               ",\"reliable\":" + (e.reliable ? "true" : "false") +
               ",\"transient_local\":" + (e.transient_local ? "true" : "false") +
               ",\"deadline_ns\":" + std::to_string(e.deadline_ns) +
               ",\"guid\":" + json_string(e.guid) + "}";
      }
      out += "]}";
    }
    out += "]}";
    std::printf("%s\n", out.c_str());
    return;
  }
  std::printf("domain %d: %zu participant(s), %zu topic(s)\n", domain, snap.participants.size(),
              topics.size());
  for (const auto& [name, row] : topics) {
    std::printf("%s  [%s]  writers %d, readers %d\n", name.c_str(), row.type.c_str(), row.writers,
                row.readers);
    for (const dds::DiscoveredEndpoint* e : row.endpoints) {
      std::printf("    %s  %-22s %s\n", e->writer ? "writer" : "reader",
                  e->participant.empty() ? "?" : e->participant.c_str(), qos_text(*e).c_str());
    }
  }
}

int run_list(const Options& o) {
  auto participant = make_participant(o);
  const int64_t begin = monotonic_ns();
  int64_t first_seen = -1;
  bool noticed = false;
  while (!shutdown_requested()) {
    const int64_t now = monotonic_ns();
    const dds::DiscoverySnapshot snap = participant->discovered();
    if (!snap.endpoints.empty()) {
      if (first_seen < 0) first_seen = now;
      if (s_since(first_seen, now) >= o.wait_s) {
        print_list(snap, participant->domain_id(), o.json);
        std::fflush(stdout);
        return kExitOk;
      }
    } else if (o.timeout_s > 0 && s_since(begin, now) >= o.timeout_s) {
      std::fprintf(stderr,
                   "mpog-monitor: nothing discovered on DDS domain %d within %g s (%zu "
                   "participant(s), no topic): is the stack running, on this domain?\n",
                   participant->domain_id(), o.timeout_s, snap.participants.size());
      return kExitNothing;
    } else if (!noticed && now - begin >= kQuietNoticeNs) {
      noticed = true;
      std::fprintf(stderr, "mpog-monitor: nothing discovered yet on DDS domain %d; waiting%s\n",
                   participant->domain_id(), until_text(o.timeout_s).c_str());
    }
    timespec ts{0, 50000000};
    nanosleep(&ts, nullptr);
  }
  return kExitNothing;
}

// A window report (hz, delay).
void print_report(const Options& o, const char* what, const WindowSummary& s, uint64_t samples) {
  if (o.command == "hz") {
    const double rate = s.mean > 0 ? 1.0 / s.mean : 0.0;
    if (o.json) {
      std::printf(
          "{\"topic\":%s,\"rate_hz\":%s,\"min_s\":%s,\"max_s\":%s,\"std_s\":%s,\"window\":%zu,"
          "\"samples\":%llu}\n",
          json_string(o.topic).c_str(), json_number(rate).c_str(), json_number(s.min).c_str(),
          json_number(s.max).c_str(), json_number(s.std_dev).c_str(), s.count,
          static_cast<unsigned long long>(samples));
    } else {
      std::printf("%s: average rate %.3f Hz  min %.6f s  max %.6f s  std dev %.6f s  window %zu\n",
                  what, rate, s.min, s.max, s.std_dev, s.count);
    }
  } else {
    if (o.json) {
      std::printf(
          "{\"topic\":%s,\"delay_mean_s\":%s,\"min_s\":%s,\"max_s\":%s,\"std_s\":%s,"
          "\"window\":%zu,\"samples\":%llu,\"clock\":\"CLOCK_MONOTONIC\"}\n",
          json_string(o.topic).c_str(), json_number(s.mean).c_str(), json_number(s.min).c_str(),
          json_number(s.max).c_str(), json_number(s.std_dev).c_str(), s.count,
          static_cast<unsigned long long>(samples));
    } else {
      std::printf("%s: average delay %.6f s  min %.6f s  max %.6f s  std dev %.6f s  window %zu\n",
                  what, s.mean, s.min, s.max, s.std_dev, s.count);
    }
  }
  std::fflush(stdout);
}

template <class T>
int run_topic(const Options& o, const char* profile) {
  auto participant = make_participant(o);
  int rc = kExitOk;
  {
    dds::Subscriber<T> reader(*participant, o.topic, profile);
    WindowStats window(static_cast<std::size_t>(o.window));
    const int64_t begin = monotonic_ns();
    int64_t last_arrival = -1;
    int64_t next_report = -1;
    uint64_t samples = 0;
    long reports = 0;
    bool noticed = false;
    bool done = false;
    while (!done && !shutdown_requested()) {
      reader.wait(std::chrono::milliseconds(100));
      reader.take([&](const T& s) {
        if (done || (o.car >= 0 && static_cast<int>(s.car_id()) != o.car)) return;
        const int64_t now = monotonic_ns();
        ++samples;
        if (o.command == "echo") {
          std::printf("%s\n", to_json(s).c_str());
          std::fflush(stdout);
          if (o.count > 0 && static_cast<long>(samples) >= o.count) done = true;
        } else if (o.command == "hz") {
          if (last_arrival >= 0) window.add(s_since(last_arrival, now));
          last_arrival = now;
        } else {
          window.add(s_since(s.stamp_ns(), stamp_ns()));  // the stamps' clock (docs/stack.md)
        }
        if (next_report < 0) next_report = now + kNsPerS;
      });
      const int64_t now = monotonic_ns();
      if (o.command != "echo" && next_report >= 0 && now >= next_report && window.count() > 0) {
        print_report(o, o.topic.c_str(), window.summary(), samples);
        next_report += kNsPerS;
        if (o.count > 0 && ++reports >= o.count) done = true;
      }
      if (o.duration_s > 0 && s_since(begin, now) >= o.duration_s) break;
      if (samples > 0) continue;
      if (o.timeout_s > 0 && s_since(begin, now) >= o.timeout_s) {
        const dds::DiscoverySnapshot snap = participant->discovered();
        int writers = 0;
        for (const auto& e : snap.endpoints) writers += e.writer && e.topic == o.topic ? 1 : 0;
        std::fprintf(stderr,
                     "mpog-monitor: no sample on %s%s within %g s (DDS domain %d: %zu "
                     "participant(s), %d writer(s) of this topic)\n",
                     o.topic.c_str(),
                     o.car >= 0 ? (" of car " + std::to_string(o.car)).c_str() : "", o.timeout_s,
                     participant->domain_id(), snap.participants.size(), writers);
        rc = kExitNothing;
        break;
      }
      if (!noticed && now - begin >= kQuietNoticeNs) {
        noticed = true;
        const dds::DiscoverySnapshot snap = participant->discovered();
        std::fprintf(stderr, "mpog-monitor: %s on DDS domain %d; waiting for %s%s\n",
                     snap.participants.empty() ? "nothing discovered yet" : "no sample yet",
                     participant->domain_id(), o.topic.c_str(), until_text(o.timeout_s).c_str());
      }
    }
  }
  return rc;
}

struct KnownTopic {
  std::string name;
  const char* type;
  int (*run)(const Options&, const char*);
};

std::vector<KnownTopic> make_known_topics() {
  std::vector<KnownTopic> topics = {
      {dds::kVehicleStateTopic, dds::TopicType<msg::VehicleState>::type_name(),
       &run_topic<msg::VehicleState>},
      {dds::kGameModesTopic, dds::TopicType<msg::GameModes>::type_name(),
       &run_topic<msg::GameModes>},
      {dds::kBeliefTopic, dds::TopicType<msg::Belief>::type_name(), &run_topic<msg::Belief>},
      {dds::kTrackerStatusTopic, dds::TopicType<msg::TrackerStatus>::type_name(),
       &run_topic<msg::TrackerStatus>},
  };
  // EgoPlan: a topic per car (common/dds/topics.h).
  for (int car = 0; car < kMaxPlayers; ++car) {
    topics.push_back({dds::ego_plan_topic(car), dds::TopicType<msg::EgoPlan>::type_name(),
                      &run_topic<msg::EgoPlan>});
  }
  return topics;
}

const std::vector<KnownTopic>& known_topics() {
  static const std::vector<KnownTopic> kTopics = make_known_topics();
  return kTopics;
}

}  // namespace

bool is_inspect_command(const char* name) {
  for (const char* c : kInspectCommands) {
    if (std::strcmp(name, c) == 0) return true;
  }
  return false;
}

int run_inspect(int argc, char** argv) {
  try {
    Options o;
    if (auto rc = parse(argc, argv, &o)) return *rc;
    install_shutdown_handlers();
    if (o.command == "list") return run_list(o);
    std::string name = o.topic;
    if (!name.empty() && name[0] == '/') name.erase(0, 1);  // ROS-style "/mpog/vehicle_state"
    for (const KnownTopic& t : known_topics()) {
      if (name == t.name) {
        o.topic = t.name;
        return t.run(o, dds::kMonitorProfile);
      }
    }
    std::string known;
    for (const KnownTopic& t : known_topics()) {
      known += std::string("\n  ") + t.name + "  [" + t.type + "]";
    }
    std::fprintf(stderr, "mpog-monitor %s: unknown topic '%s'; this stack's topics are:%s\n",
                 o.command.c_str(), o.topic.c_str(), known.c_str());
    return kExitUsage;
  } catch (const UsageError& e) {
    std::fprintf(stderr, "mpog-monitor: %s\n(try mpog-monitor %s --help)\n", e.what(), argv[0]);
    return kExitUsage;
  } catch (const std::invalid_argument& e) {  // DDS configuration (profile, domain)
    std::fprintf(stderr, "mpog-monitor: %s\n", e.what());
    return kExitUsage;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "mpog-monitor: %s\n", e.what());
    return kExitNothing;
  }
}

}  // namespace mpog::services
