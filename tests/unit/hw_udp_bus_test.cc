// The user-space CAN bus (udp://GROUP:PORT, cannelloni v2 on loopback multicast): three processes
// see each other's frames and never their own; a foreign cannelloni peer's multi-frame datagrams;
// malformed datagrams counted and dropped; a burst within the sized receive buffer; poll_fd.
// Its point-to-point form (udp://LOCAL_IP:LOCAL_PORT/REMOTE_IP:REMOTE_PORT, cannelloni's own
// unicast mode): frames cross a loopback pair in order both ways, only the remote endpoint is
// heard, a peer that is not up yet loses frames but breaks nothing. Those use a 127.A.B.C address
// of their own derived from the pid.
// Every test uses its own multicast group derived from the pid, so parallel ctest runs do not
// collide; every wait is bounded.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "hw/can_bus.h"
#include "hw/cannelloni.h"

namespace mpog::hw {
namespace {

using std::chrono::milliseconds;

// 239.A.B.C from the pid (unique among live processes), and a port per test.
struct Group {
  std::string address;
  uint16_t port;
  std::string uri() const { return "udp://" + address + ":" + std::to_string(port); }
};

Group unique_group(int test_index) {
  const auto pid = static_cast<unsigned>(::getpid());
  Group g;
  g.address = "239." + std::to_string(100 + (pid >> 16) % 100) + "." +
              std::to_string((pid >> 8) & 0xFF) + "." + std::to_string(pid & 0xFF);
  g.port = static_cast<uint16_t>(21000 + test_index);
  return g;
}

// Sends raw bytes to the group from a plain UDP socket (a foreign peer, e.g. cannelloni).
void send_raw(const Group& g, const std::vector<uint8_t>& bytes) {
  const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  ASSERT_GE(fd, 0);
  in_addr lo{};
  lo.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::setsockopt(fd, IPPROTO_IP, IP_MULTICAST_IF, &lo, sizeof(lo)), 0);
  sockaddr_in dst{};
  dst.sin_family = AF_INET;
  dst.sin_port = htons(g.port);
  ASSERT_EQ(::inet_pton(AF_INET, g.address.c_str(), &dst.sin_addr), 1);
  const ssize_t n = ::sendto(fd, bytes.data(), bytes.size(), 0,
                             reinterpret_cast<const sockaddr*>(&dst), sizeof(dst));
  EXPECT_EQ(n, static_cast<ssize_t>(bytes.size()));
  ::close(fd);
}

CanFrame ext_frame(uint32_t id, uint8_t b0) {
  const uint8_t data[2] = {b0, static_cast<uint8_t>(~b0)};
  return make_extended_frame(id, data, 2);
}

bool readable(int fd) {
  pollfd p{fd, POLLIN, 0};
  return ::poll(&p, 1, 0) == 1;
}

// One member of the three-process test: sends kFrames frames with ids member*0x100 + j, then
// expects exactly the other two members' frames. Returns 0, or a code saying what went wrong.
constexpr int kMembers = 3;
constexpr int kFrames = 5;

int run_member(CanBus& bus, int member) {
  for (int j = 0; j < kFrames; ++j) {
    const auto id = static_cast<uint32_t>((member + 1) * 0x100 + j);
    if (bus.send(ext_frame(id, static_cast<uint8_t>(j)), milliseconds(100)) != CanStatus::kOk) {
      return 10;
    }
  }
  std::vector<int> next(kMembers, 0);
  int received = 0;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (received < (kMembers - 1) * kFrames) {
    const auto left = deadline - std::chrono::steady_clock::now();
    CanFrame f;
    if (left <= std::chrono::nanoseconds::zero() ||
        bus.receive(&f, std::chrono::duration_cast<CanBus::Timeout>(left)) != CanStatus::kOk) {
      std::fprintf(stderr, "member %d: received %d of %d frames\n", member, received,
                   (kMembers - 1) * kFrames);
      return 11;
    }
    const int from = static_cast<int>((f.id & kCanEffMask) >> 8) - 1;
    const int j = static_cast<int>(f.id & 0xFF);
    if (from == member) {
      std::fprintf(stderr, "member %d: received its own frame %08X\n", member, f.id);
      return 12;
    }
    if (from < 0 || from >= kMembers || j != next[static_cast<std::size_t>(from)] || f.dlc != 2 ||
        f.data[0] != j || f.data[1] != static_cast<uint8_t>(~j)) {
      std::fprintf(stderr, "member %d: unexpected frame %08X\n", member, f.id);
      return 13;
    }
    ++next[static_cast<std::size_t>(from)];
    ++received;
  }
  // Nothing else may arrive: no echo of our own frames, no duplicates.
  CanFrame extra;
  if (bus.receive(&extra, milliseconds(200)) != CanStatus::kTimeout) {
    std::fprintf(stderr, "member %d: extra frame %08X\n", member, extra.id);
    return 14;
  }
  const CanBusStats s = bus.stats();
  if (s.tx_frames != kFrames || s.rx_frames != (kMembers - 1) * kFrames || s.malformed != 0) {
    return 15;
  }
  return 0;
}

// Reads one byte from fd within timeout_ms.
bool read_byte(int fd, int timeout_ms) {
  pollfd p{fd, POLLIN, 0};
  if (::poll(&p, 1, timeout_ms) != 1) return false;
  char c = 0;
  return ::read(fd, &c, 1) == 1;
}

TEST(UdpBusTest, ThreeProcessesSeeEachOtherButNotThemselves) {
  const Group g = unique_group(1);
  int ready[2];
  ASSERT_EQ(::pipe(ready), 0);
  std::vector<pid_t> children;
  std::vector<int> go_write;
  for (int member = 1; member < kMembers; ++member) {
    int go[2];
    ASSERT_EQ(::pipe(go), 0);
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      ::close(go[1]);
      ::close(ready[0]);
      int code = 0;
      try {
        auto bus = open_can_bus(g.uri());
        const char c = 'r';
        if (::write(ready[1], &c, 1) != 1) ::_exit(20);
        if (!read_byte(go[0], 10000)) ::_exit(21);  // all members have joined
        code = run_member(*bus, member);
      } catch (const std::exception& e) {
        std::fprintf(stderr, "member %d: %s\n", member, e.what());
        code = 22;
      }
      ::_exit(code);
    }
    ::close(go[0]);
    go_write.push_back(go[1]);
    children.push_back(pid);
  }
  ::close(ready[1]);
  auto bus = open_can_bus(g.uri());
  bool all_ready = true;
  for (int i = 1; i < kMembers; ++i) all_ready = all_ready && read_byte(ready[0], 10000);
  EXPECT_TRUE(all_ready);
  for (const int fd : go_write) {
    const char c = 'g';
    EXPECT_EQ(::write(fd, &c, 1), 1);
    ::close(fd);
  }
  ::close(ready[0]);
  const int parent_code = all_ready ? run_member(*bus, 0) : -1;
  EXPECT_EQ(parent_code, 0);

