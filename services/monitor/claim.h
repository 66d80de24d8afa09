// mpog-monitor claim-domain: runs a command in a DDS domain no other run on this host uses
// (common/dds/domain_claim.h; docs/operations.md, "One domain per run").
//
//   claim-domain [--range LO..HI] [--lock-dir DIR] -- COMMAND [ARG...]
//
// Claims a free domain of LO..HI (default 10..209; the search starts at LO + pid % size, so runs
// started together spread), exports MPOG_DDS_DOMAIN=N and execs COMMAND in this process, which
// keeps the claim until it and every child that inherited the claim's descriptor have exited.
// deploy/launch.sh runs itself so when MPOG_DDS_DOMAIN is not set; so do the tests.
#pragma once

namespace mpog::services {

// The name run_claim_domain handles.
inline constexpr const char* kClaimDomainCommand = "claim-domain";
bool is_claim_domain_command(const char* name);
// argv[0] is the command. Returns only when COMMAND did not start: 1 no free domain, 2 bad usage,
// 126 COMMAND cannot be executed, 127 it is not found (as env(1)); otherwise COMMAND's own exit.
int run_claim_domain(int argc, char** argv);

}  // namespace mpog::services
