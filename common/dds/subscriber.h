// A typed DDS subscriber: one DataReader on a topic, with its QoS from a profile of the profiles
// XML. Reading never blocks except in wait(); samples are taken into one preallocated member, so a
// steady-state take allocates nothing for bounded types.
//
//   mpog::dds::Subscriber<mpog::msg::VehicleState> states(participant, kVehicleStateTopic,
//                                                          kStateProfile);
//   std::array<mpog::msg::VehicleState, kCars> latest;   // keyed topic: keep the latest per car
//   states.wait(std::chrono::milliseconds(20));          // optional: block until data arrives
//   states.take([&](const mpog::msg::VehicleState& s) {
//     if (s.car_id() < kCars) latest[s.car_id()] = s;
//   });
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <string>

#include "common/dds/participant.h"
#include "common/dds/topic_core.h"
#include "common/dds/topic_type.h"

namespace mpog::dds {

// T: a generated topic type; Type: its binding (TopicType<T> from "<Type>Topic.h").
// Use from one thread at a time. Movable (construction only), not copyable.
template <class T, class Type = TopicType<T>>
class Subscriber {
 public:
  // Throws std::invalid_argument naming the topic or profile (see internal::ReaderCore).
  Subscriber(Participant& participant, const std::string& topic, const std::string& profile)
      : core_(&participant, topic, Type::create(), profile) {}

  // Takes every sample available now, oldest first (per instance: in the order written), and calls
  // on_sample(const T&) for each; returns how many. The reference is valid during the call only.
  template <class F>
  int take(F&& on_sample) {
    int n = 0;
    while (core_.take_next(&sample_)) {
      on_sample(static_cast<const T&>(sample_));
      ++n;
    }
    return n;
  }

  // Takes every sample available now and copies the newest into *latest: false, with *latest
  // untouched, when there was none. Meant for topics with one instance; on a keyed topic with
  // several (VehicleState: one per car) use take() and keep the latest per key.
  bool take_latest(T* latest) {
    bool any = false;
    // Copied per sample: a malformed one taken after the last good one overwrites sample_.
    while (core_.take_next(&sample_)) {
      *latest = sample_;
      any = true;
    }
    return any;
  }

  // Samples taken whose payload did not deserialise: dropped (ReaderCore::take_next).
  uint64_t malformed_samples() const { return core_.malformed_samples(); }

  // The DDS writer GUID of the sample take() last passed on (valid during and after the call, until
  // the next take): which process wrote it.
  std::array<uint8_t, 16> last_writer() const { return core_.last_writer(); }

  // Blocks until a sample is available or `timeout` has passed: true in the first case. It may
  // return true with nothing to take (a sample that only announced an instance state change).
  bool wait(std::chrono::nanoseconds timeout) { return core_.wait(timeout); }

  // Publishers matched right now (zero until discovery finds them).
  int matched_count() const { return core_.matched_count(); }
  // Polls until at least `count` publishers are matched; false on timeout.
  bool wait_for_matched(int count, std::chrono::nanoseconds timeout) const {
    return core_.wait_for_matched(count, timeout);
  }
  // Requested-deadline misses since creation (profiles with a deadline; see deploy/dds/README.md).
  int64_t deadline_missed_count() const { return core_.deadline_missed_count(); }
  QosSummary qos() const { return core_.qos(); }
  const std::string& topic() const { return core_.topic(); }

 private:
  internal::ReaderCore core_;
  T sample_;
};

}  // namespace mpog::dds
