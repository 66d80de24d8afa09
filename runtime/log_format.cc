#include "runtime/log_format.h"

#include <spdlog/pattern_formatter.h>
#include <sys/stat.h>

#include <cerrno>
#include <cstdlib>

namespace mpog::runtime {

bool journal_stream_is(int fd) {
  const char* v = std::getenv("JOURNAL_STREAM");
  if (v == nullptr || *v == '\0') return false;
  char* end = nullptr;
  errno = 0;
  const unsigned long long dev = std::strtoull(v, &end, 10);
  if (errno != 0 || end == v || *end != ':') return false;
  const char* ino_text = end + 1;
  const unsigned long long ino = std::strtoull(ino_text, &end, 10);
  if (errno != 0 || end == ino_text || *end != '\0') return false;
  struct stat st {};
  if (fstat(fd, &st) != 0) return false;
  return static_cast<unsigned long long>(st.st_dev) == dev &&
         static_cast<unsigned long long>(st.st_ino) == ino;
}

int syslog_priority(spdlog::level::level_enum level) {
  switch (level) {
    case spdlog::level::critical:
      return 2;
    case spdlog::level::err:
      return 3;
    case spdlog::level::warn:
      return 4;
    case spdlog::level::trace:
    case spdlog::level::debug:
      return 7;
    default:
      return 6;
  }
}

namespace {

// "<N>" before the line and before every further line of the message.
class JournalFormatter final : public spdlog::formatter {
 public:
  JournalFormatter()
      : inner_(std::make_unique<spdlog::pattern_formatter>("[%l] %v",
                                                           spdlog::pattern_time_type::local)) {}

  void format(const spdlog::details::log_msg& msg, spdlog::memory_buf_t& dest) override {
    line_.clear();
    inner_->format(msg, line_);
    const char prefix[3] = {'<', static_cast<char>('0' + syslog_priority(msg.level)), '>'};
    dest.append(prefix, prefix + 3);
    const char* p = line_.data();
    const char* const last = p + line_.size();
    for (const char* c = p; c < last; ++c) {
      if (*c != '\n' || c + 1 == last) continue;
      dest.append(p, c + 1);
      dest.append(prefix, prefix + 3);
      p = c + 1;
    }
    dest.append(p, last);
  }

  std::unique_ptr<spdlog::formatter> clone() const override {
    return std::make_unique<JournalFormatter>();
  }

 private:
  std::unique_ptr<spdlog::pattern_formatter> inner_;
  spdlog::memory_buf_t line_;
};

}  // namespace

std::unique_ptr<spdlog::formatter> make_log_formatter(bool journal) {
  if (journal) return std::make_unique<JournalFormatter>();
  return std::make_unique<spdlog::pattern_formatter>("[%H:%M:%S.%e] [%n] [%l] %v",
                                                     spdlog::pattern_time_type::local);
}

}  // namespace mpog::runtime
