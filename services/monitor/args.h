// What mpog-monitor's hand-parsed commands (inspect.h: list, echo, hz, delay; record.h: record,
// play) share: the usage error (exit 2) and the checked number parsers, whose messages name the
// flag and the value.
#pragma once

#include <stdexcept>
#include <string>

namespace mpog::services {

struct UsageError : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

// A finite number >= lo; UsageError "FLAG: expected ..., got 'TEXT'" otherwise.
double parse_seconds(const std::string& flag, const char* text, double lo = 0.0);
// A decimal integer in [lo, hi].
long parse_long(const std::string& flag, const char* text, long lo, long hi);

}  // namespace mpog::services
