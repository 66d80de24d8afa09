// Private to the DDS layer: the participant listener behind ParticipantConfig::discovery. Its
// callbacks run on Fast DDS's discovery threads; snapshot() may be called from any thread.
#pragma once

#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <map>
#include <mutex>
#include <string>

#include "common/dds/discovery.h"
#include "common/dds/handshakes.h"

namespace mpog::dds::internal {

class DiscoveryListener final : public eprosima::fastdds::dds::DomainParticipantListener {
 public:
  void on_participant_discovery(eprosima::fastdds::dds::DomainParticipant* participant,
                                eprosima::fastrtps::rtps::ParticipantDiscoveryInfo&& info) override;
  void on_publisher_discovery(eprosima::fastdds::dds::DomainParticipant* participant,
                              eprosima::fastrtps::rtps::WriterDiscoveryInfo&& info) override;
  void on_subscriber_discovery(eprosima::fastdds::dds::DomainParticipant* participant,
                               eprosima::fastrtps::rtps::ReaderDiscoveryInfo&& info) override;

#if HAVE_SECURITY
  void onParticipantAuthentication(
      eprosima::fastdds::dds::DomainParticipant* participant,
      eprosima::fastrtps::rtps::ParticipantAuthenticationInfo&& info) override;
#endif

  DiscoverySnapshot snapshot() const;
  // Secure participants: every peer's handshake (owned by the caller; set before creating the
  // participant).
  void track_handshakes(HandshakeTracker* tracker) {
    handshakes_ = tracker;
  }

 private:
  HandshakeTracker* handshakes_ = nullptr;
  mutable std::mutex mutex_;
  std::map<std::string, std::string> participants_;      // GUID prefix -> name
  std::map<std::string, DiscoveredEndpoint> endpoints_;  // endpoint GUID -> what it announced
  std::map<std::string, std::string> endpoint_prefix_;   // endpoint GUID -> its GUID prefix
};

}  // namespace mpog::dds::internal
