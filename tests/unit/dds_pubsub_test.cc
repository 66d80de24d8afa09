// Publish/subscribe within one process over loopback UDP: two participants (as two services
// would be), VehicleState samples arrive intact, per car, in order.
#include <fastdds/rtps/common/InstanceHandle.h>
#include <fastdds/rtps/common/SerializedPayload.h>
#include <gtest/gtest.h>

#include <array>
#include <chrono>
#include <cstdint>
#include <fastdds/dds/topic/TopicDataType.hpp>
#include <memory>
#include <thread>
#include <utility>
#include <vector>

#include "VehicleStateTopic.h"
#include "common/dds/participant.h"
#include "common/dds/publisher.h"
#include "common/dds/raw_topic.h"
#include "common/dds/subscriber.h"
#include "common/dds/topics.h"
#include "tests/unit/dds_test_util.h"

namespace mpog::dds {
namespace {

using mpog::msg::VehicleState;
using std::chrono::milliseconds;
using test::kMatchTimeout;
using test::MakeState;
using test::TestConfig;

// Waits until `sub` has taken `count` samples (or the timeout), appending them to *out.
bool TakeUntil(Subscriber<VehicleState>* sub, size_t count, std::vector<VehicleState>* out) {
  const auto deadline = std::chrono::steady_clock::now() + kMatchTimeout;
  while (out->size() < count) {
    if (std::chrono::steady_clock::now() >= deadline) return false;
    sub->wait(milliseconds(50));
    sub->take([&](const VehicleState& s) { out->push_back(s); });
  }
  return true;
}

// A raw reader must key every payload (Fast DDS 2.9.1 aborts on a keyed reader's sample without a
// key: `mpog-monitor record` did, on VehicleState samples its check refused): with RawKey::kLenient
// a payload that does not decode gets the key of 16 0xFF bytes; a strict (publisher's) raw type
// gives it none, so that Fast DDS refuses to send it. A payload that decodes keys as the typed one.
TEST(DdsRawTopic, AReaderKeysEveryPayloadAWriterOnlyOneThatDecodes) {
  using eprosima::fastdds::dds::TopicDataType;
  using eprosima::fastrtps::rtps::InstanceHandle_t;
  using eprosima::fastrtps::rtps::SerializedPayload_t;
  std::unique_ptr<TopicDataType> typed(TopicType<VehicleState>::create());
  std::unique_ptr<TopicDataType> strict(make_raw_type(TopicType<VehicleState>::create()));
  std::unique_ptr<TopicDataType> lenient(
      make_raw_type(TopicType<VehicleState>::create(), RawKey::kLenient));
  VehicleState state = MakeState(3, 7);
  SerializedPayload_t payload(typed->m_typeSize);
  ASSERT_TRUE(typed->serialize(&state, &payload));
  RawSample good;
  good.cdr.assign(payload.data, payload.data + payload.length);
  RawSample longer = good;
  longer.cdr.insert(longer.cdr.end(), {1, 2, 3, 4, 5, 6, 7, 8});
  RawSample cut = good;
  cut.cdr.resize(good.cdr.size() / 2);

  InstanceHandle_t from_typed, from_strict, from_lenient;
  ASSERT_TRUE(typed->getKey(&state, &from_typed, false));
  ASSERT_TRUE(strict->getKey(&good, &from_strict, false));
  ASSERT_TRUE(lenient->getKey(&good, &from_lenient, false));
  EXPECT_EQ(from_strict, from_typed);
  EXPECT_EQ(from_lenient, from_typed);
  for (RawSample* bad : {&longer, &cut}) {
    InstanceHandle_t none, malformed;
    EXPECT_FALSE(strict->getKey(bad, &none, false));
    ASSERT_TRUE(lenient->getKey(bad, &malformed, false));
    for (int i = 0; i < 16; ++i) EXPECT_EQ(malformed.value[i], 0xFF) << i;
    EXPECT_NE(malformed, from_typed);
  }
}

TEST(DdsPubSub, SampleArrivesEqualToTheOneSent) {
  Participant a(TestConfig("dds_pubsub_a"));
  Participant b(TestConfig("dds_pubsub_b"));
  EXPECT_EQ(a.participant_profile(), "loopback");
  Publisher<VehicleState> pub(a, kVehicleStateTopic, kStateProfile);
  Subscriber<VehicleState> sub(b, kVehicleStateTopic, kStateProfile);
  ASSERT_TRUE(pub.wait_for_matched(1, kMatchTimeout));
  ASSERT_TRUE(sub.wait_for_matched(1, kMatchTimeout));
  EXPECT_EQ(pub.matched_count(), 1);
  EXPECT_EQ(sub.matched_count(), 1);

  const VehicleState sent = MakeState(3, 41);
  ASSERT_TRUE(pub.publish(sent));
  ASSERT_TRUE(sub.wait(kMatchTimeout));
  VehicleState received;
  ASSERT_TRUE(sub.take_latest(&received));
  EXPECT_TRUE(received == sent);
  EXPECT_EQ(received.car_id(), 3);
  EXPECT_EQ(received.seq(), 41u);
  EXPECT_EQ(received.px_m(), sent.px_m());
  EXPECT_EQ(received.xi_rad(), sent.xi_rad());
  // Nothing left: take_latest leaves the output alone and reports false.
  const VehicleState before = received;
  EXPECT_FALSE(sub.take_latest(&received));
  EXPECT_TRUE(received == before);
}

TEST(DdsPubSub, TwoCarsOnOneKeyedTopicBothArriveInOrderPerCar) {
  Participant plant(TestConfig("dds_pubsub_plant"));
  Participant planner(TestConfig("dds_pubsub_planner"));
  Publisher<VehicleState> pub(plant, kVehicleStateTopic, kStateProfile);
  Subscriber<VehicleState> sub(planner, kVehicleStateTopic, kStateProfile);
  ASSERT_TRUE(pub.wait_for_matched(1, kMatchTimeout));
  ASSERT_TRUE(sub.wait_for_matched(1, kMatchTimeout));

  // Interleaved, as the plant publishes every car each step. The reader keeps 4 per car, so three
  // samples per car written back to back all stay in its history.
  constexpr uint32_t kPerCar = 3;
  for (uint32_t seq = 0; seq < kPerCar; ++seq) {
    ASSERT_TRUE(pub.publish(MakeState(0, seq)));
    ASSERT_TRUE(pub.publish(MakeState(1, seq)));
  }
  std::vector<VehicleState> got;
  ASSERT_TRUE(TakeUntil(&sub, 2 * kPerCar, &got)) << "received " << got.size();
  EXPECT_EQ(got.size(), 2 * kPerCar);

  // Keep the latest per car, as the planner does.
  std::array<VehicleState, 2> latest;
  std::array<int, 2> count{0, 0};
  std::array<int64_t, 2> last_seq{-1, -1};
  for (const VehicleState& s : got) {
    ASSERT_LT(s.car_id(), 2);
    EXPECT_TRUE(s == MakeState(s.car_id(), s.seq()))
        << "car " << int(s.car_id()) << " seq " << s.seq();
    EXPECT_GT(static_cast<int64_t>(s.seq()), last_seq[s.car_id()]) << "out of order";
    last_seq[s.car_id()] = s.seq();
    latest[s.car_id()] = s;
    ++count[s.car_id()];
  }
  EXPECT_EQ(count[0], static_cast<int>(kPerCar));
  EXPECT_EQ(count[1], static_cast<int>(kPerCar));
  EXPECT_TRUE(latest[0] == MakeState(0, kPerCar - 1));
  EXPECT_TRUE(latest[1] == MakeState(1, kPerCar - 1));
}

TEST(DdsPubSub, KeepLastDropsTheOldestPerCarNotTheOtherCar) {
  Participant a(TestConfig("dds_pubsub_a"));
  Participant b(TestConfig("dds_pubsub_b"));
  Publisher<VehicleState> pub(a, kVehicleStateTopic, kStateProfile);
  Subscriber<VehicleState> sub(b, kVehicleStateTopic, kStateProfile);
  ASSERT_TRUE(pub.wait_for_matched(1, kMatchTimeout));
  ASSERT_TRUE(sub.wait_for_matched(1, kMatchTimeout));
  ASSERT_EQ(sub.qos().history_depth, 4);

  // Car 0 once, then car 1 ten times: car 1 keeps its newest 4, car 0 keeps its only sample.
  ASSERT_TRUE(pub.publish(MakeState(0, 7)));
  for (uint32_t seq = 0; seq < 10; ++seq) ASSERT_TRUE(pub.publish(MakeState(1, seq)));
  std::vector<VehicleState> got;
  // The last sample of car 1 marks the end of the burst.
  const auto deadline = std::chrono::steady_clock::now() + kMatchTimeout;
  bool saw_last = false;
  while (!saw_last && std::chrono::steady_clock::now() < deadline) {
    sub.wait(milliseconds(50));
    sub.take([&](const VehicleState& s) {
      got.push_back(s);
      saw_last = saw_last || (s.car_id() == 1 && s.seq() == 9);
    });
  }
  ASSERT_TRUE(saw_last);
  sub.take([&](const VehicleState& s) { got.push_back(s); });
  bool car0 = false;
  int car1 = 0;
  for (const VehicleState& s : got) {
    if (s.car_id() == 0) car0 = s == MakeState(0, 7);
    if (s.car_id() == 1) ++car1;
  }
  EXPECT_TRUE(car0) << "car 0's sample was pushed out by car 1's";
  EXPECT_GE(car1, 1);
  EXPECT_LE(car1, 10);
}

TEST(DdsPubSub, EndpointsOfOneParticipantShareATopicAndSeeEachOther) {
  Participant a(TestConfig("dds_pubsub_a"));
  Participant b(TestConfig("dds_pubsub_b"));
  Publisher<VehicleState> pub(a, kVehicleStateTopic, kStateProfile);
  // A second writer on the same participant reuses its topic.
  Publisher<VehicleState> pub2(a, kVehicleStateTopic, kStateProfile);
  Subscriber<VehicleState> remote(b, kVehicleStateTopic, kStateProfile);
  Subscriber<VehicleState> local(a, kVehicleStateTopic, kStateProfile);
  ASSERT_TRUE(remote.wait_for_matched(2, kMatchTimeout));
  ASSERT_TRUE(local.wait_for_matched(2, kMatchTimeout));
  ASSERT_TRUE(pub.wait_for_matched(2, kMatchTimeout));

  ASSERT_TRUE(pub.publish(MakeState(0, 1)));
  ASSERT_TRUE(pub2.publish(MakeState(1, 1)));
  std::vector<VehicleState> at_remote, at_local;
  ASSERT_TRUE(TakeUntil(&remote, 2, &at_remote));
  ASSERT_TRUE(TakeUntil(&local, 2, &at_local));
  EXPECT_EQ(at_remote.size(), 2u);
  EXPECT_EQ(at_local.size(), 2u);
}

TEST(DdsPubSub, MovedEndpointsKeepWorking) {
  Participant a(TestConfig("dds_pubsub_a"));
  Participant b(TestConfig("dds_pubsub_b"));
  Publisher<VehicleState> original_pub(a, kVehicleStateTopic, kStateProfile);
  Subscriber<VehicleState> original_sub(b, kVehicleStateTopic, kStateProfile);
  Publisher<VehicleState> pub(std::move(original_pub));
  std::vector<Subscriber<VehicleState>> subs;
  subs.push_back(std::move(original_sub));
  ASSERT_TRUE(pub.wait_for_matched(1, kMatchTimeout));
  ASSERT_TRUE(subs[0].wait_for_matched(1, kMatchTimeout));
  ASSERT_TRUE(pub.publish(MakeState(4, 9)));
  ASSERT_TRUE(subs[0].wait(kMatchTimeout));
  VehicleState got;
  ASSERT_TRUE(subs[0].take_latest(&got));
  EXPECT_TRUE(got == MakeState(4, 9));
}

TEST(DdsPubSub, WaitTimesOutWithoutData) {
  Participant a(TestConfig("dds_pubsub_a"));
  Subscriber<VehicleState> sub(a, kVehicleStateTopic, kStateProfile);
  const auto start = std::chrono::steady_clock::now();
  EXPECT_FALSE(sub.wait(milliseconds(100)));
  const auto waited = std::chrono::steady_clock::now() - start;
  EXPECT_GE(waited, milliseconds(100));
  EXPECT_LT(waited, milliseconds(2000));
  EXPECT_EQ(sub.take([](const VehicleState&) {}), 0);
  EXPECT_EQ(sub.matched_count(), 0);
}

TEST(DdsPubSub, WaitWakesWhenASampleArrives) {
  Participant a(TestConfig("dds_pubsub_a"));
  Participant b(TestConfig("dds_pubsub_b"));
  Publisher<VehicleState> pub(a, kVehicleStateTopic, kStateProfile);
  Subscriber<VehicleState> sub(b, kVehicleStateTopic, kStateProfile);
  ASSERT_TRUE(pub.wait_for_matched(1, kMatchTimeout));
  ASSERT_TRUE(sub.wait_for_matched(1, kMatchTimeout));
  ASSERT_TRUE(pub.publish(MakeState(2, 5)));
  const auto start = std::chrono::steady_clock::now();
  ASSERT_TRUE(sub.wait(kMatchTimeout));
  EXPECT_LT(std::chrono::steady_clock::now() - start, milliseconds(1000));
  VehicleState got;
  ASSERT_TRUE(sub.take_latest(&got));
  EXPECT_TRUE(got == MakeState(2, 5));
}

TEST(DdsPubSub, DeadlineMissesAreCountedOnceTheWriterGoesQuiet) {
  Participant a(TestConfig("dds_pubsub_a"));
  Participant b(TestConfig("dds_pubsub_b"));
  Publisher<VehicleState> pub(a, kVehicleStateTopic, kStateProfile);
  Subscriber<VehicleState> sub(b, kVehicleStateTopic, kStateProfile);
  ASSERT_TRUE(pub.wait_for_matched(1, kMatchTimeout));
  ASSERT_TRUE(sub.wait_for_matched(1, kMatchTimeout));
  ASSERT_EQ(sub.qos().deadline_ns, 50'000'000);
  ASSERT_TRUE(pub.publish(MakeState(0, 0)));
  ASSERT_TRUE(sub.wait(kMatchTimeout));
  // Silence for 6 deadline periods.
  std::this_thread::sleep_for(milliseconds(300));
  EXPECT_GE(sub.deadline_missed_count(), 2);
}

}  // namespace
}  // namespace mpog::dds
