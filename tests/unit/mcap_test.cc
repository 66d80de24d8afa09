// services/monitor/mcap.h: the writer's files read back by the reader (the official reader's
// verdict on them is tests/integration/monitor_record_play.sh), and the reader's refusals.
#include "services/monitor/mcap.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

namespace {

using mpog::mcap::Compression;
using mpog::mcap::FormatError;
using mpog::mcap::Message;
using mpog::mcap::Recording;
using mpog::mcap::Writer;
using mpog::mcap::WriterOptions;

std::string temp_path(const std::string& name) {
  return "/tmp/mpog-mcap-test-" + std::to_string(getpid()) + "-" + name;
}

bool exists(const std::string& path) {
  return std::ifstream(path).good();
}

std::vector<uint8_t> read_bytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

// Seeded random messages on two channels; small chunks so that the file has several.
std::vector<Message> write_random(const std::string& path, Compression compression, uint32_t seed,
                                  int count) {
  std::mt19937 rng(seed);
  WriterOptions o;
  o.compression = compression;
  o.chunk_size = 4096;
  Writer w(path, o);
  const uint16_t s1 = w.add_schema("a::A", "omgidl", "struct A { double x; };");
  const uint16_t s2 = w.add_schema("b::B", "omgidl", "struct B { uint8 y; };");
  const uint16_t c1 = w.add_channel(s1, "topic/a", "cdr", {{"k", "v"}});
  const uint16_t c2 = w.add_channel(s2, "topic/b", "cdr");
  std::vector<Message> written;
  uint64_t t = 1700000000000000000ULL;
  for (int i = 0; i < count; ++i) {
    Message m;
    m.channel_id = (rng() % 3 == 0) ? c2 : c1;
    m.sequence = static_cast<uint32_t>(i);
    t += rng() % 20000000;
    m.log_time_ns = t;
    m.publish_time_ns = t - rng() % 1000;
    m.data.resize(rng() % 300);
    for (auto& b : m.data) b = static_cast<uint8_t>(rng());
    w.write(m.channel_id, m.sequence, m.log_time_ns, m.publish_time_ns, m.data.data(),
            m.data.size());
    written.push_back(m);
  }
  EXPECT_FALSE(exists(path)) << "the file must not appear before close()";
  EXPECT_TRUE(exists(path + ".partial"));
  w.close();
  EXPECT_TRUE(exists(path));
  EXPECT_FALSE(exists(path + ".partial"));
  return written;
}

void expect_same(const std::vector<Message>& written, const Recording& r) {
  ASSERT_EQ(r.messages.size(), written.size());
  for (std::size_t i = 0; i < written.size(); ++i) {
    EXPECT_EQ(r.messages[i].channel_id, written[i].channel_id) << i;
    EXPECT_EQ(r.messages[i].sequence, written[i].sequence) << i;
    EXPECT_EQ(r.messages[i].log_time_ns, written[i].log_time_ns) << i;
    EXPECT_EQ(r.messages[i].publish_time_ns, written[i].publish_time_ns) << i;
    EXPECT_EQ(r.messages[i].data, written[i].data) << i;
  }
}

TEST(Mcap, WrittenFilesReadBackWithTheirSummary) {
  for (const Compression c : {Compression::kZstd, Compression::kNone}) {
    const std::string path = temp_path("roundtrip.mcap");
    const auto written = write_random(path, c, 7, 400);
    const Recording r = mpog::mcap::read_file(path);
    expect_same(written, r);
    ASSERT_EQ(r.schemas.size(), 2U);
    EXPECT_EQ(r.schemas.at(1).name, "a::A");
    EXPECT_EQ(r.schemas.at(2).data, "struct B { uint8 y; };");
    ASSERT_EQ(r.channels.size(), 2U);
    EXPECT_EQ(r.channels.at(0).topic, "topic/a");
    EXPECT_EQ(r.channels.at(0).metadata.at("k"), "v");
    EXPECT_EQ(r.channels.at(1).message_encoding, "cdr");
    ASSERT_TRUE(r.has_statistics);
    EXPECT_EQ(r.statistics.message_count, written.size());
    EXPECT_GT(r.statistics.chunk_count, 5U);
    EXPECT_EQ(r.statistics.message_start_time, written.front().log_time_ns);
    EXPECT_EQ(r.statistics.message_end_time, written.back().log_time_ns);
    uint64_t on_b = 0;
    for (const auto& m : written) on_b += m.channel_id == 1 ? 1 : 0;
    EXPECT_EQ(r.statistics.channel_message_counts.at(1), on_b);
    std::remove(path.c_str());
  }
}

TEST(Mcap, ZstdChunksAreSmallerThanStoredOnes) {
  // Compressible payloads (repeated bytes): zstd must actually compress the chunks.
  const std::string a = temp_path("stored.mcap");
  const std::string b = temp_path("zstd.mcap");
  for (const auto& [path, c] :
       {std::pair{a, Compression::kNone}, std::pair{b, Compression::kZstd}}) {
    WriterOptions o;
    o.compression = c;
    Writer w(path, o);
    const uint16_t ch = w.add_channel(w.add_schema("a::A", "omgidl", "x"), "t", "cdr");
    const std::vector<uint8_t> data(200, 0x42);
    for (uint32_t i = 0; i < 500; ++i) w.write(ch, i, 1000 + i, 1000 + i, data.data(), data.size());
    w.close();
  }
  EXPECT_LT(read_bytes(b).size() * 5, read_bytes(a).size());
  std::remove(a.c_str());
  std::remove(b.c_str());
}

TEST(Mcap, EveryTruncationIsRefused) {
  const std::string path = temp_path("trunc.mcap");
  write_random(path, Compression::kZstd, 11, 60);
  const std::vector<uint8_t> bytes = read_bytes(path);
  std::remove(path.c_str());
  for (std::size_t n = 0; n < bytes.size(); n += 1 + n / 50) {
    const std::vector<uint8_t> cut(bytes.begin(), bytes.begin() + static_cast<long>(n));
    EXPECT_THROW(mpog::mcap::parse(cut), FormatError) << "cut at " << n << " of " << bytes.size();
  }
}

TEST(Mcap, CorruptBytesAreRefused) {
  // A flipped byte anywhere after the header is caught by a CRC, a length or a structure check.
  const std::string path = temp_path("corrupt.mcap");
  write_random(path, Compression::kZstd, 13, 80);
  const std::vector<uint8_t> bytes = read_bytes(path);
  std::remove(path.c_str());
  std::mt19937 rng(5);
  int refused = 0;
  const int trials = 200;
  for (int i = 0; i < trials; ++i) {
    std::vector<uint8_t> b = bytes;
    const std::size_t at = 8 + rng() % (b.size() - 8);
    b[at] ^= static_cast<uint8_t>(1 + rng() % 255);
    try {
      mpog::mcap::parse(b);
    } catch (const FormatError&) {
      ++refused;
    }
  }
  EXPECT_EQ(refused, trials);
}

TEST(Mcap, ErrorsSayWhatIsWrong) {
  const std::string path = temp_path("errors.mcap");
  write_random(path, Compression::kZstd, 17, 50);
  std::vector<uint8_t> bytes = read_bytes(path);
  std::remove(path.c_str());
  auto message_of = [](const std::vector<uint8_t>& b) -> std::string {
    try {
      mpog::mcap::parse(b);
    } catch (const FormatError& e) {
      return e.what();
    }
    return "";
  };
  std::vector<uint8_t> cut(bytes.begin(), bytes.end() - 1);
  EXPECT_NE(message_of(cut).find("truncated"), std::string::npos) << message_of(cut);
  std::vector<uint8_t> not_mcap = bytes;
  not_mcap[1] = 'X';
  EXPECT_NE(message_of(not_mcap).find("not an MCAP file"), std::string::npos);
  std::vector<uint8_t> summary = bytes;
  summary[summary.size() - 8 - 29 - 1] ^= 1;  // the last byte before the footer: a summary offset
  EXPECT_NE(message_of(summary).find("summary's CRC"), std::string::npos) << message_of(summary);
}

TEST(Mcap, AnUnclosedWriterLeavesNothing) {
  const std::string path = temp_path("abandoned.mcap");
  {
    Writer w(path);
    const uint16_t ch = w.add_channel(w.add_schema("a::A", "omgidl", "x"), "t", "cdr");
    const uint8_t byte = 1;
    w.write(ch, 0, 1, 1, &byte, 1);
    EXPECT_TRUE(exists(path + ".partial"));
  }  // destroyed without close(): an error path
  EXPECT_FALSE(exists(path));
  EXPECT_FALSE(exists(path + ".partial"));
  EXPECT_THROW(Writer("/nonexistent-dir/x.mcap"), std::runtime_error);
}

TEST(Mcap, WriterRejectsMisuse) {
  const std::string path = temp_path("misuse.mcap");
  Writer w(path);
  EXPECT_THROW(w.add_channel(3, "t", "cdr"), std::invalid_argument);
  const uint16_t ch = w.add_channel(w.add_schema("a::A", "omgidl", "x"), "t", "cdr");
  const uint8_t byte = 1;
  EXPECT_THROW(w.write(static_cast<uint16_t>(ch + 1), 0, 1, 1, &byte, 1), std::invalid_argument);
  w.write(ch, 0, 1, 1, &byte, 1);
  EXPECT_THROW(w.add_schema("b", "omgidl", "y"), std::logic_error);
}

}  // namespace
