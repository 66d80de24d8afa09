// Small command-line helpers shared by the in-process tools inside their CLI11 options' callbacks
// (cli/app.h): strict number parsing and usage errors (exit code 2) that name the offending value.
#pragma once

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <string>

#include "cli/exit_codes.h"

namespace mpog::cli {

inline constexpr int kUsageError = kExitUsage;

[[noreturn]] inline void usage_error(const char* program, const std::string& message) {
  std::fprintf(stderr, "%s: %s\n(try --help)\n", program, message.c_str());
  std::exit(kUsageError);
}

// Parses a finite double or exits with a usage error naming the flag and the text.
inline double parse_double(const char* program, const std::string& flag, const char* text) {
  if (text == nullptr) usage_error(program, flag + " needs a value");
  char* end = nullptr;
  const double v = std::strtod(text, &end);
  if (end == text || *end != '\0' || !std::isfinite(v)) {
    usage_error(program, flag + ": not a finite number: '" + text + "'");
  }
  return v;
}

inline long parse_int(const char* program, const std::string& flag, const char* text) {
  if (text == nullptr) usage_error(program, flag + " needs a value");
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(text, &end, 10);
  if (end == text || *end != '\0') usage_error(program, flag + ": not an integer: '" + text + "'");
  if (errno == ERANGE) {
    usage_error(program, flag + ": '" + text + "' is out of range (" +
                             std::to_string(std::numeric_limits<long>::min()) + ".." +
                             std::to_string(std::numeric_limits<long>::max()) + ")");
  }
  return v;
}

// An integer in [lo, hi] or a usage error "FLAG must be in LO..HI, got TEXT".
inline int parse_int_in(const char* program, const std::string& flag, const char* text, long lo,
                        long hi) {
  const long v = parse_int(program, flag, text);
  if (v < lo || v > hi) {
    usage_error(program, flag + " must be in " + std::to_string(lo) + ".." + std::to_string(hi) +
                             ", got " + std::string(text));
  }
  return static_cast<int>(v);
}

}  // namespace mpog::cli
