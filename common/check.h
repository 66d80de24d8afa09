// Always-on checks, in the three tiers of docs/STYLE.md:
//  - MPOG_THROW_UNLESS: user input (construction, configuration) -> std::invalid_argument naming
//  the value;
//  - MPOG_DEMAND: internal invariants -> abort with file:line, in every build type;
//  - the real-time path returns a status instead (see the solvers).
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>

namespace mpog::internal {
[[noreturn]] void abort_with(const char* condition, const char* file, int line);
}  // namespace mpog::internal

#define MPOG_DEMAND(condition)                                                      \
  do {                                                                              \
    if (!(condition)) ::mpog::internal::abort_with(#condition, __FILE__, __LINE__); \
  } while (0)

// `message` is a stream expression: MPOG_THROW_UNLESS(dt > 0, "dt_s must be > 0, got " << dt);
#define MPOG_THROW_UNLESS(condition, message)                \
  do {                                                       \
    if (!(condition)) {                                      \
      std::ostringstream mpog_throw_stream_;                 \
      mpog_throw_stream_ << message;                         \
      throw std::invalid_argument(mpog_throw_stream_.str()); \
    }                                                        \
  } while (0)
