#include "common/dds/raw_topic.h"

#include <fastdds/rtps/common/SerializedPayload.h>

#include <cstring>
#include <fastdds/dds/topic/TopicDataType.hpp>
#include <memory>

namespace mpog::dds {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::rtps::InstanceHandle_t;
using eprosima::fastrtps::rtps::SerializedPayload_t;

namespace {

// Decodes `cdr` into a fresh sample of `type`; calls use(sample) when it decodes.
template <class Use>
bool with_decoded(fdds::TopicDataType* type, const std::vector<uint8_t>& cdr, Use use) {
  if (cdr.size() < 4 || cdr.size() > type->m_typeSize) return false;
  SerializedPayload_t payload(static_cast<uint32_t>(cdr.size()));
  std::memcpy(payload.data, cdr.data(), cdr.size());
  payload.length = static_cast<uint32_t>(cdr.size());
  void* sample = type->createData();
  bool ok = false;
  try {
    ok = type->deserialize(&payload, sample);
    if (ok) {
      // Encoding the decoded sample again must give the payload's length: a payload cut short
      // fails to decode, one with bytes beyond its sample (another type's) is caught here.
      SerializedPayload_t again(type->m_typeSize);
      ok = type->serialize(sample, &again) && again.length == payload.length;
    }
    if (ok) use(sample);
  } catch (...) {
    ok = false;
  }
  type->deleteData(sample);
  return ok;
}

class RawType final : public fdds::TopicDataType {
 public:
  RawType(fdds::TopicDataType* type, RawKey key) : type_(type), key_(key) {
    setName(type_->getName());
    m_typeSize = type_->m_typeSize;
    m_isGetKeyDefined = type_->m_isGetKeyDefined;
    // As the typed endpoints of the topic types (idl/CMakeLists.txt, NO_WIRE_TYPEOBJECT): match
    // by type name only.
    auto_fill_type_object(false);
    auto_fill_type_information(false);
  }

  bool serialize(void* data, SerializedPayload_t* payload) override {
    const auto* s = static_cast<const RawSample*>(data);
    if (s->cdr.size() < 4 || s->cdr.size() > payload->max_size) return false;
    std::memcpy(payload->data, s->cdr.data(), s->cdr.size());
    payload->length = static_cast<uint32_t>(s->cdr.size());
    payload->encapsulation = s->cdr[1] == 0 ? CDR_BE : CDR_LE;
    return true;
  }

  bool deserialize(SerializedPayload_t* payload, void* data) override {
    auto* s = static_cast<RawSample*>(data);
    s->cdr.assign(payload->data, payload->data + payload->length);
    return true;
  }

  std::function<uint32_t()> getSerializedSizeProvider(void* data) override {
    return [data]() { return static_cast<uint32_t>(static_cast<RawSample*>(data)->cdr.size()); };
  }

  void* createData() override { return new RawSample(); }
  void deleteData(void* data) override { delete static_cast<RawSample*>(data); }

  bool getKey(void* data, InstanceHandle_t* handle, bool force_md5) override {
    if (!m_isGetKeyDefined) return false;
    bool ok = false;
    with_decoded(type_.get(), static_cast<RawSample*>(data)->cdr,
                 [&](void* sample) { ok = type_->getKey(sample, handle, force_md5); });
    if (!ok && key_ == RawKey::kLenient) {
      for (int i = 0; i < 16; ++i) handle->value[i] = 0xFF;
      return true;
    }
    return ok;
  }

 private:
  std::unique_ptr<fdds::TopicDataType> type_;
  RawKey key_;
};

}  // namespace

fdds::TopicDataType* make_raw_type(fdds::TopicDataType* type, RawKey key) {
  return new RawType(type, key);
}

RawChecker::RawChecker(fdds::TopicDataType* type) : type_(type) {}

RawChecker::~RawChecker() {
  delete type_;
}

bool RawChecker::decodes(const std::vector<uint8_t>& cdr) const {
  return with_decoded(type_, cdr, [](void*) {});
}

}  // namespace mpog::dds
