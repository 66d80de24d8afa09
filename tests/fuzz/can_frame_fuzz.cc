// Raw CAN frames from hostile bytes into both ends of a car's bus (vesc_ends.h: the plant's
// emulated VESC and the tracker's VESC client, the tracker ticking and checked by the motor
// oracle). The input is a sequence of 14-byte records: [gap in ms][id, u32 LE, with the EFF / RTR /
// ERR flags][dlc, unchecked: > 8 too][8 data bytes]; a short last record is zero-filled.
#include "hw/can_frame.h"
#include "hw/vesc.h"
#include "tests/fuzz/fuzz_target.h"
#include "tests/fuzz/vesc_ends.h"

namespace {

using namespace mpog;
namespace vesc = mpog::hw::vesc;

constexpr std::size_t kRecord = 14;
constexpr std::size_t kMaxRecords = 64;

void put_frame(mpog::fuzz::Input* out, uint8_t gap_ms, const hw::CanFrame& f) {
  out->push_back(gap_ms);
  mpog::fuzz::put(out, f.id);
  out->push_back(f.dlc);
  out->insert(out->end(), f.data.begin(), f.data.end());
}

}  // namespace

std::vector<mpog::fuzz::Input> mpog::fuzz::seeds() {
  // What car 0's bus carries: its tracker's commands and its VESC's status frames.
  const uint8_t id = car0_vesc_id();
  std::vector<Input> out;
  Input drive, feedback;
  hw::CanFrame f;
  for (int k = 0; k < 6; ++k) {
    vesc::encode_set_rpm(id, 2000.0 + 500.0 * k, &f);
    put_frame(&drive, 10, f);
    vesc::encode_set_servo_pos(id, 0.5 + 0.02 * k, 0, &f);
    put_frame(&drive, 0, f);
    vesc::encode_status(id, vesc::Status{1000.0 * k, 2.0, 0.1}, &f);
    put_frame(&feedback, 20, f);
  }
  vesc::encode_set_current(id, 5.0, &f);
  put_frame(&drive, 10, f);
  vesc::encode_set_current_brake(id, 10.0, &f);
  put_frame(&drive, 10, f);
  vesc::encode_set_duty(id, 0.2, &f);
  put_frame(&drive, 10, f);
  vesc::encode_status_4(id, vesc::Status4{40.0, 50.0, 1.0, 2.0}, &f);
  put_frame(&feedback, 5, f);
  vesc::encode_status_5(id, vesc::Status5{100, 12.0}, &f);
  put_frame(&feedback, 5, f);
  out.push_back(drive);
  out.push_back(feedback);
  return out;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  mpog::fuzz::VescEnds ends;
  const std::size_t records = std::min((size + kRecord - 1) / kRecord, kMaxRecords);
  for (std::size_t r = 0; r < records; ++r) {
    mpog::fuzz::ByteReader in(data + r * kRecord, std::min(kRecord, size - r * kRecord));
    const int64_t gap_ns = static_cast<int64_t>(in.take<uint8_t>()) * 1'000'000;
    hw::CanFrame f;
    f.id = in.take<uint32_t>();
    f.dlc = in.take<uint8_t>();
    for (uint8_t& b : f.data) b = in.take<uint8_t>();
    ends.deliver(f, gap_ns);
  }
  return 0;
}
