// Small command-line helpers shared by the in-process tools inside their CLI11 options' callbacks
// (cli/app.h): strict parsing of doubles and usage errors (exit code 2) that name the offending
// value. Integers: cli::to_int (cli/app.h).
#pragma once

#include <cmath>
#include <cstdio>
#include <cstdlib>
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

}  // namespace mpog::cli
