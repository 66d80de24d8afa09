// DDS Security's handshakes as one participant sees them (no Fast DDS here; the participant's
// listener feeds it, common/dds/discovery.cc): a peer is discovered, then authorized or refused.
// A peer discovered long ago with neither outcome is a stalled handshake: Fast DDS 2.9.1 sometimes
// never completes one, with no error on either side (docs/operations.md, "A handshake that never
// completes"), and the pair then never matches. Thread-safe (the callbacks come from Fast DDS's
// threads).
#pragma once

#include <cstdint>
#include <map>
#include <mutex>
#include <set>
#include <string>
#include <vector>

namespace mpog::dds {

class HandshakeTracker {
 public:
  // `prefix`: the peer's GUID prefix as text; `name`: its participant name; times on
  // runtime::monotonic_ns().
  void discovered(const std::string& prefix, const std::string& name, int64_t now_ns);
  void authorized(const std::string& prefix);
  void refused(const std::string& prefix);
  void removed(const std::string& prefix);

  struct Stalled {
    std::string prefix;
    std::string name;
    double waiting_s = 0.0;
  };
  // Peers discovered at least after_s before now_ns with neither outcome, oldest first.
  std::vector<Stalled> stalled(int64_t now_ns, double after_s) const;
  int authorized_count() const;
  int refused_count() const;

 private:
  struct Peer {
    std::string name;
    int64_t discovered_ns = 0;
  };
  mutable std::mutex mutex_;
  std::map<std::string, Peer> pending_;  // discovered, no outcome yet
  std::set<std::string> authorized_;     // outcomes, also of peers not (yet) discovered
  std::set<std::string> refused_;
};

}  // namespace mpog::dds