  // Reap the children, bounded: kill any that hang.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(15);
  for (std::size_t i = 0; i < children.size(); ++i) {
    int status = 0;
    pid_t done = 0;
    while ((done = ::waitpid(children[i], &status, WNOHANG)) == 0 &&
           std::chrono::steady_clock::now() < deadline) {
      ::usleep(10000);
    }
    if (done == 0) {
      ::kill(children[i], SIGKILL);
      ::waitpid(children[i], &status, 0);
      ADD_FAILURE() << "member " << i + 1 << " hung";
      continue;
    }
    ASSERT_TRUE(WIFEXITED(status)) << "member " << i + 1;
    EXPECT_EQ(WEXITSTATUS(status), 0) << "member " << i + 1 << " failed (see stderr)";
  }
}

TEST(UdpBusTest, TwoMembersInOneProcessNoSelfEcho) {
  const Group g = unique_group(2);
  auto a = open_can_bus(g.uri());
  auto b = open_can_bus(g.uri());
  ASSERT_EQ(a->send(ext_frame(0x0117, 1), milliseconds(100)), CanStatus::kOk);
  CanFrame f;
  int64_t stamp = 0;
  ASSERT_EQ(b->receive(&f, milliseconds(1000), &stamp), CanStatus::kOk);
  EXPECT_EQ(f, ext_frame(0x0117, 1));
  const int64_t now_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                             std::chrono::system_clock::now().time_since_epoch())
                             .count();
  EXPECT_LT(std::abs(now_ns - stamp), int64_t{5000000000});  // a wall-clock receive stamp
  EXPECT_EQ(a->receive(&f, milliseconds(100)), CanStatus::kTimeout);
  EXPECT_EQ(b->receive(&f, milliseconds(10)), CanStatus::kTimeout);
}

