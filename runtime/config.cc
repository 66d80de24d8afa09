#include "runtime/config.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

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
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    line = trim(line);
    if (line.empty()) continue;
    const std::string where = path + ":" + std::to_string(number);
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
  std::vector<std::pair<std::string, std::string>> flags;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      help_ = true;
      return;
    }
    if (a.rfind("--", 0) != 0) {
      throw ConfigError("argument '" + a + "' is not a --key value flag");
    }
    a = a.substr(2);
    std::string key, value;
    const auto eq = a.find('=');
    if (eq != std::string::npos) {
      key = a.substr(0, eq);
      value = a.substr(eq + 1);
    } else {
      key = a;
      if (i + 1 >= argc) throw ConfigError("flag '--" + key + "' needs a value");
      value = argv[++i];
    }
    // Flags use dashes or underscores alike: --plan-timeout-s == --plan_timeout_s.
    for (char& c : key) {
      if (c == '-') c = '_';
    }
    flags.emplace_back(key, value);
  }
  for (const auto& [k, v] : flags) {
    if (k == "config") load_file(v);
  }
  for (const auto& [k, v] : flags) {
    if (k != "config") set(k, v, "flag --" + k);
  }
}

std::string Config::help_text(const std::string& program, const std::string& summary) const {
  std::ostringstream o;
  o << "usage: " << program << " [--config FILE] [--KEY VALUE ...]\n" << summary << "\n\n";
  o << "  --config FILE  key = value file (deploy/config/*.conf); flags override it\n";
  o << "  --help         this text\n\nkeys (flag --KEY, or KEY = VALUE in the file), default:\n";
  for (const std::string& name : order_) {
    const Entry& e = entries_.at(name);
    o << "  " << name << " = " << e.key.default_value << "\n      " << e.key.help << "\n";
  }
  o << "\nA bad key or value exits with code " << kConfigExitCode << ", naming it.\n";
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
  const std::string& v = entry(key).value;
  errno = 0;
  char* end = nullptr;
  const long long n = std::strtoll(v.c_str(), &end, 10);
  if (v.empty() || end != v.c_str() + v.size() || errno != 0) fail(key, "not an integer");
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
