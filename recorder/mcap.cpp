#include "recorder/mcap.hpp"

#include <algorithm>
#include <array>
#include <cstring>
#include <stdexcept>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <zstd.h>

namespace cdcr::recording::mcap {
namespace {

/// The largest uncompressed chunk the reader accepts (the writer's are 1 MiB).
constexpr std::uint64_t kMaxChunkBytes = 256ull << 20;
constexpr std::array<char, 8> kMagic = {'\x89', 'M', 'C', 'A', 'P', '0', '\r', '\n'};
enum Op : std::uint8_t {
  kHeader = 0x01, kFooter = 0x02, kSchema = 0x03, kChannel = 0x04, kMessage = 0x05, kChunk = 0x06,
  kMessageIndex = 0x07, kChunkIndex = 0x08, kStatistics = 0x0B, kMetadata = 0x0C, kMetadataIndex = 0x0D,
  kSummaryOffset = 0x0E, kDataEnd = 0x0F,
};

std::array<std::uint32_t, 256> make_crc_table() {
  std::array<std::uint32_t, 256> table{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1u) != 0 ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    table[i] = c;
  }
  return table;
}

// ---- little-endian writing ----
void put_u8(std::string& s, std::uint8_t v) { s.push_back(static_cast<char>(v)); }
void put_u16(std::string& s, std::uint16_t v) { for (int i = 0; i < 2; ++i) s.push_back(static_cast<char>(v >> (8 * i))); }
void put_u32(std::string& s, std::uint32_t v) { for (int i = 0; i < 4; ++i) s.push_back(static_cast<char>(v >> (8 * i))); }
void put_u64(std::string& s, std::uint64_t v) { for (int i = 0; i < 8; ++i) s.push_back(static_cast<char>(v >> (8 * i))); }
void put_string(std::string& s, std::string_view v) {
  put_u32(s, static_cast<std::uint32_t>(v.size()));
  s.append(v);
}
void put_string_map(std::string& s, const std::map<std::string, std::string>& m) {
  std::string body;
  for (const auto& [k, v] : m) {
    put_string(body, k);
    put_string(body, v);
  }
  put_string(s, body);   // a uint32 byte length then the entries
}

std::string schema_body(const Schema& schema) {
  std::string b;
  put_u16(b, schema.id);
  put_string(b, schema.name);
  put_string(b, schema.encoding);
  put_string(b, schema.data);
  return b;
}
std::string channel_body(const Channel& channel) {
  std::string b;
  put_u16(b, channel.id);
  put_u16(b, channel.schema_id);
  put_string(b, channel.topic);
  put_string(b, channel.message_encoding);
  put_string_map(b, channel.metadata);
  return b;
}

// ---- bounded reading ----
class Cursor {
 public:
  Cursor(const char* data, std::size_t size, std::uint64_t base, const std::string& file)
      : p_(data), n_(size), base_(base), file_(file) {}
  std::size_t left() const noexcept { return n_ - at_; }
  std::uint64_t offset() const noexcept { return base_ + at_; }
  [[noreturn]] void fail(const std::string& what) const {
    throw std::runtime_error(fmt::format("{}: byte {}: {}", file_, offset(), what));
  }
  const char* take(std::size_t k, const char* what) {
    if (k > left()) fail(fmt::format("{} needs {} bytes, {} left", what, k, left()));
    const char* r = p_ + at_;
    at_ += k;
    return r;
  }
  template <class T>
  T uint(const char* what) {
    const auto* b = reinterpret_cast<const unsigned char*>(take(sizeof(T), what));
    T v = 0;
    for (std::size_t i = 0; i < sizeof(T); ++i) v |= static_cast<T>(static_cast<T>(b[i]) << (8 * i));
    return v;
  }
  std::string string(const char* what) {
    const auto len = uint<std::uint32_t>(what);
    return std::string(take(len, what), len);
  }
  std::map<std::string, std::string> string_map(const char* what) {
    const auto len = uint<std::uint32_t>(what);
    Cursor inner(take(len, what), len, offset() - len, file_);
    std::map<std::string, std::string> m;
    while (inner.left() > 0) {
      std::string k = inner.string(what);
      m[std::move(k)] = inner.string(what);
    }
    return m;
  }

