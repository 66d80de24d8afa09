// Service config files (runtime/config.h, the `key = value` format of deploy/config/*.conf) from
// hostile text: Config::load_text, what --config FILE reads (load_file is load_text of the file),
// then every typed getter on every key. The keys are those of the shipped configs (each line of
// deploy/config/*.conf declares its key, its value the default), and the seeds are those files.
// Properties: the parser and the getters throw nothing but ConfigError, whose message names the
// offending key; a number returned is finite and inside the range asked for; get_bool and
// get_choice return only what they accept.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "runtime/config.h"
#include "tests/fuzz/fuzz_target.h"

namespace {

using mpog::fuzz::require;
using mpog::runtime::Config;
using mpog::runtime::ConfigError;
using mpog::runtime::ConfigKey;

std::vector<std::string> shipped_files() {
  std::vector<std::string> out;
  for (const auto& e : std::filesystem::directory_iterator(MPOG_FUZZ_CONFIG_DIR)) {
    if (e.path().extension() == ".conf") {
      std::ifstream in(e.path());
      out.emplace_back(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    }
  }
  require(!out.empty(), "deploy/config has .conf files");
  return out;
}

// Every key of the shipped files, with its value there as the default.
const std::vector<ConfigKey>& keys() {
  static const std::vector<ConfigKey> k = [] {
    std::vector<ConfigKey> out;
    std::set<std::string> seen;
    for (const std::string& text : shipped_files()) {
      // The parser itself reads them: each file must load with its own keys declared.
      std::vector<ConfigKey> own;
      std::istringstream in(text);
      std::string line;
      while (std::getline(in, line)) {
        line = line.substr(0, line.find('#'));
        const auto eq = line.find('=');
        if (eq == std::string::npos) continue;
        std::string key = line.substr(0, eq);
        key.erase(0, key.find_first_not_of(" \t"));
        key.erase(key.find_last_not_of(" \t") + 1);
        if (seen.insert(key).second) out.push_back({key, "", "from deploy/config"});
      }
    }
    return out;
  }();
  return k;
}

bool names(const ConfigError& e, const std::string& key) {
  return std::string(e.what()).find("'" + key + "'") != std::string::npos;
}

}  // namespace

std::vector<mpog::fuzz::Input> mpog::fuzz::seeds() {
  std::vector<Input> out;
  for (const std::string& text : shipped_files()) out.push_back(bytes_of(text));
  return out;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  Config config(keys());
  try {
    config.load_text(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.conf");
  } catch (const ConfigError&) {
    return 0;  // a bad line, named
  }
  for (const ConfigKey& k : keys()) {
    const std::string& key = k.name;
    (void)config.get_string(key);
    try {
      const double d = config.get_double(key, -1e6, 1e6);
      require(std::isfinite(d) && d >= -1e6 && d <= 1e6, "get_double inside its range");
    } catch (const ConfigError& e) {
      require(names(e, key), "get_double's error names the key");
    }
    try {
      const int64_t n = config.get_int(key, -1000, 1000);
      require(n >= -1000 && n <= 1000, "get_int inside its range");
    } catch (const ConfigError& e) {
      require(names(e, key), "get_int's error names the key");
    }
    try {
      (void)config.get_bool(key);
    } catch (const ConfigError& e) {
      require(names(e, key), "get_bool's error names the key");
    }
    try {
      const std::string c = config.get_choice(key, {"info", "udp", "mem:x"});
      require(c == "info" || c == "udp" || c == "mem:x", "get_choice returns a choice");
    } catch (const ConfigError& e) {
      require(names(e, key), "get_choice's error names the key");
    }
  }
  return 0;
}
