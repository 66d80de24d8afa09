#include <fastdds/rtps/builtin/data/ParticipantProxyData.h>
#include <fastdds/rtps/builtin/data/ReaderProxyData.h>
#include <fastdds/rtps/builtin/data/WriterProxyData.h>
#include <fastdds/rtps/participant/ParticipantDiscoveryInfo.h>
#include <fastdds/rtps/reader/ReaderDiscoveryInfo.h>
#include <fastdds/rtps/writer/WriterDiscoveryInfo.h>

#include <algorithm>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <sstream>
#include <stdexcept>
#include <tuple>

#include "common/dds/discovery_listener.h"
#include "common/dds/participant.h"
#include "common/dds/participant_impl.h"
#include "runtime/runtime.h"

namespace mpog::dds {
namespace internal {

namespace rtps = eprosima::fastrtps::rtps;
namespace fdds = eprosima::fastdds::dds;

namespace {

template <class T>
std::string to_text(const T& value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

template <class Qos>
void fill_qos(const Qos& qos, DiscoveredEndpoint* e) {
  e->reliable = qos.m_reliability.kind == fdds::RELIABLE_RELIABILITY_QOS;
  e->transient_local = qos.m_durability.kind == fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
  e->deadline_ns = qos.m_deadline.period.is_infinite() ? -1 : qos.m_deadline.period.to_ns();
}

}  // namespace

void DiscoveryListener::on_participant_discovery(fdds::DomainParticipant*,
                                                 rtps::ParticipantDiscoveryInfo&& info) {
  const std::string prefix = to_text(info.info.m_guid.guidPrefix);
  if (handshakes_ != nullptr) {
    if (info.status == rtps::ParticipantDiscoveryInfo::DISCOVERED_PARTICIPANT) {
      handshakes_->discovered(prefix, info.info.m_participantName.to_string(),
                              runtime::monotonic_ns());
    } else if (info.status == rtps::ParticipantDiscoveryInfo::REMOVED_PARTICIPANT ||
               info.status == rtps::ParticipantDiscoveryInfo::DROPPED_PARTICIPANT) {
      handshakes_->removed(prefix);
    }
  }
  const std::lock_guard<std::mutex> lock(mutex_);
  switch (info.status) {
    case rtps::ParticipantDiscoveryInfo::DISCOVERED_PARTICIPANT:
    case rtps::ParticipantDiscoveryInfo::CHANGED_QOS_PARTICIPANT:
      participants_[prefix] = info.info.m_participantName.to_string();
      break;
    case rtps::ParticipantDiscoveryInfo::REMOVED_PARTICIPANT:
    case rtps::ParticipantDiscoveryInfo::DROPPED_PARTICIPANT:
    default:
      participants_.erase(prefix);
      // Its endpoints go with it (their own removal is not always announced).
      for (auto it = endpoint_prefix_.begin(); it != endpoint_prefix_.end();) {
        if (it->second == prefix) {
          endpoints_.erase(it->first);
          it = endpoint_prefix_.erase(it);
        } else {
          ++it;
        }
      }
      break;
  }
}

#if HAVE_SECURITY
void DiscoveryListener::onParticipantAuthentication(fdds::DomainParticipant*,
                                                    rtps::ParticipantAuthenticationInfo&& info) {
  if (handshakes_ == nullptr) return;
  const std::string prefix = to_text(info.guid.guidPrefix);
  if (info.status == rtps::ParticipantAuthenticationInfo::AUTHORIZED_PARTICIPANT) {
    handshakes_->authorized(prefix);
  } else {
    handshakes_->refused(prefix);
  }
}
#endif

void DiscoveryListener::on_publisher_discovery(fdds::DomainParticipant*,
                                               rtps::WriterDiscoveryInfo&& info) {
  const std::string guid = to_text(info.info.guid());
  const std::lock_guard<std::mutex> lock(mutex_);
  if (info.status == rtps::WriterDiscoveryInfo::REMOVED_WRITER) {
    endpoints_.erase(guid);
    endpoint_prefix_.erase(guid);
    return;
  }
  DiscoveredEndpoint e;
  e.writer = true;
  e.topic = info.info.topicName().to_string();
  e.type = info.info.typeName().to_string();
  e.guid = guid;
  fill_qos(info.info.m_qos, &e);
  endpoints_[guid] = e;
  endpoint_prefix_[guid] = to_text(info.info.guid().guidPrefix);
}

void DiscoveryListener::on_subscriber_discovery(fdds::DomainParticipant*,
                                                rtps::ReaderDiscoveryInfo&& info) {
  const std::string guid = to_text(info.info.guid());
  const std::lock_guard<std::mutex> lock(mutex_);
  if (info.status == rtps::ReaderDiscoveryInfo::REMOVED_READER) {
    endpoints_.erase(guid);
    endpoint_prefix_.erase(guid);
    return;
  }
  DiscoveredEndpoint e;
  e.writer = false;
  e.topic = info.info.topicName().to_string();
  e.type = info.info.typeName().to_string();
  e.guid = guid;
  fill_qos(info.info.m_qos, &e);
  endpoints_[guid] = e;
  endpoint_prefix_[guid] = to_text(info.info.guid().guidPrefix);
}

DiscoverySnapshot DiscoveryListener::snapshot() const {
  DiscoverySnapshot s;
  const std::lock_guard<std::mutex> lock(mutex_);
  for (const auto& [prefix, name] : participants_) s.participants.push_back(name);
  for (const auto& [guid, e] : endpoints_) {
    DiscoveredEndpoint copy = e;
    const auto prefix = endpoint_prefix_.find(guid);
    if (prefix != endpoint_prefix_.end()) {
      const auto name = participants_.find(prefix->second);
      if (name != participants_.end()) copy.participant = name->second;
    }
    s.endpoints.push_back(std::move(copy));
  }
  std::sort(s.endpoints.begin(), s.endpoints.end(),
            [](const DiscoveredEndpoint& a, const DiscoveredEndpoint& b) {
              return std::make_tuple(a.topic, !a.writer, a.guid) <
                     std::make_tuple(b.topic, !b.writer, b.guid);
            });
  return s;
}

}  // namespace internal

DiscoverySnapshot Participant::discovered() const {
  if (!impl_->discovery) {
    throw std::logic_error(
        "Participant::discovered(): created without ParticipantConfig::discovery");
  }
  return impl_->discovery->snapshot();
}

}  // namespace mpog::dds
