// mpog-can: candump / cansend / canplayer for every CAN bus URI (socketcan:IFACE, udp://GROUP:PORT,
// mem:NAME).
//
//   mpog-can dump URI [--log] [--decode-vesc] [--count N] [--timeout-ms T] [--filter ID:MASK]...
//   mpog-can send URI ID#DATA
//   mpog-can play FILE [URI] [IFACE=URI]...
//
// dump prints one line per frame in candump -ta style, or with --log in candump -L's log format
// (hw/can_log.h); --count stops after N frames, --timeout-ms after T ms (exit 1 when --count frames
// did not arrive in time). send takes cansend syntax: 3 hex digits = standard id, 8 = extended;
// data as hex bytes, optionally dot-separated; ID#R[len] for a remote frame. play sends a candump
// -L log's frames with the log's timing, as canplayer: the first at once, each next one at its
// offset from the first; a line's interface goes to the bus IFACE=URI names, else to URI, else to
// the interface itself (a URI, or a name N: socketcan:N). The whole file is checked before the
// first frame is sent. Exit codes: 0 done, 1 bus or timeout failure, 2 usage error or a malformed
// log line (FILE:LINE: ...).
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cinttypes>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "cli/app.h"
#include "hw/can_bus.h"
#include "hw/can_log.h"
#include "hw/vesc.h"

