// The command-line convention (cli/app.h): checked integers, options in command-line order,
// --flag=value against --flag value, exit codes, --version and the completion words.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "cli/app.h"
#include "cli/version.h"
#include "runtime/config.h"

namespace mpog::cli {
namespace {

std::string ErrorOf(const std::string& text, int64_t lo, int64_t hi) {
  try {
    to_int(text, lo, hi);
  } catch (const CLI::ValidationError& e) {
    return e.what();
  }
  return "";
}

TEST(CliToInt, AcceptsDecimalIntegersInRange) {
  EXPECT_EQ(to_int("42", 0, 100), 42);
  EXPECT_EQ(to_int("-7", -10, 10), -7);
  EXPECT_EQ(to_int("+7", -10, 10), 7);
  EXPECT_EQ(to_int("9223372036854775807", 0, INT64_MAX), INT64_MAX);
}

TEST(CliToInt, RefusesOverflowRangeAndJunkNamingTheText) {
  EXPECT_NE(ErrorOf("99999999999999999999", 0, INT64_MAX).find("got 99999999999999999999"),
            std::string::npos);
  EXPECT_NE(ErrorOf("-99999999999999999999", INT64_MIN, 0).find("got -99999999999999999999"),
            std::string::npos);
  EXPECT_NE(ErrorOf("300", 0, 254).find("must be in 0..254, got 300"), std::string::npos);
  for (const char* junk : {"", "-", "1.5", "0x10", "12a", " 1", "1e3"}) {
    EXPECT_NE(ErrorOf(junk, 0, 1000).find("not an integer"), std::string::npos) << junk;
  }
}

// The one integer syntax: what to_int, runtime::Config::get_int and mpog-toy's options take.
TEST(CliParseInteger, StrictDecimalWithinInt64) {
  EXPECT_EQ(parse_integer("42"), 42);
  EXPECT_EQ(parse_integer("-9223372036854775808"), INT64_MIN);
  EXPECT_EQ(parse_integer("+9223372036854775807"), INT64_MAX);
  for (const char* junk : {"", "+", "1.5", "0x10", "12a", " 1", "1 ", "1e3", "9223372036854775808",
                           "-99999999999999999999"}) {
    EXPECT_EQ(parse_integer(junk), std::nullopt) << junk;
  }
  runtime::Config c({{"n", "0", "a number"}});
  for (const char* junk : {" 7", "0x10", "99999999999999999999"}) {
    const char* argv[] = {"prog", "--n", junk};
    c.parse_args(3, argv);
    EXPECT_THROW(c.get_int("n", INT64_MIN, INT64_MAX), runtime::ConfigError) << junk;
  }
}

struct Parsed {
  std::vector<std::pair<std::string, std::string>> values;
  int json = 0;
  std::optional<int> rc;
};

Parsed Parse(std::vector<const char*> args) {
  Parsed p;
  auto app = make_app("tool", "a test tool");
  auto record = [&p](const std::string& flag, const char* text) {
    p.values.emplace_back(flag, text);
  };
  value(*app, "--rate-hz,--rate_hz", "R", "a rate", record);
  value(*app, "--seed", "N", "a seed", [&p](const std::string& flag, const char* text) {
    p.values.emplace_back(flag, std::to_string(to_int(text, 0, INT64_MAX)));
  });
  flag(*app, "--json", "JSON", [&p] { ++p.json; });
  args.insert(args.begin(), "tool");
  p.rc = parse(*app, static_cast<int>(args.size()), args.data());
  return p;
}

TEST(CliParse, EqualsAndSpaceAreTheSameAndOrderIsKept) {
  const Parsed a = Parse({"--rate-hz=5", "--seed", "3", "--rate_hz", "7", "--json"});
  const Parsed b = Parse({"--rate-hz", "5", "--seed=3", "--rate_hz=7", "--json"});
  EXPECT_FALSE(a.rc.has_value());
  EXPECT_FALSE(b.rc.has_value());
  const std::vector<std::pair<std::string, std::string>> want = {
      {"--rate-hz", "5"}, {"--seed", "3"}, {"--rate-hz", "7"}};
  EXPECT_EQ(a.values, want);  // each occurrence once, in command-line order
  EXPECT_EQ(b.values, want);
  EXPECT_EQ(a.json, 1);
}

TEST(CliParse, UsageErrorsExitTwoAndHelpVersionZero) {
  EXPECT_EQ(Parse({"--bogus"}).rc, kExitUsage);
  EXPECT_EQ(Parse({"--seed", "99999999999999999999"}).rc, kExitUsage);
  EXPECT_EQ(Parse({"--seed"}).rc, kExitUsage);  // a value is missing
  std::fflush(stdout);
  EXPECT_EQ(Parse({"--help"}).rc, kExitOk);
  EXPECT_EQ(Parse({"--version"}).rc, kExitOk);
  EXPECT_EQ(Parse({kCompletionOption}).rc, kExitOk);
}

TEST(CliVersion, NamesTheProjectVersionAndTheTree) {
  const std::string v = version_line("tool");
  EXPECT_EQ(v.rfind(std::string("tool ") + project_version() + "\ngit ", 0), 0U) << v;
  EXPECT_FALSE(std::string(git_description()).empty());
}

TEST(CliCompletion, ListsSubcommandsAndVisibleOptionsOnly) {
  auto app = make_app("tool", "");
  app->add_subcommand("run", "run it");
  flag(*app, "--json", "JSON", [] {});
  const std::string words = completion_words(*app);
  EXPECT_NE(words.find("run\n"), std::string::npos) << words;
  EXPECT_NE(words.find("--json\n"), std::string::npos) << words;
  EXPECT_NE(words.find("--version\n"), std::string::npos) << words;
  EXPECT_EQ(words.find(kCompletionOption), std::string::npos) << words;  // hidden itself
}

TEST(CliConfig, KeysTakeDashesOrUnderscoresAndBothSyntaxes) {
  runtime::Config c({{"plan_timeout_s", "1", "a timeout"}, {"dds.domain", "0", "the domain"}});
  const char* argv[] = {"prog", "--plan-timeout-s=2.5", "--dds.domain", "7"};
  c.parse_args(4, argv);
  EXPECT_DOUBLE_EQ(c.get_double("plan_timeout_s", 0, 10), 2.5);
  EXPECT_EQ(c.get_int("dds.domain", 0, 232), 7);
  runtime::Config d({{"plan_timeout_s", "1", "a timeout"}});
  const char* argv2[] = {"prog", "--plan_timeout_s", "3"};
  d.parse_args(3, argv2);
  EXPECT_DOUBLE_EQ(d.get_double("plan_timeout_s", 0, 10), 3);
  runtime::Config e({{"car", "0", "the car"}});
  const char* argv3[] = {"prog", "--car", "99999999999999999999"};
  e.parse_args(3, argv3);
  try {
    e.get_int("car", 0, 3);
    ADD_FAILURE() << "no error";
  } catch (const runtime::ConfigError& err) {
    EXPECT_NE(std::string(err.what()).find("'99999999999999999999'"), std::string::npos);
  }
  runtime::Config f({{"car", "0", "the car"}});
  const char* argv4[] = {"prog", "--version"};
  f.parse_args(2, argv4);
  EXPECT_NE(f.version_text().find(project_version()), std::string::npos);
  runtime::Config g({{"car", "0", "the car"}});
  const char* argv5[] = {"prog", "--bogus", "1"};
  EXPECT_THROW(g.parse_args(3, argv5), runtime::ConfigError);
}

}  // namespace
}  // namespace mpog::cli
