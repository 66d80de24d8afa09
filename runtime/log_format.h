// How the processes' log lines look: on a terminal or in a file "[HH:MM:SS.mmm] [name] [level]
// message"; under systemd, when stderr is the journal's stream (JOURNAL_STREAM), "<N>[level]
// message": the syslog priority prefix of sd-daemon(3), which journald strips and stores as the
// entry's PRIORITY (journalctl -p err), and no timestamp (journald stamps every entry). No
// libsystemd: the stream protocol is the prefix. docs/operations.md, "Logs".
#pragma once

#include <spdlog/common.h>
#include <spdlog/formatter.h>

#include <memory>

namespace mpog::runtime {

// True when the environment's JOURNAL_STREAM ("DEVICE:INODE", systemd.exec(5)) names the file `fd`
// is open on (fstat's st_dev and st_ino): the process's output on fd goes to the journal. False
// when JOURNAL_STREAM is unset or does not parse, or fd is another file (a redirection by hand
// inherits JOURNAL_STREAM but is no journal).
bool journal_stream_is(int fd);

// The syslog priority of a level (sd-daemon.h's SD_* values): critical 2 (SD_CRIT), error 3
// (SD_ERR), warn 4 (SD_WARNING), info 6 (SD_INFO), debug and trace 7 (SD_DEBUG).
int syslog_priority(spdlog::level::level_enum level);

// The formatter of every log line. journal: "<N>[level] message", each further line of a
// multi-line message with its own "<N>" (journald reads every line as an entry); otherwise
// "[HH:MM:SS.mmm] [name] [level] message".
std::unique_ptr<spdlog::formatter> make_log_formatter(bool journal);

}  // namespace mpog::runtime
