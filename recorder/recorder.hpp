#pragma once
/// @file
/// cdcr-recorder: writes every sample of the recorded topics (recording.hpp) to a recording file.
/// The 1 kHz topics come batched in cdcr/record_batch (services/record_batch.hpp), the slow ones
/// from their own readers. Not on the control path: it acknowledges no lockstep step; its readers
/// keep 2 s of batches per source and 4000 samples per slow instance, so it may fall behind without
/// a loss, and the samples' and batches' sequence numbers tell any gap.

#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <string_view>

#include "services/node.hpp"
#include "services/wait_loop.hpp"

namespace cdcr::recording {

struct RecorderCounters {
  std::uint64_t samples = 0;
  std::uint64_t sequence_gaps = 0;   ///< samples missing between consecutive seq numbers of one writer
  std::uint64_t batches = 0;          ///< cdcr/record_batch samples taken
  std::uint64_t batch_gaps = 0;       ///< batches missing between consecutive seq numbers of one source
  std::uint64_t malformed_batches = 0;  ///< batches whose entries did not parse (recorded up to the bad one)
  std::uint64_t malformed_entries = 0;  ///< entries of an unknown topic or not a whole sample of theirs
  std::uint64_t foreign_entries = 0;    ///< whole samples their batch's source does not write (forged)
  std::uint64_t unbound_batches = 0;    ///< batches under a source id their writer's partition does not name
  std::map<std::string, std::uint64_t> samples_per_topic;
};

/// The recording file's format: the text rows of recording.hpp, or MCAP (mcap.hpp: one channel per
/// topic, each sample's wire CDR bytes, the IDL text as the omgidl schema, zstd chunks).
enum class Format : std::uint8_t { kText, kMcap };
/// "text" or "mcap"; "" picks by the file's extension (.mcap: MCAP). Throws std::invalid_argument
/// naming the value otherwise.
Format format_for(std::string_view format, const std::filesystem::path& out);

class Recorder {
 public:
  /// Opens `out` for writing (throws std::invalid_argument naming it if it cannot) and creates the
  /// readers (throws as Reader).
  Recorder(const dds::Participant& participant, const std::filesystem::path& out, Format format = Format::kText);
  ~Recorder();
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  /// Records until a stop is requested (request_stop(), or SIGINT/SIGTERM through StopOnSignals on
  /// loop()), or `duration_s` of wall time passed (0: no limit). Flushes and writes the end line.
  void run(double duration_s);
  dds::WaitLoop& loop() noexcept;
  const RecorderCounters& counters() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cdcr::recording
