#include "common/dds/participant.h"

#include <spdlog/spdlog.h>

#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastdds/dds/publisher/qos/PublisherQos.hpp>
#include <fastdds/dds/subscriber/qos/SubscriberQos.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <set>
#include <stdexcept>
#include <thread>
#include <utility>

#include "common/check.h"
#include "common/dds/participant_impl.h"
#include "runtime/runtime.h"

#ifndef MPOG_DDS_DEFAULT_PROFILES_FILE
#error "MPOG_DDS_DEFAULT_PROFILES_FILE: the default profiles XML (set in common/dds/CMakeLists.txt)"
#endif

// AddressSanitizer builds: libfastrtps 2.9 deletes every RTPSReader through a base whose size
// differs (StatisticsReaderImpl), which ASan reports as new-delete-type-mismatch inside the
// library at each reader's deletion, also the builtin ones at participant shutdown. That check
// is off for every program that uses this layer; ASAN_OPTIONS can still set it.
#if defined(__SANITIZE_ADDRESS__)
#define MPOG_DDS_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define MPOG_DDS_ASAN 1
#endif
#endif
#if defined(MPOG_DDS_ASAN)
extern "C" const char* __asan_default_options() {
  return "new_delete_type_mismatch=0";
}
#endif

namespace mpog::dds {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;

namespace {

constexpr const char* kDefaultParticipantProfile = "loopback";

std::string env_or(const char* variable, const std::string& fallback) {
  const char* value = std::getenv(variable);
  return (value != nullptr && value[0] != '\0') ? std::string(value) : fallback;
}

int resolve_domain_id(int configured) {
  if (configured >= 0) {
    MPOG_THROW_UNLESS(configured <= kMaxDomainId,
                      "DDS domain id must be in [0, " << kMaxDomainId << "], got " << configured);
    return configured;
  }
  MPOG_THROW_UNLESS(configured == -1, "DDS domain id must be in [0, "
                                          << kMaxDomainId << "] or -1 (from MPOG_DDS_DOMAIN), got "
                                          << configured);
  const char* value = std::getenv("MPOG_DDS_DOMAIN");
  if (value == nullptr || value[0] == '\0') return kDefaultDomainId;
  errno = 0;
  char* end = nullptr;
  const long id = std::strtol(value, &end, 10);
  MPOG_THROW_UNLESS(
      errno == 0 && end != value && *end == '\0' && id >= 0 && id <= kMaxDomainId,
      "MPOG_DDS_DOMAIN must be an integer in [0, " << kMaxDomainId << "], got '" << value << "'");
  return static_cast<int>(id);
}

// Fast DDS keeps loaded profiles process-wide, and a second load of the same file fails on the
// duplicate profile names: load each path once.
void load_profiles_once(const std::string& path) {
  static std::mutex mutex;
  static std::set<std::string> loaded;
  const std::lock_guard<std::mutex> lock(mutex);
  if (loaded.count(path) != 0) return;
  MPOG_THROW_UNLESS(std::ifstream(path).good(), "cannot read the DDS QoS profiles file '"
                                                    << path
                                                    << "' (set MPOG_DDS_PROFILES_FILE or "
                                                       "ParticipantConfig::profiles_file)");
  const ReturnCode_t rc =
      fdds::DomainParticipantFactory::get_instance()->load_XML_profiles_file(path);
  MPOG_THROW_UNLESS(rc == ReturnCode_t::RETCODE_OK,
                    "the DDS QoS profiles file '"
                        << path << "' did not load (malformed XML or a duplicate profile name)");
  loaded.insert(path);
}

}  // namespace

namespace internal {

ParticipantImpl::TopicUse ParticipantImpl::acquire_topic(
    const std::string& name, std::unique_ptr<fdds::TopicDataType> type) {
  const std::lock_guard<std::mutex> lock(mutex);
  const std::string type_name = type->getName();
  const bool keyed = type->m_isGetKeyDefined;
  auto found = topics.find(name);
  if (found != topics.end()) {
    const std::string existing = found->second.topic->get_type_name();
    MPOG_THROW_UNLESS(existing == type_name, "DDS topic '" << name << "' already has type '"
                                                           << existing << "', not '" << type_name
                                                           << "'");
  } else {
    if (participant->find_type(type_name).empty()) {
      const ReturnCode_t rc = participant->register_type(fdds::TypeSupport(type.release()));
      if (rc != ReturnCode_t::RETCODE_OK) {
        throw std::runtime_error("Fast DDS refused to register type '" + type_name + "'");
      }
    }
    fdds::Topic* topic = participant->create_topic(name, type_name, fdds::TOPIC_QOS_DEFAULT);
    if (topic == nullptr) refused("topic '" + name + "' of type '" + type_name + "'");
    found = topics.emplace(name, TopicEntry{topic, 0}).first;
  }
  ++found->second.uses;
  ++endpoints;
  TopicUse use;
  use.topic = found->second.topic;
  if (keyed) {
    std::unique_ptr<std::mutex>& key_lock = key_locks[type_name];
    if (!key_lock) key_lock = std::make_unique<std::mutex>();
    use.key_lock = key_lock.get();
  }
  return use;
}

void ParticipantImpl::release_topic(fdds::Topic* topic) {
  const std::lock_guard<std::mutex> lock(mutex);
  --endpoints;
  for (auto it = topics.begin(); it != topics.end(); ++it) {
    if (it->second.topic != topic) continue;
    if (--it->second.uses == 0) {
      participant->delete_topic(topic);
      topics.erase(it);
    }
    return;
  }
  MPOG_DEMAND(false && "released a topic this participant does not hold");
}

void ParticipantImpl::refused(const std::string& what) const {
  if (security) {
    throw std::invalid_argument("Fast DDS refused to create " + what + ": the permissions '" +
                                security->permissions + "' of identity '" + security->identity +
                                "' do not grant it (deploy/security/make-pki.sh)");
  }
  throw std::runtime_error("Fast DDS refused to create " + what + " (inconsistent QoS?)");
}

}  // namespace internal

namespace {

// A file as the plugins take it: "file://" and the absolute path (Fast DDS 2.9 rejects "file:"
// alone).
std::string file_uri(const std::string& path) {
  return "file://" + std::filesystem::absolute(path).string();
}

// The builtin plugins' properties (Fast DDS 2.9 names) for the files `f`.
void add_security_properties(fdds::DomainParticipantQos* qos, const SecurityFiles& f) {
  auto& p = qos->properties().properties();
  const std::string auth = "dds.sec.auth.builtin.PKI-DH.";
  const std::string access = "dds.sec.access.builtin.Access-Permissions.";
  p.emplace_back("dds.sec.auth.plugin", "builtin.PKI-DH");
  p.emplace_back(auth + "identity_ca", file_uri(f.ca));
  p.emplace_back(auth + "identity_certificate", file_uri(f.certificate));
  p.emplace_back(auth + "private_key", file_uri(f.private_key));
  p.emplace_back("dds.sec.access.plugin", "builtin.Access-Permissions");
  p.emplace_back(access + "permissions_ca", file_uri(f.ca));
  p.emplace_back(access + "governance", file_uri(f.governance));
  p.emplace_back(access + "permissions", file_uri(f.permissions));
  p.emplace_back("dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC");
}

}  // namespace

Participant::Participant(const ParticipantConfig& config)
    : impl_(std::make_unique<internal::ParticipantImpl>()) {
  impl_->domain_id = resolve_domain_id(config.domain_id);
  impl_->profiles_file = !config.profiles_file.empty()
                             ? config.profiles_file
                             : env_or("MPOG_DDS_PROFILES_FILE", MPOG_DDS_DEFAULT_PROFILES_FILE);
  impl_->participant_profile =
      !config.participant_profile.empty()
          ? config.participant_profile
          : env_or("MPOG_DDS_PARTICIPANT_PROFILE", kDefaultParticipantProfile);
  load_profiles_once(impl_->profiles_file);

  fdds::DomainParticipantFactory* factory = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipantQos qos;
  MPOG_THROW_UNLESS(factory->get_participant_qos_from_profile(impl_->participant_profile, qos) ==
                        ReturnCode_t::RETCODE_OK,
                    "unknown DDS participant profile '" << impl_->participant_profile << "' in '"
                                                        << impl_->profiles_file << "'");
  if (!config.name.empty()) qos.name(config.name);
  const std::string security_dir = !config.security_dir.empty()
                                       ? config.security_dir
                                       : env_or("MPOG_DDS_SECURITY_DIR", std::string());
  if (!security_dir.empty()) {
    impl_->security = security_files(security_dir, config.security_identity);
    check_security_files(*impl_->security);
    add_security_properties(&qos, *impl_->security);
  }
  if (config.discovery || impl_->security) {
    impl_->discovery = std::make_unique<internal::DiscoveryListener>();
  }
  if (impl_->security) {
    impl_->handshakes = std::make_unique<HandshakeTracker>();
    impl_->discovery->track_handshakes(impl_->handshakes.get());
  }
  // StatusMask::none(): the listener only gets the discovery callbacks, which are not
  // status-driven; with data_on_readers in the mask its (empty) on_data_on_readers would take
  // on_data_available from the readers' listeners.
  impl_->participant =
      factory->create_participant(static_cast<fdds::DomainId_t>(impl_->domain_id), qos,
                                  impl_->discovery.get(), fdds::StatusMask::none());
  if (impl_->participant == nullptr && impl_->security) {
    throw std::invalid_argument(
        "Fast DDS refused the DDS Security credentials of identity '" + impl_->security->identity +
        "' in '" + impl_->security->dir + "' for domain " + std::to_string(impl_->domain_id) +
        " (its permissions' domains, subject or validity; the files themselves verify)");
  }
  if (impl_->participant == nullptr) {
    throw std::runtime_error("Fast DDS refused to create a participant in domain " +
                             std::to_string(impl_->domain_id) + " with profile '" +
                             impl_->participant_profile + "'");
  }
  impl_->publisher = impl_->participant->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  impl_->subscriber = impl_->participant->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  if (impl_->publisher == nullptr || impl_->subscriber == nullptr) {
    impl_->participant->delete_contained_entities();
    factory->delete_participant(impl_->participant);
    throw std::runtime_error("Fast DDS refused to create a publisher or subscriber");
  }
  if (impl_->handshakes) {
    internal::ParticipantImpl* impl = impl_.get();
    impl_->handshake_watch = std::thread([impl, name = config.name] {
      std::unique_lock<std::mutex> lock(impl->watch_mutex);
      while (!impl->watch_cv.wait_for(lock, std::chrono::seconds(1),
                                      [impl] { return impl->watch_stop; })) {
        for (const auto& peer :
             impl->handshakes->stalled(runtime::monotonic_ns(), kHandshakeStallS)) {
          if (!impl->warned.insert(peer.prefix).second) continue;
          spdlog::warn(
              "DDS Security: {}'s handshake with participant '{}' ({}) has not completed {:.0f} s "
              "after its discovery: a Fast DDS 2.9.1 stall; the two never match until one of them "
              "restarts (docs/operations.md, \"A handshake that never completes\")",
              name.empty() ? std::string("this participant") : name, peer.name, peer.prefix,
              peer.waiting_s);
        }
      }
    });
  }
}

Participant::Handshakes Participant::handshakes() const {
  Handshakes h;
  if (!impl_->handshakes) return h;
  const int64_t now = runtime::monotonic_ns();
  h.authorized = impl_->handshakes->authorized_count();
  h.refused = impl_->handshakes->refused_count();
  h.stalled = static_cast<int>(impl_->handshakes->stalled(now, kHandshakeStallS).size());
  return h;
}

Participant::~Participant() {
  // A Publisher or Subscriber outliving its Participant would later delete entities that no
  // longer exist.
  MPOG_DEMAND(impl_->endpoints == 0 && "destroy every Publisher/Subscriber before the Participant");
  if (impl_->handshake_watch.joinable()) {
    {
      const std::lock_guard<std::mutex> lock(impl_->watch_mutex);
      impl_->watch_stop = true;
    }
    impl_->watch_cv.notify_all();
    impl_->handshake_watch.join();
  }
  impl_->participant->delete_contained_entities();
  fdds::DomainParticipantFactory::get_instance()->delete_participant(impl_->participant);
}

int Participant::domain_id() const {
  return impl_->domain_id;
}
const std::string& Participant::profiles_file() const {
  return impl_->profiles_file;
}
const std::string& Participant::participant_profile() const {
  return impl_->participant_profile;
}
bool Participant::secure() const {
  return impl_->security.has_value();
}
const std::string& Participant::security_identity() const {
  static const std::string kNone;
  return impl_->security ? impl_->security->identity : kNone;
}

}  // namespace mpog::dds
