// The MCAP writer against two readers: our own (every length, offset and CRC checked) and the
// format's reference reader, @mcap/core (tests/mcap/check_mcap.mjs, run with node), which nobody
// here wrote. CRC-32 against zlib's.
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <zlib.h>

#include "recorder/mcap.hpp"
#include "recorder/recording.hpp"
#include "tests/support/mcap_reference.hpp"

namespace cdcr::recording::mcap {
namespace {

std::filesystem::path temp_file(const std::string& stem) {
  return std::filesystem::temp_directory_path() / (stem + "_" + std::to_string(::getpid()) + ".mcap");
}

std::string hex(const std::string& bytes) {
  static const char* digits = "0123456789abcdef";
  std::string out;
  for (unsigned char c : bytes) {
    out += digits[c >> 4];
    out += digits[c & 15];
  }
  return out;
}

struct Sent {
  std::uint16_t channel;
  std::uint64_t time;
  std::string data;
};

/// Three channels on two schemas, `n` messages each, interleaved in time; returns what was sent.
std::vector<Sent> write_sample_file(const std::filesystem::path& path, Compression compression, std::size_t chunk_size,
                                    int n) {
  Writer::Options options;
  options.compression = compression;
  options.chunk_size = chunk_size;
  options.profile = "";
  Writer w(path, options);
  const std::uint16_t tip = w.add_schema("cdcr::msg::TipState", "omgidl", "module cdcr { module msg { struct TipState { double t_s; }; }; };");
  const std::uint16_t cmd = w.add_schema("cdcr::msg::CableCmd", "omgidl", "module cdcr { module msg { struct CableCmd { double x; }; }; };");
  EXPECT_EQ(w.add_schema("cdcr::msg::TipState", "omgidl", "ignored: same name"), tip);
  const std::uint16_t a = w.add_channel(tip, "cdcr/tip_state", "cdr");
  const std::uint16_t b = w.add_channel(cmd, "cdcr/cable_cmd", "cdr", {{"controller", "fnitsmc-a"}});
  const std::uint16_t c = w.add_channel(cmd, "cdcr/cable_cmd_b", "cdr");
  std::mt19937 rng(7);
  std::vector<Sent> sent;
  for (int k = 0; k < n; ++k) {
    for (const std::uint16_t ch : {a, b, c}) {
      std::string data(8 + rng() % 200, '\0');
      for (char& x : data) x = static_cast<char>(rng());
      const std::uint64_t t = 1'000'000'000ull + 1'000'000ull * static_cast<std::uint64_t>(k) + ch;
      w.write(ch, static_cast<std::uint32_t>(k), t, t - 5, data.data(), data.size());
      sent.push_back({ch, t, data});
    }
  }
  w.add_metadata("cdcr_recorder", {{"end", "samples=3"}, {"format", "test"}});
  w.close();
  EXPECT_EQ(w.messages_written(), sent.size());
  return sent;
}

nlohmann::json reference_reader(const std::filesystem::path& path) { return test_support::mcap_reference_reader(path); }

TEST(Mcap, Crc32IsZlibs) {
  std::mt19937 rng(3);
  for (std::size_t size : {0u, 1u, 7u, 64u, 1000u, 65537u}) {
    std::string data(size, '\0');
    for (char& c : data) c = static_cast<char>(rng());
    const auto expected = static_cast<std::uint32_t>(::crc32(0L, reinterpret_cast<const Bytef*>(data.data()),
                                                             static_cast<uInt>(data.size())));
    EXPECT_EQ(crc32(data.data(), data.size()), expected) << size;
    // Continued over two pieces, as the writer does.
    const std::size_t half = size / 2;
    EXPECT_EQ(crc32(data.data() + half, size - half, crc32(data.data(), half)), expected) << size;
  }
}

TEST(Mcap, OurReaderGetsBackEveryMessageWithEitherCompression) {
  for (const Compression compression : {Compression::kNone, Compression::kZstd}) {
    const auto path = temp_file(std::string("cdcr_mcap_roundtrip_") + std::string(to_string(compression)));
    // Small chunks: several of them, each restating its schemas and channels.
    const std::vector<Sent> sent = write_sample_file(path, compression, 4096, 60);
    const File f = read_file(path);
    EXPECT_EQ(f.library, "cdcr-recorder");
    ASSERT_EQ(f.schemas.size(), 2u);
    EXPECT_EQ(f.schemas.at(1).name, "cdcr::msg::TipState");
    EXPECT_EQ(f.schemas.at(2).encoding, "omgidl");
    ASSERT_EQ(f.channels.size(), 3u);
    EXPECT_EQ(f.channels.at(1).metadata.at("controller"), "fnitsmc-a");
    EXPECT_GT(f.chunks, 3u);
    ASSERT_EQ(f.messages.size(), sent.size());
    for (std::size_t i = 0; i < sent.size(); ++i) {
      EXPECT_EQ(f.messages[i].channel_id, sent[i].channel);
      EXPECT_EQ(f.messages[i].log_time_ns, sent[i].time);
      EXPECT_EQ(f.messages[i].publish_time_ns, sent[i].time - 5);
      EXPECT_EQ(f.messages[i].data, sent[i].data) << i;
    }
    EXPECT_EQ(f.statistics_channel_counts.at(0), 60u);
    EXPECT_EQ(f.metadata.at("cdcr_recorder").at("end"), "samples=3");
    std::filesystem::remove(path);
  }
}

// A recorder killed before it closed its file: the whole chunks are read back, the cut one is lost.
TEST(Mcap, AFileNeverClosedIsRefusedUnlessRecoveredAndThenGivesItsWholeChunks) {
  const auto path = temp_file("cdcr_mcap_truncated");
  const std::vector<Sent> sent = write_sample_file(path, Compression::kZstd, 4096, 60);
  const File whole = read_file(path);
  ASSERT_GT(whole.chunks, 3u);
  std::ifstream in(path, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  in.close();
  // Cut inside the data section: in the middle of the file, and just after the first quarter.
  for (const std::size_t keep : {bytes.size() / 2, bytes.size() / 4}) {
    {
      std::ofstream out(path, std::ios::binary | std::ios::trunc);
      out.write(bytes.data(), static_cast<std::streamsize>(keep));
    }
    EXPECT_THROW(read_file(path), std::runtime_error) << keep;
    const File f = read_file(path, Truncated::kRecover);
    EXPECT_TRUE(f.recovered);
    EXPECT_GT(f.chunks, 0u) << keep;
    EXPECT_LT(f.chunks, whole.chunks) << keep;
    EXPECT_GT(f.bytes_dropped, 0u) << keep;
    ASSERT_GT(f.messages.size(), 0u) << keep;
    ASSERT_LT(f.messages.size(), sent.size()) << keep;
    for (std::size_t i = 0; i < f.messages.size(); ++i) {   // a prefix of what was written, in order
      EXPECT_EQ(f.messages[i].channel_id, sent[i].channel) << i;
      EXPECT_EQ(f.messages[i].data, sent[i].data) << i;
    }
  }
  // A whole file is checked in full either way.
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  }
  EXPECT_FALSE(read_file(path, Truncated::kRecover).recovered);
  std::filesystem::remove(path);
}

TEST(Mcap, TheFormatsReferenceReaderReadsEveryRecordAndTheIndexes) {
  for (const Compression compression : {Compression::kNone, Compression::kZstd}) {
    SCOPED_TRACE(std::string("compression '") + std::string(to_string(compression)) + "'");
    const auto path = temp_file(std::string("cdcr_mcap_reference_") + std::string(to_string(compression)));
    const std::vector<Sent> sent = write_sample_file(path, compression, 4096, 60);
    const nlohmann::json j = reference_reader(path);
    ASSERT_FALSE(j.is_null());
    EXPECT_EQ(j["messages"], sent.size());
    EXPECT_EQ(j["indexedMessages"], sent.size()) << "the chunk and message indexes lead to every message";
    EXPECT_EQ(j["statisticsMessageCount"], sent.size());
    EXPECT_EQ(j["counts"]["cdcr/tip_state"], 60);
    EXPECT_EQ(j["counts"]["cdcr/cable_cmd"], 60);
    EXPECT_EQ(j["indexedCounts"]["cdcr/cable_cmd_b"], 60);
    EXPECT_GT(j["chunkIndexes"].get<int>(), 3);
    EXPECT_EQ(j["opcodes"]["DataEnd"], 1);
    EXPECT_EQ(j["opcodes"]["Footer"], 1);
    EXPECT_EQ(j["opcodes"]["Statistics"], 1);
    EXPECT_EQ(j["opcodes"]["Metadata"], 1);
    EXPECT_EQ(j["opcodes"]["MetadataIndex"], 1);
    // The stream reader hands out a chunk's records, not the chunk; every chunk restates its schemas.
    EXPECT_EQ(j["opcodes"]["Schema"].get<int>(), 2 * j["chunkIndexes"].get<int>() + 2) << "2 a chunk + 2 in the summary";
    EXPECT_EQ(j["opcodes"]["MessageIndex"].get<int>(), 3 * j["chunkIndexes"].get<int>());
    EXPECT_EQ(j["library"], "cdcr-recorder");
    // The bytes of a message as the other reader saw them.
    EXPECT_EQ(j["firstData"]["cdcr/tip_state"], hex(sent[0].data));
    ASSERT_EQ(j["schemas"].size(), 2u);
    EXPECT_EQ(j["schemas"][0]["name"], "cdcr::msg::TipState");
    EXPECT_EQ(j["schemas"][0]["encoding"], "omgidl");
    std::filesystem::remove(path);
  }
}

TEST(Mcap, AnEmptyFileIsValidForBothReaders) {
  const auto path = temp_file("cdcr_mcap_empty");
  {
    Writer w(path, Writer::Options{});
    w.close();
  }
  const File f = read_file(path);
  EXPECT_TRUE(f.messages.empty());
  EXPECT_EQ(f.chunks, 0u);
  const nlohmann::json j = reference_reader(path);
  ASSERT_FALSE(j.is_null());
  EXPECT_EQ(j["messages"], 0);
  std::filesystem::remove(path);
}

std::string file_bytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {(std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>()};
}

void put_file(const std::filesystem::path& path, const std::string& b) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(b.data(), static_cast<std::streamsize>(b.size()));
}

/// Offset of the first top-level record with `opcode` after the magic (test files are well formed).
std::size_t record_at(const std::string& b, std::uint8_t opcode) {
  std::size_t at = 8;
  while (at + 9 <= b.size() && static_cast<std::uint8_t>(b[at]) != opcode) {
    std::uint64_t len = 0;
    for (int i = 0; i < 8; ++i) len |= static_cast<std::uint64_t>(static_cast<unsigned char>(b[at + 1 + i])) << (8 * i);
    at += 9 + len;
  }
  return at;
}

void put_u64_at(std::string& b, std::size_t at, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) b[at + i] = static_cast<char>(v >> (8 * i));
}