TEST(UdpBusTest, ForeignCannelloniPeerMultiFrameDatagram) {
  const Group g = unique_group(3);
  auto rx = open_can_bus(g.uri());
  const CanFrame in[3] = {ext_frame(0x0917, 1), make_standard_frame(0x123, nullptr, 0),
                          ext_frame(0x1B17, 3)};
  std::vector<uint8_t> bytes(cannelloni::encoded_size(in, 3));
  ASSERT_GT(cannelloni::encode(in, 3, 9, bytes.data(), bytes.size()), 0U);
  send_raw(g, bytes);
  CanFrame f;
  int64_t stamps[3] = {};
  for (int i = 0; i < 3; ++i) {
    // poll_fd stays readable while frames of the datagram are pending.
    pollfd p{rx->poll_fd(), POLLIN, 0};
    ASSERT_EQ(::poll(&p, 1, 1000), 1) << i;
    ASSERT_EQ(rx->receive(&f, CanBus::kNoWait, &stamps[i]), CanStatus::kOk) << i;
    EXPECT_EQ(f, in[i]) << i;
  }
  EXPECT_EQ(stamps[0], stamps[2]);
  EXPECT_FALSE(readable(rx->poll_fd()));
  EXPECT_EQ(rx->receive(&f, milliseconds(10)), CanStatus::kTimeout);
}

TEST(UdpBusTest, MalformedDatagramsAreCountedAndDropped) {
  const Group g = unique_group(4);
  auto rx = open_can_bus(g.uri());
  auto tx = open_can_bus(g.uri());
  send_raw(g, {});                                     // empty
  send_raw(g, {1, 0, 0, 0, 0});                        // version 1
  send_raw(g, {2, 0, 0, 0, 2, 0, 0, 1, 0x23, 0});      // count 2, one frame
  send_raw(g, {2, 0, 0, 0, 1, 0, 0, 1, 0x23, 12, 0});  // len 12
  send_raw(g, {'h', 'e', 'l', 'l', 'o', ' ', 'c', 'a', 'n'});
  ASSERT_EQ(tx->send(ext_frame(0x42, 7), milliseconds(100)), CanStatus::kOk);
  CanFrame f;
  ASSERT_EQ(rx->receive(&f, milliseconds(1000)), CanStatus::kOk);
  EXPECT_EQ(f, ext_frame(0x42, 7));
  EXPECT_EQ(rx->stats().malformed, 5U);
  EXPECT_EQ(rx->stats().rx_frames, 1U);
  EXPECT_EQ(rx->receive(&f, milliseconds(10)), CanStatus::kTimeout);
}

TEST(UdpBusTest, BurstOfAThousandFramesFitsTheReceiveBuffer) {
  const Group g = unique_group(5);
  auto rx = open_can_bus(g.uri());
  auto tx = open_can_bus(g.uri());
  constexpr int kBurst = 1000;
  for (int i = 0; i < kBurst; ++i) {
    ASSERT_EQ(
        tx->send(ext_frame(static_cast<uint32_t>(i), static_cast<uint8_t>(i)), milliseconds(100)),
        CanStatus::kOk);
  }
  int received = 0;
  CanFrame f;
  while (received < kBurst && rx->receive(&f, milliseconds(1000)) == CanStatus::kOk) {
    EXPECT_EQ(f.id & kCanEffMask, static_cast<uint32_t>(received));
    ++received;
  }
  EXPECT_EQ(received, kBurst);
  EXPECT_EQ(rx->stats().rx_drops, 0U);
}

