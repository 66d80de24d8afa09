#include "common/dds/topic_core.h"

#include <spdlog/spdlog.h>

#include <condition_variable>
#include <fastdds/dds/core/status/StatusMask.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <utility>

#include "common/check.h"
#include "common/dds/participant_impl.h"
#include "common/dds/topic_type.h"

namespace mpog::dds::internal {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;
using Clock = std::chrono::steady_clock;

namespace {

template <class Qos>
QosSummary summarize(const Qos& qos) {
  QosSummary s;
  s.reliable = qos.reliability().kind == fdds::RELIABLE_RELIABILITY_QOS;
  s.transient_local = qos.durability().kind == fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
  s.keep_all = qos.history().kind == fdds::KEEP_ALL_HISTORY_QOS;
  s.history_depth = qos.history().depth;
  const auto& period = qos.deadline().period;
  s.deadline_ns = period.is_infinite() ? -1 : period.to_ns();
  return s;
}

// Matched counts are polled: discovery is rare and a 1 ms poll is far below its latency.
template <class CountFn>
bool poll_until(int count, std::chrono::nanoseconds timeout, CountFn matched) {
  const Clock::time_point deadline = Clock::now() + timeout;
  while (matched() < count) {
    if (Clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return true;
}

void check_topic_name(const std::string& topic) {
  MPOG_THROW_UNLESS(!topic.empty(), "DDS topic name must not be empty");
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// WriterCore

struct WriterCore::Impl {
  ParticipantImpl* participant = nullptr;
  std::string topic_name;
  ParticipantImpl::TopicUse topic;
  fdds::DataWriter* writer = nullptr;
};

WriterCore::WriterCore(Participant* participant, const std::string& topic,
                       fdds::TopicDataType* type, const std::string& profile)
    : impl_(std::make_unique<Impl>()) {
  std::unique_ptr<fdds::TopicDataType> owned(type);
  MPOG_DEMAND(participant != nullptr && owned != nullptr);
  check_topic_name(topic);
  ParticipantImpl* p = participant->impl_.get();
  fdds::DataWriterQos qos;
  MPOG_THROW_UNLESS(
      p->publisher->get_datawriter_qos_from_profile(profile, qos) == ReturnCode_t::RETCODE_OK,
      "unknown DDS data writer profile '" << profile << "' for topic '" << topic << "' in '"
                                          << p->profiles_file << "'");
  impl_->participant = p;
  impl_->topic_name = topic;
  impl_->topic = p->acquire_topic(topic, std::move(owned));
  impl_->writer =
      p->publisher->create_datawriter(impl_->topic.topic, qos, nullptr, fdds::StatusMask::none());
  if (impl_->writer == nullptr) {
    p->release_topic(impl_->topic.topic);
    p->refused("a data writer on topic '" + topic + "' with profile '" + profile + "'");
  }
}

WriterCore::WriterCore(WriterCore&&) noexcept = default;

WriterCore::~WriterCore() {
  if (!impl_) return;  // moved from
  {
    // Deleting the writer unregisters its instances, which computes keys.
    std::unique_lock<std::mutex> lock;
    if (impl_->topic.key_lock != nullptr) {
      lock = std::unique_lock<std::mutex>(*impl_->topic.key_lock);
    }
    impl_->participant->publisher->delete_datawriter(impl_->writer);
  }
  impl_->participant->release_topic(impl_->topic.topic);
}

bool WriterCore::write(const void* sample) {
  // DataWriter::write takes a non-const pointer but only reads the sample.
  void* data = const_cast<void*>(sample);
  if (impl_->topic.key_lock == nullptr) return impl_->writer->write(data);
  const std::lock_guard<std::mutex> lock(*impl_->topic.key_lock);
  return impl_->writer->write(data);
}

bool WriterCore::wait_for_acknowledgments(std::chrono::nanoseconds timeout) {
  const int64_t ns = timeout.count();
  const eprosima::fastrtps::Duration_t wait(static_cast<int32_t>(ns / 1000000000),
                                            static_cast<uint32_t>(ns % 1000000000));
  return impl_->writer->wait_for_acknowledgments(wait) == ReturnCode_t::RETCODE_OK;
}

int WriterCore::matched_count() const {
  fdds::PublicationMatchedStatus status;
  impl_->writer->get_publication_matched_status(status);
  return status.current_count;
}

bool WriterCore::wait_for_matched(int count, std::chrono::nanoseconds timeout) const {
  return poll_until(count, timeout, [this] { return matched_count(); });
}

QosSummary WriterCore::qos() const {
  return summarize(impl_->writer->get_qos());
}

const std::string& WriterCore::topic() const {
  return impl_->topic_name;
}

// ---------------------------------------------------------------------------------------------
// ReaderCore

struct ReaderCore::Impl final : public fdds::DataReaderListener {
  // Called on a Fast DDS receive thread, with the reader's own lock held, after the sample is in
  // the reader's history: counts the arrival and wakes wait(). wait() never calls into the reader
  // while holding `mutex` (that order would deadlock against this one).
  void on_data_available(fdds::DataReader*) override {
    {
      const std::lock_guard<std::mutex> lock(mutex);
      ++arrivals;
    }
    available.notify_all();
  }

  ParticipantImpl* participant = nullptr;
  std::string topic_name;
  ParticipantImpl::TopicUse topic;
  fdds::DataReader* reader = nullptr;
  fdds::SampleInfo info;
  std::mutex mutex;  // guards arrivals
  std::condition_variable available;
  uint64_t arrivals = 0;
  uint64_t malformed = 0;
  Clock::time_point last_malformed_log{};
  uint64_t unlogged_malformed = 0;
};

ReaderCore::ReaderCore(Participant* participant, const std::string& topic,
                       fdds::TopicDataType* type, const std::string& profile)
    : impl_(std::make_unique<Impl>()) {
  std::unique_ptr<fdds::TopicDataType> owned(type);
  MPOG_DEMAND(participant != nullptr && owned != nullptr);
  check_topic_name(topic);
  ParticipantImpl* p = participant->impl_.get();
  fdds::DataReaderQos qos;
  MPOG_THROW_UNLESS(
      p->subscriber->get_datareader_qos_from_profile(profile, qos) == ReturnCode_t::RETCODE_OK,
      "unknown DDS data reader profile '" << profile << "' for topic '" << topic << "' in '"
                                          << p->profiles_file << "'");
  impl_->participant = p;
  impl_->topic_name = topic;
  impl_->topic = p->acquire_topic(topic, std::move(owned));
  impl_->reader = p->subscriber->create_datareader(impl_->topic.topic, qos, impl_.get(),
                                                   fdds::StatusMask::data_available());
  if (impl_->reader == nullptr) {
    p->release_topic(impl_->topic.topic);
    p->refused("a data reader on topic '" + topic + "' with profile '" + profile + "'");
  }
}

ReaderCore::ReaderCore(ReaderCore&&) noexcept = default;

ReaderCore::~ReaderCore() {
  if (!impl_) return;  // moved from
  impl_->reader->set_listener(nullptr);
  impl_->participant->subscriber->delete_datareader(impl_->reader);
  impl_->participant->release_topic(impl_->topic.topic);
}

bool ReaderCore::take_next(void* sample) {
  while (true) {
    deserialize_failed() = false;
    if (impl_->reader->take_next_sample(sample, &impl_->info) != ReturnCode_t::RETCODE_OK) {
      return false;
    }
    if (deserialize_failed()) {
      ++impl_->malformed;
      ++impl_->unlogged_malformed;
      const Clock::time_point now = Clock::now();
      if (impl_->malformed == 1 || now - impl_->last_malformed_log >= std::chrono::seconds(1)) {
        spdlog::warn(
            "topic {}: {} malformed sample(s) dropped ({} so far): the payload does not "
            "deserialise",
            impl_->topic_name, impl_->unlogged_malformed, impl_->malformed);
        impl_->last_malformed_log = now;
        impl_->unlogged_malformed = 0;
      }
      continue;
    }
    if (impl_->info.valid_data) return true;
  }
}

uint64_t ReaderCore::malformed_samples() const {
  return impl_->malformed;
}

std::array<uint8_t, 16> ReaderCore::last_writer() const {
  std::array<uint8_t, 16> id{};
  const auto& guid = impl_->info.sample_identity.writer_guid();
  for (int i = 0; i < 12; ++i) id[static_cast<std::size_t>(i)] = guid.guidPrefix.value[i];
  for (int i = 0; i < 4; ++i) id[static_cast<std::size_t>(12 + i)] = guid.entityId.value[i];
  return id;
}

int64_t ReaderCore::last_source_timestamp_ns() const {
  const auto& t = impl_->info.source_timestamp;
  return t.seconds() < 0 ? -1 : t.to_ns();
}

bool ReaderCore::wait(std::chrono::nanoseconds timeout) {
  // A sample that arrived before `seen` was read is in the history (unread count); one arriving
  // later changes `arrivals`. Either way no wake-up is lost.
  uint64_t seen = 0;
  {
    const std::lock_guard<std::mutex> lock(impl_->mutex);
    seen = impl_->arrivals;
  }
  if (impl_->reader->get_unread_count() > 0) return true;
  std::unique_lock<std::mutex> lock(impl_->mutex);
  return impl_->available.wait_for(lock, timeout, [&] { return impl_->arrivals != seen; });
}

int ReaderCore::matched_count() const {
  fdds::SubscriptionMatchedStatus status;
  impl_->reader->get_subscription_matched_status(status);
  return status.current_count;
}

bool ReaderCore::wait_for_matched(int count, std::chrono::nanoseconds timeout) const {
  return poll_until(count, timeout, [this] { return matched_count(); });
}

int64_t ReaderCore::deadline_missed_count() const {
  fdds::RequestedDeadlineMissedStatus status;
  impl_->reader->get_requested_deadline_missed_status(status);
  return status.total_count;
}

QosSummary ReaderCore::qos() const {
  return summarize(impl_->reader->get_qos());
}

const std::string& ReaderCore::topic() const {
  return impl_->topic_name;
}

}  // namespace mpog::dds::internal
