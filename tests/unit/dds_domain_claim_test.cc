// common/dds/domain_claim.h: distinct claims, the lock released with its holder (also across exec),
// a domain whose ports are bound skipped, the /proc/net/udp parser, and the errors.
#include <arpa/inet.h>
#include <fcntl.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <stdexcept>
#include <string>

#include "common/dds/domain_claim.h"

namespace mpog::dds {
namespace {

// A lock directory of the test's own, so that the claims below meet only each other.
class DomainClaimTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char dir[] = "/tmp/mpog-claim-test.XXXXXX";
    ASSERT_NE(::mkdtemp(dir), nullptr);
    dir_ = dir;
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  // A domain of [lo, lo + 19] none of whose ports is bound, found by claiming it.
  int FreeDomain(int lo) { return DomainClaim::acquire(lo, lo + 19, lo, dir_).domain(); }
  std::string dir_;
};

TEST_F(DomainClaimTest, ClaimsAreDistinctAndADomainIsFreeAgainWhenItsClaimEnds) {
  std::optional<DomainClaim> a = DomainClaim::acquire(100, 119, 105, dir_);
  const DomainClaim b = DomainClaim::acquire(100, 119, 105, dir_);
  const DomainClaim c = DomainClaim::acquire(100, 119, 105, dir_);
  const int first = a->domain();
  EXPECT_GE(first, 100);
  EXPECT_LE(first, 119);
  EXPECT_NE(b.domain(), first);
  EXPECT_NE(c.domain(), first);
  EXPECT_NE(c.domain(), b.domain());
  a.reset();
  EXPECT_EQ(DomainClaim::acquire(100, 119, 105, dir_).domain(), first);
}

TEST_F(DomainClaimTest, TheSearchWrapsAroundTheRange) {
  const int d = FreeDomain(150);
  std::optional<DomainClaim> next;
  try {
    next = DomainClaim::acquire(d + 1, d + 1, d + 1, dir_);
  } catch (const std::runtime_error&) {  // d + 1's ports are bound: as unavailable as held
  }
  // From d + 1, the only other domain of [d, d + 1] is below the start.
  EXPECT_EQ(DomainClaim::acquire(d, d + 1, d + 1, dir_).domain(), d);
}

TEST_F(DomainClaimTest, AFullRangeIsAnErrorNamingTheRangeAndTheDirectory) {
  const int d = FreeDomain(60);
  const DomainClaim held = DomainClaim::acquire(d, d, d, dir_);
  try {
    (void)DomainClaim::acquire(d, d, d, dir_);
    FAIL() << "a second claim of the only domain succeeded";
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("no free DDS domain in " + std::to_string(d) + ".." + std::to_string(d)),
              std::string::npos)
        << what;
    EXPECT_NE(what.find(dir_), std::string::npos) << what;
  }
}

TEST_F(DomainClaimTest, ADomainWithABoundPortIsSkipped) {
  const int d = FreeDomain(80);
  const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  ASSERT_GE(fd, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = htons(static_cast<uint16_t>(domain_port_lo(d) + 117));
  // EADDRINUSE: someone else bound it, which makes it as bound for the claim.
  const int rc = ::bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr);
  ASSERT_TRUE(rc == 0 || errno == EADDRINUSE) << std::strerror(errno);
  bool listed = false;
  for (int port : bound_udp_ports()) listed = listed || port == domain_port_lo(d) + 117;
  EXPECT_TRUE(listed) << "the bound port is not in /proc/net/udp";
  EXPECT_THROW((void)DomainClaim::acquire(d, d, d, dir_), std::runtime_error);
  EXPECT_NE(DomainClaim::acquire(d, d + 1, d, dir_).domain(), d);
  ::close(fd);
  EXPECT_EQ(DomainClaim::acquire(d, d, d, dir_).domain(), d);
}

