// mpog-monitor serve: the stack live in a browser and in Foxglove (docs/operations.md, "The live
// view").
//
//   serve [--port P] [--bind ADDR] [--web DIR] [--scenario NAME|PATH] [--duration-s D]
//
// A Foxglove WebSocket server (services/monitor/foxglove_server.h) on ADDR:P (default
// 127.0.0.1:8765) with one channel per topic of the stack (services/monitor/stack_topics.h;
// encoding "cdr", schema encoding "omgidl" with the type's IDL: the channels of `record`'s MCAP
// files) carrying every sample as it arrived on the wire, plus the latched channel "mpog/scene"
// (JSON: the scenario's lanes, conflict points, cars and vehicle). Over HTTP, at "/", the page
// built from services/monitor/web (the lanes and cars, each mode's predicted paths, the belief,
// speed and acceleration, the services' rates and misses; it also opens MCAP files).
#pragma once

namespace mpog::services {

// The name run_serve handles.
inline constexpr const char* kServeCommand = "serve";
// True for kServeCommand.
bool is_serve_command(const char* name);
// argv[0] is the command. Returns the exit code: 0 stopped by SIGINT/SIGTERM or --duration-s; 1 the
// port cannot be listened on (in use), the page's files are missing; 2 bad usage.
int run_serve(int argc, char** argv);

}  // namespace mpog::services
