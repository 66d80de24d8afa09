// ParticipantConfig::discovery (common/dds/discovery.h): a participant learns another's writer and
// reader on a topic with their type, QoS and participant name, forgets them when they go, and its
// listener (StatusMask::none()) leaves on_data_available to its own readers.
#include <gtest/gtest.h>

#include <chrono>
#include <stdexcept>
#include <thread>

#include "VehicleStateTopic.h"
#include "common/dds/participant.h"
#include "common/dds/publisher.h"
#include "common/dds/subscriber.h"
#include "common/dds/topics.h"
#include "dds_test_util.h"

namespace mpog::dds {
namespace {

using test::kMatchTimeout;
using test::TestConfig;

template <class Pred>
bool poll(Pred done) {
  const auto deadline = std::chrono::steady_clock::now() + kMatchTimeout;
  while (!done()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return true;
}

int count(const DiscoverySnapshot& s, bool writer, const std::string& topic) {
  int n = 0;
  for (const DiscoveredEndpoint& e : s.endpoints) n += e.writer == writer && e.topic == topic;
  return n;
}

TEST(Discovery, SeesRemoteWritersAndReadersWithTypeAndQos) {
  ParticipantConfig watcher_config = TestConfig("watcher");
  watcher_config.discovery = true;
  Participant watcher(watcher_config);
  Participant stack(TestConfig("the-stack"));
  {
    Publisher<msg::VehicleState> pub(stack, kVehicleStateTopic, kStateProfile);
    Subscriber<msg::VehicleState> sub(stack, kVehicleStateTopic, kLatchedProfile);
    ASSERT_TRUE(poll([&] {
      const DiscoverySnapshot s = watcher.discovered();
      return count(s, true, kVehicleStateTopic) == 1 && count(s, false, kVehicleStateTopic) == 1;
    }));
    const DiscoverySnapshot s = watcher.discovered();
    ASSERT_EQ(s.participants.size(), 1u);
    EXPECT_EQ(s.participants[0], "the-stack");
    ASSERT_EQ(s.endpoints.size(), 2u);
    const DiscoveredEndpoint& w = s.endpoints[0];  // writers first
    EXPECT_TRUE(w.writer);
    EXPECT_EQ(w.type, "mpog::msg::VehicleState");
    EXPECT_EQ(w.participant, "the-stack");
    EXPECT_FALSE(w.reliable);  // "state": best-effort, volatile, 50 ms deadline
    EXPECT_FALSE(w.transient_local);
    EXPECT_EQ(w.deadline_ns, 50000000);
    const DiscoveredEndpoint& r = s.endpoints[1];
    EXPECT_FALSE(r.writer);
    EXPECT_TRUE(r.reliable);  // "latched": reliable, transient local, no deadline
    EXPECT_TRUE(r.transient_local);
    EXPECT_EQ(r.deadline_ns, -1);
    EXPECT_NE(w.guid, r.guid);
  }
  // Gone with their deletion.
  EXPECT_TRUE(poll([&] { return watcher.discovered().endpoints.empty(); }));
}

TEST(Discovery, ReadersOfTheDiscoveringParticipantStillGetTheirData) {
  ParticipantConfig watcher_config = TestConfig("watcher");
  watcher_config.discovery = true;
  Participant watcher(watcher_config);
  Participant stack(TestConfig("the-stack"));
  Publisher<msg::VehicleState> pub(stack, kVehicleStateTopic, kStateProfile);
  Subscriber<msg::VehicleState> sub(watcher, kVehicleStateTopic, kMonitorProfile);
  ASSERT_TRUE(sub.wait_for_matched(1, kMatchTimeout));
  ASSERT_TRUE(pub.wait_for_matched(1, kMatchTimeout));
  EXPECT_FALSE(sub.qos().reliable);  // the monitor profile: best-effort, volatile
  EXPECT_FALSE(sub.qos().transient_local);
  // wait() blocks before the sample exists, so only the reader's own on_data_available can end it
  // early: with data_on_readers in the participant listener's mask, that callback would go to the
  // listener instead and wait() would run into its timeout.
  for (uint32_t seq = 0; seq < 3; ++seq) {
    sub.take([](const msg::VehicleState&) {});
    bool woke = false;
    double waited_s = 0.0;
    std::thread waiter([&] {
      const auto t0 = std::chrono::steady_clock::now();
      woke = sub.wait(std::chrono::seconds(3));
      waited_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    });
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    pub.publish(test::MakeState(0, seq));
    waiter.join();
    EXPECT_TRUE(woke) << "sample " << seq;
    EXPECT_LT(waited_s, 1.5) << "sample " << seq << ": wait() was not woken by the sample";
    EXPECT_EQ(sub.take([](const msg::VehicleState&) {}), 1);
  }
}

TEST(Discovery, OffByDefault) {
  Participant p(TestConfig("plain"));
  EXPECT_THROW(p.discovered(), std::logic_error);
}

}  // namespace
}  // namespace mpog::dds