 private:
  const char* p_;
  std::size_t n_;
  std::size_t at_ = 0;
  std::uint64_t base_;
  const std::string& file_;
};

}  // namespace

std::uint32_t crc32(const void* data, std::size_t size, std::uint32_t crc) noexcept {
  static const std::array<std::uint32_t, 256> table = make_crc_table();
  const auto* p = static_cast<const unsigned char*>(data);
  crc = ~crc;
  for (std::size_t i = 0; i < size; ++i) crc = table[(crc ^ p[i]) & 0xffu] ^ (crc >> 8);
  return ~crc;
}

std::string_view to_string(Compression compression) noexcept {
  return compression == Compression::kZstd ? "zstd" : "";
}


// ---- Writer ----

Writer::Writer(const std::filesystem::path& path, Options options) : path_(path), options_(std::move(options)) {
  out_.open(path, std::ios::binary | std::ios::trunc);
  if (!out_) throw std::invalid_argument(fmt::format("MCAP: cannot write '{}'", path.string()));
  std::string head(kMagic.begin(), kMagic.end());
  std::string body;
  put_string(body, options_.profile);
  put_string(body, options_.library);
  put_record(head, kHeader, body);
  emit(head);
}

Writer::~Writer() {
  if (closed_) return;
  try {
    close();
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
  }
}

std::uint16_t Writer::add_schema(std::string name, std::string encoding, std::string data) {
  for (const Schema& s : schemas_)
    if (s.name == name) return s.id;
  if (schemas_.size() >= 0xfffe) throw std::invalid_argument("MCAP: more than 65534 schemas");
  schemas_.push_back(Schema{static_cast<std::uint16_t>(schemas_.size() + 1), std::move(name), std::move(encoding),
                            std::move(data)});
  schema_in_chunk_.push_back(false);
  schema_written_.push_back(false);
  return schemas_.back().id;
}

std::uint16_t Writer::add_channel(std::uint16_t schema_id, std::string topic, std::string message_encoding,
                                  std::map<std::string, std::string> metadata) {
  if (schema_id == 0 || schema_id > schemas_.size())
    throw std::invalid_argument(fmt::format("MCAP: channel '{}' names schema {}, which was not added", topic, schema_id));
  if (channels_.size() >= 0xffff) throw std::invalid_argument("MCAP: more than 65535 channels");
  channels_.push_back(Channel{static_cast<std::uint16_t>(channels_.size()), schema_id, std::move(topic),
                              std::move(message_encoding), std::move(metadata)});
  channel_in_chunk_.push_back(false);
  channel_written_.push_back(false);
  return channels_.back().id;
}

void Writer::put_record(std::string& out, std::uint8_t opcode, const std::string& body) {
  put_u8(out, opcode);
  put_u64(out, body.size());
  out += body;
}

void Writer::emit(const std::string& bytes) {
  out_.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!out_) throw std::runtime_error(fmt::format("MCAP: writing '{}' failed (disk full?)", path_.string()));
  data_crc_ = crc32(bytes.data(), bytes.size(), data_crc_);
  offset_ += bytes.size();
}

