// The stack's topics as mpog-monitor's untyped commands see them (record, play, serve): each
// topic's name, its publishers' QoS profile, its type's name, OMG IDL text (the type's idl/*.idl
// with what it includes) and TopicDataType factory. One list, used by all three.
#pragma once

#include <fastdds/dds/topic/TopicDataType.hpp>
#include <string>
#include <vector>

namespace mpog::services {

struct TopicSpec {
  std::string name;
  const char* writer_profile;  // the stack's publishers' profile (play's writers)
  const char* type_name;
  const char* idl;
  eprosima::fastdds::dds::TopicDataType* (*create)();
};

// Every topic of the stack: VehicleState, GameModes, Belief, TrackerStatus, then EgoPlan as one
// topic per car (mpog/ego_plan/car0 .. car<kMaxPlayers-1>; common/dds/topics.h).
const std::vector<TopicSpec>& stack_topics();
// The topic of that name ("/mpog/..." accepted, ROS-style), or nullptr.
const TopicSpec* find_stack_topic(std::string name);
// "\n  NAME  [TYPE]" per topic, for the error that names an unknown topic.
std::string known_topics_text();

// The encodings of a topic's messages and schemas, in MCAP channels and Foxglove WebSocket
// channels alike (the spec's well-known ones, which Foxglove decodes).
inline constexpr const char* kSchemaEncoding = "omgidl";
inline constexpr const char* kMessageEncoding = "cdr";

}  // namespace mpog::services
