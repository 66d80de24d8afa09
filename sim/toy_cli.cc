#include "sim/toy_cli.h"

#include <stdlib.h>
#include <sys/wait.h>

#include <CLI/CLI.hpp>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <sstream>
#include <vector>

#include "cli/app.h"

namespace mpog::toy_cli {

bool parse_double(const std::string& text, double* value) {
  if (text.empty()) return false;
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end != text.c_str() + text.size() || errno == ERANGE || !std::isfinite(v)) return false;
  *value = v;
  return true;
}

bool parse_int(const std::string& text, int* value) {
  const std::optional<int64_t> v = cli::parse_integer(text);
  if (!v || *v < std::numeric_limits<int>::min() || *v > std::numeric_limits<int>::max()) {
    return false;
  }
  *value = static_cast<int>(*v);
  return true;
}

bool parse_double_list(const std::string& text, std::vector<double>* values, std::string* bad) {
  values->clear();
  size_t begin = 0;
  while (true) {
    const size_t comma = text.find(',', begin);
    const std::string item =
        text.substr(begin, comma == std::string::npos ? std::string::npos : comma - begin);
    double v = 0.0;
    if (!parse_double(item, &v)) {
      *bad = item;
      return false;
    }
    values->push_back(v);
    if (comma == std::string::npos) return true;
    begin = comma + 1;
  }
}

std::string gp_quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    out += c;
    if (c == '\'') out += '\'';
  }
  return out + "'";
}

std::string sh_quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'') {
      out += "'\\''";
    } else {
      out += c;
    }
  }
  return out + "'";
}

std::string make_temp_dir(const char* tool) {
  namespace fs = std::filesystem;
  const std::string tmpl = (fs::temp_directory_path() / "mpog-toy-XXXXXX").string();
  std::vector<char> buf(tmpl.begin(), tmpl.end());
  buf.push_back('\0');
  if (mkdtemp(buf.data()) == nullptr) {
    std::fprintf(stderr, "%s: cannot create a temporary directory: %s\n", tool,
                 std::strerror(errno));
    return "";
  }
  return buf.data();
}

bool run_gnuplot(const char* tool, const std::string& dir, const std::string& script,
                 const std::string& png) {
  namespace fs = std::filesystem;
  const std::string err = (fs::path(dir) / "gnuplot.err").string();
  const std::string command = "gnuplot " + sh_quote(script) + " 2>" + sh_quote(err);
  const int rc = std::system(command.c_str());
  bool ok = rc != -1 && WIFEXITED(rc) && WEXITSTATUS(rc) == 0;
  if (!ok) {
    std::ostringstream msg;
    msg << std::ifstream(err).rdbuf();
    const int code = rc != -1 && WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
    std::fprintf(stderr, "%s: gnuplot failed (exit %d%s) writing %s\n%s", tool, code,
                 code == 127 ? ": is gnuplot installed?" : "", png.c_str(), msg.str().c_str());
  } else {
    std::error_code ec;
    if (!fs::exists(png, ec) || fs::file_size(png, ec) == 0) {
      std::fprintf(stderr, "%s: gnuplot wrote no %s\n", tool, png.c_str());
      ok = false;
    }
  }
  fs::remove_all(dir);
  return ok;
}

std::string parse_options(const std::string& program, int argc, char** argv,
                          const std::set<std::string>& with_value,
                          const std::set<std::string>& flags,
                          std::map<std::string, std::string>* out,
                          const std::vector<std::pair<std::string, std::string>>& subcommands) {
  auto app = cli::make_app(program, "");
  for (const std::string& name : with_value) {
    cli::value(*app, name, "VALUE", "",
               [out, name](const std::string&, const char* text) { (*out)[name] = text; });
  }
  for (const std::string& name : flags) {
    if (name == "--help" || name == "-h") continue;  // CLI11's own help flag
    cli::flag(*app, name, "", [out, name] { (*out)[name] = "1"; });
  }
  for (const auto& [name, help] : subcommands) app->add_subcommand(name, help)->prefix_command();
  try {
    app->parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    (*out)["--help"] = "1";
  } catch (const CLI::CallForVersion& e) {
    std::printf("%s\n", e.what());
    std::exit(cli::kExitOk);
  } catch (const CLI::Success&) {  // --completion-words, printed
    std::exit(cli::kExitOk);
  } catch (const CLI::ParseError& e) {
    return e.what();
  }
  return "";
}

}  // namespace mpog::toy_cli