void Writer::write(std::uint16_t channel_id, std::uint32_t sequence, std::uint64_t log_time_ns,
                   std::uint64_t publish_time_ns, const void* data, std::size_t size) {
  if (closed_) throw std::runtime_error("MCAP: write after close");
  if (channel_id >= channels_.size())
    throw std::invalid_argument(fmt::format("MCAP: message on channel {}, which was not added", channel_id));
  // Every chunk carries the schemas and channels its messages use, so each can be read on its own.
  const Channel& channel = channels_[channel_id];
  if (!schema_in_chunk_[channel.schema_id - 1]) {
    put_record(chunk_, kSchema, schema_body(schemas_[channel.schema_id - 1]));
    schema_in_chunk_[channel.schema_id - 1] = true;
    schema_written_[channel.schema_id - 1] = true;
  }
  if (!channel_in_chunk_[channel_id]) {
    put_record(chunk_, kChannel, channel_body(channel));
    channel_in_chunk_[channel_id] = true;
    channel_written_[channel_id] = true;
  }
  chunk_index_[channel_id].emplace_back(log_time_ns, chunk_.size());
  std::string body;
  body.reserve(22 + size);
  put_u16(body, channel_id);
  put_u32(body, sequence);
  put_u64(body, log_time_ns);
  put_u64(body, publish_time_ns);
  body.append(static_cast<const char*>(data), size);
  put_record(chunk_, kMessage, body);
  if (!chunk_has_messages_) {
    chunk_start_ns_ = chunk_end_ns_ = log_time_ns;
    chunk_has_messages_ = true;
  }
  chunk_start_ns_ = std::min(chunk_start_ns_, log_time_ns);
  chunk_end_ns_ = std::max(chunk_end_ns_, log_time_ns);
  if (message_count_ == 0) start_ns_ = end_ns_ = log_time_ns;
  start_ns_ = std::min(start_ns_, log_time_ns);
  end_ns_ = std::max(end_ns_, log_time_ns);
  ++message_count_;
  ++channel_counts_[channel_id];
  if (chunk_.size() >= options_.chunk_size) flush_chunk();
}

void Writer::flush_chunk() {
  if (chunk_.empty()) return;
  std::string records;
  if (options_.compression == Compression::kZstd) {
    records.resize(ZSTD_compressBound(chunk_.size()));
    const std::size_t n = ZSTD_compress(records.data(), records.size(), chunk_.data(), chunk_.size(), 3);
    if (ZSTD_isError(n) != 0) throw std::runtime_error(fmt::format("MCAP: zstd: {}", ZSTD_getErrorName(n)));
    records.resize(n);
  } else {
    records = chunk_;
  }
  std::string body;
  put_u64(body, chunk_has_messages_ ? chunk_start_ns_ : 0);
  put_u64(body, chunk_has_messages_ ? chunk_end_ns_ : 0);
  put_u64(body, chunk_.size());
  put_u32(body, crc32(chunk_.data(), chunk_.size()));
  put_string(body, to_string(options_.compression));
  put_u64(body, records.size());
  body += records;
  std::string rec;
  put_record(rec, kChunk, body);
  ChunkIndex index{chunk_has_messages_ ? chunk_start_ns_ : 0, chunk_has_messages_ ? chunk_end_ns_ : 0, offset_,
                   rec.size(), 0, records.size(), chunk_.size(), {}};
  emit(rec);
  const std::uint64_t index_start = offset_;
  for (const auto& [channel_id, entries] : chunk_index_) {
    std::string b;
    put_u16(b, channel_id);
    put_u32(b, static_cast<std::uint32_t>(entries.size() * 16));
    for (const auto& [time, at] : entries) {
      put_u64(b, time);
      put_u64(b, at);
    }
    std::string r;
    put_record(r, kMessageIndex, b);
    index.index_offsets[channel_id] = offset_;
    emit(r);
  }
  index.index_length = offset_ - index_start;
  chunk_indexes_.push_back(std::move(index));
  chunk_.clear();
  chunk_index_.clear();
  chunk_has_messages_ = false;
  std::fill(schema_in_chunk_.begin(), schema_in_chunk_.end(), false);
  std::fill(channel_in_chunk_.begin(), channel_in_chunk_.end(), false);
}

