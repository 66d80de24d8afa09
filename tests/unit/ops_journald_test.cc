// Log lines for journald (runtime/log_format.h): with JOURNAL_STREAM naming stderr, setup_logging's
// lines carry the syslog priority prefix (<7> debug, <6> info, <4> warning, <3> error,
// <2> critical) and no timestamp; without it, or when it names another file, they are unchanged
// ("[HH:MM:SS.mmm] [name] [level] message"). Also the STATUS= text of a loop report.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <spdlog/details/log_msg.h>
#include <spdlog/spdlog.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "runtime/log_format.h"
#include "runtime/loop.h"
#include "runtime/runtime.h"

namespace {

using mpog::runtime::journal_stream_is;
using mpog::runtime::make_log_formatter;
using mpog::runtime::syslog_priority;

std::string temp_path(const std::string& tag) {
  return "/tmp/mpog-journald-test-" + std::to_string(getpid()) + "-" + tag;
}

// "DEVICE:INODE" of fd, as systemd writes JOURNAL_STREAM.
std::string stream_id(int fd) {
  struct stat st {};
  EXPECT_EQ(fstat(fd, &st), 0);
  return std::to_string(static_cast<unsigned long long>(st.st_dev)) + ":" +
         std::to_string(static_cast<unsigned long long>(st.st_ino));
}

// Sets or unsets JOURNAL_STREAM for a scope.
class ScopedJournalStream {
 public:
  explicit ScopedJournalStream(const char* value) {
    if (const char* old = std::getenv("JOURNAL_STREAM")) old_ = old, had_ = true;
    if (value != nullptr)
      setenv("JOURNAL_STREAM", value, 1);
    else
      unsetenv("JOURNAL_STREAM");
  }
  ~ScopedJournalStream() {
    if (had_)
      setenv("JOURNAL_STREAM", old_.c_str(), 1);
    else
      unsetenv("JOURNAL_STREAM");
  }

