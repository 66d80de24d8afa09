#include "runtime/config.h"

#include <CLI/CLI.hpp>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "cli/app.h"

namespace mpog::runtime {

namespace {

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

bool valid_key(const std::string& k) {
  if (k.empty()) return false;
  for (char c : k) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '.';
    if (!ok) return false;
  }
  return true;
}

}  // namespace

Config::Config(std::vector<ConfigKey> keys) {
  for (ConfigKey& k : keys) {
    if (entries_.count(k.name) != 0)
      throw ConfigError("config key '" + k.name + "' declared twice");
    order_.push_back(k.name);
    Entry e;
    e.value = k.default_value;
    e.key = std::move(k);
    entries_.emplace(e.key.name, std::move(e));
  }
}

void Config::set(const std::string& key, const std::string& value, const std::string& source) {
  auto it = entries_.find(key);
  if (it == entries_.end()) {
    throw ConfigError("unknown config key '" + key + "' = '" + value + "' (" + source + ")");
  }
  it->second.value = value;
  it->second.source = source;
}

void Config::load_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError("config file '" + path + "' cannot be read");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw ConfigError("config file '" + path + "' cannot be read");
  load_text(text.str(), path);
}

void Config::load_text(std::string_view text, const std::string& source) {
  std::istringstream in{std::string(text)};
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    line = trim(line);
    if (line.empty()) continue;
    const std::string where = source + ":" + std::to_string(number);
    const auto eq = line.find('=');
    if (eq == std::string::npos) {
      throw ConfigError("config line '" + line + "' (" + where + ") is not key = value");
    }
    const std::string key = trim(line.substr(0, eq));
    const std::string value = trim(line.substr(eq + 1));
    if (!valid_key(key)) {
      throw ConfigError("config key '" + key + "' = '" + value + "' (" + where +
                        ") is not a valid key");
    }
    set(key, value, where);
  }
}

void Config::parse_args(int argc, const char* const* argv) {
  // The keys as CLI11 options: --plan-timeout-s (the convention) and --plan_timeout_s (the
  // keys' own spelling) alike; --key value or --key=value. Values are kept as text, in the
  // command line's order, and checked by the typed getters (which name key, value and source).
  const std::string program = argc > 0 ? argv[0] : "mpog";
  CLI::App app(program);
  app.set_help_flag("-h,--help", "this text");
  cli::add_standard_options(app, program.substr(program.rfind('/') + 1));
  std::string config_file;
  app.add_option("--config", config_file, "key = value file (deploy/config/*.conf)");
  std::vector<std::pair<std::string, std::string>> flags;
  for (const std::string& name : order_) {
    std::string dashed = name;
    for (char& c : dashed) {
      if (c == '_') c = '-';
    }
    const std::string names = dashed == name ? "--" + name : "--" + dashed + ",--" + name;
    app.add_option(names, entries_.at(name).key.help)
        ->type_name("VALUE")
        ->trigger_on_parse()
        ->each([&flags, name](const std::string& v) { flags.emplace_back(name, v); });
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    help_ = true;
    return;
  } catch (const CLI::CallForVersion& e) {
    version_ = e.what();
    return;
  } catch (const CLI::Success&) {  // --completion-words, printed
    completed_ = true;
    return;
  } catch (const CLI::ParseError& e) {
    throw ConfigError(e.what());
  }
  if (!config_file.empty()) load_file(config_file);
  for (const auto& [k, v] : flags) set(k, v, "flag --" + k);
}

std::string Config::help_text(const std::string& program, const std::string& summary) const {
  std::ostringstream o;
  o << "usage: " << program << " [--config FILE] [--KEY VALUE ...]\n" << summary << "\n\n";
  o << "  --config FILE  key = value file (deploy/config/*.conf); flags override it\n";
  o << "  --help         this text\n  --version      the version (project and git description)\n";
  o << "\nkeys (flag --KEY VALUE or --KEY=VALUE, dashes or underscores alike; or KEY = VALUE in\n"
       "the file), default:\n";
  for (const std::string& name : order_) {
    const Entry& e = entries_.at(name);
    o << "  " << name << " = " << e.key.default_value << "\n      " << e.key.help << "\n";
  }
  o << "\nExit codes: 0 done, 1 a run-time failure, " << kConfigExitCode
    << " a bad key or value (the message names it).\n";
  return o.str();
}

const Config::Entry& Config::entry(const std::string& key) const {
  auto it = entries_.find(key);
  if (it == entries_.end()) throw ConfigError("config key '" + key + "' is not declared");
  return it->second;
}

void Config::fail(const std::string& key, const std::string& reason) const {
  const Entry& e = entry(key);
  throw ConfigError("config key '" + key + "' = '" + e.value + "' (" + e.source + "): " + reason);
}

std::string Config::get_string(const std::string& key) const {
  return entry(key).value;
}

double Config::get_double(const std::string& key, double min, double max) const {
  const std::string& v = entry(key).value;
  errno = 0;
  char* end = nullptr;
  const double d = std::strtod(v.c_str(), &end);
  if (v.empty() || end != v.c_str() + v.size() || errno != 0 || !std::isfinite(d)) {
    fail(key, "not a finite number");
  }
  if (d < min || d > max) {
    std::ostringstream o;
    o << "out of range [" << min << ", " << max << "]";
    fail(key, o.str());
  }
  return d;
}

int64_t Config::get_int(const std::string& key, int64_t min, int64_t max) const {
  const std::optional<int64_t> parsed = cli::parse_integer(entry(key).value);
  if (!parsed) fail(key, "not an integer");
  const int64_t n = *parsed;
  if (n < min || n > max) {
    fail(key, "out of range [" + std::to_string(min) + ", " + std::to_string(max) + "]");
  }
  return n;
}

bool Config::get_bool(const std::string& key) const {
  const std::string& v = entry(key).value;
  if (v == "true" || v == "1" || v == "yes" || v == "on") return true;
  if (v == "false" || v == "0" || v == "no" || v == "off") return false;
  fail(key, "not a boolean (true/false)");
}

std::string Config::get_choice(const std::string& key,
                               const std::vector<std::string>& choices) const {
  const std::string& v = entry(key).value;
  std::string list;
  for (const std::string& c : choices) {
    if (v == c) return v;
    list += (list.empty() ? "" : ", ") + c;
  }
  fail(key, "not one of " + list);
}

}  // namespace mpog::runtime
