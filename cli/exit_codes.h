// The exit codes of every mpog executable (README.md, "Command lines"; docs/operations.md).
#pragma once

namespace mpog::cli {

// The run did what it was asked (and --help, --version).
inline constexpr int kExitOk = 0;
// A run-time failure: a solve, a file, a device, a peer, a merge that failed its checks.
inline constexpr int kExitFailure = 1;
// A usage or configuration error: an unknown option, a value that does not parse or is out of
// range, a bad config file line or scenario. The message names the offending value.
inline constexpr int kExitUsage = 2;

}  // namespace mpog::cli