TEST(UdpBusTest, ErrorFramesFromAPeerTrackBusState) {
  const Group g = unique_group(6);
  auto rx = open_can_bus(g.uri());
  auto tx = open_can_bus(g.uri());
  CanFrame err;
  err.id = kCanErrFlag | kCanErrBusOff;
  err.dlc = 8;
  ASSERT_EQ(tx->send(err, milliseconds(100)), CanStatus::kOk);
  ASSERT_EQ(tx->send(ext_frame(1, 1), milliseconds(100)), CanStatus::kOk);
  CanFrame f;
  ASSERT_EQ(rx->receive(&f, milliseconds(1000)), CanStatus::kOk);
  EXPECT_EQ(f, ext_frame(1, 1));
  EXPECT_EQ(rx->bus_state().state, BusState::kBusOff);
  EXPECT_EQ(rx->stats().bus_off_events, 1U);
}

TEST(UdpBusTest, FiltersApplyToUdpFrames) {
  const Group g = unique_group(7);
  auto rx = open_can_bus(g.uri());
  auto tx = open_can_bus(g.uri());
  ASSERT_EQ(rx->set_filters({extended_id_filter(0x0917)}), CanStatus::kOk);
  tx->send(ext_frame(0x0918, 0), milliseconds(100));
  tx->send(ext_frame(0x0917, 5), milliseconds(100));
  CanFrame f;
  ASSERT_EQ(rx->receive(&f, milliseconds(1000)), CanStatus::kOk);
  EXPECT_EQ(f, ext_frame(0x0917, 5));
}

// 127.A.B.C from the pid: a loopback address (all of 127/8 is on lo) no other test process uses.
std::string unique_loopback() {
  const auto pid = static_cast<unsigned>(::getpid());
  return "127." + std::to_string(100 + (pid >> 16) % 100) + "." +
         std::to_string((pid >> 8) & 0xFF) + "." + std::to_string(pid & 0xFF);
}

std::string link_uri(const std::string& ip, int local_port, int remote_port) {
  return "udp://" + ip + ":" + std::to_string(local_port) + "/" + ip + ":" +
         std::to_string(remote_port);
}

// A plain UDP socket bound to ip:port that sends `bytes` to ip:to_port (a cannelloni peer).
void send_from(const std::string& ip, uint16_t port, uint16_t to_port,
               const std::vector<uint8_t>& bytes) {
  const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  ASSERT_GE(fd, 0);
  sockaddr_in local{};
  local.sin_family = AF_INET;
  local.sin_port = htons(port);
  ASSERT_EQ(::inet_pton(AF_INET, ip.c_str(), &local.sin_addr), 1);
  ASSERT_EQ(::bind(fd, reinterpret_cast<const sockaddr*>(&local), sizeof(local)), 0)
      << ip << ":" << port;
  sockaddr_in dst = local;
  dst.sin_port = htons(to_port);
  EXPECT_EQ(::sendto(fd, bytes.data(), bytes.size(), 0, reinterpret_cast<const sockaddr*>(&dst),
                     sizeof(dst)),
            static_cast<ssize_t>(bytes.size()));
  ::close(fd);
}

