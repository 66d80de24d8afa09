#include "common/dds/handshakes.h"

#include <algorithm>

namespace mpog::dds {

void HandshakeTracker::discovered(const std::string& prefix, const std::string& name,
                                  int64_t now_ns) {
  const std::lock_guard<std::mutex> lock(mutex_);
  if (authorized_.count(prefix) != 0 || refused_.count(prefix) != 0) return;  // outcome first
  if (pending_.count(prefix) != 0) return;  // rediscovered: it waits since the first time
  pending_[prefix] = Peer{name, now_ns};
}

void HandshakeTracker::authorized(const std::string& prefix) {
  const std::lock_guard<std::mutex> lock(mutex_);
  pending_.erase(prefix);
  refused_.erase(prefix);
  authorized_.insert(prefix);
}

void HandshakeTracker::refused(const std::string& prefix) {
  const std::lock_guard<std::mutex> lock(mutex_);
  pending_.erase(prefix);
  if (authorized_.count(prefix) == 0) refused_.insert(prefix);
}

void HandshakeTracker::removed(const std::string& prefix) {
  const std::lock_guard<std::mutex> lock(mutex_);
  pending_.erase(prefix);
  authorized_.erase(prefix);
  refused_.erase(prefix);
}

std::vector<HandshakeTracker::Stalled> HandshakeTracker::stalled(int64_t now_ns,
                                                                 double after_s) const {
  std::vector<Stalled> out;
  const std::lock_guard<std::mutex> lock(mutex_);
  for (const auto& [prefix, peer] : pending_) {
    const double waiting_s = static_cast<double>(now_ns - peer.discovered_ns) * 1e-9;
    if (waiting_s >= after_s) out.push_back(Stalled{prefix, peer.name, waiting_s});
  }
  std::sort(out.begin(), out.end(),
            [](const Stalled& a, const Stalled& b) { return a.waiting_s > b.waiting_s; });
  return out;
}

int HandshakeTracker::authorized_count() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return static_cast<int>(authorized_.size());
}

int HandshakeTracker::refused_count() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return static_cast<int>(refused_.size());
}

}  // namespace mpog::dds
