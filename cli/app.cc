#include "cli/app.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>

#include "cli/version.h"

namespace mpog::cli {

void add_standard_options(CLI::App& app, const std::string& program) {
  app.set_version_flag("--version", version_line(program),
                       "print the version (project and git description) and exit");
  CLI::App* self = &app;
  app.add_flag_callback(
         kCompletionOption,
         [self] {
           // The words of the subcommand being completed (the last one on the command line).
           const CLI::App* target = self;
           while (!target->get_subcommands().empty()) target = target->get_subcommands().back();
           std::fputs(completion_words(*target).c_str(), stdout);
           throw CLI::Success();
         },
         "print the subcommands and options, one a line (for bash completion)")
      ->group("");
}

std::unique_ptr<CLI::App> make_app(const std::string& name, const std::string& description) {
  auto app = std::make_unique<CLI::App>(description, name);
  // The program's first word: "mpog-sim" for "mpog-sim merge".
  add_standard_options(*app, name.substr(0, name.find(' ')));
  app->set_help_flag("-h,--help", "print this help and exit");
  // Subcommands made after this pass options they do not know (--version, --completion-words)
  // up to this App.
  app->fallthrough();
  return app;
}

std::string completion_words(const CLI::App& app) {
  std::ostringstream o;
  for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; })) {
    if (!sub->get_group().empty()) o << sub->get_name() << "\n";
  }
  for (const CLI::Option* opt : app.get_options()) {
    if (opt->get_group().empty()) continue;  // hidden
    for (const std::string& l : opt->get_lnames()) o << "--" << l << "\n";
    for (const std::string& s : opt->get_snames()) o << "-" << s << "\n";
  }
  return o.str();
}

std::optional<int> parse(CLI::App& app, int argc, const char* const* argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    std::fputs(app.help().c_str(), stdout);
    return kExitOk;
  } catch (const CLI::CallForAllHelp&) {
    std::fputs(app.help("", CLI::AppFormatMode::All).c_str(), stdout);
    return kExitOk;
  } catch (const CLI::CallForVersion& e) {
    std::printf("%s\n", e.what());
    return kExitOk;
  } catch (const CLI::Success&) {  // --completion-words, printed
    return kExitOk;
  } catch (const CLI::ParseError& e) {
    std::string message = e.what();
    // CLI11 reports a missing subcommand or positional before the words it did not know: name
    // those words.
    const std::vector<std::string> extra = app.remaining();
    if (!extra.empty()) {
      if (app.get_require_subcommand_min() > 0 && app.get_subcommands().empty() &&
          extra.front()[0] != '-') {
        std::string known;
        for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; })) {
          known += (known.empty() ? "" : ", ") + sub->get_name();
        }
        message = "unknown command '" + extra.front() + "' (one of " + known + ")";
      } else {
        message = "The following argument" + std::string(extra.size() > 1 ? "s were" : " was") +
                  " not expected:";
        for (const std::string& w : extra) message += " " + w;
      }
    }
    std::fprintf(stderr, "%s: %s\n(try %s --help)\n", app.get_name().c_str(), message.c_str(),
                 app.get_name().c_str());
    return kExitUsage;
  }
  return std::nullopt;
}

CLI::Option* value(CLI::App& app, const std::string& names, const std::string& value_name,
                   const std::string& help,
                   std::function<void(const std::string& flag, const char* text)> on_value) {
  CLI::Option* opt = app.add_option(names, help);
  const std::string flag = "--" + opt->get_lnames().front();
  opt->type_name(value_name)
      ->expected(1)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeLast)
      ->trigger_on_parse();
  opt->each([flag, on_value](const std::string& text) { on_value(flag, text.c_str()); });
  return opt;
}

CLI::Option* flag(CLI::App& app, const std::string& names, const std::string& help,
                  std::function<void()> on_flag) {
  CLI::Option* opt = app.add_flag_callback(names, std::move(on_flag), help);
  opt->trigger_on_parse();
  return opt;
}

namespace {

bool is_integer_syntax(const std::string& text) {
  std::size_t i = (!text.empty() && (text[0] == '-' || text[0] == '+')) ? 1 : 0;
  bool digits = i < text.size();
  for (std::size_t k = i; k < text.size(); ++k) digits = digits && text[k] >= '0' && text[k] <= '9';
  return digits;
}

}  // namespace

std::optional<int64_t> parse_integer(const std::string& text) {
  if (!is_integer_syntax(text)) return std::nullopt;
  errno = 0;
  const long long v = std::strtoll(text.c_str(), nullptr, 10);
  if (errno == ERANGE) return std::nullopt;
  return static_cast<int64_t>(v);
}

int64_t to_int(const std::string& text, int64_t lo, int64_t hi) {
  if (!is_integer_syntax(text)) throw CLI::ValidationError("not an integer: '" + text + "'");
  const std::optional<int64_t> v = parse_integer(text);
  if (!v || *v < lo || *v > hi) {
    throw CLI::ValidationError("must be in " + std::to_string(lo) + ".." + std::to_string(hi) +
                               ", got " + text);
  }
  return *v;
}

double to_double(const std::string& text) {
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size() || !std::isfinite(v)) {
    throw CLI::ValidationError("not a finite number: '" + text + "'");
  }
  return v;
}

}  // namespace mpog::cli
