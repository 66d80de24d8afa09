#include "services/monitor/mcap.h"

#include <unistd.h>
#include <zlib.h>
#include <zstd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <iterator>
#include <set>

namespace mpog::mcap {

namespace {

constexpr uint8_t kMagic[8] = {0x89, 'M', 'C', 'A', 'P', 0x30, '\r', '\n'};

// Record opcodes (the spec's "Records").
constexpr uint8_t kHeader = 0x01;
constexpr uint8_t kFooter = 0x02;
constexpr uint8_t kSchema = 0x03;
constexpr uint8_t kChannel = 0x04;
constexpr uint8_t kMessage = 0x05;
constexpr uint8_t kChunk = 0x06;
constexpr uint8_t kMessageIndex = 0x07;
constexpr uint8_t kChunkIndex = 0x08;
constexpr uint8_t kStatistics = 0x0B;
constexpr uint8_t kSummaryOffset = 0x0E;
constexpr uint8_t kDataEnd = 0x0F;

constexpr int kZstdLevel = 3;
// Opcode (1) + content length (8).
constexpr std::size_t kRecordHead = 9;
// Footer: opcode, length, summary_start (8), summary_offset_start (8), summary_crc (4).
constexpr std::size_t kFooterContent = 20;

uint32_t crc32_of(uint32_t crc, const uint8_t* data, std::size_t size) {
  // zlib's crc32 takes uInt lengths: feed it in pieces.
  while (size > 0) {
    const auto n = static_cast<uInt>(std::min<std::size_t>(size, 1U << 30));
    crc = static_cast<uint32_t>(::crc32(crc, data, n));
    data += n;
    size -= n;
  }
  return crc;
}

// Little-endian serialisation of the spec's field types.
struct Out {
  std::vector<uint8_t> b;
  void u8(uint8_t v) { b.push_back(v); }
  void u16(uint16_t v) { put(v, 2); }
  void u32(uint32_t v) { put(v, 4); }
  void u64(uint64_t v) { put(v, 8); }
  void put(uint64_t v, int n) {
    for (int i = 0; i < n; ++i) b.push_back(static_cast<uint8_t>(v >> (8 * i)));
  }
  void str(const std::string& s) {
    u32(static_cast<uint32_t>(s.size()));
    b.insert(b.end(), s.begin(), s.end());
  }
  void bytes(const uint8_t* p, std::size_t n) { b.insert(b.end(), p, p + n); }
};

// One record: opcode, content length, content.
std::vector<uint8_t> record(uint8_t opcode, const Out& content) {
  Out r;
  r.u8(opcode);
  r.u64(content.b.size());
  r.bytes(content.b.data(), content.b.size());
  return r.b;
}

std::vector<uint8_t> schema_record(const Schema& s) {
  Out c;
  c.u16(s.id);
  c.str(s.name);
  c.str(s.encoding);
  c.str(s.data);  // uint32 length-prefixed bytes, as a string
  return record(kSchema, c);
}

std::vector<uint8_t> channel_record(const Channel& ch) {
  Out c;
  c.u16(ch.id);
  c.u16(ch.schema_id);
  c.str(ch.topic);
  c.str(ch.message_encoding);
  Out m;
  for (const auto& [k, v] : ch.metadata) {
    m.str(k);
    m.str(v);
  }
  c.u32(static_cast<uint32_t>(m.b.size()));
  c.bytes(m.b.data(), m.b.size());
  return record(kChannel, c);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Writer

Writer::Writer(const std::string& path, WriterOptions options)
    : path_(path), partial_(path + ".partial"), options_(std::move(options)) {
  file_ = std::fopen(partial_.c_str(), "wb");
  if (file_ == nullptr) {
    throw std::runtime_error("cannot create " + partial_ + ": " + std::strerror(errno));
  }
  emit(std::vector<uint8_t>(std::begin(kMagic), std::end(kMagic)));
  Out h;
  h.str("");  // profile: none (our own topics, not ROS)
  h.str(options_.library);
  emit(record(kHeader, h));
}

Writer::~Writer() {
  if (file_ != nullptr) {
    std::fclose(file_);
    std::remove(partial_.c_str());
  }
}

void Writer::fail(const std::string& what) {
  const int err = errno;
  std::fclose(file_);
  file_ = nullptr;
  std::remove(partial_.c_str());
  throw std::runtime_error(what + " " + partial_ + ": " + std::strerror(err));
}

void Writer::emit(const std::vector<uint8_t>& bytes) {
  if (file_ == nullptr) throw std::logic_error("mcap::Writer used after close");
  if (std::fwrite(bytes.data(), 1, bytes.size(), file_) != bytes.size()) fail("cannot write");
  data_crc_ = crc32_of(data_crc_, bytes.data(), bytes.size());
  offset_ += bytes.size();
}

uint16_t Writer::add_schema(const std::string& name, const std::string& encoding,
                            const std::string& data) {
  if (started_) throw std::logic_error("mcap::Writer: a schema after the first message");
  Schema s{static_cast<uint16_t>(schemas_.size() + 1), name, encoding, data};
  emit(schema_record(s));
  schemas_.push_back(s);
  return s.id;
}

uint16_t Writer::add_channel(uint16_t schema_id, const std::string& topic,
                             const std::string& message_encoding,
                             const std::map<std::string, std::string>& metadata) {
  if (started_) throw std::logic_error("mcap::Writer: a channel after the first message");
  if (schema_id == 0 || schema_id > schemas_.size()) {
    throw std::invalid_argument("mcap::Writer: unknown schema id " + std::to_string(schema_id));
  }
  Channel ch{static_cast<uint16_t>(channels_.size()), schema_id, topic, message_encoding, metadata};
  emit(channel_record(ch));
  channels_.push_back(ch);
  return ch.id;
}

void Writer::write(uint16_t channel_id, uint32_t sequence, uint64_t log_time_ns,
                   uint64_t publish_time_ns, const uint8_t* data, std::size_t size) {
  if (channel_id >= channels_.size()) {
    throw std::invalid_argument("mcap::Writer: unknown channel id " + std::to_string(channel_id));
  }
  started_ = true;
  Out c;
  c.u16(channel_id);
  c.u32(sequence);
  c.u64(log_time_ns);
  c.u64(publish_time_ns);
  c.bytes(data, size);
  const std::vector<uint8_t> r = record(kMessage, c);
  if (chunk_.empty()) {
    chunk_start_ = log_time_ns;
    chunk_end_ = log_time_ns;
  }
  chunk_start_ = std::min(chunk_start_, log_time_ns);
  chunk_end_ = std::max(chunk_end_, log_time_ns);
  chunk_index_[channel_id].push_back({log_time_ns, chunk_.size()});
  chunk_.insert(chunk_.end(), r.begin(), r.end());
  if (message_count_ == 0) {
    start_time_ = log_time_ns;
    end_time_ = log_time_ns;
  }
  start_time_ = std::min(start_time_, log_time_ns);
  end_time_ = std::max(end_time_, log_time_ns);
  ++message_count_;
  ++channel_counts_[channel_id];
  if (chunk_.size() >= options_.chunk_size) flush_chunk();
}

void Writer::flush_chunk() {
  if (chunk_.empty()) return;
  std::vector<uint8_t> stored;
  std::string compression;
  if (options_.compression == Compression::kZstd) {
    compression = "zstd";
    stored.resize(ZSTD_compressBound(chunk_.size()));
    const std::size_t n =
        ZSTD_compress(stored.data(), stored.size(), chunk_.data(), chunk_.size(), kZstdLevel);
    if (ZSTD_isError(n) != 0) {
      throw std::runtime_error(std::string("zstd compression failed: ") + ZSTD_getErrorName(n));
    }
    stored.resize(n);
  } else {
    stored = chunk_;
  }
  ChunkIndex ci{};
  ci.start_time = chunk_start_;
  ci.end_time = chunk_end_;
  ci.offset = offset_;
  ci.compressed_size = stored.size();
  ci.uncompressed_size = chunk_.size();
  Out c;
  c.u64(chunk_start_);
  c.u64(chunk_end_);
  c.u64(chunk_.size());
  c.u32(crc32_of(0, chunk_.data(), chunk_.size()));
  c.str(compression);
  c.u64(stored.size());
  c.bytes(stored.data(), stored.size());
  emit(record(kChunk, c));
  ci.length = offset_ - ci.offset;
  const uint64_t index_start = offset_;
  for (const auto& [channel, entries] : chunk_index_) {  // by channel id
    Out m;
    m.u16(channel);
    m.u32(static_cast<uint32_t>(entries.size() * 16));
    for (const IndexEntry& e : entries) {
      m.u64(e.log_time);
      m.u64(e.offset);
    }
    ci.index_offsets.emplace_back(channel, offset_);
    emit(record(kMessageIndex, m));
  }
  ci.index_length = offset_ - index_start;
  chunks_.push_back(ci);
  chunk_.clear();
  chunk_index_.clear();
}

void Writer::close() {
  flush_chunk();
  Out de;
  de.u32(data_crc_);
  emit(record(kDataEnd, de));

  // The summary section, in groups: schemas, channels, statistics, chunk indexes.
  const uint64_t summary_start = offset_;
  uint32_t summary_crc = 0;
  struct Group {
    uint8_t opcode;
    uint64_t start, length;
  };
  std::vector<Group> groups;
  auto put = [&](const std::vector<uint8_t>& r) {
    if (std::fwrite(r.data(), 1, r.size(), file_) != r.size()) fail("cannot write");
    summary_crc = crc32_of(summary_crc, r.data(), r.size());
    offset_ += r.size();
  };
  auto group = [&](uint8_t opcode, const std::vector<std::vector<uint8_t>>& records) {
    if (records.empty()) return;
    const uint64_t start = offset_;
    for (const auto& r : records) put(r);
    groups.push_back({opcode, start, offset_ - start});
  };
  std::vector<std::vector<uint8_t>> rs;
  for (const Schema& s : schemas_) rs.push_back(schema_record(s));
  group(kSchema, rs);
  rs.clear();
  for (const Channel& ch : channels_) rs.push_back(channel_record(ch));
  group(kChannel, rs);
  Out st;
  st.u64(message_count_);
  st.u16(static_cast<uint16_t>(schemas_.size()));
  st.u32(static_cast<uint32_t>(channels_.size()));
  st.u32(0);  // attachments
  st.u32(0);  // metadata
  st.u32(static_cast<uint32_t>(chunks_.size()));
  st.u64(start_time_);
  st.u64(end_time_);
  Out counts;
  for (const auto& [channel, n] : channel_counts_) {
    counts.u16(channel);
    counts.u64(n);
  }
  st.u32(static_cast<uint32_t>(counts.b.size()));
  st.bytes(counts.b.data(), counts.b.size());
  group(kStatistics, {record(kStatistics, st)});
  rs.clear();
  for (const ChunkIndex& ci : chunks_) {
    Out c;
    c.u64(ci.start_time);
    c.u64(ci.end_time);
    c.u64(ci.offset);
    c.u64(ci.length);
    Out offsets;
    for (const auto& [channel, at] : ci.index_offsets) {
      offsets.u16(channel);
      offsets.u64(at);
    }
    c.u32(static_cast<uint32_t>(offsets.b.size()));
    c.bytes(offsets.b.data(), offsets.b.size());
    c.u64(ci.index_length);
    c.str(options_.compression == Compression::kZstd ? "zstd" : "");
    c.u64(ci.compressed_size);
    c.u64(ci.uncompressed_size);
    rs.push_back(record(kChunkIndex, c));
  }
  group(kChunkIndex, rs);

  const uint64_t summary_offset_start = offset_;
  for (const Group& g : groups) {
    Out so;
    so.u8(g.opcode);
    so.u64(g.start);
    so.u64(g.length);
    put(record(kSummaryOffset, so));
  }
  // The footer: its CRC covers the summary, the summary offsets and the footer up to the CRC.
  Out f;
  f.u8(kFooter);
  f.u64(kFooterContent);
  f.u64(summary_start);
  f.u64(summary_offset_start);
  summary_crc = crc32_of(summary_crc, f.b.data(), f.b.size());
  f.u32(summary_crc);
  f.bytes(kMagic, sizeof(kMagic));
  if (std::fwrite(f.b.data(), 1, f.b.size(), file_) != f.b.size()) fail("cannot write");
  if (std::fflush(file_) != 0 || fsync(fileno(file_)) != 0) fail("cannot flush");
  if (std::fclose(file_) != 0) {
    file_ = nullptr;
    std::remove(partial_.c_str());
    throw std::runtime_error("cannot close " + partial_ + ": " + std::strerror(errno));
  }
  file_ = nullptr;
  if (std::rename(partial_.c_str(), path_.c_str()) != 0) {
    const int err = errno;
    std::remove(partial_.c_str());
    throw std::runtime_error("cannot rename " + partial_ + " to " + path_ + ": " +
                             std::strerror(err));
  }
}

// ---------------------------------------------------------------------------------------------
// Reader

namespace {

// Reads fields from [begin, end) of a buffer; every read checks the bounds. `base` is the
// buffer's offset in the file (for messages), `what` the region (a record, a chunk).
class In {
 public:
  In(const uint8_t* begin, const uint8_t* end, uint64_t base, std::string what)
      : p_(begin), begin_(begin), end_(end), base_(base), what_(std::move(what)) {}
  uint8_t u8() { return static_cast<uint8_t>(get(1)); }
  uint16_t u16() { return static_cast<uint16_t>(get(2)); }
  uint32_t u32() { return static_cast<uint32_t>(get(4)); }
  uint64_t u64() { return get(8); }
  std::string str() {
    const uint32_t n = u32();
    need(n);
    std::string s(reinterpret_cast<const char*>(p_), n);
    p_ += n;
    return s;
  }
  const uint8_t* take(uint64_t n) {
    need(n);
    const uint8_t* at = p_;
    p_ += n;
    return at;
  }
  uint64_t left() const { return static_cast<uint64_t>(end_ - p_); }
  bool done() const { return p_ == end_; }
  uint64_t offset() const { return base_ + static_cast<uint64_t>(p_ - begin_); }
  [[noreturn]] void error(const std::string& why) const {
    throw FormatError("at byte " + std::to_string(offset()) + " (" + what_ + "): " + why);
  }

 private:
  void need(uint64_t n) const {
    if (n > left()) {
      error("needs " + std::to_string(n) + " more bytes, " + std::to_string(left()) +
            " left (truncated or corrupt)");
    }
  }
  uint64_t get(int n) {
    need(static_cast<uint64_t>(n));
    uint64_t v = 0;
    for (int i = 0; i < n; ++i) v |= static_cast<uint64_t>(p_[i]) << (8 * i);
    p_ += n;
    return v;
  }
  const uint8_t* p_;
  const uint8_t* begin_;
  const uint8_t* end_;
  uint64_t base_;
  std::string what_;
};

struct Parser {
  Recording rec;
  std::set<uint32_t> seen_schema_ids;

  void schema(In& in) {
    Schema s;
    s.id = in.u16();
    s.name = in.str();
    s.encoding = in.str();
    s.data = in.str();
    if (s.id == 0) in.error("a schema with id 0 (reserved)");
    auto [it, fresh] = rec.schemas.emplace(s.id, s);
    if (!fresh && (it->second.name != s.name || it->second.data != s.data)) {
      in.error("schema id " + std::to_string(s.id) + " defined twice, differently");
    }
  }

  void channel(In& in) {
    Channel ch;
    ch.id = in.u16();
    ch.schema_id = in.u16();
    ch.topic = in.str();
    ch.message_encoding = in.str();
    const uint32_t n = in.u32();
    const uint64_t at = in.offset();
    const uint8_t* p = in.take(n);
    In m(p, p + n, at, "channel metadata");
    while (!m.done()) {
      std::string k = m.str();
      ch.metadata[k] = m.str();
    }
    if (ch.schema_id != 0 && rec.schemas.count(ch.schema_id) == 0) {
      in.error("channel " + std::to_string(ch.id) + " (" + ch.topic + ") names schema " +
               std::to_string(ch.schema_id) + ", which is not defined before it");
    }
    auto [it, fresh] = rec.channels.emplace(ch.id, ch);
    if (!fresh && (it->second.topic != ch.topic || it->second.schema_id != ch.schema_id)) {
      in.error("channel id " + std::to_string(ch.id) + " defined twice, differently");
    }
  }

  void message(In& in) {
    Message msg;
    msg.channel_id = in.u16();
    msg.sequence = in.u32();
    msg.log_time_ns = in.u64();
    msg.publish_time_ns = in.u64();
    const uint64_t n = in.left();
    const uint8_t* p = in.take(n);
    msg.data.assign(p, p + n);
    if (rec.channels.count(msg.channel_id) == 0) {
      in.error("a message on channel " + std::to_string(msg.channel_id) +
               ", which is not defined before it");
    }
    rec.messages.push_back(std::move(msg));
  }

  // The records of [p, p + n): the data section (top level) or a chunk's records.
  void records(const uint8_t* p, uint64_t n, uint64_t base, const std::string& what, bool in_chunk,
               uint64_t* data_end_at) {
    In in(p, p + n, base, what);
    while (!in.done()) {
      const uint64_t at = in.offset();
      const uint8_t op = in.u8();
      const uint64_t len = in.u64();
      if (len > in.left()) {
        in.error("record 0x" + hex(op) + " of " + std::to_string(len) + " bytes, " +
                 std::to_string(in.left()) + " left (truncated)");
      }
      const uint8_t* body = in.take(len);
      In r(body, body + len, at + kRecordHead, "record 0x" + hex(op) + " at " + std::to_string(at));
      switch (op) {
        case kSchema:
          schema(r);
          break;
        case kChannel:
          channel(r);
          break;
        case kMessage:
          message(r);
          break;
        case kChunk:
          if (in_chunk) r.error("a chunk inside a chunk");
          chunk(r);
          break;
        case kDataEnd:
          if (in_chunk) r.error("DataEnd inside a chunk");
          *data_end_at = at;
          return;
        case kHeader:
        case kFooter:
          r.error("a header or footer record inside the data section");
        default:
          if (in_chunk && op != kSchema && op != kChannel && op != kMessage) {
            r.error("a chunk may hold schemas, channels and messages only");
          }
          break;  // message indexes, attachments, metadata: skipped
      }
    }
    if (!in_chunk) in.error("the data section has no DataEnd record (truncated)");
  }

  void chunk(In& in) {
    const uint64_t start = in.u64();
    const uint64_t end = in.u64();
    const uint64_t size = in.u64();
    const uint32_t crc = in.u32();
    const std::string compression = in.str();
    const uint64_t stored_size = in.u64();
    const uint64_t at = in.offset();
    const uint8_t* stored = in.take(stored_size);
    if (size > (uint64_t{1} << 32)) in.error("a chunk of " + std::to_string(size) + " bytes");
    std::vector<uint8_t> plain;
    if (compression.empty()) {
      if (stored_size != size) in.error("an uncompressed chunk whose sizes differ");
      plain.assign(stored, stored + stored_size);
    } else if (compression == "zstd") {
      plain.resize(size);
      const std::size_t n = ZSTD_decompress(plain.data(), plain.size(), stored, stored_size);
      if (ZSTD_isError(n) != 0) {
        in.error(std::string("the zstd chunk does not decompress: ") + ZSTD_getErrorName(n));
      }
      if (n != size) {
        in.error("the chunk decompresses to " + std::to_string(n) + " bytes, its header says " +
                 std::to_string(size));
      }
    } else {
      in.error("unsupported chunk compression '" + compression + "' (this reader: zstd, none)");
    }
    if (crc != 0 && crc32_of(0, plain.data(), plain.size()) != crc) {
      in.error("the chunk's CRC does not match its records (corrupt)");
    }
    const std::size_t first = rec.messages.size();
    records(plain.data(), plain.size(), at, "chunk at " + std::to_string(at), true, nullptr);
    for (std::size_t i = first; i < rec.messages.size(); ++i) {
      const uint64_t t = rec.messages[i].log_time_ns;
      if (t < start || t > end) in.error("a message's log time lies outside its chunk's range");
    }
  }

  static std::string hex(uint8_t op) {
    const char* digits = "0123456789abcdef";
    return std::string{digits[op >> 4], digits[op & 15]};
  }
};

}  // namespace

Recording parse(const std::vector<uint8_t>& bytes) {
  const std::size_t n = bytes.size();
  const std::size_t minimum = 2 * sizeof(kMagic) + kRecordHead + kFooterContent;
  if (n < minimum) {
    throw FormatError("too short for an MCAP file (" + std::to_string(n) + " bytes; truncated?)");
  }
  if (std::memcmp(bytes.data(), kMagic, sizeof(kMagic)) != 0) {
    throw FormatError("not an MCAP file (no MCAP magic at the start)");
  }
  if (std::memcmp(bytes.data() + n - sizeof(kMagic), kMagic, sizeof(kMagic)) != 0) {
    throw FormatError("no MCAP magic at the end: the file is truncated (recording interrupted?)");
  }
  const std::size_t footer_at = n - sizeof(kMagic) - kRecordHead - kFooterContent;
  In footer(bytes.data() + footer_at, bytes.data() + n - sizeof(kMagic), footer_at, "footer");
  if (footer.u8() != kFooter || footer.u64() != kFooterContent) footer.error("no footer record");
  const uint64_t summary_start = footer.u64();
  const uint64_t summary_offset_start = footer.u64();
  const uint32_t summary_crc = footer.u32();

  Parser p;
  In head(bytes.data() + sizeof(kMagic), bytes.data() + footer_at, sizeof(kMagic), "header");
  if (head.u8() != kHeader) head.error("the first record is not a header");
  const uint64_t head_len = head.u64();
  {
    const uint8_t* h = head.take(head_len);
    In hr(h, h + head_len, sizeof(kMagic) + kRecordHead, "header");
    p.rec.profile = hr.str();
    p.rec.library = hr.str();
  }
  const uint64_t data_at = head.offset();
  const uint64_t data_limit = summary_start != 0 ? summary_start : footer_at;
  if (data_limit < data_at || data_limit > footer_at) {
    footer.error("summary_start " + std::to_string(summary_start) + " lies outside the file");
  }
  uint64_t data_end_at = 0;
  p.records(bytes.data() + data_at, data_limit - data_at, data_at, "data section", false,
            &data_end_at);
  {
    In de(bytes.data() + data_end_at + kRecordHead, bytes.data() + data_limit,
          data_end_at + kRecordHead, "DataEnd");
    const uint32_t crc = de.u32();
    if (crc != 0 && crc32_of(0, bytes.data(), data_end_at) != crc) {
      de.error("the data section's CRC does not match (corrupt)");
    }
  }
  if (summary_start != 0) {
    if (summary_offset_start < summary_start || summary_offset_start > footer_at) {
      footer.error("summary_offset_start " + std::to_string(summary_offset_start) +
                   " lies outside the summary");
    }
    const uint64_t crc_len = footer_at + kRecordHead + 16 - summary_start;
    if (summary_crc != 0 && crc32_of(0, bytes.data() + summary_start, crc_len) != summary_crc) {
      footer.error("the summary's CRC does not match (corrupt)");
    }
    In s(bytes.data() + summary_start, bytes.data() + summary_offset_start, summary_start,
         "summary");
    while (!s.done()) {
      const uint8_t op = s.u8();
      const uint64_t len = s.u64();
      const uint8_t* body = s.take(len);
      if (op != kStatistics) continue;
      In st(body, body + len, s.offset() - len, "statistics");
      Statistics& t = p.rec.statistics;
      t.message_count = st.u64();
      t.schema_count = st.u16();
      t.channel_count = st.u32();
      st.u32();  // attachments
      st.u32();  // metadata
      t.chunk_count = st.u32();
      t.message_start_time = st.u64();
      t.message_end_time = st.u64();
      const uint32_t m = st.u32();
      const uint64_t at = st.offset();
      const uint8_t* mp = st.take(m);
      In counts(mp, mp + m, at, "statistics channel counts");
      while (!counts.done()) {
        const uint16_t ch = counts.u16();
        t.channel_message_counts[ch] = counts.u64();
      }
      p.rec.has_statistics = true;
    }
    if (p.rec.has_statistics) {
      const Statistics& t = p.rec.statistics;
      if (t.message_count != p.rec.messages.size()) {
        throw FormatError("the statistics count " + std::to_string(t.message_count) +
                          " messages, the data section holds " +
                          std::to_string(p.rec.messages.size()) + " (corrupt)");
      }
    }
  }
  return std::move(p.rec);
}

Recording read_file(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw FormatError(path + ": cannot open: " + std::strerror(errno));
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  try {
    return parse(bytes);
  } catch (const FormatError& e) {
    throw FormatError(path + ": " + e.what());
  }
}

}  // namespace mpog::mcap