namespace {

using mpog::hw::CanBus;
using mpog::hw::CanFilter;
using mpog::hw::CanFrame;
using mpog::hw::CanStatus;
using mpog::hw::hex_value;
using mpog::hw::is_hex;

using mpog::cli::kExitFailure;
using mpog::cli::kExitOk;
using mpog::cli::kExitUsage;

// The syntax notes of --help (the options describe themselves).
constexpr const char* kSyntax =
    "URI: socketcan:IFACE | udp://GROUP:PORT (e.g. udp://239.0.0.1:20000) |\n"
    "     udp://LOCAL_IP:PORT/REMOTE_IP:PORT (point to point, as cannelloni) | mem:NAME\n"
    "ID#DATA (cansend syntax): 123#DEADBEEF (standard id: 3 hex digits), 00000317#0000C738\n"
    "  (extended id: 8 hex digits), 123#11.22.33 (dot-separated bytes), 123#R or 123#R4 (remote).\n"
    "--filter ID:MASK (candump syntax, hex; 8-digit ID = extended; ID~MASK inverts), repeatable.\n"
    "--log: candump -L lines, \"(1700000000.123456) can0 123#DEADBEEF\" (a file for play or\n"
    "  canplayer). play: FILE's frames with its timing (canplayer); a line's interface is sent to\n"
    "  the URI an IFACE=URI assignment names, else to URI, else to the interface itself (a URI,\n"
    "  or a SocketCAN interface name).\n";

struct UsageError : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

// candump's ID:MASK (and ID~MASK).
CanFilter parse_filter(const std::string& text) {
  std::size_t sep = text.find(':');
  bool inverted = false;
  if (sep == std::string::npos) {
    sep = text.find('~');
    inverted = true;
  }
  if (sep == std::string::npos) {
    throw UsageError("malformed filter '" + text + "' (expected ID:MASK or ID~MASK, hex)");
  }
  const std::string id = text.substr(0, sep);
  const std::string mask = text.substr(sep + 1);
  if (!is_hex(id) || !is_hex(mask) || id.size() > 8 || mask.size() > 8) {
    throw UsageError("malformed filter '" + text + "' (expected ID:MASK or ID~MASK, hex)");
  }
  CanFilter f;
  f.id = hex_value(id);
  f.mask = hex_value(mask) & ~mpog::hw::kCanErrFlag;
  if (id.size() == 8) f.id |= mpog::hw::kCanEffFlag;
  if (inverted) f.id |= mpog::hw::kCanInvFilter;
  return f;
}

std::string error_classes_text(uint32_t classes) {
  static const struct {
    uint32_t bit;
    const char* name;
  } kNames[] = {
      {mpog::hw::kCanErrTxTimeout, "tx-timeout"}, {mpog::hw::kCanErrLostArb, "lost-arb"},
      {mpog::hw::kCanErrCrtl, "controller"},      {mpog::hw::kCanErrProt, "protocol"},
      {mpog::hw::kCanErrTrx, "transceiver"},      {mpog::hw::kCanErrAck, "no-ack"},
      {mpog::hw::kCanErrBusOff, "bus-off"},       {mpog::hw::kCanErrBusError, "bus-error"},
      {mpog::hw::kCanErrRestarted, "restarted"},  {mpog::hw::kCanErrCnt, "counters"}};
  std::string out;
  for (const auto& n : kNames) {
    if ((classes & n.bit) != 0) {
      if (!out.empty()) out += ',';
      out += n.name;
    }
  }
  return out;
}

// The interface field of a candump -L line for a bus: a SocketCAN bus's interface (as candump
// writes it), any other bus's URI.
std::string log_interface(const std::string& uri) {
  const mpog::hw::CanUri parsed = mpog::hw::parse_can_uri(uri);
  return parsed.scheme == mpog::hw::CanUri::Scheme::kSocketCan ? parsed.name : uri;
}

void print_log_line(const CanBus& bus, const CanFrame& f, int64_t stamp_ns) {
  std::printf("%s\n", mpog::hw::format_log_line(stamp_ns, log_interface(bus.name()), f).c_str());
  std::fflush(stdout);
}

void print_frame(const CanBus& bus, const CanFrame& f, int64_t stamp_ns, bool decode_vesc) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), " (%010" PRId64 ".%06" PRId64 ")  ", stamp_ns / 1000000000,
                (stamp_ns % 1000000000) / 1000);
  std::string out = buf;
  out += bus.name();
  out += "  ";
  if (f.error()) {
    std::snprintf(buf, sizeof(buf), "%08" PRIX32,
                  f.id & (mpog::hw::kCanErrFlag | mpog::hw::kCanErrMask));
  } else if (f.extended()) {
    std::snprintf(buf, sizeof(buf), "%08" PRIX32, f.id & mpog::hw::kCanEffMask);
  } else {
    std::snprintf(buf, sizeof(buf), "%03" PRIX32, f.id & mpog::hw::kCanSffMask);
  }
  out += buf;
  std::snprintf(buf, sizeof(buf), "   [%u] ", static_cast<unsigned>(f.dlc));
  out += buf;
  if (f.remote()) {
    out += " remote request";
  } else {
    for (uint8_t i = 0; i < f.dlc && i < mpog::hw::kCanMaxDlc; ++i) {
      std::snprintf(buf, sizeof(buf), " %02X", static_cast<unsigned>(f.data[i]));
      out += buf;
    }
  }
  if (f.error()) out += "   ERRORFRAME " + error_classes_text(f.id & mpog::hw::kCanErrMask);
  if (decode_vesc) {
    const std::string d = mpog::hw::vesc::describe(f);
    if (!d.empty()) out += "  " + d;
  }
  std::printf("%s\n", out.c_str());
  std::fflush(stdout);
}

struct DumpArgs {
  std::string uri;
  bool decode_vesc = false;
  bool log = false;
  long count = -1;
  long timeout_ms = -1;
  std::vector<CanFilter> filters;
};

