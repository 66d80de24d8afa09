// A classic CAN frame (CAN 2.0A/B, up to 8 data bytes) with the kernel's id conventions,
// kernel-style receive filters, and the interpretation of error frames (bus state, error counters).
// Pure code: no I/O, no allocation. The id layout is linux/can.h's, so a CanFrame converts to and
// from `struct can_frame` bit for bit (to_linux / from_linux).
#pragma once

#include <array>
#include <cstdint>
#include <vector>

struct can_frame;  // linux/can.h

namespace mpog::hw {

// Flags and masks in CanFrame::id, with linux/can.h's values.
inline constexpr uint32_t kCanEffFlag = 0x80000000U;  // 29-bit extended id
inline constexpr uint32_t kCanRtrFlag = 0x40000000U;  // remote transmission request
inline constexpr uint32_t kCanErrFlag = 0x20000000U;  // error frame (received from the driver)
inline constexpr uint32_t kCanSffMask = 0x000007FFU;
inline constexpr uint32_t kCanEffMask = 0x1FFFFFFFU;
inline constexpr uint32_t kCanErrMask = 0x1FFFFFFFU;    // error classes in an error frame's id
inline constexpr uint32_t kCanInvFilter = 0x20000000U;  // in CanFilter::id: invert the filter
inline constexpr uint8_t kCanMaxDlc = 8;

// Error classes in an error frame's id (linux/can/error.h).
inline constexpr uint32_t kCanErrTxTimeout = 0x001U;
inline constexpr uint32_t kCanErrLostArb = 0x002U;
inline constexpr uint32_t kCanErrCrtl = 0x004U;  // controller state in data[1]
inline constexpr uint32_t kCanErrProt = 0x008U;
inline constexpr uint32_t kCanErrTrx = 0x010U;
inline constexpr uint32_t kCanErrAck = 0x020U;
inline constexpr uint32_t kCanErrBusOff = 0x040U;
inline constexpr uint32_t kCanErrBusError = 0x080U;
inline constexpr uint32_t kCanErrRestarted = 0x100U;
inline constexpr uint32_t kCanErrCnt = 0x200U;  // TX/RX error counters in data[6], data[7]
// data[1] of a kCanErrCrtl frame.
inline constexpr uint8_t kCanErrCrtlRxWarning = 0x04;
inline constexpr uint8_t kCanErrCrtlTxWarning = 0x08;
inline constexpr uint8_t kCanErrCrtlRxPassive = 0x10;
inline constexpr uint8_t kCanErrCrtlTxPassive = 0x20;
inline constexpr uint8_t kCanErrCrtlActive = 0x40;

struct CanFrame {
  uint32_t id = 0;  // arbitration id | kCanEffFlag | kCanRtrFlag | kCanErrFlag
  uint8_t dlc = 0;  // 0..8 for a valid frame (decoders must still reject more: see is_valid)
  std::array<uint8_t, 8> data{};

  bool extended() const { return (id & kCanEffFlag) != 0; }
  bool remote() const { return (id & kCanRtrFlag) != 0; }
  bool error() const { return (id & kCanErrFlag) != 0; }
  // The 11- or 29-bit identifier without flags (the error classes for an error frame).
  uint32_t arbitration_id() const { return id & (extended() ? kCanEffMask : kCanSffMask); }
};

bool operator==(const CanFrame& a, const CanFrame& b);  // id, dlc and the first dlc data bytes
inline bool operator!=(const CanFrame& a, const CanFrame& b) {
  return !(a == b);
}

// dlc <= 8 and no id bits outside the standard (11-bit) or extended (29-bit) range.
bool is_valid(const CanFrame& frame);

// Builders; the id is masked to 11 / 29 bits, dlc to 8 (bytes beyond `size` are zero).
CanFrame make_standard_frame(uint32_t id, const uint8_t* data, uint8_t size);
CanFrame make_extended_frame(uint32_t id, const uint8_t* data, uint8_t size);

void to_linux(const CanFrame& frame, struct can_frame* out);
CanFrame from_linux(const struct can_frame& in);

// A kernel CAN_RAW_FILTER entry: a data frame with id `rx` passes when
// (rx & mask) == (id & mask), or != when kCanInvFilter is set in `id`. The mask may include
// kCanEffFlag and kCanRtrFlag to tell standard from extended and data from remote frames.
struct CanFilter {
  uint32_t id = 0;
  uint32_t mask = 0;
};

// The filter that passes every data frame (the kernel's default for a new socket).
inline std::vector<CanFilter> accept_all_filters() {
  return {CanFilter{0, 0}};
}
// An exact match on one extended (29-bit) id.
inline CanFilter extended_id_filter(uint32_t id) {
  return CanFilter{(id & kCanEffMask) | kCanEffFlag, kCanEffMask | kCanEffFlag | kCanRtrFlag};
}

// Kernel semantics: error frames never match data filters; an empty list passes nothing;
// otherwise a frame passes when any filter matches.
bool filters_match(const CanFilter* filters, std::size_t count, uint32_t rx_id);
inline bool filters_match(const std::vector<CanFilter>& filters, uint32_t rx_id) {
  return filters_match(filters.data(), filters.size(), rx_id);
}

// Bus state as the CAN controller reports it through error frames.
enum class BusState : uint8_t { kErrorActive, kErrorWarning, kErrorPassive, kBusOff };
const char* to_string(BusState state);

struct BusErrorState {
  BusState state = BusState::kErrorActive;
  uint8_t tx_error_counter = 0;  // from kCanErrCnt frames
  uint8_t rx_error_counter = 0;
  uint32_t last_error_classes = 0;  // error classes of the last error frame
};

// Applies one error frame to `state` (bus-off, restarted, controller warning/passive/active, error
// counters). Returns true when the frame reports bus-off. A non-error frame changes nothing.
bool apply_error_frame(const CanFrame& frame, BusErrorState* state);

}  // namespace mpog::hw
