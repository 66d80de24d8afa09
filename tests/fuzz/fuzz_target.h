// The contract of every fuzz target in tests/fuzz/ (one file, one untrusted input kind):
//   - extern "C" int LLVMFuzzerTestOneInput(const uint8_t*, size_t): one input, its properties
//     checked with require() (a failed property aborts: libFuzzer reports the input, the smoke
//     driver names it);
//   - mpog::fuzz::seeds(): valid inputs built with the project's own encoders (a serialised topic
//     sample, a VESC frame, a scenario file), which the seeded smoke driver (fuzz_driver.cc)
//     mutates and `<target>_smoke --write-seeds DIR` writes out as libFuzzer's starting corpus.
// tests/fuzz/CMakeLists.txt builds each target both ways (mpog_fuzz_target); docs/fuzzing.md.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size);

namespace mpog::fuzz {

using Input = std::vector<uint8_t>;

// Defined by each target.
std::vector<Input> seeds();

// A property failed: prints `what` to stderr and aborts.
[[noreturn]] void fail(const char* what);
inline void require(bool condition, const char* what) {
  if (!condition) fail(what);
}

// Sends the project's spdlog output to a null sink (messages are still formatted, so the log
// calls on the rejection paths run; a fuzzer printing them would spend its time on stderr).
// MPOG_FUZZ_LOG=1 keeps the default logger. Idempotent.
void quiet_logging();

// Reads the fuzzer's bytes as typed values, little-endian, zeros past the end.
class ByteReader {
 public:
  ByteReader(const uint8_t* data, std::size_t size) : data_(data), size_(size) {}
  template <typename T>
  T take() {
    T v{};
    uint8_t raw[sizeof(T)] = {};
    for (std::size_t i = 0; i < sizeof(T) && pos_ < size_; ++i) raw[i] = data_[pos_++];
    std::memcpy(&v, raw, sizeof(T));
    return v;
  }
  std::size_t remaining() const { return size_ - pos_; }
  const uint8_t* rest() const { return data_ + pos_; }
  void skip(std::size_t n) { pos_ += n < remaining() ? n : remaining(); }

 private:
  const uint8_t* data_;
  std::size_t size_;
  std::size_t pos_ = 0;
};

// Appends a value's bytes (for building seeds in ByteReader's layout).
template <typename T>
void put(Input* out, const T& v) {
  uint8_t raw[sizeof(T)];
  std::memcpy(raw, &v, sizeof(T));
  out->insert(out->end(), raw, raw + sizeof(T));
}

inline Input bytes_of(const std::string& text) {
  return Input(text.begin(), text.end());
}

}  // namespace mpog::fuzz