int dump(const DumpArgs& d) {
  const std::string& uri = d.uri;
  const bool decode_vesc = d.decode_vesc, log = d.log;
  const long count = d.count, timeout_ms = d.timeout_ms;
  const std::vector<CanFilter>& filters = d.filters;
  if (log && decode_vesc) throw UsageError("--log and --decode-vesc exclude each other");
  auto bus = mpog::hw::open_can_bus(uri);
  bus->set_error_filter(mpog::hw::kCanErrMask);
  if (!filters.empty() && bus->set_filters(filters) != CanStatus::kOk) {
    std::fprintf(stderr, "mpog-can: %s: could not set the filters\n", uri.c_str());
    return kExitFailure;
  }
  const auto start = std::chrono::steady_clock::now();
  const auto end = start + std::chrono::milliseconds(timeout_ms < 0 ? 0 : timeout_ms);
  long printed = 0;
  while (count < 0 || printed < count) {
    CanBus::Timeout wait = CanBus::kForever;
    if (timeout_ms >= 0) {
      wait = std::chrono::duration_cast<CanBus::Timeout>(end - std::chrono::steady_clock::now());
      if (wait < CanBus::Timeout::zero()) wait = CanBus::kNoWait;
    }
    CanFrame frame;
    int64_t stamp_ns = 0;
    const CanStatus status = bus->receive(&frame, wait, &stamp_ns);
    if (status == CanStatus::kOk) {
      if (log) {
        print_log_line(*bus, frame, stamp_ns);
      } else {
        print_frame(*bus, frame, stamp_ns, decode_vesc);
      }
      ++printed;
      continue;
    }
    if (status == CanStatus::kTimeout) {
      if (count >= 0) {
        std::fprintf(stderr, "mpog-can: %s: timed out after %ld ms with %ld of %ld frames\n",
                     uri.c_str(), timeout_ms, printed, count);
        return kExitFailure;
      }
      return kExitOk;
    }
    std::fprintf(stderr, "mpog-can: %s: receive failed (%" PRIu64 " I/O errors)\n", uri.c_str(),
                 bus->stats().io_errors);
    return kExitFailure;
  }
  return kExitOk;
}

int send(const std::string& uri, const std::string& frame_text) {
  const CanFrame frame = mpog::hw::parse_frame_text(frame_text);
  auto bus = mpog::hw::open_can_bus(uri);
  const CanStatus status = bus->send(frame, std::chrono::milliseconds(100));
  if (status != CanStatus::kOk) {
    std::fprintf(stderr, "mpog-can: %s: send failed: %s\n", uri.c_str(),
                 mpog::hw::to_string(status));
    return kExitFailure;
  }
  return kExitOk;
}

// Thrown for a malformed log line: FILE:LINE: what (exit 2, as a usage error).
struct LogError : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

