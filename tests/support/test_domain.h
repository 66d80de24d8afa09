// The DDS domain of a test process: one it claims (common/dds/domain_claim.h) on its first call
// and holds until it exits, so that ctest's parallel test processes (and a deploy/launch.sh run
// beside them) never share a domain. Link mpog_dds_domain_claim.
#pragma once

#include "common/dds/domain_claim.h"

namespace mpog::test {

// A fresh claim, for a test that runs several stacks one after another.
inline dds::DomainClaim ClaimTestDomain() {
  return dds::DomainClaim::acquire(dds::kClaimFirstDomain, dds::kClaimLastDomain,
                                   dds::default_claim_dir());
}

// The process's domain, claimed on the first call.
inline int TestDomain() {
  static const dds::DomainClaim claim = ClaimTestDomain();
  return claim.domain();
}

// A udp:// CAN bus port of a claimed domain's own: 62000 + domain (deploy/launch.sh's buses are
// 61000 + domain), so no two claimed runs share a bus, as none shares a domain. 62010..62209 for
// the claim range, above the kernel's ephemeral ports (32768..60999).
inline int TestCanPort(int domain) {
  return 62000 + domain;
}

}  // namespace mpog::test
