// mem:NAME — an in-process bus for tests. A registry maps each name to a hub; every member owns a
// bounded queue and an eventfd that is readable exactly while the queue is non-empty. send() copies
// the frame into every other member's queue (the oldest frame is dropped, and counted, when full).
#include <poll.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <cerrno>
#include <iterator>
#include <map>
#include <stdexcept>
#include <utility>
#include <vector>

#include "hw/can_backends.h"
#include "hw/posix_io.h"

namespace mpog::hw::internal {

namespace {

class MemMember;

// The members of one named bus. Members register on open and leave on destruction; the hub's
// mutex is held while a frame is delivered, so a member cannot go away mid-delivery.
struct MemHub {
  std::mutex mutex;
  std::vector<MemMember*> members;
};

// name -> hub. A hub lives as long as one of its members (weak_ptr here, shared_ptr in members).
// Each open drops the names whose hub has gone: a process that opens buses of ever new names (a
// test rig per input of a fuzz campaign) keeps a registry the size of its live buses, not of every
// name it ever used (an expired weak_ptr of make_shared keeps the hub's storage).
std::mutex& registry_mutex() {
  static std::mutex m;
  return m;
}
std::map<std::string, std::weak_ptr<MemHub>>& registry() {
  static std::map<std::string, std::weak_ptr<MemHub>> r;
  return r;
}

struct QueuedFrame {
  CanFrame frame;
  int64_t stamp_ns = 0;
};

class MemMember final : public CanBus {
 public:
  MemMember(const std::string& uri, std::shared_ptr<MemHub> hub, UniqueFd event_fd,
            std::size_t capacity)
      : CanBus(uri, uri, event_fd.get()),
        hub_(std::move(hub)),
        event_fd_(std::move(event_fd)),
        queue_(capacity) {
    std::lock_guard<std::mutex> lock(hub_->mutex);
    hub_->members.push_back(this);
  }

  ~MemMember() override {
    std::lock_guard<std::mutex> lock(hub_->mutex);
    auto& m = hub_->members;
    for (std::size_t i = 0; i < m.size(); ++i) {
      if (m[i] == this) {
        m.erase(m.begin() + static_cast<std::ptrdiff_t>(i));
        break;
      }
    }
  }

  // Called by another member's send, with the hub mutex held.
  void deliver(const CanFrame& frame, int64_t stamp_ns) {
    std::lock_guard<std::mutex> lock(queue_mutex_);
    if (size_ == queue_.size()) {  // full: drop the oldest, as a socket buffer overflow would
      head_ = (head_ + 1) % queue_.size();
      --size_;
      count().rx_drops.fetch_add(1, std::memory_order_relaxed);
    }
    queue_[(head_ + size_) % queue_.size()] = QueuedFrame{frame, stamp_ns};
    ++size_;
    if (size_ == 1) {
      const uint64_t one = 1;
      if (::write(event_fd_.get(), &one, sizeof(one)) != static_cast<ssize_t>(sizeof(one))) {
        count().io_errors.fetch_add(1, std::memory_order_relaxed);
      }
    }
  }

 protected:
  CanStatus read_frame(CanFrame* frame, int64_t* stamp_ns, const CanDeadline& deadline) override {
    for (;;) {
      if (pop(frame, stamp_ns)) return CanStatus::kOk;
      const int rc = wait_fd(event_fd_.get(), POLLIN, deadline);
      if (rc == 0) return pop(frame, stamp_ns) ? CanStatus::kOk : CanStatus::kTimeout;
      if (rc < 0) {
        count().io_errors.fetch_add(1, std::memory_order_relaxed);
        return CanStatus::kError;
      }
    }
  }

  CanStatus write_frame(const CanFrame& frame, const CanDeadline& /*deadline*/) override {
    const int64_t stamp = realtime_now_ns();
    std::lock_guard<std::mutex> lock(hub_->mutex);
    for (MemMember* member : hub_->members) {
      if (member != this) member->deliver(frame, stamp);
    }
    return CanStatus::kOk;
  }

 private:
  bool pop(CanFrame* frame, int64_t* stamp_ns) {
    std::lock_guard<std::mutex> lock(queue_mutex_);
    if (size_ == 0) return false;
    *frame = queue_[head_].frame;
    *stamp_ns = queue_[head_].stamp_ns;
    head_ = (head_ + 1) % queue_.size();
    --size_;
    if (size_ == 0) {
      uint64_t value = 0;
      if (::read(event_fd_.get(), &value, sizeof(value)) < 0 && errno != EAGAIN) {
        count().io_errors.fetch_add(1, std::memory_order_relaxed);
      }
    }
    return true;
  }

  std::shared_ptr<MemHub> hub_;
  UniqueFd event_fd_;
  std::mutex queue_mutex_;
  std::vector<QueuedFrame> queue_;  // ring buffer, allocated once
  std::size_t head_ = 0;
  std::size_t size_ = 0;
};

}  // namespace

std::size_t mem_bus_names() {
  std::lock_guard<std::mutex> lock(registry_mutex());
  return registry().size();
}

std::unique_ptr<CanBus> open_mem_bus(const std::string& uri, const std::string& name,
                                     const CanBusOptions& options) {
  UniqueFd event_fd(::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC));
  if (!event_fd.valid()) {
    throw std::runtime_error(uri + ": eventfd failed: " + errno_text(errno));
  }
  std::shared_ptr<MemHub> hub;
  {
    std::lock_guard<std::mutex> lock(registry_mutex());
    auto& names = registry();
    for (auto it = names.begin(); it != names.end();) {
      it = it->second.expired() ? names.erase(it) : std::next(it);
    }
    auto& entry = names[name];
    hub = entry.lock();
    if (!hub) {
      hub = std::make_shared<MemHub>();
      entry = hub;
    }
  }
  return std::make_unique<MemMember>(uri, std::move(hub), std::move(event_fd),
                                     options.mem_queue_frames);
}

}  // namespace mpog::hw::internal
