// libFuzzer target for the decoders of untrusted bytes: every VESC decoder on a frame built from
// arbitrary bytes (including dlc > 8 and every flag), the cannelloni datagram parser, and the
// properties that must hold: no crash, no out-of-bounds read, decode(encode(x)) within one
// quantisation step, parse(encode(parse(bytes))) == parse(bytes).
//
// Built two ways (tests/fuzz/CMakeLists.txt, mpog_fuzz_target): with fuzz_driver.cc as the ctest
// vesc_fuzz_smoke, and, in the "fuzz" preset, as a real libFuzzer binary.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "hw/can_frame.h"
#include "hw/cannelloni.h"
#include "hw/vesc.h"
#include "tests/fuzz/fuzz_target.h"

namespace {

using mpog::hw::CanFrame;
namespace vesc = mpog::hw::vesc;
namespace cannelloni = mpog::hw::cannelloni;

void require(bool condition) {
  mpog::fuzz::require(condition, "a VESC / cannelloni codec property");
}

std::vector<uint8_t> frame_bytes(const CanFrame& f) {
  std::vector<uint8_t> out(13);
  std::memcpy(out.data(), &f.id, 4);
  out[4] = f.dlc;
  std::memcpy(out.data() + 5, f.data.data(), 8);
  return out;
}

CanFrame frame_from(const uint8_t* data, std::size_t size) {
  CanFrame f;
  if (size >= 4) std::memcpy(&f.id, data, 4);
  if (size >= 5) f.dlc = data[4];  // deliberately unchecked: decoders must reject dlc > 8
  if (size > 5) std::memcpy(f.data.data(), data + 5, std::min<std::size_t>(size - 5, 8));
  return f;
}

void check_decoders(const CanFrame& f, uint8_t controller_id) {
  const auto s = vesc::decode_status(f, controller_id);
  const auto s4 = vesc::decode_status_4(f, controller_id);
  const auto s5 = vesc::decode_status_5(f, controller_id);
  const auto fb = vesc::decode_feedback(f, controller_id);
  const auto cmd = vesc::decode_command(f, controller_id);
  const bool any_status = s.ok() || s4.ok() || s5.ok();
  require(fb.ok() == any_status);
  require(!(s.ok() && s4.ok()) && !(s.ok() && s5.ok()) && !(s4.ok() && s5.ok()));
  require(!(cmd.ok() && any_status));
  if (s.ok()) {
    require(std::isfinite(s.value.erpm) && std::fabs(s.value.current_a) <= 3276.8 &&
            std::fabs(s.value.duty) <= 32.768);
    // Re-encoding a decoded status gives the same bytes.
    CanFrame again;
    require(vesc::encode_status(controller_id, s.value, &again));
    require(again == f);
  }
  if (cmd.ok()) {
    require(std::isfinite(cmd.value.value));
    require(cmd.value.target_id == controller_id || cmd.value.target_id == vesc::kBroadcastId);
  }
  (void)vesc::describe(f);
}

void check_cannelloni(const uint8_t* data, std::size_t size) {
  static std::vector<CanFrame> frames(cannelloni::kMaxFramesPerDatagram);
  const cannelloni::ParseResult r = cannelloni::parse(data, size, frames.data(), frames.size());
  if (r.status != cannelloni::ParseStatus::kOk) {
    require(r.frames == 0);
    return;
  }
  require(r.frames + r.fd_frames_skipped == r.count);
  for (std::size_t i = 0; i < r.frames; ++i) require(frames[i].dlc <= 8);
  if (r.fd_frames_skipped > 0) return;  // FD frames are not re-encoded: no byte-level property
  // Classic only: re-encoding reproduces the datagram byte for byte.
  std::vector<uint8_t> again(cannelloni::encoded_size(frames.data(), r.frames));
  require(cannelloni::encode(frames.data(), r.frames, r.seq_no, again.data(), again.size()) ==
          size);
  require(std::memcmp(again.data(), data, size) == 0);
}

void check_round_trips(const uint8_t* data, std::size_t size) {
  if (size < 10) return;
  double value = 0.0;
  std::memcpy(&value, data + 1, sizeof(value));
  const uint8_t id = data[0] == vesc::kBroadcastId ? 0 : data[0];
  if (!std::isfinite(value)) {
    CanFrame f;
    require(!vesc::encode_set_rpm(id, value, &f) && !vesc::encode_set_servo_pos(id, value, 0, &f));
    return;
  }
  if (std::fabs(value) > 1e4) value = std::fmod(value, 1e4);
  CanFrame f;
  require(vesc::encode_set_current(id, value, &f));
  const auto d = vesc::decode_command(f, id);
  require(d.ok() && d.value.kind == vesc::CommandKind::kCurrent);
  require(std::fabs(d.value.value - value) <= 0.5 / vesc::kCurrentScale + 1e-9);
  require(vesc::encode_set_servo_pos(id, value, data[9], &f));
  const auto servo = vesc::decode_command(f, id);
  require(servo.ok() && servo.value.value >= 0.0 && servo.value.value <= 1.0);
}

}  // namespace

// Valid VESC frames (as the 13 bytes frame_from reads) and a cannelloni datagram, plus the edge
// cases of the old driver: a header announcing 0xFFFF frames, an FD frame, the largest datagram.
std::vector<mpog::fuzz::Input> mpog::fuzz::seeds() {
  std::vector<Input> out;
  CanFrame f;
  vesc::encode_set_current(23, 51.0, &f);
  out.push_back(frame_bytes(f));
  vesc::encode_set_servo_pos(23, 0.53, 1, &f);
  out.push_back(frame_bytes(f));
  vesc::encode_status(23, vesc::Status{4614.0, 3.0, 0.2}, &f);
  out.push_back(frame_bytes(f));
  vesc::encode_status_4(23, vesc::Status4{40.0, 50.0, 1.0, 2.0}, &f);
  out.push_back(frame_bytes(f));
  vesc::encode_status_5(23, vesc::Status5{100, 16.0}, &f);
  out.push_back(frame_bytes(f));
  const CanFrame frames[2] = {f, mpog::hw::make_standard_frame(0x123, nullptr, 0)};
  Input d(cannelloni::encoded_size(frames, 2));
  cannelloni::encode(frames, 2, 5, d.data(), d.size());
  out.push_back(d);
  out.push_back({2, 0, 0, 0xFF, 0xFF});
  out.push_back({2, 0, 0, 0, 1, 0x80, 0, 0x01, 0x17, 0xFF});
  Input big(cannelloni::kMaxDatagramSize, 0);
  big[0] = 2;
  out.push_back(big);
  return out;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  const CanFrame f = frame_from(data, size);
  const uint8_t controller_id = size > 13 ? data[13] : static_cast<uint8_t>(f.id & 0xFF);
  check_decoders(f, controller_id);
  check_decoders(f, static_cast<uint8_t>(f.id & 0xFF));
  mpog::hw::BusErrorState state;
  mpog::hw::apply_error_frame(f, &state);
  (void)mpog::hw::filters_match(mpog::hw::accept_all_filters(), f.id);
  check_cannelloni(data, size);
  check_round_trips(data, size);
  return 0;
}
