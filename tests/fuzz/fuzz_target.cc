#include "tests/fuzz/fuzz_target.h"

#include <spdlog/sinks/null_sink.h>
#include <spdlog/spdlog.h>

#include <cstdio>
#include <cstdlib>
#include <memory>

namespace mpog::fuzz {

void fail(const char* what) {
  std::fprintf(stderr, "fuzz property failed: %s\n", what);
  std::fflush(stderr);
  std::abort();
}

void quiet_logging() {
  static const bool done = [] {
    const char* keep = std::getenv("MPOG_FUZZ_LOG");
    if (keep == nullptr || std::string(keep) != "1") {
      auto logger =
          std::make_shared<spdlog::logger>("fuzz", std::make_shared<spdlog::sinks::null_sink_mt>());
      logger->set_level(spdlog::level::info);  // the services' default level
      spdlog::set_default_logger(logger);
    }
    return true;
  }();
  (void)done;
}

}  // namespace mpog::fuzz
