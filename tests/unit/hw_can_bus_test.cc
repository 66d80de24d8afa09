// The CAN bus interface on the in-process backend (mem:NAME): delivery without self-echo, kernel
// filter semantics, error frames and bus state, counters, timeouts, poll_fd; frame conversion to
// linux/can.h; open_can_bus() errors, including socketcan on a kernel without CAN.
#include <gtest/gtest.h>
#include <linux/can.h>
#include <poll.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>

#include "hw/can_backends.h"
#include "hw/can_bus.h"

namespace mpog::hw {
namespace {

using std::chrono::milliseconds;

// A bus name no other test uses.
std::string unique_mem_uri(const char* tag) {
  return std::string("mem:") + tag + "-" + std::to_string(::getpid());
}

CanFrame std_frame(uint32_t id, uint8_t b0 = 0) {
  const uint8_t data[1] = {b0};
  return make_standard_frame(id, data, 1);
}

CanFrame ext_frame(uint32_t id, uint8_t b0 = 0) {
  const uint8_t data[1] = {b0};
  return make_extended_frame(id, data, 1);
}

bool readable(int fd) {
  pollfd p{fd, POLLIN, 0};
  return ::poll(&p, 1, 0) == 1;
}

TEST(CanFrameTest, ConvertsToAndFromLinuxCanFrame) {
  CanFrame f = ext_frame(0x0117, 0xAB);
  f.dlc = 4;
  f.data = {0x00, 0x00, 0xC7, 0x38, 0, 0, 0, 0};
  struct can_frame cf {};
  to_linux(f, &cf);
  EXPECT_EQ(cf.can_id, 0x0117U | CAN_EFF_FLAG);
  EXPECT_EQ(cf.can_dlc, 4);
  EXPECT_EQ(cf.data[2], 0xC7);
  EXPECT_EQ(from_linux(cf), f);
  EXPECT_EQ(sizeof(cf), static_cast<std::size_t>(CAN_MTU));
}

TEST(CanFrameTest, Validity) {
  EXPECT_TRUE(is_valid(std_frame(0x7FF)));
  CanFrame f = std_frame(0);
  f.id = 0x800;  // 12 bits in a standard frame
  EXPECT_FALSE(is_valid(f));
  EXPECT_TRUE(is_valid(ext_frame(0x1FFFFFFF)));
  f = ext_frame(1);
  f.dlc = 9;
  EXPECT_FALSE(is_valid(f));
  f.id = kCanErrFlag | kCanErrBusOff;
  f.dlc = 8;
  EXPECT_TRUE(is_valid(f));
}

TEST(CanFilterTest, KernelSemantics) {
  // A standard-id filter without EFF in the mask also passes extended frames with those low bits
  // (as the kernel); with EFF in the mask it passes only standard frames.
  const std::vector<CanFilter> loose = {{0x123, kCanSffMask}};
  EXPECT_TRUE(filters_match(loose, 0x123));
  EXPECT_TRUE(filters_match(loose, 0x123 | kCanEffFlag));
  EXPECT_FALSE(filters_match(loose, 0x124));
  const std::vector<CanFilter> strict = {{0x123, kCanSffMask | kCanEffFlag}};
  EXPECT_TRUE(filters_match(strict, 0x123));
  EXPECT_FALSE(filters_match(strict, 0x123 | kCanEffFlag));
  // Extended: CAN_EFF_FLAG in id and mask.
  const std::vector<CanFilter> ext = {extended_id_filter(0x0917)};
  EXPECT_TRUE(filters_match(ext, 0x0917 | kCanEffFlag));
  EXPECT_FALSE(filters_match(ext, 0x0917));                              // standard
  EXPECT_FALSE(filters_match(ext, 0x0917 | kCanEffFlag | kCanRtrFlag));  // remote
  EXPECT_FALSE(filters_match(ext, 0x0918 | kCanEffFlag));
  // candump's 00000317:000000FF: every extended id whose low byte is 0x17.
  const std::vector<CanFilter> low_byte = {{0x317 | kCanEffFlag, 0xFF | kCanEffFlag}};
  EXPECT_TRUE(filters_match(low_byte, 0x0917 | kCanEffFlag));
  EXPECT_FALSE(filters_match(low_byte, 0x0918 | kCanEffFlag));
  // Inverted.
  const std::vector<CanFilter> inv = {{0x100 | kCanInvFilter, kCanSffMask}};
  EXPECT_FALSE(filters_match(inv, 0x100));
  EXPECT_TRUE(filters_match(inv, 0x101));
  // Several filters: any; none: nothing; error frames never pass data filters.
  const std::vector<CanFilter> two = {{0x100, kCanSffMask}, {0x200, kCanSffMask}};
  EXPECT_TRUE(filters_match(two, 0x200));
  EXPECT_FALSE(filters_match(std::vector<CanFilter>{}, 0x100));
  EXPECT_TRUE(filters_match(accept_all_filters(), 0x1234 | kCanEffFlag));
  EXPECT_FALSE(filters_match(accept_all_filters(), kCanErrFlag | kCanErrBusOff));
}

TEST(CanErrorStateTest, BusOffRestartAndControllerStates) {
  BusErrorState s;
  CanFrame f;
  f.id = kCanErrFlag | kCanErrCrtl | kCanErrCnt;
  f.dlc = 8;
  f.data = {0, kCanErrCrtlTxWarning, 0, 0, 0, 0, 100, 7};
  EXPECT_FALSE(apply_error_frame(f, &s));
  EXPECT_EQ(s.state, BusState::kErrorWarning);
  EXPECT_EQ(s.tx_error_counter, 100);
  EXPECT_EQ(s.rx_error_counter, 7);
  f.data[1] = kCanErrCrtlRxPassive;
  apply_error_frame(f, &s);
  EXPECT_EQ(s.state, BusState::kErrorPassive);
  f.id = kCanErrFlag | kCanErrBusOff;
  EXPECT_TRUE(apply_error_frame(f, &s));
  EXPECT_EQ(s.state, BusState::kBusOff);
  f.id = kCanErrFlag | kCanErrRestarted;
  EXPECT_FALSE(apply_error_frame(f, &s));
  EXPECT_EQ(s.state, BusState::kErrorActive);
  EXPECT_FALSE(apply_error_frame(std_frame(1), &s));
}

TEST(MemBusTest, MembersSeeOthersButNotThemselves) {
  const std::string uri = unique_mem_uri("three");
  auto a = open_can_bus(uri);
  auto b = open_can_bus(uri);
  auto c = open_can_bus(uri);
  ASSERT_EQ(a->send(std_frame(0x100, 1), milliseconds(10)), CanStatus::kOk);
  ASSERT_EQ(b->send(std_frame(0x200, 2), milliseconds(10)), CanStatus::kOk);

  CanFrame f;
  int64_t stamp = 0;
  ASSERT_EQ(a->receive(&f, milliseconds(100), &stamp), CanStatus::kOk);
  EXPECT_EQ(f.id, 0x200U);
  EXPECT_GT(stamp, 0);
  EXPECT_EQ(a->receive(&f, CanBus::kNoWait), CanStatus::kTimeout);  // not its own 0x100

  ASSERT_EQ(b->receive(&f, milliseconds(100)), CanStatus::kOk);
  EXPECT_EQ(f.id, 0x100U);
  EXPECT_EQ(b->receive(&f, CanBus::kNoWait), CanStatus::kTimeout);

  ASSERT_EQ(c->receive(&f, milliseconds(100)), CanStatus::kOk);
  EXPECT_EQ(f.id, 0x100U);  // in send order
  ASSERT_EQ(c->receive(&f, milliseconds(100)), CanStatus::kOk);
  EXPECT_EQ(f.id, 0x200U);
  EXPECT_EQ(c->receive(&f, CanBus::kNoWait), CanStatus::kTimeout);

  EXPECT_EQ(a->stats().tx_frames, 1U);
  EXPECT_EQ(a->stats().rx_frames, 1U);
  EXPECT_EQ(c->stats().rx_frames, 2U);
}

TEST(MemBusTest, DifferentNamesAreDifferentBuses) {
  auto a = open_can_bus(unique_mem_uri("x1"));
  auto b = open_can_bus(unique_mem_uri("x2"));
  ASSERT_EQ(a->send(std_frame(1), CanBus::kNoWait), CanStatus::kOk);
  CanFrame f;
  EXPECT_EQ(b->receive(&f, milliseconds(20)), CanStatus::kTimeout);
}

// A bus name lives as long as a member of it: a process that opens ever new names (a fuzz rig per
// input) keeps a registry of its live buses, not of every name it used.
TEST(MemBusTest, ClosedNamesLeaveTheRegistry) {
  const std::size_t before = internal::mem_bus_names();
  const std::string kept_uri = unique_mem_uri("registry-kept");
  auto kept = open_can_bus(kept_uri);
  for (int i = 0; i < 1000; ++i) {
    const std::string uri = unique_mem_uri("registry") + "-" + std::to_string(i);  // a new name
    auto a = open_can_bus(uri);
    auto b = open_can_bus(uri);
    ASSERT_EQ(a->send(std_frame(0x100, 1), milliseconds(10)), CanStatus::kOk);
  }
  // kept's name, and the last one closed (no open since): not the other 999.
  EXPECT_LE(internal::mem_bus_names(), before + 2);
  // A name still open keeps its bus: a new member meets the old one.
  auto again = open_can_bus(kept_uri);
  ASSERT_EQ(again->send(std_frame(0x123, 2), milliseconds(10)), CanStatus::kOk);
  CanFrame f;
  ASSERT_EQ(kept->receive(&f, milliseconds(100)), CanStatus::kOk);
  EXPECT_EQ(f.id, 0x123U);
}

TEST(MemBusTest, FiltersSelectFrames) {
  const std::string uri = unique_mem_uri("filters");
  auto tx = open_can_bus(uri);
  auto rx = open_can_bus(uri);
  ASSERT_EQ(rx->set_filters({extended_id_filter(0x0917), {0x100, kCanSffMask | kCanEffFlag}}),
            CanStatus::kOk);
  tx->send(ext_frame(0x0918), CanBus::kNoWait);  // other extended id
  tx->send(std_frame(0x117), CanBus::kNoWait);   // standard, same low bits as 0x917
  tx->send(ext_frame(0x100), CanBus::kNoWait);   // extended 0x100: EFF in the mask excludes it
  tx->send(ext_frame(0x0917, 0x55), CanBus::kNoWait);  // pass
  tx->send(std_frame(0x100, 0x66), CanBus::kNoWait);   // pass
  CanFrame f;
  ASSERT_EQ(rx->receive(&f, milliseconds(100)), CanStatus::kOk);
  EXPECT_EQ(f.id, 0x0917U | kCanEffFlag);
  EXPECT_EQ(f.data[0], 0x55);
  ASSERT_EQ(rx->receive(&f, milliseconds(100)), CanStatus::kOk);
  EXPECT_EQ(f.id, 0x100U);
  EXPECT_EQ(rx->receive(&f, milliseconds(10)), CanStatus::kTimeout);
  EXPECT_EQ(rx->stats().rx_frames, 2U);

  // No filters: nothing passes; the default again: everything.
  ASSERT_EQ(rx->set_filters({}), CanStatus::kOk);
  tx->send(std_frame(0x1), CanBus::kNoWait);
  EXPECT_EQ(rx->receive(&f, milliseconds(10)), CanStatus::kTimeout);
  ASSERT_EQ(rx->set_filters(accept_all_filters()), CanStatus::kOk);
  tx->send(std_frame(0x2), CanBus::kNoWait);
  EXPECT_EQ(rx->receive(&f, milliseconds(100)), CanStatus::kOk);
  EXPECT_EQ(f.id, 0x2U);

  EXPECT_THROW(rx->set_filters(std::vector<CanFilter>(513)), std::invalid_argument);
}

TEST(MemBusTest, ErrorFramesAreCountedAndTrackBusOff) {
  const std::string uri = unique_mem_uri("errors");
  auto tx = open_can_bus(uri);
  auto rx = open_can_bus(uri);
  CanFrame err;
  err.id = kCanErrFlag | kCanErrBusOff;
  err.dlc = 8;
  ASSERT_EQ(tx->send(err, CanBus::kNoWait), CanStatus::kOk);
  tx->send(std_frame(0x10), CanBus::kNoWait);
  CanFrame f;
  // The default error filter is 0: the error frame is consumed, the data frame returned.
  ASSERT_EQ(rx->receive(&f, milliseconds(100)), CanStatus::kOk);
  EXPECT_EQ(f.id, 0x10U);
  EXPECT_EQ(rx->stats().error_frames, 1U);
  EXPECT_EQ(rx->stats().bus_off_events, 1U);
  EXPECT_EQ(rx->bus_state().state, BusState::kBusOff);

  // With the bus-off class in the error filter the caller sees it too.
  rx->set_error_filter(kCanErrBusOff | kCanErrRestarted);
  err.id = kCanErrFlag | kCanErrRestarted;
  tx->send(err, CanBus::kNoWait);
  ASSERT_EQ(rx->receive(&f, milliseconds(100)), CanStatus::kOk);
  EXPECT_TRUE(f.error());
  EXPECT_EQ(rx->bus_state().state, BusState::kErrorActive);
  err.id = kCanErrFlag | kCanErrProt;  // not in the filter: counted only
  tx->send(err, CanBus::kNoWait);
  EXPECT_EQ(rx->receive(&f, milliseconds(10)), CanStatus::kTimeout);
  EXPECT_EQ(rx->stats().error_frames, 3U);
}

TEST(MemBusTest, InvalidFramesAreRefusedAndCounted) {
  auto bus = open_can_bus(unique_mem_uri("invalid"));
  CanFrame f = std_frame(0);
  f.dlc = 9;
  EXPECT_EQ(bus->send(f, CanBus::kNoWait), CanStatus::kError);
  f.dlc = 1;
  f.id = 0xFFF;
  EXPECT_EQ(bus->send(f, CanBus::kNoWait), CanStatus::kError);
  EXPECT_EQ(bus->stats().tx_invalid, 2U);
  EXPECT_EQ(bus->stats().tx_frames, 0U);
}

TEST(MemBusTest, ReceiveHonoursTheTimeout) {
  auto bus = open_can_bus(unique_mem_uri("timeout"));
  CanFrame f;
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(bus->receive(&f, milliseconds(50)), CanStatus::kTimeout);
  const auto waited = std::chrono::steady_clock::now() - t0;
  EXPECT_GE(waited, milliseconds(45));
  EXPECT_LT(waited, milliseconds(1000));
  const auto t1 = std::chrono::steady_clock::now();
  EXPECT_EQ(bus->receive(&f, CanBus::kNoWait), CanStatus::kTimeout);
  EXPECT_LT(std::chrono::steady_clock::now() - t1, milliseconds(20));
  EXPECT_EQ(bus->receive(&f, milliseconds(-5)), CanStatus::kTimeout);  // negative = no wait
}

TEST(MemBusTest, PollFdIsReadableExactlyWhileFramesWait) {
  const std::string uri = unique_mem_uri("pollfd");
  auto tx = open_can_bus(uri);
  auto rx = open_can_bus(uri);
  ASSERT_GE(rx->poll_fd(), 0);
  EXPECT_FALSE(readable(rx->poll_fd()));
  tx->send(std_frame(1), CanBus::kNoWait);
  tx->send(std_frame(2), CanBus::kNoWait);
  EXPECT_TRUE(readable(rx->poll_fd()));
  CanFrame f;
  ASSERT_EQ(rx->receive(&f, CanBus::kNoWait), CanStatus::kOk);
  EXPECT_TRUE(readable(rx->poll_fd()));
  ASSERT_EQ(rx->receive(&f, CanBus::kNoWait), CanStatus::kOk);
  EXPECT_FALSE(readable(rx->poll_fd()));
}

TEST(MemBusTest, FullQueueDropsTheOldestAndCounts) {
  const std::string uri = unique_mem_uri("overflow");
  CanBusOptions options;
  options.mem_queue_frames = 8;
  auto tx = open_can_bus(uri, options);
  auto rx = open_can_bus(uri, options);
  for (uint32_t i = 0; i < 20; ++i) tx->send(std_frame(i), CanBus::kNoWait);
  EXPECT_EQ(rx->stats().rx_drops, 12U);
  CanFrame f;
  ASSERT_EQ(rx->receive(&f, CanBus::kNoWait), CanStatus::kOk);
  EXPECT_EQ(f.id, 12U);  // the newest 8 remain
}

TEST(MemBusTest, ConcurrentSendersAndAReceiverLoseNothing) {
  const std::string uri = unique_mem_uri("threads");
  CanBusOptions options;
  options.mem_queue_frames = 1 << 14;
  auto rx = open_can_bus(uri, options);
  constexpr int kPerSender = 2000;
  std::atomic<bool> ok{true};
  std::vector<std::thread> senders;
  for (int s = 0; s < 3; ++s) {
    senders.emplace_back([&uri, &options, &ok, s] {
      auto tx = open_can_bus(uri, options);
      for (int i = 0; i < kPerSender; ++i) {
        if (tx->send(ext_frame(static_cast<uint32_t>(s << 16 | i)), CanBus::kNoWait) !=
            CanStatus::kOk) {
          ok = false;
        }
      }
    });
  }
  int received = 0;
  std::array<int, 3> next{};  // per sender, frames arrive in order
  CanFrame f;
  while (received < 3 * kPerSender && rx->receive(&f, milliseconds(2000)) == CanStatus::kOk) {
    const int s = static_cast<int>((f.id & kCanEffMask) >> 16);
    const int i = static_cast<int>(f.id & 0xFFFF);
    ASSERT_LT(s, 3);
    EXPECT_EQ(i, next[static_cast<std::size_t>(s)]++);
    ++received;
  }
  for (auto& t : senders) t.join();
  EXPECT_TRUE(ok);
  EXPECT_EQ(received, 3 * kPerSender);
  EXPECT_EQ(rx->stats().rx_drops, 0U);
}

TEST(OpenCanBusTest, UnknownSchemeNamesTheUri) {
  try {
    open_can_bus("tcp://127.0.0.1:5000");
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("tcp://127.0.0.1:5000"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("unknown CAN bus URI scheme"), std::string::npos);
  }
  EXPECT_THROW(open_can_bus(""), std::invalid_argument);
  EXPECT_THROW(open_can_bus("vcan0"), std::invalid_argument);
}

TEST(OpenCanBusTest, BadSyntaxNamesTheUri) {
  for (const char* uri : {"udp://239.0.0.1",
                          "udp://239.0.0.1:",
                          "udp://239.0.0.1:0",
                          "udp://239.0.0.1:65536",
                          "udp://239.0.0.1:12x4",
                          "udp://10.0.0.1:20000",
                          "udp://localhost:20000",
                          "udp://:20000",
                          "udp://239.0.0:20000",
                          "socketcan:",
                          "socketcan:waytoolonginterfacename",
                          "socketcan:can 0",
                          "socketcan://can0",
                          "mem:",
                          "udp://127.0.0.1:20000/",
                          "udp://127.0.0.1:20000/10.0.0.1",
                          "udp://127.0.0.1:20000/10.0.0.1:0",
                          "udp://127.0.0.1/10.0.0.1:20000",
                          "udp://127.0.0.1:x/10.0.0.1:20000",
                          "udp://127.0.0.1:20000/239.0.0.1:20000",
                          "udp://239.0.0.1:20000/127.0.0.1:20000",
                          "udp://127.0.0.1:20000/0.0.0.0:20000",
                          "udp://127.0.0.1:20000/127.0.0.1:20000",
                          "udp://127.0.0.1:20000/host:20000"}) {
    try {
      open_can_bus(uri);
      ADD_FAILURE() << uri << ": no exception";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(uri), std::string::npos) << e.what();
    }
  }
}

// The part of a udp:// URI at fault is named, beside the URI.
TEST(OpenCanBusTest, UdpLinkErrorsNameTheOffendingPart) {
  const std::pair<const char*, const char*> cases[] = {
      {"udp://127.0.0.1:20000/10.0.0.1", "'10.0.0.1': missing ':PORT' (REMOTE_IP:REMOTE_PORT)"},
      {"udp://127.0.0.1:20000/10.0.0.1:0", "port '0' is not 1..65535"},
      {"udp://127.0.0.1:x/10.0.0.1:20000", "port 'x' is not 1..65535"},
      {"udp://127.0.0.1:20000/host:20000", "'host' is not an IPv4 address (REMOTE_IP:REMOTE_PORT)"},
      {"udp://127.0.0.1:20000/239.0.0.1:20000", "remote address '239.0.0.1' is not a unicast"},
      {"udp://239.0.0.1:20000/127.0.0.1:20000", "local address '239.0.0.1' is not a unicast"},
      {"udp://127.0.0.1:20000/0.0.0.0:20000", "remote address '0.0.0.0' is not a unicast"},
      {"udp://127.0.0.1:20000/127.0.0.1:20000", "the remote endpoint is the local one"},
      {"udp://10.0.0.1:20000", "'10.0.0.1' is not a multicast group"},
  };
  for (const auto& [uri, why] : cases) {
    try {
      parse_can_uri(uri);
      ADD_FAILURE() << uri << ": no exception";
    } catch (const std::invalid_argument& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(std::string("'") + uri + "'"), std::string::npos) << what;
      EXPECT_NE(what.find(why), std::string::npos) << what;
    }
  }
}

