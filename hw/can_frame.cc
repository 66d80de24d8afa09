#include "hw/can_frame.h"

#include <linux/can.h>
#include <linux/can/error.h>

#include <algorithm>
#include <cstring>

namespace mpog::hw {

static_assert(kCanEffFlag == CAN_EFF_FLAG && kCanRtrFlag == CAN_RTR_FLAG &&
              kCanErrFlag == CAN_ERR_FLAG && kCanSffMask == CAN_SFF_MASK &&
              kCanEffMask == CAN_EFF_MASK && kCanErrMask == CAN_ERR_MASK &&
              kCanInvFilter == CAN_INV_FILTER);
static_assert(kCanErrTxTimeout == CAN_ERR_TX_TIMEOUT && kCanErrLostArb == CAN_ERR_LOSTARB &&
              kCanErrCrtl == CAN_ERR_CRTL && kCanErrProt == CAN_ERR_PROT &&
              kCanErrTrx == CAN_ERR_TRX && kCanErrAck == CAN_ERR_ACK &&
              kCanErrBusOff == CAN_ERR_BUSOFF && kCanErrBusError == CAN_ERR_BUSERROR &&
              kCanErrRestarted == CAN_ERR_RESTARTED && kCanErrCnt == CAN_ERR_CNT);
static_assert(kCanErrCrtlRxWarning == CAN_ERR_CRTL_RX_WARNING &&
              kCanErrCrtlTxWarning == CAN_ERR_CRTL_TX_WARNING &&
              kCanErrCrtlRxPassive == CAN_ERR_CRTL_RX_PASSIVE &&
              kCanErrCrtlTxPassive == CAN_ERR_CRTL_TX_PASSIVE &&
              kCanErrCrtlActive == CAN_ERR_CRTL_ACTIVE);
static_assert(kCanMaxDlc == CAN_MAX_DLEN);

bool operator==(const CanFrame& a, const CanFrame& b) {
  if (a.id != b.id || a.dlc != b.dlc) return false;
  const std::size_t n = std::min<std::size_t>(a.dlc, kCanMaxDlc);
  return std::equal(a.data.begin(), a.data.begin() + n, b.data.begin());
}

bool is_valid(const CanFrame& frame) {
  if (frame.dlc > kCanMaxDlc) return false;
  if (frame.error()) return (frame.id & ~(kCanErrFlag | kCanErrMask)) == 0;
  const uint32_t id_mask = frame.extended() ? kCanEffMask : kCanSffMask;
  return (frame.id & ~(kCanEffFlag | kCanRtrFlag) & ~id_mask) == 0;
}

namespace {
CanFrame make_frame(uint32_t id, const uint8_t* data, uint8_t size) {
  CanFrame frame;
  frame.id = id;
  frame.dlc = std::min(size, kCanMaxDlc);
  if (data != nullptr && frame.dlc > 0) std::memcpy(frame.data.data(), data, frame.dlc);
  return frame;
}
}  // namespace

CanFrame make_standard_frame(uint32_t id, const uint8_t* data, uint8_t size) {
  return make_frame(id & kCanSffMask, data, size);
}

CanFrame make_extended_frame(uint32_t id, const uint8_t* data, uint8_t size) {
  return make_frame((id & kCanEffMask) | kCanEffFlag, data, size);
}

void to_linux(const CanFrame& frame, struct can_frame* out) {
  std::memset(out, 0, sizeof(*out));
  out->can_id = frame.id;
  out->can_dlc = std::min(frame.dlc, kCanMaxDlc);
  std::memcpy(out->data, frame.data.data(), sizeof(out->data));
}

CanFrame from_linux(const struct can_frame& in) {
  CanFrame frame;
  frame.id = in.can_id;
  frame.dlc = std::min<uint8_t>(in.can_dlc, kCanMaxDlc);
  std::memcpy(frame.data.data(), in.data, frame.data.size());
  return frame;
}

bool filters_match(const CanFilter* filters, std::size_t count, uint32_t rx_id) {
  if ((rx_id & kCanErrFlag) != 0) return false;  // error frames go through the error filter only
  for (std::size_t i = 0; i < count; ++i) {
    // As the kernel (net/can/af_can.c): the mask keeps the id bits, EFF and RTR; the filter id is
    // compared under the mask; kCanInvFilter inverts the match.
    const uint32_t mask = filters[i].mask & (kCanEffMask | kCanEffFlag | kCanRtrFlag);
    const uint32_t want = filters[i].id & mask;
    const bool inverted = (filters[i].id & kCanInvFilter) != 0;
    const bool equal = (rx_id & mask) == want;
    if (equal != inverted) return true;
  }
  return false;
}

const char* to_string(BusState state) {
  switch (state) {
    case BusState::kErrorActive:
      return "error-active";
    case BusState::kErrorWarning:
      return "error-warning";
    case BusState::kErrorPassive:
      return "error-passive";
    case BusState::kBusOff:
      return "bus-off";
  }
  return "unknown";
}

bool apply_error_frame(const CanFrame& frame, BusErrorState* state) {
  if (!frame.error()) return false;
  const uint32_t classes = frame.id & kCanErrMask;
  const uint8_t dlc = std::min(frame.dlc, kCanMaxDlc);
  state->last_error_classes = classes;
  if ((classes & kCanErrCnt) != 0 && dlc >= 8) {
    state->tx_error_counter = frame.data[6];
    state->rx_error_counter = frame.data[7];
  }
  if ((classes & kCanErrRestarted) != 0) state->state = BusState::kErrorActive;
  if ((classes & kCanErrCrtl) != 0 && dlc >= 2 && state->state != BusState::kBusOff) {
    const uint8_t crtl = frame.data[1];
    if ((crtl & (kCanErrCrtlRxPassive | kCanErrCrtlTxPassive)) != 0) {
      state->state = BusState::kErrorPassive;
    } else if ((crtl & (kCanErrCrtlRxWarning | kCanErrCrtlTxWarning)) != 0) {
      state->state = BusState::kErrorWarning;
    } else if ((crtl & kCanErrCrtlActive) != 0) {
      state->state = BusState::kErrorActive;
    }
  }
  if ((classes & kCanErrBusOff) != 0) {
    state->state = BusState::kBusOff;
    return true;
  }
  return false;
}

}  // namespace mpog::hw
