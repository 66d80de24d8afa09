// What mpog-toy's commands share (sim/toy_main.cc, sim/toy_approx_cmd.cc): number parsing, quoting
// for gnuplot and the shell, and running gnuplot on a script in a temporary directory.
#pragma once

#include <map>
#include <set>
#include <string>
#include <utility>
#include <vector>

namespace mpog::toy_cli {

// Parses a whole string as a finite double / an int (cli::parse_integer's syntax, within int).
bool parse_double(const std::string& text, double* value);
bool parse_int(const std::string& text, int* value);
// Parses "a,b,c" as finite doubles (none empty); false on the first bad item, written to `bad`.
bool parse_double_list(const std::string& text, std::vector<double>* values, std::string* bad);

// The options of `program` ("mpog-toy", "mpog-toy approx") parsed by CLI11 (cli/app.h): --key
// value / --key=value pairs into `out` (a repeated key: the last); flags take no value and map to
// "1"; --help (when `flags` holds it) maps "--help" to "1". Returns "" or the usage error (CLI11's
// message naming the option or value). --version and --completion-words print and exit 0.
// `subcommands` (name, help) are listed by --help and --completion-words; the caller dispatches
// them before calling this.
std::string parse_options(const std::string& program, int argc, char** argv,
                          const std::set<std::string>& with_value,
                          const std::set<std::string>& flags,
                          std::map<std::string, std::string>* out,
                          const std::vector<std::pair<std::string, std::string>>& subcommands = {});

// Single-quoted gnuplot string ('' is a literal quote inside) / POSIX shell word.
std::string gp_quote(const std::string& s);
std::string sh_quote(const std::string& s);

// A fresh temporary directory (mkdtemp under the system's temp path); empty on failure (reported
// on stderr as `tool: ...`).
std::string make_temp_dir(const char* tool);
// Runs gnuplot on `script` (its stderr to dir/gnuplot.err) and checks `png` was written; reports
// failures on stderr as `tool: ...`. Removes `dir` in every case.
bool run_gnuplot(const char* tool, const std::string& dir, const std::string& script,
                 const std::string& png);

}  // namespace mpog::toy_cli
