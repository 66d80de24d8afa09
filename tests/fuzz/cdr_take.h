// A topic sample from bytes as a Fast DDS 2.9 DataReader makes it (ReadTakeCommand::
// deserialize_sample): the payload, its 4-byte encapsulation header included, into the
// TopicDataType the DDS layer registers for the type (dds::TopicType<T>::create(), the generated
// PubSubType as idl/topic_binding.cxx.in sets it up), deserialised into one sample that is reused
// from take to take (as dds::Subscriber's member), then whatever the DDS layer's reader does with
// the result (dds::ReaderCore::take_next). serialize() is the writer's side, for the seeds.
#pragma once

#include <fastdds/rtps/common/SerializedPayload.h>

#include <cstring>
#include <fastdds/dds/topic/TopicDataType.hpp>
#include <memory>

#include "common/dds/topic_type.h"
#include "tests/fuzz/fuzz_target.h"

namespace mpog::fuzz {

template <class T>
class CdrTake {
 public:
  CdrTake() : type_(dds::TopicType<T>::create()) {}

  // True when the reader hands the sample to the service (then sample() holds it): as
  // ReaderCore::take_next, false when the type marked the payload as not deserialising.
  bool take(const uint8_t* data, std::size_t size) {
    eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<uint32_t>(size));
    if (size > 0) std::memcpy(payload.data, data, size);
    payload.length = static_cast<uint32_t>(size);
    dds::deserialize_failed() = false;
    type_->deserialize(&payload, &sample_);  // Fast DDS 2.9 ignores the result
    return !dds::deserialize_failed();
  }
  const T& sample() const { return sample_; }

  static Input serialize(const T& sample) {
    std::unique_ptr<eprosima::fastdds::dds::TopicDataType> type(dds::TopicType<T>::create());
    const uint32_t size = type->getSerializedSizeProvider(const_cast<T*>(&sample))();
    eprosima::fastrtps::rtps::SerializedPayload_t payload(size);
    require(type->serialize(const_cast<T*>(&sample), &payload), "serialize a seed");
    return Input(payload.data, payload.data + payload.length);
  }

 private:
  std::unique_ptr<eprosima::fastdds::dds::TopicDataType> type_;
  T sample_;
};

}  // namespace mpog::fuzz
