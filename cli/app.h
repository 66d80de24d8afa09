// The command-line convention of every mpog executable, on CLI11 (README.md, "Command lines"):
//   --flag value and --flag=value alike; long names with dashes (a tool whose options were spelt
//   with underscores accepts both); --help on the tool and on each subcommand; --version (the
//   project version and the git description); integers checked for overflow and range; exit
//   codes 0 / 1 / 2 (cli/exit_codes.h); a usage error names the offending value.
// Every App made by make_app also has the hidden --completion-words, which prints its
// subcommands and options one a line: deploy/completion/mpog.bash completes from it, so the
// completion cannot drift from the definitions.
#pragma once

#include <CLI/CLI.hpp>
#include <cstdint>
#include <functional>
#include <limits>
#include <optional>
#include <string>

#include "cli/exit_codes.h"

namespace mpog::cli {

// The hidden option of every App that prints its completion words.
inline constexpr const char* kCompletionOption = "--completion-words";

// An App named `name` ("mpog-sim", or "mpog-sim merge" for a subcommand parsed on its own) with
// --version and --completion-words.
std::unique_ptr<CLI::App> make_app(const std::string& name, const std::string& description);
// Adds --version and --completion-words to an existing App (runtime::Config's).
void add_standard_options(CLI::App& app, const std::string& program);

// The App's subcommands and options, one a line (what --completion-words prints).
std::string completion_words(const CLI::App& app);

// Parses argv (argv[0] is the program). std::nullopt: go on. Otherwise the exit code, the output
// already written: kExitOk after --help, --version or --completion-words (stdout), kExitUsage
// after a usage error ("PROGRAM: message" and a hint on stderr).
std::optional<int> parse(CLI::App& app, int argc, const char* const* argv);

// An option taking one value, its callback run when it is parsed (in command-line order, so a
// later option overrides an earlier one) with the option's first long name and the text.
CLI::Option* value(CLI::App& app, const std::string& names, const std::string& value_name,
                   const std::string& help,
                   std::function<void(const std::string& flag, const char* text)> on_value);
// A flag without a value.
CLI::Option* flag(CLI::App& app, const std::string& names, const std::string& help,
                  std::function<void()> on_flag);

// The one integer syntax of every tool, its options and its config keys: a strict decimal integer,
// digits with an optional sign and nothing else (no spaces, no "0x"), within int64; std::nullopt
// otherwise.
std::optional<int64_t> parse_integer(const std::string& text);
// For an option's callback (CLI11 puts the option's name in front of the message): parse_integer;
// a text that is not one throws CLI::ValidationError "not an integer: 'TEXT'", a value beyond
// int64 or outside [lo, hi] "must be in LO..HI, got TEXT", which parse() reports as
// "--flag: must be in LO..HI, got TEXT" with exit code 2.
int64_t to_int(const std::string& text, int64_t lo = std::numeric_limits<int64_t>::min(),
               int64_t hi = std::numeric_limits<int64_t>::max());
// A finite double (strtod syntax, the whole text), or CLI::ValidationError.
double to_double(const std::string& text);

}  // namespace mpog::cli