int play(const std::string& path, const std::vector<std::string>& targets) {
  std::string default_uri;
  std::map<std::string, std::string> assigned;  // log interface -> bus URI
  for (const std::string& arg : targets) {
    const std::size_t eq = arg.find('=');
    if (eq != std::string::npos) {
      if (eq == 0 || eq + 1 == arg.size()) throw UsageError("malformed assignment '" + arg + "'");
      assigned[arg.substr(0, eq)] = arg.substr(eq + 1);
    } else if (default_uri.empty()) {
      default_uri = arg;
    } else {
      throw UsageError("unexpected argument '" + arg + "' for play");
    }
  }
  std::ifstream in(path);
  if (!in) throw UsageError("cannot open '" + path + "': " + std::strerror(errno));
  std::vector<mpog::hw::CanLogLine> lines;
  std::string text;
  for (int number = 1; std::getline(in, text); ++number) {
    if (!text.empty() && text.back() == '\r') text.pop_back();
    if (text.empty()) continue;
    try {
      lines.push_back(mpog::hw::parse_log_line(text));
    } catch (const mpog::hw::CanTextError& e) {
      throw LogError(path + ":" + std::to_string(number) + ": " + e.what());
    }
  }
  if (in.bad()) throw UsageError("cannot read '" + path + "'");
  // The buses, opened (and their URIs checked) before the first frame goes out.
  std::map<std::string, std::unique_ptr<CanBus>> buses;  // by URI
  std::vector<CanBus*> bus_of(lines.size());
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const std::string& iface = lines[i].interface;
    std::string uri;
    if (auto a = assigned.find(iface); a != assigned.end()) {
      uri = a->second;
    } else if (!default_uri.empty()) {
      uri = default_uri;
    } else {
      uri = iface.find(':') != std::string::npos ? iface : "socketcan:" + iface;
    }
    auto& bus = buses[uri];
    if (!bus) bus = mpog::hw::open_can_bus(uri);
    bus_of[i] = bus.get();
  }
  const auto start = std::chrono::steady_clock::now();
  long sent = 0;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const int64_t offset_ns = lines[i].stamp_ns - lines.front().stamp_ns;
    if (offset_ns > 0) std::this_thread::sleep_until(start + std::chrono::nanoseconds(offset_ns));
    const CanStatus status = bus_of[i]->send(lines[i].frame, std::chrono::milliseconds(100));
    if (status != CanStatus::kOk) {
      std::fprintf(stderr, "mpog-can: %s: send of %s failed: %s (%ld of %zu frames sent)\n",
                   bus_of[i]->name().c_str(), mpog::hw::format_frame_text(lines[i].frame).c_str(),
                   mpog::hw::to_string(status), sent, lines.size());
      return kExitFailure;
    }
    ++sent;
  }
  return kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  auto app =
      mpog::cli::make_app("mpog-can",
                          "candump / cansend / canplayer for every CAN bus URI (socketcan:IFACE, "
                          "udp://GROUP:PORT, mem:NAME).");
  app->footer(kSyntax);
  app->require_subcommand(1);
  app->set_help_all_flag("--help-all", "print this help and every command's");
  DumpArgs d;
  CLI::App* dump_cmd = app->add_subcommand(
      "dump", "print one line per frame in candump -ta style (or candump -L's log format)");
  dump_cmd->add_option("uri", d.uri, "the bus")->type_name("URI")->required();
  dump_cmd->add_flag("--log", d.log, "candump -L lines (a file for play or canplayer)");
  dump_cmd->add_flag("--decode-vesc", d.decode_vesc, "decode the VESC frames");
  mpog::cli::value(*dump_cmd, "--count", "N",
                   "stop after N frames (exit 1 when they did not arrive in time)",
                   [&](const std::string&, const char* v) {
                     d.count = mpog::cli::to_int(v, 0, std::numeric_limits<long>::max());
                   });
  mpog::cli::value(*dump_cmd, "--timeout-ms", "T", "stop after T ms",
                   [&](const std::string&, const char* v) {
                     d.timeout_ms = mpog::cli::to_int(v, 0, std::numeric_limits<long>::max());
                   });
  mpog::cli::value(
      *dump_cmd, "--filter", "ID:MASK",
      "candump's filter (hex; 8-digit ID = extended; ID~MASK inverts), repeatable",
      [&](const std::string&, const char* v) { d.filters.push_back(parse_filter(v)); });
  std::string send_uri, frame_text;
  CLI::App* send_cmd = app->add_subcommand("send", "send one frame (cansend syntax)");
  send_cmd->add_option("uri", send_uri, "the bus")->type_name("URI")->required();
  send_cmd->add_option("frame", frame_text, "the frame")->type_name("ID#DATA")->required();
  std::string play_file;
  std::vector<std::string> play_targets;
  CLI::App* play_cmd = app->add_subcommand(
      "play",
      "send a candump -L log's frames with the log's timing (canplayer); the whole file is "
      "checked before the first frame is sent");
  play_cmd->add_option("file", play_file, "the log")->type_name("FILE")->required();
  play_cmd
      ->add_option("targets", play_targets,
                   "where a line's interface is sent: the URI an IFACE=URI names, else URI, "
                   "else the interface itself (a URI, or a SocketCAN interface name)")
      ->type_name("[URI] [IFACE=URI]...");
  try {
    if (auto rc = mpog::cli::parse(*app, argc, argv)) return *rc;
    if (dump_cmd->parsed()) return dump(d);
    if (send_cmd->parsed()) return send(send_uri, frame_text);
    return play(play_file, play_targets);
  } catch (const LogError& e) {
    std::fprintf(stderr, "mpog-can: %s\n", e.what());
    return kExitUsage;
  } catch (const std::invalid_argument& e) {  // UsageError and bad URIs
    std::fprintf(stderr, "mpog-can: %s\n(try mpog-can --help)\n", e.what());
    return kExitUsage;
  } catch (const std::exception& e) {  // the bus could not be opened
    std::fprintf(stderr, "mpog-can: %s\n", e.what());
    return kExitFailure;
  }
}
