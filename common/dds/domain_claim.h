// A DDS domain claimed by one run on this host, so that runs side by side (ctest's parallel tests,
// two deploy/launch.sh on one machine) never share a domain and never see each other's samples.
//
// A domain N is free when
//   - no other claimer holds it: an exclusive flock(2) on <lock_dir>/mpog-dds-domain-N.lock,
//     held by the claim's open file description (the claimer and, across exec and fork, whatever
//     inherits it) and released by the kernel when the last holder exits, however it exits; and
//   - no UDP socket of this network namespace is bound to one of N's ports (Fast DDS's default
//     port mapping: kRtpsPortBase + kRtpsDomainGain * N + 0..kRtpsDomainGain-1, every participant
//     of N binds some of them), which also keeps a claim off a domain a run that does not claim
//     (a service started by hand, a systemd unit) is using.
// `mpog-monitor claim-domain -- CMD` runs CMD with MPOG_DDS_DOMAIN set to a claimed domain
// (services/monitor/claim.h); the C++ tests claim theirs in process (tests/support/test_domain.h).
#pragma once

#include <string>
#include <vector>

namespace mpog::dds {

// The RTPS default port mapping (PB, DG): domain N's ports are PB + DG * N + [0, DG).
inline constexpr int kRtpsPortBase = 7400;
inline constexpr int kRtpsDomainGain = 250;

// The domains runs claim from by default: below the services' default domain (participant.h's
// kDefaultDomainId, 220) and above the small ones a user picks by hand.
inline constexpr int kClaimFirstDomain = 10;
inline constexpr int kClaimLastDomain = 209;

// The first port of domain N (its last is domain_port_lo(N) + kRtpsDomainGain - 1).
constexpr int domain_port_lo(int domain) {
  return kRtpsPortBase + kRtpsDomainGain * domain;
}

// The bound UDP ports listed in /proc/net/udp-style files (those of the calling process's network
// namespace by default); a file that cannot be read is skipped.
std::vector<int> bound_udp_ports(const std::vector<std::string>& proc_files = {"/proc/net/udp",
                                                                               "/proc/net/udp6"});

// $TMPDIR, else /tmp.
std::string default_claim_dir();

class DomainClaim {
 public:
  // Claims the first free domain of [lo, hi] in the order first, first + 1, ..., hi, lo, ...,
  // first - 1 (callers spread by passing their PID: first = lo + pid % (hi - lo + 1)). Throws
  // std::invalid_argument for a range outside [0, kMaxDomainId] or first outside it, and
  // std::runtime_error naming the range and lock_dir when no domain of it is free.
  static DomainClaim acquire(int lo, int hi, int first, const std::string& lock_dir);
  // The same from first = lo + this process's pid mod (hi - lo + 1), so that runs started
  // together spread over the range (what mpog-monitor claim-domain and the tests use).
  static DomainClaim acquire(int lo, int hi, const std::string& lock_dir);

  DomainClaim(const DomainClaim&) = delete;
  DomainClaim& operator=(const DomainClaim&) = delete;
  DomainClaim(DomainClaim&& other) noexcept;
  DomainClaim& operator=(DomainClaim&& other) noexcept;
  ~DomainClaim();  // releases the claim (unless inherited by a child or kept across exec)

  int domain() const { return domain_; }
  // Keeps the claim across execve(2): the lock's descriptor loses FD_CLOEXEC, so the program
  // exec'd in this process holds it until it exits. (Children forked after this inherit it too.)
  void keep_across_exec();

 private:
  DomainClaim(int domain, int fd) : domain_(domain), fd_(fd) {}
  int domain_ = -1;
  int fd_ = -1;
};

}  // namespace mpog::dds