TEST(Mcap, ForgedSizesAndOffsetsAreRefusedWithoutReadingOrAllocatingForThem) {
  const auto path = temp_file("cdcr_mcap_forged");
  write_sample_file(path, Compression::kZstd, 4096, 20);
  const std::string good = file_bytes(path);
  auto refused = [&](const std::string& b, const std::string& expected) {
    put_file(path, b);
    try {
      read_file(path);
      ADD_FAILURE() << "accepted a file that should fail with: " << expected;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(expected), std::string::npos) << e.what();
    }
  };
  // A summary start inside the magic (it would make the data section's length negative).
  std::string b = good;
  const std::size_t footer = b.size() - 8 - 29;
  put_u64_at(b, footer + 9, 3);
  for (int i = 0; i < 4; ++i) b[footer + 25 + i] = 0;   // summary CRC "not available"
  refused(b, "summary start 3");
  // A zstd chunk claiming 4 GiB uncompressed: refused before any allocation (data CRC switched off).
  b = good;
  const std::size_t chunk = record_at(b, 0x06);
  put_u64_at(b, chunk + 9 + 16, std::uint64_t{1} << 32);
  const std::size_t data_end = record_at(b, 0x0F);
  for (int i = 0; i < 4; ++i) b[data_end + 9 + i] = 0;
  refused(b, "uncompressed");
  // The same chunk claiming a size the frame does not hold.
  b = good;
  put_u64_at(b, chunk + 9 + 16, 100);
  for (int i = 0; i < 4; ++i) b[data_end + 9 + i] = 0;
  refused(b, "does not hold");
  // Random damage: refused with a message or read, never a crash or a hang.
  std::mt19937 rng(11);
  for (int trial = 0; trial < 400; ++trial) {
    b = good;
    const int flips = 1 + static_cast<int>(rng() % 8);
    for (int i = 0; i < flips; ++i) b[rng() % b.size()] = static_cast<char>(rng());
    if (rng() % 4 == 0) b.resize(rng() % b.size());
    put_file(path, b);
    try {
      (void)read_file(path);
    } catch (const std::runtime_error&) {
    }
  }
  std::filesystem::remove(path);
}

