#include "services/monitor/claim.h"

#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <string>

#include "cli/app.h"
#include "common/dds/domain_claim.h"
#include "common/dds/participant.h"

namespace mpog::services {
namespace {

using cli::kExitFailure;
using cli::kExitUsage;
constexpr int kExitCannotExecute = 126;  // env(1)'s codes
constexpr int kExitNotFound = 127;

constexpr const char* kHelp =
    "Runs COMMAND (after --) with MPOG_DDS_DOMAIN set to a DDS domain that no other run on this "
    "host has claimed and whose UDP ports (7400 + 250 N + 0..249) no socket has bound. The claim "
    "(an flock on LOCK_DIR/mpog-dds-domain-N.lock) lasts until COMMAND and the children that "
    "inherited it exit.";
constexpr const char* kExitText =
    "Exit: COMMAND's; 1 no free domain in the range; 2 usage; 126 COMMAND cannot be executed, "
    "127 not found.\n";

struct Options {
  int lo = dds::kClaimFirstDomain;
  int hi = dds::kClaimLastDomain;
  std::string lock_dir = dds::default_claim_dir();
};

// "LO..HI", both in 0..kMaxDomainId, LO <= HI.
void parse_range(const char* text, Options* o) {
  const std::string s = text;
  const std::size_t dots = s.find("..");
  if (dots == std::string::npos) throw CLI::ValidationError("expected LO..HI, got '" + s + "'");
  o->lo = static_cast<int>(cli::to_int(s.substr(0, dots), 0, dds::kMaxDomainId));
  o->hi = static_cast<int>(cli::to_int(s.substr(dots + 2), 0, dds::kMaxDomainId));
  if (o->lo > o->hi) throw CLI::ValidationError("LO > HI in '" + s + "'");
}

}  // namespace

bool is_claim_domain_command(const char* name) {
  return std::strcmp(name, kClaimDomainCommand) == 0;
}

int run_claim_domain(int argc, char** argv) {
  int dashes = 1;
  while (dashes < argc && std::strcmp(argv[dashes], "--") != 0) ++dashes;
  Options o;
  auto app = cli::make_app("mpog-monitor claim-domain", kHelp);
  app->footer(kExitText);
  cli::value(*app, "--range", "LO..HI",
             "the domains to claim from (default " + std::to_string(dds::kClaimFirstDomain) + ".." +
                 std::to_string(dds::kClaimLastDomain) + ")",
             [&](const std::string&, const char* next) { parse_range(next, &o); });
  cli::value(*app, "--lock-dir", "DIR",
             "where the claims' lock files are (default $TMPDIR, else /tmp)",
             [&](const std::string&, const char* next) { o.lock_dir = next; });
  if (auto rc = cli::parse(*app, dashes, argv)) return *rc;
  if (dashes + 1 >= argc) {
    std::fprintf(stderr,
                 "mpog-monitor claim-domain: no COMMAND: it goes after --\n"
                 "(try mpog-monitor claim-domain --help)\n");
    return kExitUsage;
  }
  try {
    dds::DomainClaim claim = dds::DomainClaim::acquire(o.lo, o.hi, o.lock_dir);
    claim.keep_across_exec();
    const std::string domain = std::to_string(claim.domain());
    if (::setenv("MPOG_DDS_DOMAIN", domain.c_str(), 1) != 0) {
      std::fprintf(stderr, "mpog-monitor claim-domain: setenv: %s\n", std::strerror(errno));
      return kExitFailure;
    }
    char** command = argv + dashes + 1;
    ::execvp(command[0], command);
    const int err = errno;
    std::fprintf(stderr, "mpog-monitor claim-domain: %s: %s\n", command[0], std::strerror(err));
    return err == ENOENT ? kExitNotFound : kExitCannotExecute;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "mpog-monitor claim-domain: %s\n", e.what());
    return kExitFailure;
  }
}

}  // namespace mpog::services