void Writer::add_metadata(std::string name, const std::map<std::string, std::string>& values) {
  if (closed_) throw std::runtime_error("MCAP: metadata after close");
  flush_chunk();   // metadata is not allowed inside a chunk
  std::string body;
  put_string(body, name);
  put_string_map(body, values);
  std::string rec;
  put_record(rec, kMetadata, body);
  metadata_index_.emplace_back(offset_, rec.size(), std::move(name));
  emit(rec);
}

void Writer::close() {
  if (closed_) return;
  flush_chunk();
  closed_ = true;
  std::string data_end;
  std::string b;
  put_u32(b, data_crc_);
  put_record(data_end, kDataEnd, b);
  emit(data_end);

  // The summary, grouped by opcode, and one Summary Offset per group.
  const std::uint64_t summary_start = offset_;
  std::string summary;
  std::vector<std::tuple<std::uint8_t, std::uint64_t, std::uint64_t>> groups;
  auto group = [&](std::uint8_t op, const std::string& records) {
    if (records.empty()) return;
    groups.emplace_back(op, summary_start + summary.size(), records.size());
    summary += records;
  };
  std::string schemas, channels, statistics, chunk_indexes;
  for (std::size_t i = 0; i < schemas_.size(); ++i)
    if (schema_written_[i]) put_record(schemas, kSchema, schema_body(schemas_[i]));
  for (std::size_t i = 0; i < channels_.size(); ++i)
    if (channel_written_[i]) put_record(channels, kChannel, channel_body(channels_[i]));
  {
    std::string s;
    put_u64(s, message_count_);
    put_u16(s, static_cast<std::uint16_t>(std::count(schema_written_.begin(), schema_written_.end(), true)));
    put_u32(s, static_cast<std::uint32_t>(std::count(channel_written_.begin(), channel_written_.end(), true)));
    put_u32(s, 0);   // attachments
    put_u32(s, static_cast<std::uint32_t>(metadata_index_.size()));
    put_u32(s, static_cast<std::uint32_t>(chunk_indexes_.size()));
    put_u64(s, start_ns_);
    put_u64(s, end_ns_);
    std::string counts;
    for (const auto& [id, n] : channel_counts_) {
      put_u16(counts, id);
      put_u64(counts, n);
    }
    put_string(s, counts);
    put_record(statistics, kStatistics, s);
  }
  for (const ChunkIndex& c : chunk_indexes_) {
    std::string s;
    put_u64(s, c.start_ns);
    put_u64(s, c.end_ns);
    put_u64(s, c.offset);
    put_u64(s, c.length);
    std::string offsets;
    for (const auto& [id, at] : c.index_offsets) {
      put_u16(offsets, id);
      put_u64(offsets, at);
    }
    put_string(s, offsets);
    put_u64(s, c.index_length);
    put_string(s, to_string(options_.compression));
    put_u64(s, c.compressed);
    put_u64(s, c.uncompressed);
    put_record(chunk_indexes, kChunkIndex, s);
  }
  std::string metadata_indexes;
  for (const auto& [at, length, name] : metadata_index_) {
    std::string s;
    put_u64(s, at);
    put_u64(s, length);
    put_string(s, name);
    put_record(metadata_indexes, kMetadataIndex, s);
  }
  group(kSchema, schemas);
  group(kChannel, channels);
  group(kStatistics, statistics);
  group(kChunkIndex, chunk_indexes);
  group(kMetadataIndex, metadata_indexes);
  const std::uint64_t summary_offset_start = summary_start + summary.size();
  for (const auto& [op, start, length] : groups) {
    std::string s;
    put_u8(s, op);
    put_u64(s, start);
    put_u64(s, length);
    put_record(summary, kSummaryOffset, s);
  }
  std::string footer = summary;
  put_u8(footer, kFooter);
  put_u64(footer, 20);
  put_u64(footer, summary.empty() ? 0 : summary_start);
  put_u64(footer, groups.empty() ? 0 : summary_offset_start);
  put_u32(footer, crc32(footer.data(), footer.size()));
  footer.append(kMagic.begin(), kMagic.end());
  emit(footer);
  out_.flush();
  if (!out_) throw std::runtime_error(fmt::format("MCAP: writing '{}' failed (disk full?)", path_.string()));
  out_.close();
}

