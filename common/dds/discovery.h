// What a participant learns from DDS discovery about the other participants of its domain: their
// names and every remote writer and reader (topic, type, QoS). For the monitor's `list`, and for
// tools that must know whether anything is running. Enable it with ParticipantConfig::discovery;
// Participant::discovered() returns a snapshot. No Fast DDS type appears here.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace mpog::dds {

// One remote endpoint as its discovery announcement describes it.
struct DiscoveredEndpoint {
  bool writer = false;  // false: a reader
  std::string topic;
  std::string type;
  std::string guid;         // the endpoint's GUID as Fast DDS prints it
  std::string participant;  // the name its participant announced (empty when not known yet)
  bool reliable = false;
  bool transient_local = false;
  int64_t deadline_ns = -1;  // -1: none
};

struct DiscoverySnapshot {
  std::vector<std::string> participants;      // names of the remote participants alive now
  std::vector<DiscoveredEndpoint> endpoints;  // sorted by topic, then writers first
};

}  // namespace mpog::dds
