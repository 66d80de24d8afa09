#include "services/monitor/stack_topics.h"

#include "BeliefTopic.h"
#include "EgoPlanTopic.h"
#include "GameModesTopic.h"
#include "TrackerStatusTopic.h"
#include "VehicleStateTopic.h"
#include "common/dds/topic_type.h"
#include "common/dds/topics.h"
#include "common/limits.h"

namespace mpog::services {
namespace {

template <class T>
TopicSpec spec(std::string name, const char* profile) {
  using Type = dds::TopicType<T>;
  return {std::move(name), profile, Type::type_name(), Type::idl(), &Type::create};
}

std::vector<TopicSpec> make_topics() {
  std::vector<TopicSpec> topics = {
      spec<msg::VehicleState>(dds::kVehicleStateTopic, dds::kStateProfile),
      spec<msg::GameModes>(dds::kGameModesTopic, dds::kModesProfile),
      spec<msg::Belief>(dds::kBeliefTopic, dds::kTelemetryProfile),
      spec<msg::TrackerStatus>(dds::kTrackerStatusTopic, dds::kTelemetryProfile),
  };
  // EgoPlan: a topic per car (common/dds/topics.h).
  for (int car = 0; car < kMaxPlayers; ++car) {
    topics.push_back(spec<msg::EgoPlan>(dds::ego_plan_topic(car), dds::kPlanProfile));
  }
  return topics;
}

}  // namespace

const std::vector<TopicSpec>& stack_topics() {
  static const std::vector<TopicSpec> kTopics = make_topics();
  return kTopics;
}

const TopicSpec* find_stack_topic(std::string name) {
  if (!name.empty() && name[0] == '/') name.erase(0, 1);  // ROS-style "/mpog/vehicle_state"
  for (const TopicSpec& t : stack_topics()) {
    if (name == t.name) return &t;
  }
  return nullptr;
}

std::string known_topics_text() {
  std::string known;
  for (const TopicSpec& t : stack_topics())
    known += std::string("\n  ") + t.name + "  [" + t.type_name + "]";
  return known;
}

}  // namespace mpog::services