// ---- reader ----

namespace {

void read_records(Cursor& c, File& f, bool in_chunk, std::uint64_t& chunks, const std::string& name);

Schema parse_schema(Cursor& r) {
  Schema s;
  s.id = r.uint<std::uint16_t>("schema id");
  s.name = r.string("schema name");
  s.encoding = r.string("schema encoding");
  s.data = r.string("schema data");
  return s;
}

Channel parse_channel(Cursor& r) {
  Channel ch;
  ch.id = r.uint<std::uint16_t>("channel id");
  ch.schema_id = r.uint<std::uint16_t>("channel schema id");
  ch.topic = r.string("channel topic");
  ch.message_encoding = r.string("channel message encoding");
  ch.metadata = r.string_map("channel metadata");
  return ch;
}

void read_chunk(Cursor& r, File& f, std::uint64_t& chunks, const std::string& name) {
  r.uint<std::uint64_t>("chunk start time");
  r.uint<std::uint64_t>("chunk end time");
  const auto uncompressed_size = r.uint<std::uint64_t>("chunk uncompressed size");
  const auto crc = r.uint<std::uint32_t>("chunk crc");
  const std::string compression = r.string("chunk compression");
  const auto size = r.uint<std::uint64_t>("chunk records length");
  const std::uint64_t records_at = r.offset();
  const char* records = r.take(size, "chunk records");
  std::string plain;
  if (compression.empty()) {
    plain.assign(records, size);
  } else if (compression == "zstd") {
    // The size is the file's word: bound it, and make the frame agree, before allocating for it.
    if (uncompressed_size > kMaxChunkBytes)
      r.fail(fmt::format("a chunk of {} bytes uncompressed (at most {} read)", uncompressed_size, kMaxChunkBytes));
    if (ZSTD_getFrameContentSize(records, size) != uncompressed_size)
      r.fail(fmt::format("the zstd frame at {} does not hold the chunk's {} bytes", records_at, uncompressed_size));
    plain.resize(uncompressed_size);
    const std::size_t n = ZSTD_decompress(plain.data(), plain.size(), records, size);
    if (ZSTD_isError(n) != 0 || n != uncompressed_size)
      r.fail(fmt::format("zstd chunk at {} does not decompress to its {} bytes", records_at, uncompressed_size));
  } else {
    r.fail("chunk compression '" + compression + "' is not supported");
  }
  if (plain.size() != uncompressed_size) r.fail("chunk records differ from their uncompressed size");
  if (crc != 0 && crc32(plain.data(), plain.size()) != crc) r.fail("chunk CRC mismatch");
  Cursor inner(plain.data(), plain.size(), 0, name);
  std::uint64_t unused = 0;
  read_records(inner, f, true, unused, name);
  ++chunks;
}

void read_records(Cursor& c, File& f, bool in_chunk, std::uint64_t& chunks, const std::string& name) {
  while (c.left() > 0) {
    const auto op = c.uint<std::uint8_t>("opcode");
    const auto len = c.uint<std::uint64_t>("record length");
    const std::uint64_t at = c.offset();
    Cursor r(c.take(len, "record"), len, at, name);
    if (op == kSchema) {
      Schema s = parse_schema(r);
      if (s.id == 0) continue;   // invalid, ignored as the specification says
      if (auto it = f.schemas.find(s.id); it != f.schemas.end() && (it->second.name != s.name || it->second.data != s.data))
        r.fail(fmt::format("schema {} defined twice, differently", s.id));
      f.schemas[s.id] = std::move(s);
    } else if (op == kChannel) {
      Channel ch = parse_channel(r);
      if (ch.schema_id != 0 && !f.schemas.contains(ch.schema_id))
        r.fail(fmt::format("channel {} names schema {} before it was defined", ch.id, ch.schema_id));
      f.channels[ch.id] = std::move(ch);
    } else if (op == kMessage) {
      Message m;
      m.channel_id = r.uint<std::uint16_t>("message channel");
      m.sequence = r.uint<std::uint32_t>("message sequence");
      m.log_time_ns = r.uint<std::uint64_t>("message log time");
      m.publish_time_ns = r.uint<std::uint64_t>("message publish time");
      if (!f.channels.contains(m.channel_id)) r.fail(fmt::format("message on channel {}, not defined before", m.channel_id));
      const std::size_t n = r.left();
      m.data.assign(r.take(n, "message data"), n);
      f.messages.push_back(std::move(m));
    } else if (op == kChunk && !in_chunk) {
      read_chunk(r, f, chunks, name);
    } else if (op == kMetadata && !in_chunk) {
      std::string key = r.string("metadata name");
      f.metadata[std::move(key)] = r.string_map("metadata");
    } else if (in_chunk) {
      r.fail(fmt::format("record 0x{:02x} inside a chunk", op));
    }
    // Other data-section records (message indexes, attachments, metadata) carry nothing read here.
  }
}

}  // namespace

