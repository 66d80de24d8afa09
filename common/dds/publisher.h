// A typed DDS publisher: one DataWriter on a topic, with its QoS from a profile of the profiles
// XML.
//
//   #include "VehicleStateTopic.h"          // the generated type and its binding (idl/)
//   #include "common/dds/publisher.h"
//   #include "common/dds/topics.h"
//   mpog::dds::Publisher<mpog::msg::VehicleState> state_pub(participant, kVehicleStateTopic,
//                                                           kStateProfile);
//   if (!state_pub.publish(state)) { /* count it; never throw on the real-time path */ }
#pragma once

#include <chrono>
#include <string>

#include "common/dds/participant.h"
#include "common/dds/topic_core.h"
#include "common/dds/topic_type.h"

namespace mpog::dds {

// T: a generated topic type; Type: its binding (TopicType<T> from "<Type>Topic.h").
// Use from one thread at a time. Movable (construction only), not copyable.
template <class T, class Type = TopicType<T>>
class Publisher {
 public:
  // Throws std::invalid_argument naming the topic or profile (see internal::WriterCore).
  Publisher(Participant& participant, const std::string& topic, const std::string& profile)
      : core_(&participant, topic, Type::create(), profile) {}

  // Serialises and sends `sample` (synchronously, on the calling thread). False when Fast DDS did
  // not accept it. No heap allocation in steady state for bounded types (tests/unit/dds_*).
  bool publish(const T& sample) { return core_.write(&sample); }

  // Subscribers matched right now (discovery is asynchronous: zero until they are found).
  int matched_count() const { return core_.matched_count(); }
  // Polls until at least `count` subscribers are matched; false on timeout.
  bool wait_for_matched(int count, std::chrono::nanoseconds timeout) const {
    return core_.wait_for_matched(count, timeout);
  }
  QosSummary qos() const { return core_.qos(); }
  const std::string& topic() const { return core_.topic(); }

 private:
  internal::WriterCore core_;
};

}  // namespace mpog::dds
