// The SocketCAN backend on a real vcan interface. This CI kernel has no CAN: here every test but
// the first is skipped, and the qemu guest harness runs this binary where vcan exists. The
// interface is $MPOG_VCAN_IFACE, default vcan0 (create it with: ip link add dev vcan0 type vcan; ip
// link set vcan0 up).
#include <gtest/gtest.h>
#include <poll.h>

#include <chrono>
#include <cstdlib>
#include <memory>
#include <stdexcept>
#include <string>

#include "hw/can_bus.h"
#include "hw/vesc.h"

namespace mpog::hw {
namespace {

using std::chrono::milliseconds;

std::string vcan_uri() {
  const char* iface = std::getenv("MPOG_VCAN_IFACE");
  return std::string("socketcan:") + (iface != nullptr && *iface != '\0' ? iface : "vcan0");
}

bool vcan_required() {
  const char* required = std::getenv("MPOG_VCAN_REQUIRED");
  return required != nullptr && std::string(required) == "1";
}

// Opens the vcan interface, or skips the test when this machine has none (fails when required).
#define OPEN_VCAN_OR_SKIP(var)                                    \
  std::unique_ptr<CanBus> var;                                    \
  try {                                                           \
    var = open_can_bus(vcan_uri());                               \
  } catch (const std::runtime_error& e) {                         \
    if (vcan_required()) FAIL() << "vcan required: " << e.what(); \
    GTEST_SKIP() << "no vcan here (" << e.what() << ")";          \
  }

TEST(SocketCanTest, OpenFailsCleanlyOrSucceeds) {
  try {
    auto bus = open_can_bus(vcan_uri());
    EXPECT_GE(bus->poll_fd(), 0);
    EXPECT_EQ(bus->name(), vcan_uri().substr(std::string("socketcan:").size()));
  } catch (const std::runtime_error& e) {
    // No kernel CAN (EAFNOSUPPORT) or no such interface: the message names the interface.
    const std::string what = e.what();
    EXPECT_FALSE(vcan_required()) << what;
    EXPECT_NE(what.find(vcan_uri().substr(10)), std::string::npos) << what;
  }
}

TEST(SocketCanTest, TwoSocketsExchangeFramesWithoutSelfEcho) {
  OPEN_VCAN_OR_SKIP(a);
  OPEN_VCAN_OR_SKIP(b);
  CanFrame f;
  while (b->receive(&f, CanBus::kNoWait) == CanStatus::kOk) {
  }
  ASSERT_TRUE(vesc::encode_set_current(23, 51.0, &f));
  ASSERT_EQ(a->send(f, milliseconds(100)), CanStatus::kOk);
  CanFrame got;
  int64_t stamp = 0;
  ASSERT_EQ(b->receive(&got, milliseconds(1000), &stamp), CanStatus::kOk);
  EXPECT_EQ(got, f);
  EXPECT_GT(stamp, 0);                                                 // SO_TIMESTAMPNS
  EXPECT_EQ(a->receive(&got, milliseconds(50)), CanStatus::kTimeout);  // no echo of its own
}

TEST(SocketCanTest, KernelFiltersAndPollFd) {
  OPEN_VCAN_OR_SKIP(tx);
  OPEN_VCAN_OR_SKIP(rx);
  ASSERT_EQ(rx->set_filters({extended_id_filter(0x0917)}), CanStatus::kOk);
  const uint8_t data[2] = {1, 2};
  tx->send(make_extended_frame(0x0918, data, 2), milliseconds(100));
  tx->send(make_standard_frame(0x117, data, 2), milliseconds(100));
  tx->send(make_extended_frame(0x0917, data, 2), milliseconds(100));
  pollfd p{rx->poll_fd(), POLLIN, 0};
  ASSERT_EQ(::poll(&p, 1, 1000), 1);
  CanFrame f;
  ASSERT_EQ(rx->receive(&f, milliseconds(1000)), CanStatus::kOk);
  EXPECT_EQ(f.id, 0x0917U | kCanEffFlag);
  EXPECT_EQ(rx->receive(&f, milliseconds(50)), CanStatus::kTimeout);
}

TEST(SocketCanTest, ErrorFramesAreCountedAndBusOffTracked) {
  // vcan has no controller, but a raw socket may put an error frame on it: the other sockets'
  // CAN_RAW_ERR_FILTER receives it as a driver's would be.
  OPEN_VCAN_OR_SKIP(tx);
  OPEN_VCAN_OR_SKIP(rx);
  CanFrame err;
  err.id = kCanErrFlag | kCanErrBusOff;
  err.dlc = 8;
  ASSERT_EQ(tx->send(err, milliseconds(100)), CanStatus::kOk);
  const uint8_t data[1] = {9};
  ASSERT_EQ(tx->send(make_standard_frame(0x42, data, 1), milliseconds(100)), CanStatus::kOk);
  CanFrame f;
  ASSERT_EQ(rx->receive(&f, milliseconds(1000)), CanStatus::kOk);  // the error frame is consumed
  EXPECT_EQ(f.id, 0x42U);
  EXPECT_EQ(rx->stats().error_frames, 1U);
  EXPECT_EQ(rx->stats().bus_off_events, 1U);
  EXPECT_EQ(rx->bus_state().state, BusState::kBusOff);
  rx->set_error_filter(kCanErrRestarted);
  err.id = kCanErrFlag | kCanErrRestarted;
  ASSERT_EQ(tx->send(err, milliseconds(100)), CanStatus::kOk);
  ASSERT_EQ(rx->receive(&f, milliseconds(1000)), CanStatus::kOk);  // now delivered
  EXPECT_TRUE(f.error());
  EXPECT_EQ(rx->bus_state().state, BusState::kErrorActive);
}

TEST(SocketCanTest, BurstOfAThousandFramesWithSizedBuffer) {
  OPEN_VCAN_OR_SKIP(tx);
  OPEN_VCAN_OR_SKIP(rx);
  constexpr int kBurst = 1000;
  int sent = 0;
  for (int i = 0; i < kBurst; ++i) {
    const uint8_t b = static_cast<uint8_t>(i);
    if (tx->send(make_extended_frame(static_cast<uint32_t>(i), &b, 1), milliseconds(100)) ==
        CanStatus::kOk) {
      ++sent;
    }
  }
  int received = 0;
  CanFrame f;
  while (received < sent && rx->receive(&f, milliseconds(1000)) == CanStatus::kOk) ++received;
  EXPECT_EQ(sent, kBurst);
  EXPECT_EQ(received, sent);
  EXPECT_EQ(rx->stats().rx_drops, 0U);
}

}  // namespace
}  // namespace mpog::hw
