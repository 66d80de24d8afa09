// The MCAP container (https://mcap.dev/spec, major version 0), written and read here: what
// mpog-monitor record writes and play reads (services/monitor/record.h). No DDS, no topic types:
// schemas, channels and messages are bytes and strings.
//
// The writer lays a file out as
//   Magic Header Schema* Channel* (Chunk MessageIndex*)* DataEnd
//   Schema* Channel* Statistics ChunkIndex*   (the summary section)
//   SummaryOffset*                            (one per group of the summary)
//   Footer Magic
// with every chunk compressed with zstd (or stored, kNone), the data section's CRC in DataEnd,
// each chunk's CRC of its uncompressed records, and the summary's CRC in the Footer. It writes to
// "<path>.partial" and renames it to <path> only once the file is complete: a recording that
// failed half-way leaves no file at <path>.
//
// The reader takes a whole file and checks all of it: the magic at both ends, every record's
// length, the chunks' CRCs and sizes, the data section's CRC, the summary's CRC and that the
// summary's statistics match the messages found. Any fault throws FormatError naming the byte
// offset and what is wrong.
#pragma once

#include <cstdint>
#include <cstdio>
#include <map>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace mpog::mcap {

struct FormatError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct Schema {
  uint16_t id = 0;  // 1.. (0 means "no schema" in a channel)
  std::string name;
  std::string encoding;  // "omgidl"
  std::string data;
};

struct Channel {
  uint16_t id = 0;
  uint16_t schema_id = 0;
  std::string topic;
  std::string message_encoding;  // "cdr"
  std::map<std::string, std::string> metadata;
};

struct Message {
  uint16_t channel_id = 0;
  uint32_t sequence = 0;
  uint64_t log_time_ns = 0;
  uint64_t publish_time_ns = 0;
  std::vector<uint8_t> data;
};

enum class Compression { kNone, kZstd };

struct WriterOptions {
  Compression compression = Compression::kZstd;
  // A chunk is closed once its uncompressed records reach this size.
  std::size_t chunk_size = 1 << 20;
  std::string library = "mpog";
};

class Writer {
 public:
  // Creates "<path>.partial" and writes the magic and the header. Throws std::runtime_error
  // naming the path when it cannot be created.
  Writer(const std::string& path, WriterOptions options = WriterOptions());
  // Not closed: removes the partial file (nothing half-written stays behind).
  ~Writer();
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  // Returns the new schema's id (1, 2, ...). Before the first message only.
  uint16_t add_schema(const std::string& name, const std::string& encoding,
                      const std::string& data);
  // Returns the new channel's id (0, 1, ...). Before the first message only.
  uint16_t add_channel(uint16_t schema_id, const std::string& topic,
                       const std::string& message_encoding,
                       const std::map<std::string, std::string>& metadata = {});
  // Appends a message of a known channel (std::invalid_argument otherwise).
  void write(uint16_t channel_id, uint32_t sequence, uint64_t log_time_ns, uint64_t publish_time_ns,
             const uint8_t* data, std::size_t size);
  // Flushes the open chunk, writes the summary and the footer, and renames the file to its path.
  // Throws std::runtime_error on an I/O error (the partial file is removed).
  void close();

  uint64_t message_count() const { return message_count_; }
  const std::string& path() const { return path_; }

 private:
  struct IndexEntry {
    uint64_t log_time;
    uint64_t offset;
  };
  struct ChunkIndex {
    uint64_t start_time, end_time, offset, length;
    std::vector<std::pair<uint16_t, uint64_t>> index_offsets;
    uint64_t index_length, compressed_size, uncompressed_size;
  };
  void emit(const std::vector<uint8_t>& bytes);  // to the file, into the data section's CRC
  void flush_chunk();
  void fail(const std::string& what);

  std::string path_;
  std::string partial_;
  WriterOptions options_;
  std::FILE* file_ = nullptr;
  uint64_t offset_ = 0;
  uint32_t data_crc_ = 0;
  bool started_ = false;  // the first message was written: no more schemas and channels
  std::vector<Schema> schemas_;
  std::vector<Channel> channels_;
  std::vector<uint8_t> chunk_;  // uncompressed records of the open chunk
  uint64_t chunk_start_ = 0, chunk_end_ = 0;
  std::map<uint16_t, std::vector<IndexEntry>> chunk_index_;
  std::vector<ChunkIndex> chunks_;
  std::map<uint16_t, uint64_t> channel_counts_;
  uint64_t message_count_ = 0;
  uint64_t start_time_ = 0, end_time_ = 0;
};

struct Statistics {
  uint64_t message_count = 0;
  uint16_t schema_count = 0;
  uint32_t channel_count = 0;
  uint32_t chunk_count = 0;
  uint64_t message_start_time = 0;
  uint64_t message_end_time = 0;
  std::map<uint16_t, uint64_t> channel_message_counts;
};

struct Recording {
  std::string profile;
  std::string library;
  std::map<uint16_t, Schema> schemas;
  std::map<uint16_t, Channel> channels;
  std::vector<Message> messages;  // in file order (within a chunk, in the order written)
  bool has_statistics = false;
  Statistics statistics;
};

// Parses and checks a whole file's bytes (see the top of this file). Throws FormatError.
Recording parse(const std::vector<uint8_t>& bytes);
// Reads `path` and parses it; FormatError messages start with the path.
Recording read_file(const std::string& path);

}  // namespace mpog::mcap
