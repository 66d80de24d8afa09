// The non-template core of Publisher<T> and Subscriber<T>: one DataWriter or DataReader, handled
// through void* samples and the type's TopicDataType (from TopicType<T>::create()), so that Fast
// DDS is included only by topic_core.cc. Use publisher.h and subscriber.h; these classes are their
// implementation.
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include "common/dds/participant.h"
#include "common/dds/topic_type.h"

namespace mpog::dds {

// The QoS an endpoint ended up with (its profile as Fast DDS applied it): for tests and the
// monitor.
struct QosSummary {
  bool reliable = false;
  bool transient_local = false;
  bool keep_all = false;
  int history_depth = 0;
  int64_t deadline_ns = -1;  // -1: no deadline
};

namespace internal {

class WriterCore {
 public:
  // Takes ownership of `type`. Throws std::invalid_argument naming the topic or the profile for an
  // empty topic name, an unknown data writer profile, or a topic that exists with another type;
  // std::runtime_error when Fast DDS refuses to create the writer.
  WriterCore(Participant* participant, const std::string& topic,
             eprosima::fastdds::dds::TopicDataType* type, const std::string& profile);
  ~WriterCore();
  WriterCore(const WriterCore&) = delete;
  WriterCore& operator=(const WriterCore&) = delete;
  WriterCore(WriterCore&&) noexcept;  // the moved-from core is empty: destroy it only
  WriterCore& operator=(WriterCore&&) = delete;

  // `sample` points to the type's C++ object. False when Fast DDS did not accept it.
  bool write(const void* sample);
  // Blocks until every matched reliable reader acknowledged every sample written, or `timeout`
  // passed: true in the first case (and at once for best-effort writers).
  bool wait_for_acknowledgments(std::chrono::nanoseconds timeout);
  int matched_count() const;
  bool wait_for_matched(int count, std::chrono::nanoseconds timeout) const;
  QosSummary qos() const;
  const std::string& topic() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

class ReaderCore {
 public:
  // As WriterCore, with a data reader profile.
  ReaderCore(Participant* participant, const std::string& topic,
             eprosima::fastdds::dds::TopicDataType* type, const std::string& profile);
  ~ReaderCore();
  ReaderCore(const ReaderCore&) = delete;
  ReaderCore& operator=(const ReaderCore&) = delete;
  ReaderCore(ReaderCore&&) noexcept;  // the moved-from core is empty: destroy it only
  ReaderCore& operator=(ReaderCore&&) = delete;

  // Takes the oldest unread sample into *sample (the type's C++ object): true when one was taken.
  // Samples that only announce an instance state change (a writer gone, an instance disposed)
  // carry no data; they are taken and skipped. A sample whose payload does not deserialise
  // (deserialize_failed(), topic_type.h) is taken, counted in malformed_samples(), logged
  // (rate-limited) and dropped.
  bool take_next(void* sample);
  uint64_t malformed_samples() const;
  // The GUID of the writer of the sample take_next last returned (guid prefix, then entity id).
  std::array<uint8_t, 16> last_writer() const;
  // The writer's source timestamp of that sample (ns since the epoch; -1: none).
  int64_t last_source_timestamp_ns() const;
  // Blocks until an unread sample is available or `timeout` has passed; true in the first case.
  bool wait(std::chrono::nanoseconds timeout);
  int matched_count() const;
  bool wait_for_matched(int count, std::chrono::nanoseconds timeout) const;
  // Requested-deadline misses since creation (per instance and period; see deploy/dds/README.md).
  int64_t deadline_missed_count() const;
  QosSummary qos() const;
  const std::string& topic() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace internal
}  // namespace mpog::dds
