// The DDS layer's root: a Participant joins one DDS domain with a participant profile from the
// QoS profiles XML (deploy/dds/mpog_qos.xml), and typed Publisher<T> and Subscriber<T>
// (publisher.h, subscriber.h) are created on it. No Fast DDS type appears here: the Fast DDS
// entities live behind a pointer to an implementation in participant.cc.
//
//   mpog::dds::Participant participant;  // domain from MPOG_DDS_DOMAIN, else kDefaultDomainId
//   mpog::dds::Publisher<mpog::msg::VehicleState> pub(participant, mpog::dds::kVehicleStateTopic,
//                                                     mpog::dds::kStateProfile);
#pragma once

#include <memory>
#include <string>

#include "common/dds/discovery.h"

namespace mpog::dds {

namespace internal {
struct ParticipantImpl;
class WriterCore;
class ReaderCore;
}  // namespace internal

// Largest domain id the default RTPS port mapping allows (7400 + 250 * id + offsets < 65536).
inline constexpr int kMaxDomainId = 232;

namespace internal {
constexpr int parse_decimal(const char* s, int value = 0) {
  return *s == '\0' ? value : parse_decimal(s + 1, 10 * value + (*s - '0'));
}
}  // namespace internal
// The domain when neither the config nor MPOG_DDS_DOMAIN names one: not 0, ROS 2's default, so
// that a ROS 2 graph on the same network does not meet ours by accident (docs/operations.md,
// "Next to ROS 2"); above the range the tests and deploy/launch.sh claim per run
// (common/dds/domain_claim.h: kClaimFirstDomain..kClaimLastDomain, 10..209). One
// source: the text (for the help texts), the number parsed from it.
inline constexpr char kDefaultDomainIdText[] = "220";
inline constexpr int kDefaultDomainId = internal::parse_decimal(kDefaultDomainIdText);
static_assert(kDefaultDomainId > 0 && kDefaultDomainId <= kMaxDomainId);
// A help text with its "@DOMAIN@" replaced by kDefaultDomainIdText (every occurrence).
inline std::string with_default_domain(std::string text) {
  const std::string key = "@DOMAIN@";
  for (std::size_t at = text.find(key); at != std::string::npos; at = text.find(key, at)) {
    text.replace(at, key.size(), kDefaultDomainIdText);
  }
  return text;
}

struct ParticipantConfig {
  // DDS domain in [0, kMaxDomainId]; -1: the environment variable MPOG_DDS_DOMAIN, else
  // kDefaultDomainId.
  int domain_id = -1;
  // QoS profiles XML; empty: the environment variable MPOG_DDS_PROFILES_FILE, else the source
  // tree's deploy/dds/mpog_qos.xml (compiled in).
  std::string profiles_file;
  // Participant profile in that file; empty: MPOG_DDS_PARTICIPANT_PROFILE, else "loopback".
  std::string participant_profile;
  // Participant name announced in discovery (for the monitor); empty keeps the profile's.
  std::string name;
  // Record the remote participants and endpoints discovery announces (common/dds/discovery.h).
  // Costs a participant listener (StatusMask::none(): discovery callbacks are not status-driven,
  // and a wider mask would take on_data_available away from the readers' own listeners).
  bool discovery = false;
  // DDS Security (common/dds/security.h; docs/operations.md, "DDS Security"): the PKI directory
  // deploy/security/make-pki.sh made; empty: the environment variable MPOG_DDS_SECURITY_DIR, and
  // when that is empty too the participant runs without security.
  std::string security_dir;
  // This participant's identity in that directory ("car0-planner", car_identity()); required when
  // security is on.
  std::string security_identity;
};

class Participant {
 public:
  // Loads the profiles file (once per process per path) and creates the participant.
  // Throws std::invalid_argument naming the offending value for: a domain id out of range or a
  // malformed MPOG_DDS_DOMAIN, a profiles file that cannot be read or does not load, an unknown
  // participant profile, DDS Security credentials that are missing, tampered with or expired
  // (check_security_files()), or a secure participant Fast DDS refuses; std::runtime_error when
  // Fast DDS refuses to create a participant without security.
  explicit Participant(const ParticipantConfig& config = ParticipantConfig());
  // Deletes every entity it contains, then the participant itself (which also removes any shared
  // memory files of the SHM transport). Every Publisher and Subscriber created on it must already
  // be destroyed: an always-on check aborts otherwise.
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  int domain_id() const;
  const std::string& profiles_file() const;
  const std::string& participant_profile() const;
  // True when the participant runs with DDS Security; then its identity's name.
  bool secure() const;
  const std::string& security_identity() const;
  // What discovery has announced so far. Throws std::logic_error unless created with
  // ParticipantConfig::discovery.
  DiscoverySnapshot discovered() const;

  // Secure participants (zeros otherwise): the peers authenticated and refused so far, and the
  // handshakes stalled now: peers discovered kHandshakeStallS ago or more with neither outcome.
  // Fast DDS 2.9.1 sometimes never completes a handshake, with no error; the participant logs each
  // stalled peer once, by name (docs/operations.md, "A handshake that never completes").
  struct Handshakes {
    int authorized = 0;
    int refused = 0;
    int stalled = 0;
  };
  static constexpr double kHandshakeStallS = 10.0;
  Handshakes handshakes() const;

 private:
  friend class internal::WriterCore;
  friend class internal::ReaderCore;
  std::unique_ptr<internal::ParticipantImpl> impl_;
};

}  // namespace mpog::dds