 private:
  std::string old_;
  bool had_ = false;
};

std::string format(bool journal, spdlog::level::level_enum level, const std::string& text) {
  auto f = make_log_formatter(journal);
  spdlog::details::log_msg msg("mpog-test", level, text);
  spdlog::memory_buf_t out;
  f->format(msg, out);
  return std::string(out.data(), out.size());
}

// What setup_logging's logger writes to stderr (redirected to a file whose id JOURNAL_STREAM
// names when `journal`, or a file of its own when `other_file`) for one line at each level.
std::vector<std::string> log_through_setup(const char* journal_stream_mode) {
  const std::string path = temp_path("stderr");
  const std::string other = temp_path("other");
  const int fd = open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
  const int other_fd = open(other.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
  EXPECT_GE(fd, 0);
  EXPECT_GE(other_fd, 0);
  std::fflush(stderr);
  const int saved = dup(STDERR_FILENO);
  dup2(fd, STDERR_FILENO);
  std::string id;
  if (std::string(journal_stream_mode) == "stderr") id = stream_id(STDERR_FILENO);
  if (std::string(journal_stream_mode) == "other") id = stream_id(other_fd);
  {
    ScopedJournalStream env(id.empty() ? nullptr : id.c_str());
    mpog::runtime::setup_logging("mpog-journald-test", "debug");
    spdlog::trace("not shown");
    spdlog::debug("a debug line");
    spdlog::info("an info line");
    spdlog::warn("a warning line");
    spdlog::error("an error line");
    spdlog::critical("a critical line");
    spdlog::default_logger()->flush();
  }
  std::fflush(stderr);
  dup2(saved, STDERR_FILENO);
  close(saved);
  close(fd);
  close(other_fd);
  std::ifstream in(path);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  unlink(path.c_str());
  unlink(other.c_str());
  return lines;
}

TEST(Journald, SyslogPriorities) {
  EXPECT_EQ(syslog_priority(spdlog::level::critical), 2);
  EXPECT_EQ(syslog_priority(spdlog::level::err), 3);
  EXPECT_EQ(syslog_priority(spdlog::level::warn), 4);
  EXPECT_EQ(syslog_priority(spdlog::level::info), 6);
  EXPECT_EQ(syslog_priority(spdlog::level::debug), 7);
  EXPECT_EQ(syslog_priority(spdlog::level::trace), 7);
}

// Whether s starts with spdlog's "[HH:MM:SS.mmm] " (digits where the pattern has d). Checked by
// hand: std::regex trips GCC 12's -Wmaybe-uninitialized under the sanitizer preset's -O1.
bool has_clock_prefix(const std::string& s) {
  static const std::string kPattern = "[dd:dd:dd.ddd] ";
  if (s.size() < kPattern.size()) return false;
  for (std::size_t i = 0; i < kPattern.size(); ++i) {
    const char c = s[i];
    if (kPattern[i] == 'd' ? !std::isdigit(static_cast<unsigned char>(c)) : c != kPattern[i]) {
      return false;
    }
  }
  return true;
}
constexpr std::size_t kClockPrefix = 15;

TEST(Journald, FormatterPrefixesAndDropsTheTimestamp) {
  EXPECT_EQ(format(true, spdlog::level::err, "boom"), "<3>[error] boom\n");
  EXPECT_EQ(format(true, spdlog::level::info, "up"), "<6>[info] up\n");
  // Every line of a multi-line message is an entry of its own: each gets the prefix.
  EXPECT_EQ(format(true, spdlog::level::warn, "first\nsecond\nthird"),
            "<4>[warning] first\n<4>second\n<4>third\n");
  const std::string plain = format(false, spdlog::level::err, "boom");
  EXPECT_TRUE(has_clock_prefix(plain) && plain.substr(kClockPrefix) == "[mpog-test] [error] boom\n")
      << plain;
}

TEST(Journald, StreamMatchesOnlyTheNamedFile) {
  const std::string path = temp_path("stream");
  const std::string other = temp_path("stream-other");
  const int fd = open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
  const int other_fd = open(other.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
  ASSERT_GE(fd, 0);
  ASSERT_GE(other_fd, 0);
  {
    ScopedJournalStream env(nullptr);
    EXPECT_FALSE(journal_stream_is(fd));
  }
  {
    ScopedJournalStream env(stream_id(fd).c_str());
    EXPECT_TRUE(journal_stream_is(fd));
    EXPECT_FALSE(journal_stream_is(other_fd));
  }
  for (const char* bad : {"", "12", "12:", ":34", "x:y", "12:34:56", "12:34x"}) {
    ScopedJournalStream env(bad);
    EXPECT_FALSE(journal_stream_is(fd)) << "JOURNAL_STREAM='" << bad << "'";
  }
  close(fd);
  close(other_fd);
  unlink(path.c_str());
  unlink(other.c_str());
}

TEST(Journald, SetupLoggingUnderSystemdPrefixesEveryLevel) {
  const std::vector<std::string> lines = log_through_setup("stderr");
  const std::vector<std::string> expected = {
      "<7>[debug] a debug line", "<6>[info] an info line", "<4>[warning] a warning line",
      "<3>[error] an error line", "<2>[critical] a critical line"};
  EXPECT_EQ(lines, expected);
}

TEST(Journald, SetupLoggingOutsideSystemdIsUnchanged) {
  for (const char* mode : {"unset", "other"}) {
    const std::vector<std::string> lines = log_through_setup(mode);
    ASSERT_EQ(lines.size(), 5u) << mode;
    const std::vector<std::string> levels = {"debug", "info", "warning", "error", "critical"};
    for (std::size_t i = 0; i < lines.size(); ++i) {
      const std::string head = "[mpog-journald-test] [" + levels[i] + "] ";
      const std::string& l = lines[i];
      EXPECT_TRUE(has_clock_prefix(l) && l.compare(kClockPrefix, head.size(), head) == 0 &&
                  l.size() >= kClockPrefix + head.size() + 5 &&
                  l.compare(l.size() - 5, 5, " line") == 0)
          << mode << ": " << l;
      EXPECT_NE(lines[i].rfind('<', 0), 0u) << mode << ": " << lines[i];
    }
  }
}

TEST(Journald, LoopStatusText) {
  mpog::runtime::LoopReport r;
  r.period_s = 0.02;
  r.rate_hz = 49.84;
  r.ticks = 1234;
  r.deadline_misses = 3;
  r.compute_p99_s = 0.001234;
  char buf[mpog::runtime::kLoopStatusSize];
  const std::size_t n = mpog::runtime::format_loop_status(r, buf, sizeof(buf));
  EXPECT_EQ(std::string(buf, n),
            "STATUS=loop 49.8 Hz (target 50.0 Hz), deadline misses 3 of 1234 ticks, compute p99 "
            "1.234 ms");
  // Cut to the buffer, still terminated.
  char small[16];
  EXPECT_EQ(mpog::runtime::format_loop_status(r, small, sizeof(small)), 15u);
  EXPECT_EQ(std::string(small), "STATUS=loop 49.");
}

}  // namespace
