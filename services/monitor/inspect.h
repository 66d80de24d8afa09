// mpog-monitor's live topic commands, what users of `ros2 topic` expect for this stack's topics:
//   list                 topics, types, writers and readers with their QoS (from DDS discovery)
//   echo TOPIC           decoded samples as JSON lines (services/monitor/topic_json.h)
//   hz TOPIC             arrival rate with min/max/std of the inter-arrival times over a window
//   delay TOPIC          now - the sample's stamp_ns (CLOCK_MONOTONIC: same host only)
// Readers use the "monitor" QoS profile (best-effort, volatile), so they never disturb the stack.
// docs/operations.md.
#pragma once

namespace mpog::services {

// The names run_inspect handles.
inline constexpr const char* kInspectCommands[] = {"list", "echo", "hz", "delay"};
// True for one of kInspectCommands.
bool is_inspect_command(const char* name);
// argv[0] is the command (list, echo, hz, delay). Returns the exit code: 0 done, 1 nothing
// discovered / no sample within --timeout-s, 2 bad usage (an unknown topic lists the known ones).
int run_inspect(int argc, char** argv);

}  // namespace mpog::services
