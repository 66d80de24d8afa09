// Steady-state publish() and take() allocate nothing on the calling thread (docs/STYLE.md habit 5):
// the writer serialises into its preallocated pool, the reader deserialises into the
// Subscriber's one member sample. Fast DDS's own threads (receive, events) are not counted: only
// the thread that runs the service's loop is.
//
// Both participants are in this process, so Fast DDS's intra-process delivery would run the
// reader's side (its keyed history allocates per sample in 2.9) on the publishing thread; that is
// switched off here, so the test sees what a service sees with its peers in other processes.
// Message objects are created before the counted loop: with fastddsgen -typeobject a generated
// type's default constructor registers its type object, which allocates (copies do not).
//
// Every global operator new and (on glibc) malloc/calloc/realloc is replaced (tests/support/
// alloc_counter.h); counting is per thread, while a CountAllocations is in scope. Under
// AddressSanitizer the replacements are left out and the test skips (ASan owns the allocator).
#include <gtest/gtest.h>

#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>

#include "VehicleStateTopic.h"
#include "common/dds/participant.h"
#include "common/dds/publisher.h"
#include "common/dds/subscriber.h"
#include "common/dds/topics.h"
#include "tests/support/alloc_counter.h"
#include "tests/unit/dds_test_util.h"

namespace mpog::dds {
namespace {

using mpog::msg::VehicleState;
using mpog::test::CountAllocations;
using test::kMatchTimeout;
using test::MakeState;
using test::TestConfig;

TEST(DdsAlloc, SteadyStatePublishAndTakeDoNotAllocate) {
  if (!MPOG_COUNT_ALLOCATIONS) GTEST_SKIP() << "allocation counting is off under AddressSanitizer";
  const char* kNoIntraprocess =
      "<dds><library_settings><intraprocess_delivery>OFF</intraprocess_delivery>"
      "</library_settings></dds>";
  ASSERT_EQ(
      eprosima::fastdds::dds::DomainParticipantFactory::get_instance()->load_XML_profiles_string(
          kNoIntraprocess, std::strlen(kNoIntraprocess)),
      eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK);
  Participant a(TestConfig("dds_alloc_a"));
  Participant b(TestConfig("dds_alloc_b"));
  Publisher<VehicleState> pub(a, kVehicleStateTopic, kStateProfile);
  Subscriber<VehicleState> sub(b, kVehicleStateTopic, kStateProfile);
  ASSERT_TRUE(pub.wait_for_matched(1, kMatchTimeout));
  ASSERT_TRUE(sub.wait_for_matched(1, kMatchTimeout));

  // The loop of a service: publish every car, wait a little, take what arrived.
  VehicleState states[2] = {MakeState(0, 0), MakeState(1, 0)};
  int64_t taken = 0;
  uint32_t last_seq = 0;
  auto on_sample = [&](const VehicleState& s) {
    ++taken;
    last_seq = s.seq();
  };
  auto step = [&](uint32_t seq) {
    for (VehicleState& s : states) {
      s.seq(seq);
      if (!pub.publish(s)) return false;
    }
    sub.wait(std::chrono::milliseconds(20));
    sub.take(on_sample);
    return true;
  };
  constexpr uint32_t kWarmSteps = 50;
  constexpr uint32_t kCountedSteps = 200;
  for (uint32_t seq = 0; seq < kWarmSteps; ++seq) ASSERT_TRUE(step(seq));
  ASSERT_GT(taken, 0);
  const int64_t taken_warm = taken;
  long allocations = 0;
  bool ok = true;
  VehicleState latest;
  {
    CountAllocations counter;
    for (uint32_t seq = kWarmSteps; seq < kWarmSteps + kCountedSteps && ok; ++seq) ok = step(seq);
    sub.take_latest(&latest);
    latest = states[0];  // copies do not allocate either
    allocations = counter.count();
  }
  ASSERT_TRUE(ok);
  EXPECT_GT(taken, taken_warm);
  EXPECT_GE(last_seq, kWarmSteps);
  EXPECT_EQ(allocations, 0) << "over " << kCountedSteps << " steps of 2 publish + wait + take";
}

}  // namespace
}  // namespace mpog::dds
