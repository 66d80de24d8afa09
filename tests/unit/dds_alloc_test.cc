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
// Every global operator new and (on glibc) malloc/calloc/realloc is replaced; counting is per
// thread, while t_counting is set. Under AddressSanitizer the replacements are left out and the
// test skips (ASan owns the allocator).
#include <gtest/gtest.h>

#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <new>

#include "VehicleStateTopic.h"
#include "common/dds/participant.h"
#include "common/dds/publisher.h"
#include "common/dds/subscriber.h"
#include "common/dds/topics.h"
#include "tests/unit/dds_test_util.h"

#if defined(__SANITIZE_ADDRESS__)
#define MPOG_COUNT_ALLOCATIONS 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define MPOG_COUNT_ALLOCATIONS 0
#else
#define MPOG_COUNT_ALLOCATIONS 1
#endif
#else
#define MPOG_COUNT_ALLOCATIONS 1
#endif

namespace {
thread_local bool t_counting = false;
thread_local long t_allocations = 0;
inline void Count() {
  if (t_counting) ++t_allocations;
}
}  // namespace

#if MPOG_COUNT_ALLOCATIONS

#if defined(__GLIBC__)
extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t count, std::size_t size);
void* __libc_realloc(void* p, std::size_t size);
void* malloc(std::size_t size) {
  Count();
  return __libc_malloc(size);
}
void* calloc(std::size_t count, std::size_t size) {
  Count();
  return __libc_calloc(count, size);
}
void* realloc(void* p, std::size_t size) {
  Count();
  return __libc_realloc(p, size);
}
}  // extern "C"
#endif

namespace {
void* NewBlock(std::size_t size) {
  Count();
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void* NewAlignedBlock(std::size_t size, std::align_val_t align) {
  Count();
  const std::size_t a = std::max(static_cast<std::size_t>(align), sizeof(void*));
  void* p = nullptr;
  if (posix_memalign(&p, a, size == 0 ? 1 : size) != 0) throw std::bad_alloc();
  return p;
}
}  // namespace

// GCC's -Wmismatched-new-delete cannot see that these replacements pair malloc with free.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif
void* operator new(std::size_t size) {
  return NewBlock(size);
}
void* operator new[](std::size_t size) {
  return NewBlock(size);
}
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  try {
    return NewBlock(size);
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept {
  try {
    return NewBlock(size);
  } catch (...) {
    return nullptr;
  }
}
void* operator new(std::size_t size, std::align_val_t align) {
  return NewAlignedBlock(size, align);
}
void* operator new[](std::size_t size, std::align_val_t align) {
  return NewAlignedBlock(size, align);
}
void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete[](void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::size_t) noexcept {
  std::free(p);
}
void operator delete(void* p, std::align_val_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::align_val_t) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t, std::align_val_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept {
  std::free(p);
}
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif

#endif  // MPOG_COUNT_ALLOCATIONS

namespace mpog::dds {
namespace {

using mpog::msg::VehicleState;
using test::kMatchTimeout;
using test::MakeState;
using test::TestConfig;

// Counts allocations on this thread while in scope.
class CountAllocations {
 public:
  CountAllocations() {
    t_allocations = 0;
    t_counting = true;
  }
  ~CountAllocations() { t_counting = false; }
  long count() const { return t_allocations; }
};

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
