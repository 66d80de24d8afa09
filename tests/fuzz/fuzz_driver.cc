// A main() for any fuzz target (fuzz_target.h) without libFuzzer: the seeded smoke of the test
// suite (ctest <target>_smoke, in every build: Release, ASan + UBSan), and the writer of the
// target's seeds for a libFuzzer campaign.
//
//   <target>_smoke [--runs N] [--seed S] [--write-seeds DIR] [PATH ...]
//
// PATH: files, or directories whose files are run first as they are (the committed corpus and
// reproducers, tests/fuzz/corpus/<target>/). Then edge cases (empty, runs of 0x00 and 0xFF), the
// target's seeds, and N (default 20000) inputs from a std::mt19937_64 seeded with S (default 1):
// random bytes, or a seed mutated (bit flips, bytes set to 0 / 0xFF / 0x7F / 0x80, an 8-byte NaN,
// infinity or huge double written over, bytes inserted or erased, truncation, two seeds spliced).
// --write-seeds DIR writes the seeds as DIR/seed-NNN and exits. Usage errors exit 2.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "tests/fuzz/fuzz_target.h"

namespace {

using mpog::fuzz::Input;

void run(const Input& input) {
  LLVMFuzzerTestOneInput(input.data(), input.size());
}

[[noreturn]] void usage(const std::string& program, const std::string& why) {
  std::fprintf(stderr, "%s: %s\nusage: %s [--runs N] [--seed S] [--write-seeds DIR] [PATH ...]\n",
               program.c_str(), why.c_str(), program.c_str());
  std::exit(2);
}

unsigned long long parse_count(const std::string& program, const std::string& flag,
                               const std::string& text) {
  std::size_t used = 0;
  unsigned long long v = 0;
  try {
    if (text.empty() || text[0] == '-') throw std::invalid_argument(text);
    v = std::stoull(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || text.empty()) {
    usage(program, flag + " must be a non-negative integer, got '" + text + "'");
  }
  return v;
}

Input read_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return Input(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

Input mutate(const std::vector<Input>& seeds, std::mt19937_64& rng) {
  if (seeds.empty() || rng() % 4 == 0) {
    Input input(rng() % 256);
    for (uint8_t& b : input) b = static_cast<uint8_t>(rng());
    return input;
  }
  Input input = seeds[rng() % seeds.size()];
  const int edits = 1 + static_cast<int>(rng() % 4);
  for (int k = 0; k < edits; ++k) {
    const std::size_t at = input.empty() ? 0 : rng() % input.size();
    switch (rng() % 7) {
      case 0:
        if (!input.empty()) input[at] ^= static_cast<uint8_t>(1u << (rng() % 8));
        break;
      case 1: {
        static const uint8_t special[] = {0x00, 0xFF, 0x7F, 0x80, 0x01, 0xFE};
        if (!input.empty()) input[at] = special[rng() % sizeof(special)];
        break;
      }
      case 2: {
        static const double special[] = {std::numeric_limits<double>::quiet_NaN(),
                                         std::numeric_limits<double>::infinity(),
                                         -std::numeric_limits<double>::infinity(),
                                         1e300,
                                         -1e300,
                                         5e-324,
                                         0.0,
                                         -1.0};
        const double d = special[rng() % (sizeof(special) / sizeof(special[0]))];
        uint8_t raw[8];
        std::memcpy(raw, &d, 8);
        // Aligned as CDR aligns doubles after the 4-byte encapsulation header, or anywhere.
        std::size_t pos = rng() % 2 == 0 ? 4 + 8 * (rng() % (input.size() / 8 + 1)) : at;
        for (int i = 0; i < 8 && pos + static_cast<std::size_t>(i) < input.size(); ++i) {
          input[pos + static_cast<std::size_t>(i)] = raw[i];
        }
        break;
      }
      case 3:
        input.insert(input.begin() + static_cast<std::ptrdiff_t>(at), 1 + rng() % 8,
                     static_cast<uint8_t>(rng()));
        break;
      case 4:
        if (!input.empty()) {
          const std::size_t n = std::min<std::size_t>(1 + rng() % 8, input.size() - at);
          input.erase(input.begin() + static_cast<std::ptrdiff_t>(at),
                      input.begin() + static_cast<std::ptrdiff_t>(at + n));
        }
        break;
      case 5:
        input.resize(rng() % (input.size() + 1));
        break;
      default: {
        const Input& other = seeds[rng() % seeds.size()];
        if (!other.empty()) {
          const std::size_t from = rng() % other.size();
          input.resize(at);
          input.insert(input.end(), other.begin() + static_cast<std::ptrdiff_t>(from), other.end());
        }
        break;
      }
    }
  }
  return input;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string program = std::filesystem::path(argv[0]).filename().string();
  unsigned long long runs = 20000;
  unsigned long long seed = 1;
  std::string write_dir;
  std::vector<std::string> paths;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) usage(program, arg + " needs a value");
      return argv[++i];
    };
    if (arg == "--runs") {
      runs = parse_count(program, arg, value());
    } else if (arg == "--seed") {
      seed = parse_count(program, arg, value());
    } else if (arg == "--write-seeds") {
      write_dir = value();
    } else if (arg == "--help" || arg == "-h") {
      std::printf("usage: %s [--runs N] [--seed S] [--write-seeds DIR] [PATH ...]\n",
                  program.c_str());
      return 0;
    } else if (!arg.empty() && arg[0] == '-') {
      usage(program, "unknown option '" + arg + "'");
    } else {
      paths.push_back(arg);
    }
  }

  const std::vector<Input> seeds = mpog::fuzz::seeds();
  if (!write_dir.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(write_dir, ec);
    for (std::size_t k = 0; k < seeds.size(); ++k) {
      char name[32];
      std::snprintf(name, sizeof(name), "seed-%03zu", k);
      std::ofstream out(std::filesystem::path(write_dir) / name, std::ios::binary);
      out.write(reinterpret_cast<const char*>(seeds[k].data()),
                static_cast<std::streamsize>(seeds[k].size()));
      if (!out) {
        std::fprintf(stderr, "%s: cannot write '%s/%s'\n", program.c_str(), write_dir.c_str(),
                     name);
        return 1;
      }
    }
    std::printf("%s: %zu seeds written to %s\n", program.c_str(), seeds.size(), write_dir.c_str());
    return 0;
  }

  std::size_t files = 0;
  for (const std::string& p : paths) {
    std::error_code ec;
    if (std::filesystem::is_directory(p, ec)) {
      std::vector<std::filesystem::path> entries;
      for (const auto& e : std::filesystem::directory_iterator(p)) {
        if (e.is_regular_file()) entries.push_back(e.path());
      }
      std::sort(entries.begin(), entries.end());
      for (const auto& e : entries) {
        run(read_file(e));
        ++files;
      }
    } else if (std::filesystem::is_regular_file(p, ec)) {
      run(read_file(p));
      ++files;
    } else {
      usage(program, "'" + p + "' is neither a file nor a directory");
    }
  }

  run({});
  for (std::size_t n = 1; n <= 64; n *= 2) {
    run(Input(n, 0x00));
    run(Input(n, 0xFF));
  }
  for (const Input& s : seeds) run(s);
  std::mt19937_64 rng(seed);
  for (unsigned long long i = 0; i < runs; ++i) run(mutate(seeds, rng));
  std::printf("%s: %zu files, %zu seeds, %llu inputs (seed %llu): no property failed\n",
              program.c_str(), files, seeds.size(), runs, seed);
  return 0;
}