namespace {
/// The records of a file whose writer never closed it (killed, crashed, disk full): every whole record
/// after the Header up to the first one cut short; what a cut chunk held is lost.
File recover(const std::string& bytes, const std::string& name) {
  File f;
  f.recovered = true;
  Cursor c(bytes.data() + kMagic.size(), bytes.size() - kMagic.size(), kMagic.size(), name);
  if (c.left() < 9 || c.uint<std::uint8_t>("header opcode") != kHeader) c.fail("the first record is not a Header");
  const auto header_len = c.uint<std::uint64_t>("header length");
  Cursor h(c.take(header_len, "header"), header_len, kMagic.size() + 9, name);
  f.profile = h.string("profile");
  f.library = h.string("library");
  const std::size_t records_from = bytes.size() - c.left();
  std::size_t whole_end = records_from;
  while (c.left() >= 9) {
    Cursor peek = c;
    const auto op = peek.uint<std::uint8_t>("opcode");
    const auto len = peek.uint<std::uint64_t>("record length");
    if (len > peek.left() || op == kDataEnd || op == kFooter) break;
    c.take(9 + len, "record");
    whole_end = bytes.size() - c.left();
  }
  f.bytes_dropped = bytes.size() - whole_end;
  Cursor records(bytes.data() + records_from, whole_end - records_from, records_from, name);
  read_records(records, f, false, f.chunks, name);
  return f;
}
}  // namespace

