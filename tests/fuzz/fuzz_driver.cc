// A main() for the fuzz target without libFuzzer: edge cases, then N seeded pseudo-random inputs
// (raw bytes, and mutated valid VESC frames and cannelloni datagrams) through
// LLVMFuzzerTestOneInput. The short run in the test suite (ctest vesc_fuzz_smoke); the long run is
// the libFuzzer binary of the "fuzz" preset.
//
//   vesc_fuzz_smoke [iterations, default 200000] [seed, default 1]
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <vector>

#include "hw/cannelloni.h"
#include "hw/vesc.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size);

namespace {

void run(const std::vector<uint8_t>& input) {
  LLVMFuzzerTestOneInput(input.data(), input.size());
}

std::vector<uint8_t> frame_bytes(const mpog::hw::CanFrame& f) {
  std::vector<uint8_t> out(13);
  std::memcpy(out.data(), &f.id, 4);
  out[4] = f.dlc;
  std::memcpy(out.data() + 5, f.data.data(), 8);
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  const long iterations = argc > 1 ? std::strtol(argv[1], nullptr, 10) : 200000;
  const unsigned long seed = argc > 2 ? std::strtoul(argv[2], nullptr, 10) : 1;
  std::mt19937_64 rng(seed);

  // Edge cases.
  run({});
  for (std::size_t n = 1; n <= 64; ++n) {
    run(std::vector<uint8_t>(n, 0x00));
    run(std::vector<uint8_t>(n, 0xFF));
  }
  run({2, 0, 0, 0xFF, 0xFF});
  run({2, 0, 0, 0, 1, 0x80, 0, 0x01, 0x17, 0xFF});
  std::vector<uint8_t> big(mpog::hw::cannelloni::kMaxDatagramSize, 0);
  big[0] = 2;
  run(big);

  // Valid VESC frames and datagrams to mutate.
  std::vector<std::vector<uint8_t>> seeds;
  {
    namespace vesc = mpog::hw::vesc;
    mpog::hw::CanFrame f;
    vesc::encode_set_current(23, 51.0, &f);
    seeds.push_back(frame_bytes(f));
    vesc::encode_set_servo_pos(23, 0.53, 1, &f);
    seeds.push_back(frame_bytes(f));
    vesc::encode_status(23, vesc::Status{4614.0, 3.0, 0.2}, &f);
    seeds.push_back(frame_bytes(f));
    vesc::encode_status_4(23, vesc::Status4{40.0, 50.0, 1.0, 2.0}, &f);
    seeds.push_back(frame_bytes(f));
    vesc::encode_status_5(23, vesc::Status5{100, 16.0}, &f);
    seeds.push_back(frame_bytes(f));
    const mpog::hw::CanFrame frames[2] = {f, mpog::hw::make_standard_frame(0x123, nullptr, 0)};
    std::vector<uint8_t> d(mpog::hw::cannelloni::encoded_size(frames, 2));
    mpog::hw::cannelloni::encode(frames, 2, 5, d.data(), d.size());
    seeds.push_back(d);
  }
  for (const auto& s : seeds) run(s);

  std::vector<uint8_t> input;
  for (long i = 0; i < iterations; ++i) {
    if (i % 2 == 0) {
      input.resize(rng() % 80);
      for (uint8_t& b : input) b = static_cast<uint8_t>(rng());
    } else {
      input = seeds[rng() % seeds.size()];
      const int flips = 1 + static_cast<int>(rng() % 4);
      for (int k = 0; k < flips && !input.empty(); ++k) {
        input[rng() % input.size()] ^= static_cast<uint8_t>(1u << (rng() % 8));
      }
      if (rng() % 8 == 0) input.resize(rng() % (input.size() + 4));
    }
    run(input);
  }
  std::printf("vesc_fuzz_smoke: %ld inputs (seed %lu), no property failed\n", iterations, seed);
  return 0;
}