TEST(Mcap, ADamagedFileIsRefusedNamingTheByte) {
  const auto path = temp_file("cdcr_mcap_damaged");
  write_sample_file(path, Compression::kNone, 4096, 20);
  std::string bytes;
  {
    std::ifstream in(path, std::ios::binary);
    bytes.assign((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  }
  auto write_back = [&](const std::string& b) {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(b.data(), static_cast<std::streamsize>(b.size()));
  };
  auto refused = [&](const std::string& b, const std::string& expected) {
    write_back(b);
    try {
      read_file(path);
      ADD_FAILURE() << "accepted a file that should fail with: " << expected;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(expected), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos) << e.what();
    }
  };
  refused(bytes.substr(0, bytes.size() - 3), "magic");                      // truncated
  std::string flipped = bytes;
  flipped[200] = static_cast<char>(flipped[200] ^ 0x40);                  // inside the first chunk's records
  refused(flipped, "CRC");
  std::string summary = bytes;
  summary[summary.size() - 8 - 29 - 10] ^= 0x01;                           // inside the summary offsets
  refused(summary, "summary CRC");
  refused(std::string("not an mcap file at all, long enough to hold the footer and both magics"), "magic");
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace cdcr::recording::mcap

// ---- the exports (recording.hpp) --------------------------------------------------------------------

namespace cdcr::recording {
namespace {

std::string read_all(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

TEST(Export, TextIsTheSameFileAndCsvQuotesTextAndDefusesFormulas) {
  const auto dir = std::filesystem::temp_directory_path() / ("cdcr_export_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const auto text = dir / "run.txt";
  const std::string original =
      "# cdcr recording v1\n"
      "#columns cdcr/system_status,header.cycle,state,last_event\n"
      "cdcr/system_status,7,1,=HYPERLINK(\"http://x\")\n"
      "#columns cdcr/reference,header.cycle,p_WT_m_0\n"
      "cdcr/reference,7,-0.25\n"
      "cdcr/system_status,8,2,fallback from a to b\n"
      "# end samples=3\n";
  { std::ofstream(text) << original; }
  // The text export of a text recording is the file itself.
  export_text(text, dir / "again.txt");
  EXPECT_EQ(read_all(dir / "again.txt"), original);
  EXPECT_THROW(export_text(text, text), std::invalid_argument) << "would empty its own input";
  EXPECT_EQ(read_all(text), original);

  const auto files = export_csv(text, dir / "csv");
  ASSERT_EQ(files.size(), 2u);
  EXPECT_EQ(read_all(dir / "csv" / "cdcr_system_status.csv"),
            "header.cycle,state,last_event\n"
            "7,1,\"'=HYPERLINK(\"\"http://x\"\")\"\n"
            "8,2,fallback from a to b\n");
  EXPECT_EQ(read_all(dir / "csv" / "cdcr_reference.csv"), "header.cycle,p_WT_m_0\n7,-0.25\n")
      << "a negative number is a number, not a formula";
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace cdcr::recording
