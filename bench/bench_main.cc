// The main() of the Google Benchmark executables (mpog-bench, mpog-sim-bench, mpog-cars-bench):
// benchmark's own flags (--benchmark_filter=..., --help), plus the project's --version; an
// unrecognised argument exits with the usage code (cli/exit_codes.h).
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstring>
#include <string>

#include "cli/exit_codes.h"
#include "cli/version.h"

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--version") == 0) {
      const std::string program = argv[0];
      std::printf("%s\n", mpog::cli::version_line(program.substr(program.rfind('/') + 1)).c_str());
      return mpog::cli::kExitOk;
    }
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return mpog::cli::kExitUsage;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return mpog::cli::kExitOk;
}
