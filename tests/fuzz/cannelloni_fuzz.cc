// cannelloni datagrams from hostile bytes, decoded as the udp:// bus decodes each datagram it
// reads (hw/udp_bus.cc: cannelloni::parse into a buffer of kMaxFramesPerDatagram frames; a
// malformed datagram is dropped whole), then every frame into both ends of a car's bus
// (vesc_ends.h: the plant's emulated VESC and the tracker, checked by the motor oracle), 1 ms
// apart. Properties: a datagram that parses holds at most its announced count of frames, each
// with dlc <= 8; a malformed one yields no frame; the ends' properties.
#include <vector>

#include "hw/cannelloni.h"
#include "hw/vesc.h"
#include "tests/fuzz/fuzz_target.h"
#include "tests/fuzz/vesc_ends.h"

namespace {

using namespace mpog;
namespace cannelloni = mpog::hw::cannelloni;
namespace vesc = mpog::hw::vesc;
using mpog::fuzz::require;

}  // namespace

std::vector<mpog::fuzz::Input> mpog::fuzz::seeds() {
  const uint8_t id = car0_vesc_id();
  std::vector<hw::CanFrame> frames(5);
  vesc::encode_set_rpm(id, 3000.0, &frames[0]);
  vesc::encode_set_servo_pos(id, 0.55, 0, &frames[1]);
  vesc::encode_status(id, vesc::Status{3000.0, 2.0, 0.1}, &frames[2]);
  vesc::encode_set_current_brake(id, 8.0, &frames[3]);
  frames[4] = hw::make_standard_frame(0x123, nullptr, 0);
  std::vector<Input> out;
  for (std::size_t n : {std::size_t{1}, std::size_t{2}, frames.size()}) {
    Input d(cannelloni::encoded_size(frames.data(), n));
    cannelloni::encode(frames.data(), n, static_cast<uint8_t>(n), d.data(), d.size());
    out.push_back(d);
  }
  return out;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  static std::vector<hw::CanFrame> frames(cannelloni::kMaxFramesPerDatagram);  // the bus's buffer
  const cannelloni::ParseResult r = cannelloni::parse(data, size, frames.data(), frames.size());
  if (r.status != cannelloni::ParseStatus::kOk) {
    require(r.frames == 0, "a malformed datagram yields no frame");
    return 0;
  }
  require(r.frames <= r.count, "no more frames than the header announces");
  mpog::fuzz::VescEnds ends;
  for (std::size_t k = 0; k < r.frames && k < 256; ++k) {
    require(frames[k].dlc <= 8, "a parsed frame with dlc > 8");
    ends.deliver(frames[k], 1'000'000);
  }
  return 0;
}
