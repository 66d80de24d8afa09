// What mpog-monitor's commands (inspect.h: list, echo, hz, delay; record.h: record, play;
// serve.h: serve) share: the usage error (exit 2), the checked seconds parser, whose message names
// the flag and the value, and the DDS options. Integers: cli::to_int (cli/app.h).
#pragma once

#include <CLI/CLI.hpp>
#include <stdexcept>
#include <string>

namespace mpog::services {

struct UsageError : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

// A finite number >= lo; UsageError "FLAG: expected ..., got 'TEXT'" otherwise.
double parse_seconds(const std::string& flag, const char* text, double lo = 0.0);

// The DDS options every command has, under "Common options": --domain D (0..232; -1 in *domain
// means the default) and --participant-profile P.
void add_dds_options(CLI::App& app, int* domain, std::string* profile);

}  // namespace mpog::services
