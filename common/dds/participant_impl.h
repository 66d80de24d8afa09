// Private to the DDS layer (included by participant.cc and topic_core.cc only): the Fast DDS
// entities behind a Participant, and the topics its endpoints share.
#pragma once

#include <condition_variable>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TopicDataType.hpp>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <thread>

#include "common/dds/discovery_listener.h"
#include "common/dds/security.h"

namespace mpog::dds::internal {

struct ParticipantImpl {
  // A topic and the lock its type's key computation needs: the generated getKey() writes into one
  // buffer per registered type, so writes of a keyed type through several writers of this
  // participant must not overlap.
  struct TopicUse {
    eprosima::fastdds::dds::Topic* topic = nullptr;
    std::mutex* key_lock = nullptr;  // null for types without a key
  };

  int domain_id = 0;
  std::string profiles_file;
  std::string participant_profile;
  eprosima::fastdds::dds::DomainParticipant* participant = nullptr;
  eprosima::fastdds::dds::Publisher* publisher = nullptr;
  eprosima::fastdds::dds::Subscriber* subscriber = nullptr;
  std::optional<SecurityFiles> security;  // set when the participant runs with DDS Security

  // Throws for an entity Fast DDS refused to create (`what`: "a data writer on topic 'X'"): with
  // security, std::invalid_argument naming the permissions that do not grant it (a configuration
  // error); without, std::runtime_error.
  [[noreturn]] void refused(const std::string& what) const;

  // Registers the type on first use (taking ownership of `type`) and returns topic `name`,
  // created on first use and shared by later endpoints. Throws std::invalid_argument when the
  // topic exists with another type.
  TopicUse acquire_topic(const std::string& name,
                         std::unique_ptr<eprosima::fastdds::dds::TopicDataType> type);
  // Releases one use of the topic; the last use deletes it.
  void release_topic(eprosima::fastdds::dds::Topic* topic);

  std::mutex mutex;  // guards everything below
  struct TopicEntry {
    eprosima::fastdds::dds::Topic* topic = nullptr;
    int uses = 0;
  };
  std::map<std::string, TopicEntry> topics;
  std::map<std::string, std::unique_ptr<std::mutex>> key_locks;  // by type name
  int endpoints = 0;

  std::unique_ptr<DiscoveryListener> discovery;  // ParticipantConfig::discovery, or secure

  // Secure participants: every peer's handshake, and a thread that logs a stalled one once
  // (kHandshakeStallS after its discovery), checking every second until the destructor.
  std::unique_ptr<HandshakeTracker> handshakes;
  std::thread handshake_watch;
  std::mutex watch_mutex;
  std::condition_variable watch_cv;
  bool watch_stop = false;       // guarded by watch_mutex
  std::set<std::string> warned;  // prefixes logged as stalled (the watch thread's)
};

}  // namespace mpog::dds::internal
