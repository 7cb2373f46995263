#pragma once
/// @file
/// MCAP (https://mcap.dev, specification v0): the open recording format Foxglove, PlotJuggler's MCAP
/// plug-in and rosbag2 read. A writer of chunked, indexed files (optionally zstd-compressed) and a
/// reader that checks every length, offset and CRC it meets. No Debian package implements MCAP;
/// tests/mcap checks the writer's files with the format's reference reader (@mcap/core).
///
/// Layout written: magic, Header, then per chunk: Chunk(Schema/Channel/Message records) and one
/// Message Index per channel in it; Data End; the summary (every Schema, every Channel, Statistics,
/// every Chunk Index, grouped by opcode), a Summary Offset per group, Footer, magic.

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <tuple>
#include <vector>

namespace cdcr::recording::mcap {

/// CRC-32 (IEEE 802.3, reflected, as zlib's crc32 and the MCAP specification), continued from `crc`.
std::uint32_t crc32(const void* data, std::size_t size, std::uint32_t crc = 0) noexcept;

enum class Compression : std::uint8_t { kNone, kZstd };
std::string_view to_string(Compression compression) noexcept;   ///< "" or "zstd" (the Chunk field)

struct Schema {
  std::uint16_t id = 0;
  std::string name;        ///< e.g. "cdcr::msg::TipState"
  std::string encoding;    ///< e.g. "omgidl"
  std::string data;        ///< e.g. the IDL text
};

struct Channel {
  std::uint16_t id = 0;
  std::uint16_t schema_id = 0;
  std::string topic;
  std::string message_encoding;   ///< e.g. "cdr"
  std::map<std::string, std::string> metadata;
};

/// Writes one MCAP file. Not real-time safe (file I/O, allocation); not thread-safe.
class Writer {
 public:
  struct Options {
    Compression compression = Compression::kZstd;
    std::size_t chunk_size = 1 << 20;   ///< a chunk is closed once its records reach this many bytes
    std::string profile;                ///< the Header's profile ("" : none)
    std::string library = "cdcr-recorder";
  };
  /// Opens `path` (replaced). Throws std::invalid_argument naming it if it cannot be written.
  Writer(const std::filesystem::path& path, Options options);
  /// Closes the file if close() was not called (errors are then only logged).
  ~Writer();
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  /// Registers a schema and returns its id (1, 2, ...). The same name twice returns the first id.
  std::uint16_t add_schema(std::string name, std::string encoding, std::string data);
  /// Registers a channel and returns its id (0, 1, ...). Throws std::invalid_argument for an
  /// unknown schema id.
  std::uint16_t add_channel(std::uint16_t schema_id, std::string topic, std::string message_encoding,
                            std::map<std::string, std::string> metadata = {});
  /// Appends one message. Throws std::invalid_argument for an unknown channel, std::runtime_error
  /// when writing fails.
  void write(std::uint16_t channel_id, std::uint32_t sequence, std::uint64_t log_time_ns,
             std::uint64_t publish_time_ns, const void* data, std::size_t size);
  /// A Metadata record (name + key/value pairs), indexed in the summary. Throws as write().
  void add_metadata(std::string name, const std::map<std::string, std::string>& values);
  /// Writes the last chunk, the summary and the footer; throws std::runtime_error on a write error.
  void close();

  std::uint64_t messages_written() const noexcept { return message_count_; }

 private:
  struct ChunkIndex {
    std::uint64_t start_ns, end_ns, offset, length, index_length, compressed, uncompressed;
    std::map<std::uint16_t, std::uint64_t> index_offsets;
  };
  void flush_chunk();
  void put_record(std::string& out, std::uint8_t opcode, const std::string& body);
  void emit(const std::string& bytes);   // to the file, counting the offset and the data CRC

  std::ofstream out_;
  std::filesystem::path path_;
  Options options_;
  std::uint64_t offset_ = 0;
  std::uint32_t data_crc_ = 0;
  bool closed_ = false;
  std::vector<Schema> schemas_;
  std::vector<Channel> channels_;
  std::vector<bool> schema_in_chunk_, channel_in_chunk_;   // already written inside the current chunk
  std::vector<bool> schema_written_, channel_written_;
  std::string chunk_;   // the current chunk's uncompressed records
  std::uint64_t chunk_start_ns_ = 0, chunk_end_ns_ = 0;
  bool chunk_has_messages_ = false;
  std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> chunk_index_;   // channel -> (time, offset)
  std::vector<ChunkIndex> chunk_indexes_;
  std::map<std::uint16_t, std::uint64_t> channel_counts_;
  std::vector<std::tuple<std::uint64_t, std::uint64_t, std::string>> metadata_index_;   // offset, length, name
  std::uint64_t message_count_ = 0, start_ns_ = 0, end_ns_ = 0;
};

/// One message as read back.
struct Message {
  std::uint16_t channel_id = 0;
  std::uint32_t sequence = 0;
  std::uint64_t log_time_ns = 0;
  std::uint64_t publish_time_ns = 0;
  std::string data;
};

/// A whole file read back, in file order. Throws std::runtime_error naming the file and the byte
/// offset of the first record that is malformed (a length past the end, a bad CRC, a message on an
/// unknown channel, a missing magic or footer, a summary that disagrees with the data).
struct File {
  std::string profile, library;
  std::map<std::uint16_t, Schema> schemas;
  std::map<std::uint16_t, Channel> channels;
  std::vector<Message> messages;
  std::uint64_t chunks = 0;
  std::map<std::uint16_t, std::uint64_t> statistics_channel_counts;   ///< from the Statistics record
  std::map<std::string, std::map<std::string, std::string>> metadata;  ///< Metadata records by name
  bool recovered = false;           ///< read with Truncated::kRecover from a file that was never closed
  std::uint64_t bytes_dropped = 0;  ///< recovered: the bytes after the last whole record (a cut chunk)
};
/// What to do with a file whose end is missing (no trailing magic: the writer was killed).
enum class Truncated : std::uint8_t { kRefuse, kRecover };
/// kRecover reads such a file's whole records (File::recovered); a file that has its end is checked
/// in full either way.
File read_file(const std::filesystem::path& path, Truncated truncated = Truncated::kRefuse);

}  // namespace cdcr::recording::mcap
