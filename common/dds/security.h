// DDS Security for a Participant (docs/operations.md, "DDS Security"): Fast DDS's builtin plugins
// DDS:Auth:PKI-DH, DDS:Access:Permissions and DDS:Crypto:AES-GCM-GMAC, with the credentials
// deploy/security/make-pki.sh makes. A participant is configured by a PKI directory and its
// identity's name there:
//   DIR/ca.pem                    the CA (identity CA and permissions CA)
//   DIR/governance.p7s            the domain's rules, signed by the CA
//   DIR/NAME/cert.pem, key.pem    the identity (its certificate signed by the CA, its key)
//   DIR/NAME/permissions.p7s      what NAME may publish and subscribe to, signed by the CA
// check_security_files() verifies them with OpenSSL before Fast DDS sees them, so that a missing,
// tampered or expired file is a clear error naming it (the plugins would only refuse the
// participant). No Fast DDS type here: participant.cc sets the plugins' properties.
#pragma once

#include <string>

namespace mpog::dds {

// Names of a car's services' identities: "carK-ne-farm", "carK-planner", "carK-tracker"
// (deploy/security/make-pki.sh makes the same names), and the others'.
inline constexpr const char* kFarmRole = "ne-farm";
inline constexpr const char* kPlannerRole = "planner";
inline constexpr const char* kTrackerRole = "tracker";
inline constexpr const char* kPlantIdentity = "plant";
inline constexpr const char* kMonitorIdentity = "monitor";
std::string car_identity(int car, const char* role);

struct SecurityFiles {
  std::string dir;
  std::string identity;
  std::string ca;
  std::string governance;
  std::string certificate;
  std::string private_key;
  std::string permissions;
};

// The files of identity `identity` in PKI directory `dir` (neither may be empty: throws
// std::invalid_argument). Nothing is read.
SecurityFiles security_files(const std::string& dir, const std::string& identity);

// Verifies the credentials as the plugins will: every file readable; the CA a PEM certificate;
// the identity's certificate signed by the CA and valid now (not expired, not yet valid); the key
// the certificate's; the governance and the permissions S/MIME documents signed by the CA and
// unaltered; the permissions granting the certificate's subject (RFC 2253, as the plugin compares
// it). Throws std::invalid_argument naming the file and what is wrong with it.
void check_security_files(const SecurityFiles& files);

}  // namespace mpog::dds
