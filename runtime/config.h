// Service configuration: a key=value file (deploy/config/*.conf) overridden by command-line flags.
//
// File format: one `key = value` per line; `#` starts a comment (whole line or after the value);
// blank lines are ignored; keys are [a-z0-9_.]+; values are trimmed. Flags (parsed by CLI11, the
// convention of cli/app.h): `--key=value` or `--key value` (the same keys, with dashes or
// underscores: --plan-timeout-s or --plan_timeout_s), `--config FILE` (read before the other flags
// apply, whatever their order), `--help`, `--version`. A key the service does not declare, a
// malformed line or a value that does not parse is a ConfigError naming the key, the value and
// where it came from; mains turn it into exit code 2 (kConfigExitCode, cli::kExitUsage).
#pragma once

#include <cstdint>
#include <map>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "cli/exit_codes.h"

namespace mpog::runtime {

inline constexpr int kConfigExitCode = cli::kExitUsage;

class ConfigError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

// One key a service accepts, with its default and a line of help.
struct ConfigKey {
  std::string name;
  std::string default_value;
  std::string help;
};

class Config {
 public:
  // Throws ConfigError for a duplicate declared key.
  explicit Config(std::vector<ConfigKey> keys);

  // Reads a file (throws ConfigError naming the file, line, key and value): load_text of its
  // contents with the path as the source.
  void load_file(const std::string& path);
  // Parses the file format from text; `source` names it in errors ("SOURCE:LINE").
  void load_text(std::string_view text, const std::string& source);
  // Parses argv (argv[0] is the program): --config FILE first, then every --key value. Sets
  // help_requested() on --help, version_text() on --version and completion_printed() after
  // --completion-words printed the options (nothing else is then checked); any other CLI11 error
  // (an unknown flag, a flag without its value) is a ConfigError.
  void parse_args(int argc, const char* const* argv);
  // Sets one key (source names where it came from, for errors). Throws for an unknown key.
  void set(const std::string& key, const std::string& value, const std::string& source);

  bool help_requested() const { return help_; }
  // cli::version_line after --version, else empty.
  const std::string& version_text() const { return version_; }
  bool completion_printed() const { return completed_; }
  std::string help_text(const std::string& program, const std::string& summary) const;

  // Typed getters: throw ConfigError "key 'k' = 'v' (source): reason" when the value does not
  // parse or is out of [min, max].
  std::string get_string(const std::string& key) const;
  double get_double(const std::string& key, double min, double max) const;
  int64_t get_int(const std::string& key, int64_t min, int64_t max) const;
  bool get_bool(const std::string& key) const;
  // One of `choices`.
  std::string get_choice(const std::string& key, const std::vector<std::string>& choices) const;

  // Throws ConfigError naming key, value and source with `reason`.
  [[noreturn]] void fail(const std::string& key, const std::string& reason) const;

 private:
  struct Entry {
    ConfigKey key;
    std::string value;
    std::string source = "default";
  };
  const Entry& entry(const std::string& key) const;

  std::vector<std::string> order_;
  std::map<std::string, Entry> entries_;
  bool help_ = false;
  std::string version_;
  bool completed_ = false;
};

}  // namespace mpog::runtime
