#pragma once
/// @file
/// cdcr-recorder: subscribes to every recorded topic (recording.hpp) and writes each sample it
/// receives to a recording file. Not on the control path: it acknowledges no lockstep step; its readers
/// keep 4000 samples per instance (QoS profile record_reader), so it may fall seconds behind without a
/// loss, and the samples' sequence numbers tell any gap.

#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <string>

#include "services/node.hpp"
#include "services/wait_loop.hpp"

namespace cdcr::recording {

struct RecorderCounters {
  std::uint64_t samples = 0;
  std::uint64_t sequence_gaps = 0;   ///< samples missing between consecutive seq numbers of one writer
  std::map<std::string, std::uint64_t> samples_per_topic;
};

class Recorder {
 public:
  /// Opens `out` for writing (throws std::invalid_argument naming it if it cannot) and creates the
  /// readers (throws as Reader).
  Recorder(const dds::Participant& participant, const std::filesystem::path& out);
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