TEST(UdpLinkTest, FramesCrossALoopbackPairInOrderBothWays) {
  const std::string ip = unique_loopback();
  auto a = open_can_bus(link_uri(ip, 22001, 22002));
  auto b = open_can_bus(link_uri(ip, 22002, 22001));
  constexpr int kBurst = 300;
  for (int i = 0; i < kBurst; ++i) {
    ASSERT_EQ(
        a->send(ext_frame(static_cast<uint32_t>(i), static_cast<uint8_t>(i)), milliseconds(100)),
        CanStatus::kOk);
  }
  CanFrame f;
  for (int i = 0; i < kBurst; ++i) {
    ASSERT_EQ(b->receive(&f, milliseconds(1000)), CanStatus::kOk) << i;
    EXPECT_EQ(f, ext_frame(static_cast<uint32_t>(i), static_cast<uint8_t>(i))) << i;
  }
  EXPECT_EQ(b->receive(&f, milliseconds(10)), CanStatus::kTimeout);
  ASSERT_EQ(b->send(ext_frame(0x0117, 9), milliseconds(100)), CanStatus::kOk);
  ASSERT_EQ(a->receive(&f, milliseconds(1000)), CanStatus::kOk);
  EXPECT_EQ(f, ext_frame(0x0117, 9));
  EXPECT_EQ(a->receive(&f, milliseconds(10)), CanStatus::kTimeout);  // never its own frames
  EXPECT_EQ(a->stats().tx_frames, static_cast<uint64_t>(kBurst));
  EXPECT_EQ(b->stats().rx_frames, static_cast<uint64_t>(kBurst));
  EXPECT_EQ(a->stats().malformed + b->stats().malformed, 0U);
}

TEST(UdpLinkTest, OnlyTheRemoteEndpointIsHeard) {
  const std::string ip = unique_loopback();
  auto a = open_can_bus(link_uri(ip, 22011, 22012));
  const CanFrame in[2] = {ext_frame(0x0917, 1), ext_frame(0x1B17, 2)};
  std::vector<uint8_t> bytes(cannelloni::encoded_size(in, 2));
  ASSERT_GT(cannelloni::encode(in, 2, 0, bytes.data(), bytes.size()), 0U);
  send_from(ip, 22013, 22011, bytes);  // a stranger: another port
  send_from(ip, 22012, 22011,
            bytes);  // the remote endpoint (a cannelloni peer's multi-frame datagram)
  CanFrame f;
  ASSERT_EQ(a->receive(&f, milliseconds(1000)), CanStatus::kOk);
  EXPECT_EQ(f, in[0]);
  ASSERT_EQ(a->receive(&f, milliseconds(1000)), CanStatus::kOk);
  EXPECT_EQ(f, in[1]);
  EXPECT_EQ(a->receive(&f, milliseconds(10)), CanStatus::kTimeout);
  EXPECT_EQ(a->stats().malformed, 1U);
  EXPECT_EQ(a->stats().rx_frames, 2U);
}

TEST(UdpLinkTest, APeerNotUpYetLosesFramesButBreaksNothing) {
  const std::string ip = unique_loopback();
  auto a = open_can_bus(link_uri(ip, 22021, 22022));
  // Nobody at the remote endpoint: the datagrams are lost (the kernel's ICMP port unreachable does
  // not reach an unconnected socket), the sends succeed, no error is counted.
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(a->send(ext_frame(0x10, static_cast<uint8_t>(i)), milliseconds(100)), CanStatus::kOk);
  }
  auto b = open_can_bus(link_uri(ip, 22022, 22021));
  ASSERT_EQ(a->send(ext_frame(0x11, 4), milliseconds(100)), CanStatus::kOk);
  CanFrame f;
  ASSERT_EQ(b->receive(&f, milliseconds(1000)), CanStatus::kOk);
  EXPECT_EQ(f, ext_frame(0x11, 4));
  ASSERT_EQ(b->send(ext_frame(0x12, 5), milliseconds(100)), CanStatus::kOk);
  ASSERT_EQ(a->receive(&f, milliseconds(1000)), CanStatus::kOk);
  EXPECT_EQ(f, ext_frame(0x12, 5));
  EXPECT_EQ(a->stats().io_errors + b->stats().io_errors, 0U);
}

TEST(UdpLinkTest, ALocalAddressNotOnThisHostFailsNamingTheUri) {
  const std::string uri = "udp://192.0.2.1:22031/127.0.0.1:22032";  // TEST-NET-1: on no interface
  try {
    open_can_bus(uri);
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(uri), std::string::npos) << what;
    EXPECT_NE(what.find("bind to 192.0.2.1:22031"), std::string::npos) << what;
  }
}

}  // namespace
}  // namespace mpog::hw
