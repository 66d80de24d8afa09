// How the DDS layer learns a topic type without its users including Fast DDS: TopicType<T> is
// specialised once per topic type by the binding header that idl/CMakeLists.txt generates next to
// fastddsgen's output (idl_gen/<Type>Topic.h, from the mpog_idl(<Type> <file>.idl) line). The
// binding's .cxx, compiled into mpog_idl, is the only place that includes the PubSubTypes header.
//
// To publish or subscribe mpog::msg::VehicleState, include "VehicleStateTopic.h" (the generated
// type plus its binding) and common/dds/publisher.h or subscriber.h.
#pragma once

namespace eprosima::fastdds::dds {
class TopicDataType;
}  // namespace eprosima::fastdds::dds

namespace mpog::dds {

// Left undefined: "incomplete type TopicType<T>" means the binding header "<Type>Topic.h" is not
// included. A specialisation has one member:
//   static eprosima::fastdds::dds::TopicDataType* create();  // a new <Type>PubSubType; the caller
//                                                            // owns it
template <class T>
struct TopicType;

// Whether the last payload a topic type's deserialize() was handed on this thread did not
// deserialise (a truncated payload, an encapsulation header that is not CDR, a bad value). Fast
// DDS 2.9's DataReader ignores deserialize()'s result and lets Fast CDR's exceptions through
// (ReadTakeCommand::deserialize_sample): a truncated sample would reach the service half
// overwritten, and a payload whose first byte is not 0 would throw out of take_next_sample into
// the service's loop and end it. So the type create() returns (idl/topic_binding.cxx.in) catches
// Fast CDR's exceptions and sets this flag, and ReaderCore::take_next clears it before each take
// and drops (counts, logs rate-limited) the sample it marks. Found by fuzzing
// (tests/fuzz/topic_*_fuzz.cc, docs/fuzzing.md).
inline bool& deserialize_failed() {
  thread_local bool failed = false;
  return failed;
}

}  // namespace mpog::dds
