#include "services/monitor/args.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>

#include "cli/app.h"
#include "common/dds/participant.h"

namespace mpog::services {

double parse_seconds(const std::string& flag, const char* text, double lo) {
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(text, &end);
  if (end == text || *end != '\0' || errno != 0 || !std::isfinite(v) || v < lo) {
    std::ostringstream msg;
    msg << flag << ": expected a number >= " << lo << ", got '" << text << "'";
    throw UsageError(msg.str());
  }
  return v;
}

void add_dds_options(CLI::App& app, int* domain, std::string* profile) {
  cli::value(app, "--domain", "D",
             "DDS domain 0..232 (default: MPOG_DDS_DOMAIN, else the build's default)",
             [domain](const std::string&, const char* next) {
               *domain = static_cast<int>(cli::to_int(next, 0, dds::kMaxDomainId));
             })
      ->group("Common options");
  cli::value(
      app, "--participant-profile", "P",
      "participant profile of the QoS XML (default: MPOG_DDS_PARTICIPANT_PROFILE, else loopback)",
      [profile](const std::string&, const char* next) { *profile = next; })
      ->group("Common options");
}

}  // namespace mpog::services