TEST_F(DomainClaimTest, AClaimKeptAcrossExecLastsUntilTheExecdProgramExits) {
  const int d = FreeDomain(30);
  std::optional<DomainClaim> claim = DomainClaim::acquire(d, d, d, dir_);
  claim->keep_across_exec();
  int go[2];
  ASSERT_EQ(::pipe(go), 0);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    ::close(go[1]);
    ::dup2(go[0], STDIN_FILENO);
    // cat holds the inherited claim until the parent closes the pipe.
    ::execl("/bin/cat", "cat", static_cast<char*>(nullptr));
    std::_Exit(127);
  }
  ::close(go[0]);
  claim.reset();  // the parent's descriptor closed: the child still holds the lock
  EXPECT_THROW((void)DomainClaim::acquire(d, d, d, dir_), std::runtime_error);
  ::close(go[1]);
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  EXPECT_EQ(DomainClaim::acquire(d, d, d, dir_).domain(), d);
}

TEST_F(DomainClaimTest, WithoutKeepAcrossExecTheClaimEndsWithTheClaimer) {
  const int d = FreeDomain(40);
  std::optional<DomainClaim> claim = DomainClaim::acquire(d, d, d, dir_);
  // The child holds the claim between fork and exec: its end of this pipe (O_CLOEXEC) closes at
  // the exec, which the parent waits for (EOF) before it looks.
  int execd[2];
  ASSERT_EQ(::pipe2(execd, O_CLOEXEC), 0);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    ::execl("/bin/sleep", "sleep", "30", static_cast<char*>(nullptr));
    std::_Exit(127);
  }
  ::close(execd[1]);
  char byte = 0;
  while (::read(execd[0], &byte, 1) < 0 && errno == EINTR) {
  }
  ::close(execd[0]);
  claim.reset();
  // O_CLOEXEC: the exec'd child does not hold it.
  EXPECT_EQ(DomainClaim::acquire(d, d, d, dir_).domain(), d);
  ::kill(child, SIGKILL);
  ::waitpid(child, nullptr, 0);
}

TEST(DomainClaim, BoundUdpPortsParsesIpv4AndIpv6Lines) {
  char path[] = "/tmp/mpog-claim-udp.XXXXXX";
  const int fd = ::mkstemp(path);
  ASSERT_GE(fd, 0);
  ::close(fd);
  {
    std::ofstream out(path);
    out << "  sl  local_address rem_address   st tx_queue rx_queue tr tm->when retrnsmt   uid\n"
        << "  530: 0100007F:1CE8 00000000:0000 07 00000000:00000000 00:00000000 00000000 0\n"
        << " 1021: 00000000:8F4D 00000000:0000 07 00000000:00000000 00:00000000 00000000 0\n"
        << "  17: 00000000000000000000000001000000:D431 00000000000000000000000000000000:0000 07\n"
        << "  99: 0100007F:1CE8 00000000:0000 07\n"  // the same port twice: listed once
        << "garbage\n";
  }
  const std::vector<int> ports = bound_udp_ports({path, "/nonexistent/udp"});
  EXPECT_EQ(ports, (std::vector<int>{0x1CE8, 0x8F4D, 0xD431}));
  ::unlink(path);
}

TEST(DomainClaim, RangesOutsideTheDomainIdsAreRefused) {
  EXPECT_THROW((void)DomainClaim::acquire(-1, 5, 0, "/tmp"), std::invalid_argument);
  EXPECT_THROW((void)DomainClaim::acquire(10, 233, 10, "/tmp"), std::invalid_argument);
  EXPECT_THROW((void)DomainClaim::acquire(20, 10, 15, "/tmp"), std::invalid_argument);
  EXPECT_THROW((void)DomainClaim::acquire(10, 20, 21, "/tmp"), std::invalid_argument);
}

TEST(DomainClaim, AnUnwritableLockDirectoryIsAnErrorNamingIt) {
  try {
    (void)DomainClaim::acquire(10, 11, 10, "/nonexistent/mpog-claims");
    FAIL() << "claimed in a directory that does not exist";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/mpog-claims"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace mpog::dds
