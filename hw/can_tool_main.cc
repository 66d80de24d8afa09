// mpog-can: candump / cansend for every CAN bus URI (socketcan:IFACE, udp://GROUP:PORT, mem:NAME).
//
//   mpog-can dump URI [--decode-vesc] [--count N] [--timeout-ms T] [--filter ID:MASK]...
//   mpog-can send URI ID#DATA
//
// dump prints one line per frame in candump -ta style; --count stops after N frames, --timeout-ms
// after T ms (exit 1 when --count frames did not arrive in time). send takes cansend syntax: 3 hex
// digits = standard id, 8 = extended; data as hex bytes, optionally dot-separated; ID#R[len] for a
// remote frame. Exit codes: 0 done, 1 bus or timeout failure, 2 usage error.
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cinttypes>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include "hw/can_bus.h"
#include "hw/vesc.h"

namespace {

using mpog::hw::CanBus;
using mpog::hw::CanFilter;
using mpog::hw::CanFrame;
using mpog::hw::CanStatus;

constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;
constexpr int kExitUsage = 2;

constexpr const char* kUsage =
    "usage:\n"
    "  mpog-can dump URI [--decode-vesc] [--count N] [--timeout-ms T] [--filter ID:MASK]...\n"
    "  mpog-can send URI ID#DATA\n"
    "URI: socketcan:IFACE | udp://GROUP:PORT (e.g. udp://239.0.0.1:20000) | mem:NAME\n"
    "ID#DATA (cansend syntax): 123#DEADBEEF (standard id: 3 hex digits), 00000317#0000C738\n"
    "  (extended id: 8 hex digits), 123#11.22.33 (dot-separated bytes), 123#R or 123#R4 (remote).\n"
    "--filter ID:MASK (candump syntax, hex; 8-digit ID = extended; ID~MASK inverts), repeatable.\n";

struct UsageError : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

bool is_hex(const std::string& s) {
  if (s.empty()) return false;
  for (const char c : s) {
    if (!std::isxdigit(static_cast<unsigned char>(c))) return false;
  }
  return true;
}

uint32_t hex_value(const std::string& s) {
  return static_cast<uint32_t>(std::strtoul(s.c_str(), nullptr, 16));
}

int hex_digit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

// cansend's ID#DATA.
CanFrame parse_frame(const std::string& text) {
  auto bad = [&text](const std::string& why) {
    return UsageError("malformed frame '" + text + "': " + why +
                      " (expected ID#DATA: 123#11.22, 00000317#0000C738, 123#R)");
  };
  const std::size_t hash = text.find('#');
  if (hash == std::string::npos) throw bad("missing '#'");
  const std::string id_text = text.substr(0, hash);
  std::string rest = text.substr(hash + 1);
  if (!is_hex(id_text)) throw bad("the id '" + id_text + "' is not hex");
  CanFrame frame;
  if (id_text.size() == 3) {
    const uint32_t id = hex_value(id_text);
    if (id > mpog::hw::kCanSffMask) throw bad("a standard id is at most 7FF");
    frame.id = id;
  } else if (id_text.size() == 8) {
    const uint32_t id = hex_value(id_text);
    if ((id & mpog::hw::kCanErrFlag) != 0) {
      // As cansend: an 8-digit id with the error flag is an error frame.
      if ((id & ~(mpog::hw::kCanErrFlag | mpog::hw::kCanErrMask)) != 0) {
        throw bad("an error frame id has only the error flag and classes");
      }
      frame.id = id;
    } else {
      if (id > mpog::hw::kCanEffMask) throw bad("an extended id is at most 1FFFFFFF");
      frame.id = id | mpog::hw::kCanEffFlag;
    }
  } else {
    throw bad("the id must have 3 hex digits (standard) or 8 (extended), got " +
              std::to_string(id_text.size()));
  }
  if (!rest.empty() && rest[0] == '#') throw bad("CAN FD frames (##) are not supported");
  if (!rest.empty() && (rest[0] == 'R' || rest[0] == 'r')) {
    if ((frame.id & mpog::hw::kCanErrFlag) != 0) throw bad("an error frame cannot be remote");
    frame.id |= mpog::hw::kCanRtrFlag;
    if (rest.size() == 1) return frame;
    if (rest.size() == 2 && rest[1] >= '0' && rest[1] <= '8') {
      frame.dlc = static_cast<uint8_t>(rest[1] - '0');
      return frame;
    }
    throw bad("a remote frame is ID#R or ID#R0..8");
  }
  std::size_t i = 0;
  while (i < rest.size()) {
    if (rest[i] == '.') {
      ++i;
      continue;
    }
    if (i + 1 >= rest.size() || hex_digit(rest[i]) < 0 || hex_digit(rest[i + 1]) < 0) {
      throw bad("data must be pairs of hex digits, optionally dot-separated");
    }
    if (frame.dlc == mpog::hw::kCanMaxDlc) throw bad("more than 8 data bytes");
    frame.data[frame.dlc++] =
        static_cast<uint8_t>(hex_digit(rest[i]) * 16 + hex_digit(rest[i + 1]));
    i += 2;
  }
  return frame;
}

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

long parse_number(const std::string& flag, const char* value) {
  if (value == nullptr) throw UsageError(flag + " needs a value");
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(value, &end, 10);
  if (end == value || *end != '\0' || errno != 0 || v < 0) {
    throw UsageError(flag + " must be a non-negative integer, got '" + std::string(value) + "'");
  }
  return v;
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

int dump(int argc, char** argv) {
  if (argc < 3) throw UsageError("dump needs a URI");
  const std::string uri = argv[2];
  bool decode_vesc = false;
  long count = -1;
  long timeout_ms = -1;
  std::vector<CanFilter> filters;
  for (int i = 3; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--decode-vesc") {
      decode_vesc = true;
    } else if (arg == "--count") {
      count = parse_number(arg, i + 1 < argc ? argv[++i] : nullptr);
    } else if (arg == "--timeout-ms") {
      timeout_ms = parse_number(arg, i + 1 < argc ? argv[++i] : nullptr);
    } else if (arg == "--filter") {
      if (i + 1 >= argc) throw UsageError("--filter needs ID:MASK");
      filters.push_back(parse_filter(argv[++i]));
    } else {
      throw UsageError("unknown option '" + arg + "' for dump");
    }
  }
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
      print_frame(*bus, frame, stamp_ns, decode_vesc);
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

int send(int argc, char** argv) {
  if (argc != 4) throw UsageError("send needs a URI and one ID#DATA");
  const std::string uri = argv[2];
  const CanFrame frame = parse_frame(argv[3]);
  auto bus = mpog::hw::open_can_bus(uri);
  const CanStatus status = bus->send(frame, std::chrono::milliseconds(100));
  if (status != CanStatus::kOk) {
    std::fprintf(stderr, "mpog-can: %s: send failed: %s\n", uri.c_str(),
                 mpog::hw::to_string(status));
    return kExitFailure;
  }
  return kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc >= 2 && (std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0)) {
    std::printf("%s", kUsage);
    return kExitOk;
  }
  try {
    if (argc < 2) throw UsageError("missing command (dump or send)");
    const std::string command = argv[1];
    if (command == "dump") return dump(argc, argv);
    if (command == "send") return send(argc, argv);
    throw UsageError("unknown command '" + command + "' (dump or send)");
  } catch (const std::invalid_argument& e) {  // UsageError and bad URIs
    std::fprintf(stderr, "mpog-can: %s\n%s", e.what(), kUsage);
    return kExitUsage;
  } catch (const std::exception& e) {  // the bus could not be opened
    std::fprintf(stderr, "mpog-can: %s\n", e.what());
    return kExitFailure;
  }
}
