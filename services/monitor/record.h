// mpog-monitor record and play: the stack's topics to an MCAP file and back (docs/operations.md,
// "Record and replay").
//
//   record -o FILE [TOPIC...]   every sample of the topics (default: all five) as it arrived on the
//                               wire (message encoding "cdr": the 4-byte encapsulation header and
//                               the CDR body, as Fast DDS serialised it), each topic's schema as
//                               OMG IDL (schema encoding "omgidl": the topic type's idl/*.idl with
//                               the files it includes), zstd-compressed chunks, message and chunk
//                               indexes, statistics, summary and CRCs (services/monitor/mcap.h).
//                               Log time: arrival (CLOCK_REALTIME); publish time: the writer's
//                               DDS source timestamp. Ends on SIGINT/SIGTERM, --duration-s or
//                               --count with a complete file; the file appears only then.
//   play FILE [--rate R] [--loop]   checks the whole file first (structure, CRCs, each channel's
//                               schema against this build's topic types, every message decodes),
//                               then republishes each message on its topic with the recorded
//                               timing divided by R.
// Readers use the "monitor" QoS profile (best-effort, volatile); play's writers use each topic's
// own profile, as the stack's publishers.
#pragma once

namespace mpog::services {

// The names run_record_command handles.
inline constexpr const char* kRecordCommands[] = {"record", "play"};
// True for one of kRecordCommands.
bool is_record_command(const char* name);
// argv[0] is the command. Returns the exit code: 0 done; 1 a file that cannot be written or read
// (truncated, corrupt, wrong schema), nothing recorded within --timeout-s, readers not found
// within --wait-s; 2 bad usage.
int run_record_command(int argc, char** argv);

}  // namespace mpog::services
