#include "services/monitor/record.h"

#include <spdlog/spdlog.h>
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "cli/app.h"
#include "common/dds/participant.h"
#include "common/dds/raw_topic.h"
#include "common/dds/topics.h"
#include "runtime/runtime.h"
#include "services/monitor/args.h"
#include "services/monitor/mcap.h"
#include "services/monitor/stack_topics.h"

namespace mpog::services {

using namespace runtime;  // NOLINT(google-build-using-namespace): the services are built on it
namespace {

constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;
constexpr int kExitUsage = 2;
constexpr int64_t kNsPerS = 1000000000LL;
constexpr const char* kRecordHelp =
    "Every sample of the TOPICs (default: all of the stack's topics) into the MCAP file FILE: CDR "
    "as on the wire, schemas as OMG IDL, zstd chunks, indexes and summary. Stops on "
    "SIGINT/SIGTERM, after D s (--duration-s) or N samples (--count); FILE appears complete then "
    "(it is written as FILE.partial until the end).";
constexpr const char* kPlayHelp =
    "Checks FILE whole (structure, CRCs, schemas against this build's topic types, every "
    "message), then publishes each message on its topic at its recorded time / R (--rate, default "
    "1); --loop starts again at the end. --wait-readers N: first wait up to W s (--wait-s, "
    "default 10) until every topic has N matched readers.";
constexpr const char* kExitText =
    "Exit: 0 done; 1 FILE cannot be written or is truncated, corrupt or of another schema,\n"
    "      nothing recorded within --timeout-s, readers not matched within --wait-s; 2 usage.\n";

struct Options {
  std::string command;
  std::string out;
  std::string file;
  std::vector<const TopicSpec*> topics;
  int domain = -1;
  std::string profile;
  double duration_s = 0.0;
  long count = 0;
  double timeout_s = 0.0;
  mcap::Compression compression = mcap::Compression::kZstd;
  double rate = 1.0;
  bool loop = false;
  int wait_readers = 0;
  double wait_s = 10.0;
  bool reliable = false;
};

// Parses argv (argv[0] is the command) into *out. std::nullopt: run; otherwise the exit code
// (--help, --version, --completion-words, a CLI11 usage error, printed). Checks throw UsageError.
std::optional<int> parse(int argc, char** argv, Options* out) {
  Options& o = *out;
  o.command = argv[0];
  const bool record = o.command == "record";
  auto app = cli::make_app("mpog-monitor " + o.command, record ? kRecordHelp : kPlayHelp);
  app->footer(kExitText);
  // An option of the other command: named as such (not just "not expected").
  const auto only = [&](const std::string& a, bool for_record) {
    if (for_record != record) {
      throw UsageError(a + " is an option of " + (for_record ? "record" : "play") + ", not " +
                       o.command);
    }
  };
  add_dds_options(*app, &o.domain, &o.profile);
  cli::flag(*app, "--reliable",
            "both commands: reliable endpoints with deep histories, for a lossless copy from play "
            "to record; they do not match the stack's endpoints (docs/operations.md)",
            [&] { o.reliable = true; });
  cli::value(*app, "-o,--out", "FILE",
             "record: the MCAP file (required; written as FILE.partial until the end)",
             [&](const std::string& a, const char* next) {
               only(a, true);
               o.out = next;
             });
  cli::value(*app, "--duration-s", "D", "record: stop after D s",
             [&](const std::string& a, const char* next) {
               only(a, true);
               o.duration_s = parse_seconds(a, next);
             });
  cli::value(*app, "--count", "N", "record: stop after N samples",
             [&](const std::string& a, const char* next) {
               only(a, true);
               o.count = cli::to_int(next, 1, 1000000000L);
             });
  cli::value(*app, "--timeout-s", "T",
             "record: give up (exit 1) when nothing is recorded within T s",
             [&](const std::string& a, const char* next) {
               only(a, true);
               o.timeout_s = parse_seconds(a, next);
             });
  cli::value(*app, "--compression", "zstd|none", "record: the chunks' compression (default zstd)",
             [&](const std::string& a, const char* next) {
               only(a, true);
               const std::string c = next;
               if (c == "zstd") {
                 o.compression = mcap::Compression::kZstd;
               } else if (c == "none") {
                 o.compression = mcap::Compression::kNone;
               } else {
                 throw UsageError("--compression: expected zstd or none, got '" + c + "'");
               }
             });
  cli::value(*app, "--rate", "R", "play: at the recorded time / R (default 1)",
             [&](const std::string& a, const char* next) {
               only(a, false);
               o.rate = parse_seconds(a, next, 1e-6);
             });
  cli::flag(*app, "--loop", "play: start again at the end", [&] {
    only("--loop", false);
    o.loop = true;
  });
  cli::value(*app, "--wait-readers", "N",
             "play: first wait until every topic has N matched readers",
             [&](const std::string& a, const char* next) {
               only(a, false);
               o.wait_readers = static_cast<int>(cli::to_int(next, 0, 1000));
             });
  cli::value(*app, "--wait-s", "W", "play: wait at most W s for them (default 10)",
             [&](const std::string& a, const char* next) {
               only(a, false);
               o.wait_s = parse_seconds(a, next);
             });
  std::vector<std::string> words;
  app->add_option("args", words,
                  record ? "the topics (default: all of the stack's topics)" : "the MCAP file")
      ->type_name(record ? "TOPIC..." : "FILE");
  if (auto rc = cli::parse(*app, argc, argv)) return *rc;
  for (const std::string& a : words) {
    if (record) {
      const TopicSpec* t = find_stack_topic(a);
      if (t == nullptr) {
        throw UsageError("unknown topic '" + a +
                         "'; this stack's topics are:" + known_topics_text());
      }
      if (std::find(o.topics.begin(), o.topics.end(), t) == o.topics.end()) o.topics.push_back(t);
    } else if (o.file.empty()) {
      o.file = a;
    } else {
      throw UsageError("unexpected argument '" + a + "'");
    }
  }
  if (record && o.out.empty()) throw UsageError("record needs -o FILE");
  if (!record && o.file.empty()) throw UsageError("play needs a FILE");
  if (record && o.topics.empty()) {
    for (const TopicSpec& t : stack_topics()) o.topics.push_back(&t);
  }
  return std::nullopt;
}

std::unique_ptr<dds::Participant> make_participant(const Options& o) {
  dds::ParticipantConfig pc;
  pc.domain_id = o.domain;
  pc.participant_profile = o.profile;
  pc.name = "mpog-monitor-" + o.command;
  return std::make_unique<dds::Participant>(pc);
}

std::unique_ptr<dds::RawChecker> checker_of(const TopicSpec& t) {
  return std::make_unique<dds::RawChecker>(t.create());
}

int run_record(const Options& o) {
  auto participant = make_participant(o);
  mcap::WriterOptions wo;
  wo.compression = o.compression;
  wo.library = "mpog-monitor record";
  mcap::Writer writer(o.out, wo);  // removes its partial file unless closed
  struct Track {
    const TopicSpec* spec;
    uint16_t channel;
    uint32_t sequence = 0;
    uint64_t bad = 0;
    std::unique_ptr<dds::RawChecker> check;  // decodes each sample
    std::unique_ptr<dds::RawSubscriber> reader;
  };
  std::vector<Track> tracks;
  for (const TopicSpec* t : o.topics) {
    const uint16_t schema = writer.add_schema(t->type_name, kSchemaEncoding, t->idl);
    Track track{
        t,      writer.add_channel(schema, t->name, kMessageEncoding, {}), 0, 0, checker_of(*t),
        nullptr};
    track.reader = std::make_unique<dds::RawSubscriber>(
        *participant, t->name, t->create(),
        o.reliable ? dds::kRecordReliableProfile : dds::kRecordProfile);
    tracks.push_back(std::move(track));
  }
  RateLimiter bad_log(std::chrono::seconds(1));
  dds::RawSample sample;
  const int64_t begin = monotonic_ns();
  uint64_t total = 0;
  int rc = kExitOk;
  bool done = false;
  // Takes every sample the readers hold into the file.
  auto take_all = [&]() {
    for (Track& t : tracks) {
      while (!done && t.reader->take(&sample)) {
        const auto log_time = static_cast<uint64_t>(stamp_ns());
        if (!t.check->decodes(sample.cdr)) {
          // A sample that does not decode as its topic's type: counted, logged, dropped.
          ++t.bad;
          uint64_t suppressed = 0;
          if (bad_log.allow(monotonic_ns(), &suppressed)) {
            spdlog::warn(
                "{}: dropped a sample of {} bytes that does not decode as {} ({} dropped "
                "on this topic; {} more warnings suppressed)",
                t.spec->name, sample.cdr.size(), t.spec->type_name, t.bad, suppressed);
          }
          continue;
        }
        const uint64_t publish_time = sample.source_timestamp_ns >= 0
                                          ? static_cast<uint64_t>(sample.source_timestamp_ns)
                                          : log_time;
        writer.write(t.channel, t.sequence++, log_time, publish_time, sample.cdr.data(),
                     sample.cdr.size());
        ++total;
        if (o.count > 0 && static_cast<long>(total) >= o.count) done = true;
      }
    }
  };
  while (!done && !shutdown_requested()) {
    tracks.front().reader->wait(std::chrono::milliseconds(2));
    take_all();
    const double elapsed = static_cast<double>(monotonic_ns() - begin) * 1e-9;
    if (o.duration_s > 0 && elapsed >= o.duration_s) break;
    if (total == 0 && o.timeout_s > 0 && elapsed >= o.timeout_s) {
      std::fprintf(stderr,
                   "mpog-monitor record: no sample within %g s on DDS domain %d; %s not written\n",
                   o.timeout_s, participant->domain_id(), o.out.c_str());
      return kExitFailure;  // the writer's destructor removes the partial file
    }
  }
  take_all();      // what arrived before the signal
  tracks.clear();  // the readers before the participant
  writer.close();
  std::string per_topic;
  for (const TopicSpec* t : o.topics)
    per_topic += std::string(per_topic.empty() ? "" : ", ") + t->name;
  std::fprintf(stderr, "mpog-monitor record: %llu messages on %zu topic(s) (%s) in %s\n",
               static_cast<unsigned long long>(total), o.topics.size(), per_topic.c_str(),
               o.out.c_str());
  return rc;
}

// What play publishes: the file's messages with their topics, checked.
struct Playlist {
  std::vector<const TopicSpec*> channel_topic;  // per channel index (in `channels`)
  std::map<uint16_t, std::size_t> channel_index;
  std::vector<mcap::Message> messages;  // sorted by log time
};

// Throws mcap::FormatError naming the file and what does not fit this build's topics.
Playlist load(const std::string& path) {
  mcap::Recording rec = mcap::read_file(path);
  Playlist pl;
  std::map<uint16_t, std::unique_ptr<dds::RawChecker>> checks;
  for (const auto& [id, ch] : rec.channels) {
    auto bad = [&](const std::string& why) {
      return mcap::FormatError(path + ": channel " + std::to_string(id) + " (topic '" + ch.topic +
                               "'): " + why);
    };
    const TopicSpec* t = find_stack_topic(ch.topic);
    if (t == nullptr) throw bad("not a topic of this stack; its topics are:" + known_topics_text());
    if (ch.message_encoding != kMessageEncoding) {
      throw bad("message encoding '" + ch.message_encoding + "', expected '" + kMessageEncoding +
                "'");
    }
    auto s = rec.schemas.find(ch.schema_id);
    if (s == rec.schemas.end()) throw bad("no schema");
    const mcap::Schema& schema = s->second;
    if (schema.encoding != kSchemaEncoding || schema.name != t->type_name) {
      throw bad("wrong schema: '" + schema.name + "' (" + schema.encoding + "), expected '" +
                t->type_name + "' (" + kSchemaEncoding + ")");
    }
    if (schema.data != t->idl) {
      throw bad("wrong schema: the file's IDL of " + schema.name +
                " differs from this build's (recorded by another version of the stack)");
    }
    pl.channel_index[id] = pl.channel_topic.size();
    pl.channel_topic.push_back(t);
    checks[id] = checker_of(*t);
  }
  for (std::size_t i = 0; i < rec.messages.size(); ++i) {
    const mcap::Message& m = rec.messages[i];
    const TopicSpec* t = pl.channel_topic[pl.channel_index.at(m.channel_id)];
    if (!checks.at(m.channel_id)->decodes(m.data)) {
      throw mcap::FormatError(path + ": message " + std::to_string(i) + " (topic '" + t->name +
                              "', sequence " + std::to_string(m.sequence) + ", " +
                              std::to_string(m.data.size()) + " bytes) does not decode as " +
                              t->type_name + " (corrupt or of another schema)");
    }
  }
  pl.messages = std::move(rec.messages);
  std::stable_sort(
      pl.messages.begin(), pl.messages.end(),
      [](const mcap::Message& a, const mcap::Message& b) { return a.log_time_ns < b.log_time_ns; });
  return pl;
}

// Sleeps until monotonic time `at_ns` in slices, so that SIGINT/SIGTERM ends it: false then.
bool sleep_until(int64_t at_ns) {
  while (!shutdown_requested()) {
    const int64_t now = monotonic_ns();
    if (now >= at_ns) return true;
    const int64_t step = std::min<int64_t>(at_ns - now, 50000000);
    timespec ts{static_cast<time_t>(step / kNsPerS), static_cast<long>(step % kNsPerS)};
    nanosleep(&ts, nullptr);
  }
  return false;
}

int run_play(const Options& o) {
  Playlist pl;
  try {
    pl = load(o.file);
  } catch (const mcap::FormatError& e) {
    std::fprintf(stderr, "mpog-monitor play: %s\n", e.what());
    return kExitFailure;
  }
  if (pl.messages.empty()) {
    std::fprintf(stderr, "mpog-monitor play: %s holds no messages\n", o.file.c_str());
    return kExitFailure;
  }
  auto participant = make_participant(o);
  int rc = kExitOk;
  uint64_t published = 0;
  uint64_t refused = 0;
  {
    std::vector<std::unique_ptr<dds::RawPublisher>> writers;
    for (const TopicSpec* t : pl.channel_topic) {
      writers.push_back(std::make_unique<dds::RawPublisher>(
          *participant, t->name, t->create(),
          o.reliable ? dds::kReplayReliableProfile : t->writer_profile));
    }
    if (o.wait_readers > 0) {
      const auto timeout = std::chrono::nanoseconds(static_cast<int64_t>(o.wait_s * 1e9));
      for (const auto& w : writers) {
        if (!w->wait_for_matched(o.wait_readers, timeout)) {
          std::fprintf(stderr,
                       "mpog-monitor play: %s has %d matched reader(s) after %g s, --wait-readers "
                       "asks for %d (DDS domain %d)\n",
                       w->topic().c_str(), w->matched_count(), o.wait_s, o.wait_readers,
                       participant->domain_id());
          return kExitFailure;
        }
      }
    }
    RateLimiter refused_log(std::chrono::seconds(1));
    dds::RawSample sample;
    bool stop = false;
    do {
      const uint64_t first = pl.messages.front().log_time_ns;
      const int64_t start = monotonic_ns();
      for (const mcap::Message& m : pl.messages) {
        const auto offset = static_cast<double>(m.log_time_ns - first) / o.rate;
        if (!sleep_until(start + static_cast<int64_t>(offset))) {
          stop = true;
          break;
        }
        sample.cdr = m.data;
        dds::RawPublisher& w = *writers[pl.channel_index.at(m.channel_id)];
        if (w.publish(sample)) {
          ++published;
        } else {
          ++refused;
          uint64_t suppressed = 0;
          if (refused_log.allow(monotonic_ns(), &suppressed)) {
            spdlog::warn("{}: Fast DDS refused a sample ({} refused; {} warnings suppressed)",
                         w.topic(), refused, suppressed);
          }
        }
      }
    } while (o.loop && !stop);
    if (o.reliable) {
      // A lossless copy: every sample acknowledged before the writers go.
      for (const auto& w : writers) {
        if (!w->wait_for_acknowledgments(std::chrono::seconds(10))) {
          std::fprintf(stderr, "mpog-monitor play: %s: not every sample acknowledged in 10 s\n",
                       w->topic().c_str());
          rc = kExitFailure;
        }
      }
    }
  }
  std::fprintf(stderr, "mpog-monitor play: %llu messages published from %s (%llu refused)\n",
               static_cast<unsigned long long>(published), o.file.c_str(),
               static_cast<unsigned long long>(refused));
  if (refused > 0) rc = kExitFailure;
  return rc;
}

}  // namespace

bool is_record_command(const char* name) {
  for (const char* c : kRecordCommands) {
    if (std::strcmp(name, c) == 0) return true;
  }
  return false;
}

int run_record_command(int argc, char** argv) {
  try {
    Options o;
    if (auto rc = parse(argc, argv, &o)) return *rc;
    install_shutdown_handlers();
    return o.command == "record" ? run_record(o) : run_play(o);
  } catch (const UsageError& e) {
    std::fprintf(stderr, "mpog-monitor: %s\n(try mpog-monitor %s --help)\n", e.what(), argv[0]);
    return kExitUsage;
  } catch (const std::invalid_argument& e) {  // DDS configuration (profile, domain)
    std::fprintf(stderr, "mpog-monitor: %s\n", e.what());
    return kExitUsage;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "mpog-monitor %s: %s\n", argv[0], e.what());
    return kExitFailure;
  }
}

}  // namespace mpog::services
