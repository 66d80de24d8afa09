#include "common/dds/domain_claim.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "common/dds/participant.h"

namespace mpog::dds {

static_assert(kClaimFirstDomain >= 0 && kClaimFirstDomain <= kClaimLastDomain &&
                  kClaimLastDomain <= kMaxDomainId,
              "the claimed range is a range of valid domains");
static_assert(kDefaultDomainId > kClaimLastDomain,
              "a service started without a domain never meets a claimed run");
static_assert(domain_port_lo(kClaimLastDomain) + kRtpsDomainGain - 1 <= 65535);

std::vector<int> bound_udp_ports(const std::vector<std::string>& proc_files) {
  std::vector<int> ports;
  for (const std::string& path : proc_files) {
    std::ifstream in(path);
    std::string line;
    std::getline(in, line);  // the header
    while (std::getline(in, line)) {
      // "  sl  local_address rem_address ...", local_address = HEXADDR:HEXPORT.
      std::istringstream fields(line);
      std::string slot;
      std::string local;
      if (!(fields >> slot >> local)) continue;
      const std::size_t colon = local.rfind(':');
      if (colon == std::string::npos || colon + 1 >= local.size()) continue;
      char* end = nullptr;
      const long port = std::strtol(local.c_str() + colon + 1, &end, 16);
      if (*end != '\0' || port <= 0 || port > 65535) continue;
      ports.push_back(static_cast<int>(port));
    }
  }
  std::sort(ports.begin(), ports.end());
  ports.erase(std::unique(ports.begin(), ports.end()), ports.end());
  return ports;
}

std::string default_claim_dir() {
  const char* tmp = std::getenv("TMPDIR");
  return tmp != nullptr && *tmp != '\0' ? tmp : "/tmp";
}

namespace {

// Opens (creating it if need be) a lock file without O_CREAT on an existing file: in a sticky
// world-writable directory (/tmp) with fs.protected_regular, O_CREAT on another user's file is
// refused even when only reading it, and a read-only descriptor is enough for flock(2).
int open_lock_file(const std::string& path) {
  for (int attempt = 0; attempt < 3; ++attempt) {
    int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd >= 0 || errno != ENOENT) return fd;
    fd = ::open(path.c_str(), O_RDONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
    if (fd >= 0 || errno != EEXIST) return fd;  // EEXIST: another claimer created it just now
  }
  return -1;
}

bool ports_bound(int domain, const std::vector<int>& bound) {
  const int lo = domain_port_lo(domain);
  const auto it = std::lower_bound(bound.begin(), bound.end(), lo);
  return it != bound.end() && *it < lo + kRtpsDomainGain;
}

}  // namespace

DomainClaim DomainClaim::acquire(int lo, int hi, int first, const std::string& lock_dir) {
  if (lo < 0 || hi > kMaxDomainId || lo > hi || first < lo || first > hi) {
    std::ostringstream msg;
    msg << "domain claim: the range " << lo << ".." << hi << " (starting at " << first
        << ") is not within 0.." << kMaxDomainId;
    throw std::invalid_argument(msg.str());
  }
  const std::vector<int> bound = bound_udp_ports();
  const int n = hi - lo + 1;
  std::string last_error;
  for (int i = 0; i < n; ++i) {
    const int domain = lo + (first - lo + i) % n;
    if (ports_bound(domain, bound)) continue;
    const std::string path = lock_dir + "/mpog-dds-domain-" + std::to_string(domain) + ".lock";
    const int fd = open_lock_file(path);
    if (fd < 0) {
      last_error = path + ": " + std::strerror(errno);
      continue;
    }
    if (::flock(fd, LOCK_EX | LOCK_NB) == 0) {
      // Checked again under the lock: a run that does not claim may have bound since.
      if (!ports_bound(domain, bound_udp_ports())) return DomainClaim(domain, fd);
    } else if (errno != EWOULDBLOCK) {
      last_error = path + ": flock: " + std::strerror(errno);
    }
    ::close(fd);
  }
  std::ostringstream msg;
  msg << "domain claim: no free DDS domain in " << lo << ".." << hi << " (each is claimed in "
      << lock_dir << " or has a UDP socket bound to its ports)";
  if (!last_error.empty()) msg << "; last error: " << last_error;
  throw std::runtime_error(msg.str());
}

DomainClaim DomainClaim::acquire(int lo, int hi, const std::string& lock_dir) {
  const int span = std::max(1, hi - lo + 1);  // a bad range: the first acquire names it
  return acquire(lo, hi, lo + static_cast<int>(::getpid() % span), lock_dir);
}

DomainClaim::DomainClaim(DomainClaim&& other) noexcept
    : domain_(std::exchange(other.domain_, -1)), fd_(std::exchange(other.fd_, -1)) {}

DomainClaim& DomainClaim::operator=(DomainClaim&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    domain_ = std::exchange(other.domain_, -1);
    fd_ = std::exchange(other.fd_, -1);
  }
  return *this;
}

DomainClaim::~DomainClaim() {
  if (fd_ >= 0) ::close(fd_);
}

void DomainClaim::keep_across_exec() {
  const int flags = ::fcntl(fd_, F_GETFD);
  if (flags < 0 || ::fcntl(fd_, F_SETFD, flags & ~FD_CLOEXEC) != 0) {
    throw std::runtime_error(std::string("domain claim: fcntl: ") + std::strerror(errno));
  }
}

}  // namespace mpog::dds