File read_file(const std::filesystem::path& path, Truncated truncated) {
  const std::string name = path.string();
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(fmt::format("{}: cannot open", name));
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  constexpr std::size_t kFooterRecord = 1 + 8 + 20;
  if (bytes.size() < kMagic.size() || std::memcmp(bytes.data(), kMagic.data(), kMagic.size()) != 0)
    throw std::runtime_error(fmt::format("{}: not an MCAP file (no magic at the start)", name));
  if (bytes.size() < 2 * kMagic.size() + kFooterRecord ||
      std::memcmp(bytes.data() + bytes.size() - kMagic.size(), kMagic.data(), kMagic.size()) != 0) {
    if (truncated == Truncated::kRecover) return recover(bytes, name);
    throw std::runtime_error(fmt::format("{}: no magic at the end (the writer did not close the file)", name));
  }
  // Footer: the record before the trailing magic.
  const std::size_t footer_at = bytes.size() - kMagic.size() - kFooterRecord;
  Cursor footer(bytes.data() + footer_at, kFooterRecord, footer_at, name);
  if (footer.uint<std::uint8_t>("footer opcode") != kFooter || footer.uint<std::uint64_t>("footer length") != 20)
    footer.fail("no footer record before the trailing magic");
  const auto summary_start = footer.uint<std::uint64_t>("summary start");
  footer.uint<std::uint64_t>("summary offset start");
  const auto summary_crc = footer.uint<std::uint32_t>("summary crc");
  // The summary, if any, lies between the Header and the footer (a value inside the magic or the
  // Header would make the data section's length negative).
  constexpr std::size_t kMinHeaderEnd = kMagic.size() + 1 + 8 + 4 + 4;
  if (summary_start != 0 && (summary_start < kMinHeaderEnd || summary_start > footer_at))
    footer.fail(fmt::format("summary start {} outside the file's {} bytes between header and footer", summary_start,
                            footer_at));
  const std::size_t crc_from = summary_start != 0 ? summary_start : footer_at;
  if (summary_crc != 0 && crc32(bytes.data() + crc_from, footer_at + 1 + 8 + 16 - crc_from) != summary_crc)
    footer.fail("summary CRC mismatch");

  File f;
  const std::size_t data_end = summary_start != 0 ? summary_start : footer_at;
  Cursor c(bytes.data() + kMagic.size(), data_end - kMagic.size(), kMagic.size(), name);
  if (c.uint<std::uint8_t>("header opcode") != kHeader) c.fail("the first record is not a Header");
  const auto header_len = c.uint<std::uint64_t>("header length");
  Cursor h(c.take(header_len, "header"), header_len, kMagic.size() + 9, name);
  f.profile = h.string("profile");
  f.library = h.string("library");
  // The data section up to Data End, whose CRC covers every byte before it.
  std::uint64_t data_end_at = 0;
  {
    Cursor scan = c;
    while (scan.left() > 0) {
      const std::uint64_t at = scan.offset();
      const auto op = scan.uint<std::uint8_t>("opcode");
      const auto len = scan.uint<std::uint64_t>("record length");
      const char* body = scan.take(len, "record");
      if (op == kDataEnd) {
        data_end_at = at;
        Cursor d(body, len, at + 9, name);
        const auto crc = d.uint<std::uint32_t>("data section crc");
        if (crc != 0 && crc32(bytes.data(), at) != crc) d.fail("data section CRC mismatch");
        break;
      }
    }
    if (data_end_at == 0) c.fail("no Data End record");
  }
  Cursor records(bytes.data() + c.offset(), data_end_at - c.offset(), c.offset(), name);
  read_records(records, f, false, f.chunks, name);
  // The summary's statistics must agree with the data.
  if (summary_start != 0) {
    Cursor s(bytes.data() + summary_start, footer_at - summary_start, summary_start, name);
    while (s.left() > 0) {
      const auto op = s.uint<std::uint8_t>("opcode");
      const auto len = s.uint<std::uint64_t>("record length");
      Cursor r(s.take(len, "record"), len, s.offset() - len, name);
      if (op != kStatistics) continue;
      if (r.uint<std::uint64_t>("message count") != f.messages.size())
        r.fail("the Statistics' message count differs from the messages in the file");
      r.uint<std::uint16_t>("schema count");
      r.uint<std::uint32_t>("channel count");
      r.uint<std::uint32_t>("attachment count");
      r.uint<std::uint32_t>("metadata count");
      if (r.uint<std::uint32_t>("chunk count") != f.chunks) r.fail("the Statistics' chunk count differs from the file");
      r.uint<std::uint64_t>("start");
      r.uint<std::uint64_t>("end");
      const auto map_len = r.uint<std::uint32_t>("channel counts");
      Cursor m(r.take(map_len, "channel counts"), map_len, r.offset() - map_len, name);
      while (m.left() > 0) {
        const auto id = m.uint<std::uint16_t>("channel id");
        f.statistics_channel_counts[id] = m.uint<std::uint64_t>("channel count");
      }
    }
  }
  return f;
}

}  // namespace cdcr::recording::mcap