TEST(OpenCanBusTest, ParsesGoodUris) {
  const CanUri u = parse_can_uri("udp://239.0.0.1:20000");
  EXPECT_EQ(u.scheme, CanUri::Scheme::kUdp);
  EXPECT_FALSE(u.unicast);
  EXPECT_EQ(u.group_ipv4, 0xEF000001U);
  EXPECT_EQ(u.port, 20000);
  const CanUri l = parse_can_uri("udp://0.0.0.0:20000/10.47.0.10:20001");
  EXPECT_EQ(l.scheme, CanUri::Scheme::kUdp);
  EXPECT_TRUE(l.unicast);
  EXPECT_EQ(l.local_ipv4, 0U);
  EXPECT_EQ(l.port, 20000);
  EXPECT_EQ(l.remote_ipv4, 0x0A2F000AU);
  EXPECT_EQ(l.remote_port, 20001);
  const CanUri s = parse_can_uri("socketcan:vcan0");
  EXPECT_EQ(s.scheme, CanUri::Scheme::kSocketCan);
  EXPECT_EQ(s.name, "vcan0");
  EXPECT_EQ(parse_can_uri("mem:car0").name, "car0");
}

TEST(OpenCanBusTest, SocketCanFailsCleanlyNamingTheInterface) {
  // On this CI kernel (no CONFIG_CAN) socket(PF_CAN) fails with EAFNOSUPPORT; on a machine with
  // CAN the interface below does not exist. Either way: std::runtime_error naming it.
  try {
    open_can_bus("socketcan:mpognosuch0");
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("mpognosuch0"), std::string::npos) << what;
    const bool no_can = what.find("kernel has no CAN support") != std::string::npos;
    const bool missing = what.find("not found") != std::string::npos;
    EXPECT_TRUE(no_can || missing) << what;
  }
}

}  // namespace
}  // namespace mpog::hw
