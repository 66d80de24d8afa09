// Untyped ("raw") DDS endpoints for recording and replay (mpog-monitor record / play): samples are
// the serialized payload exactly as it travels on the wire, the 4-byte CDR encapsulation header
// (0x00 0x01 0x00 0x00: little-endian CDR) followed by the CDR body, never decoded on the way.
// The endpoints still speak the topic's type (its name, maximum size and key, from the generated
// TopicDataType), so they match the stack's typed publishers and subscribers.
//
//   mpog::dds::RawSubscriber rec(participant, kVehicleStateTopic,
//                                TopicType<msg::VehicleState>::create(), kMonitorProfile);
//   RawSample s;
//   while (rec.take(&s)) { /* s.cdr: the payload; s.source_timestamp_ns: the writer's stamp */ }
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "common/dds/participant.h"
#include "common/dds/topic_core.h"
#include "common/dds/topic_type.h"

namespace mpog::dds {

struct RawSample {
  std::vector<uint8_t> cdr;          // encapsulation header + CDR body
  int64_t source_timestamp_ns = -1;  // the writer's source timestamp (take only; -1: none)
};

// How a raw type keys a payload that does not decode as one sample of the type.
enum class RawKey {
  kStrict,   // no key: Fast DDS refuses to write it (a publisher sends only what decodes)
  kLenient,  // a key of 16 0xFF bytes: a reader takes it, to count and drop it (Fast
             // DDS 2.9.1 aborts on a keyed reader's payload without a key)
};

// Wraps `type` (a generated <Type>PubSubType from TopicType<T>::create(); ownership passes) into
// a TopicDataType whose samples are RawSample. The caller owns the result.
eprosima::fastdds::dds::TopicDataType* make_raw_type(eprosima::fastdds::dds::TopicDataType* type,
                                                     RawKey key = RawKey::kStrict);

// Checks payloads against a topic type: decodes(cdr) is true when `cdr` decodes as one sample of
// the type, the whole payload and nothing more (it encodes again to the same length). The check a
// recorded or replayed payload passes before it is trusted.
class RawChecker {
 public:
  // `type` as for make_raw_type (ownership passes).
  explicit RawChecker(eprosima::fastdds::dds::TopicDataType* type);
  ~RawChecker();
  RawChecker(const RawChecker&) = delete;
  RawChecker& operator=(const RawChecker&) = delete;
  bool decodes(const std::vector<uint8_t>& cdr) const;

 private:
  eprosima::fastdds::dds::TopicDataType* type_;
};

class RawSubscriber {
 public:
  // `type` as for make_raw_type. Throws as Subscriber<T>.
  RawSubscriber(Participant& participant, const std::string& topic,
                eprosima::fastdds::dds::TopicDataType* type, const std::string& profile)
      : core_(&participant, topic, make_raw_type(type, RawKey::kLenient), profile) {}
  // Takes the oldest unread sample into *sample: false when there was none. A sample that does
  // not decode is taken too (RawKey::kLenient): RawChecker tells it apart.
  bool take(RawSample* sample) {
    if (!core_.take_next(sample)) return false;
    sample->source_timestamp_ns = core_.last_source_timestamp_ns();
    return true;
  }
  bool wait(std::chrono::nanoseconds timeout) { return core_.wait(timeout); }
  int matched_count() const { return core_.matched_count(); }
  const std::string& topic() const { return core_.topic(); }

 private:
  internal::ReaderCore core_;
};

class RawPublisher {
 public:
  RawPublisher(Participant& participant, const std::string& topic,
               eprosima::fastdds::dds::TopicDataType* type, const std::string& profile)
      : core_(&participant, topic, make_raw_type(type), profile) {}
  // Sends the payload as it is (its key is computed by decoding it with the topic's type). False
  // when Fast DDS did not accept it (a payload larger than the type's maximum, or not decodable).
  bool publish(const RawSample& sample) { return core_.write(&sample); }
  // Reliable writers: until every matched reader acknowledged every sample (false on timeout).
  bool wait_for_acknowledgments(std::chrono::nanoseconds timeout) {
    return core_.wait_for_acknowledgments(timeout);
  }
  int matched_count() const { return core_.matched_count(); }
  bool wait_for_matched(int count, std::chrono::nanoseconds timeout) const {
    return core_.wait_for_matched(count, timeout);
  }
  const std::string& topic() const { return core_.topic(); }

 private:
  internal::WriterCore core_;
};

}  // namespace mpog::dds
