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

}  // namespace mpog::dds
