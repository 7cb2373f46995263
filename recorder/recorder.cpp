#include "recorder/recorder.hpp"

#include <array>
#include <chrono>
#include <exception>
#include <fstream>
#include <optional>
#include <stdexcept>
#include <tuple>
#include <type_traits>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "services/controller_names.hpp"
#include "config/rate_limit.hpp"
#include "services/record_batch.hpp"
#include "recorder/idl_text.hpp"
#include "recorder/mcap.hpp"
#include "recorder/recording.hpp"
#include "services/wait_loop.hpp"

namespace cdcr::recording {
namespace {

/// How often the recorder takes what arrived: 100 takes a second instead of a wake-up per sample.
constexpr std::chrono::milliseconds kBatchPeriod{10};

/// One recorded topic's file side: its "#columns" line, written before its first sample, and the
/// last sequence number of each writer instance (key; 0 for unkeyed topics) to count gaps.
struct TopicLog {
  explicit TopicLog(std::string_view topic) : name(topic) {}
  std::string name;
  bool header_written = false;
  std::map<std::uint64_t, std::uint64_t> last_seq;
  std::uint16_t mcap_channel = 0;   // MCAP: its channel, once header_written
};

/// The fully qualified IDL name of a recorded type (the MCAP schema's name).
template <class T>
constexpr std::string_view idl_name() {
  if constexpr (std::is_same_v<T, msg::GroundTruth>) return "cdcr::msg::GroundTruth";
  else if constexpr (std::is_same_v<T, msg::MotorTorqueCmd>) return "cdcr::msg::MotorTorqueCmd";
  else if constexpr (std::is_same_v<T, msg::TipState>) return "cdcr::msg::TipState";
  else if constexpr (std::is_same_v<T, msg::MotorState>) return "cdcr::msg::MotorState";
  else if constexpr (std::is_same_v<T, msg::Reference>) return "cdcr::msg::Reference";
  else if constexpr (std::is_same_v<T, msg::CableCmd>) return "cdcr::msg::CableCmd";
  else if constexpr (std::is_same_v<T, msg::ControllerStatus>) return "cdcr::msg::ControllerStatus";
  else if constexpr (std::is_same_v<T, msg::ActiveController>) return "cdcr::msg::ActiveController";
  else if constexpr (std::is_same_v<T, msg::SystemStatus>) return "cdcr::msg::SystemStatus";
}

/// A topic read directly (the slow ones): its reader and its log.
template <class T>
struct Channel {
  Channel(const dds::Participant& participant, const dds::TopicSpec<T>& topic, std::string_view profile)
      : reader(participant, topic.name, profile), log(topic.name) {}
  dds::Reader<T> reader;
  TopicLog log;
};

template <class T>
std::uint64_t instance_key(const T& s) {
  if constexpr (requires { s.controller_id(); }) return s.controller_id();
  else return 0;
}

}  // namespace

struct Recorder::Impl {
  explicit Impl(const dds::Participant& p)
      : writer_ids(p),
        batches(p, dds::topics::kRecordBatch),
        channels(Channel<msg::ControllerStatus>(p, dds::topics::kControllerStatus, dds::qos::kRecordReader),
                 // Latched topics with their own (transient local) profile: a recorder started late
                 // still learns the current decision and state.
                 Channel<msg::ActiveController>(p, dds::topics::kActiveController, dds::qos::kLatchedRecordReader),
                 Channel<msg::SystemStatus>(p, dds::topics::kSystemStatus, dds::qos::kLatchedRecordReader)),
        batch(std::make_unique<msg::RecordBatch>()) {}

  /// One sample to the file; `wire`: its CDR bytes when they came in a batch (MCAP keeps them).
  template <class T>
  void write(TopicLog& log, const T& sample, const dds::RecordEntry* wire = nullptr) {
    if (mcap) {
      write_mcap(log, sample, wire);
    } else {
      if (!log.header_written) {
        line = "#columns " + log.name;
        for (const auto& c : columns(sample)) line += "," + c;
        line += '\n';
        out << line;
        log.header_written = true;
      }
      line = log.name;
      line += ',';
      append_row(line, sample);
      line += '\n';
      out << line;
    }
    const std::uint64_t seq = sample.header().seq();
    auto [it, inserted] = log.last_seq.try_emplace(instance_key(sample), seq);
    if (!inserted) {
      if (seq > it->second + 1) counters.sequence_gaps += seq - it->second - 1;
      it->second = seq;
    }
    ++counters.samples;
    ++counters.samples_per_topic[log.name];
  }

  template <class T>
  void write_mcap(TopicLog& log, const T& sample, const dds::RecordEntry* wire) {
    if (!log.header_written) {
      const std::uint16_t schema = mcap->add_schema(std::string(idl_name<T>()), "omgidl", std::string(kIdlText));
      log.mcap_channel = mcap->add_channel(schema, log.name, "cdr");
      log.header_written = true;
    }
    const char* bytes = nullptr;
    std::size_t size = 0;
    if (wire != nullptr) {
      bytes = wire->bytes;
      size = wire->size;
    } else {
      size = dds::serialise_cdr(sample, cdr.data(), cdr.size());
      bytes = cdr.data();
      if (size == 0) {
        ++counters.malformed_entries;   // never expected: every type is far below the buffer
        return;
      }
    }
    // The writer's stamp (CLOCK_MONOTONIC of its host) for both times: one timeline across topics.
    const std::uint64_t stamp = sample.header().stamp_ns();
    mcap->write(log.mcap_channel, static_cast<std::uint32_t>(sample.header().seq()), stamp, stamp, bytes, size);
  }

  template <class T>
  void drain(Channel<T>& channel) {
    T sample;
    while (channel.reader.take(sample) == dds::Result::kOk) write(channel.log, sample);
  }

  enum class Entry { kRecorded, kMalformed, kForeign };

  /// Decodes one batch entry of type T into its topic's log, if it is a whole T its source may write.
  template <class T>
  Entry record_entry(const dds::RecordEntry& entry, std::uint32_t source, TopicLog& log) {
    T sample;
    if (!dds::decode(entry, sample)) return Entry::kMalformed;
    if (!dds::source_may_batch(source, sample)) return Entry::kForeign;
    write(log, sample, &entry);
    return Entry::kRecorded;
  }

  void record_entry(const dds::RecordEntry& entry, std::uint32_t source) {
    Entry e = Entry::kMalformed;
    switch (entry.topic) {
      case msg::RECORD_TOPIC_GROUND_TRUTH: e = record_entry<msg::GroundTruth>(entry, source, ground_truth); break;
      case msg::RECORD_TOPIC_MOTOR_TORQUE_CMD: e = record_entry<msg::MotorTorqueCmd>(entry, source, torque_cmd); break;
      case msg::RECORD_TOPIC_TIP_STATE: e = record_entry<msg::TipState>(entry, source, tip_state); break;
      case msg::RECORD_TOPIC_MOTOR_STATE: e = record_entry<msg::MotorState>(entry, source, motor_state); break;
      case msg::RECORD_TOPIC_REFERENCE: e = record_entry<msg::Reference>(entry, source, reference); break;
      case msg::RECORD_TOPIC_CABLE_CMD: e = record_entry<msg::CableCmd>(entry, source, cable_cmd); break;
      default: break;
    }
    if (e == Entry::kMalformed) ++counters.malformed_entries;
    if (e == Entry::kForeign) ++counters.foreign_entries;
  }

  void drain_batches() {
    while (batches.take(*batch, batch_writer) == dds::Result::kOk) {
      ++counters.batches;
      // Under its writer's own id only (the writer's partition names it; secured, its identity's).
      if (const std::uint32_t writer_id = writer_ids.id_of(batch_writer); writer_id == 0 || writer_id != batch->source_id()) {
        ++counters.unbound_batches;
        if (malformed_log.allow(monotonic_ns()))
          spdlog::warn("a cdcr/record_batch under source {} not recorded: its writer's partition names source {} "
                       "({} such batches so far)",
                       batch->source_id(), writer_id, counters.unbound_batches);
        continue;
      }
      const std::uint64_t seq = batch->header().seq();
      auto [it, inserted] = last_batch_seq.try_emplace(batch->source_id(), seq);
      if (!inserted) {
        if (seq > it->second + 1) counters.batch_gaps += seq - it->second - 1;
        it->second = seq;
      }
      const std::uint32_t source = batch->source_id();
      // for_each_entry is noexcept: a write error (disk full) is carried out of it and rethrown.
      std::exception_ptr error;
      const bool well_formed = dds::for_each_entry(*batch, [&](const dds::RecordEntry& e) {
        if (error) return;
        try {
          record_entry(e, source);
        } catch (...) {
          error = std::current_exception();
        }
      });
      if (error) std::rethrow_exception(error);
      if (!well_formed) {
        ++counters.malformed_batches;
        if (malformed_log.allow(monotonic_ns())) {
          spdlog::warn("a malformed cdcr/record_batch from source {}: its entries after the first bad one are "
                       "not recorded ({} malformed batches so far)", batch->source_id(), counters.malformed_batches);
        }
      }
    }
  }

  void drain_all() {
    drain_batches();
    std::apply([this](auto&... channel) { (drain(channel), ...); }, channels);
  }

  dds::WriterIds writer_ids;
  dds::Reader<msg::RecordBatch> batches;
  dds::EndpointGuid batch_writer{};
  std::tuple<Channel<msg::ControllerStatus>, Channel<msg::ActiveController>, Channel<msg::SystemStatus>> channels;
  // The 1 kHz topics, from the batches (in kRecordedTopics' order).
  TopicLog ground_truth{dds::topics::kGroundTruth.name}, torque_cmd{dds::topics::kMotorTorqueCmd.name},
      tip_state{dds::topics::kTipState.name}, motor_state{dds::topics::kMotorState.name},
      reference{dds::topics::kReference.name}, cable_cmd{dds::topics::kCableCmd.name};
  std::unique_ptr<msg::RecordBatch> batch;   // 32 kB: taken into, not on the stack
  std::map<std::uint32_t, std::uint64_t> last_batch_seq;   // per source
  RateLimit malformed_log;
  dds::WaitLoop loop;
  std::ofstream out;                      // text
  std::optional<mcap::Writer> mcap;       // or MCAP
  std::array<char, 8192> cdr{};           // a slow topic's sample serialised for MCAP
  std::string line;
  RecorderCounters counters;
};

Format format_for(std::string_view format, const std::filesystem::path& out) {
  if (format == "text") return Format::kText;
  if (format == "mcap") return Format::kMcap;
  if (format.empty()) return out.extension() == ".mcap" ? Format::kMcap : Format::kText;
  throw std::invalid_argument("recording format '" + std::string(format) + "' is not one of text, mcap");
}

Recorder::Recorder(const dds::Participant& participant, const std::filesystem::path& out, Format format)
    : impl_(std::make_unique<Impl>(participant)) {
  if (format == Format::kMcap) {
    impl_->mcap.emplace(out, mcap::Writer::Options{});   // throws std::invalid_argument naming the file
  } else {
    impl_->out.open(out, std::ios::out | std::ios::trunc);
    if (!impl_->out) throw std::invalid_argument(fmt::format("recorder: cannot write the recording '{}'", out.string()));
    impl_->out << "# cdcr recording v1\n";
  }
  // The readers are not attached: the loop wakes every kBatchPeriod (or on a stop) and takes what
  // arrived. The 1 kHz topics come in each service's cdcr/record_batch, about 20 a second per
  // source, instead of ~7 samples every 1 ms cycle (docs/performance.md, "Issue 17, third step").
}

Recorder::~Recorder() = default;

dds::WaitLoop& Recorder::loop() noexcept { return impl_->loop; }
const RecorderCounters& Recorder::counters() const noexcept { return impl_->counters; }

void Recorder::run(double duration_s) {
  using clock = std::chrono::steady_clock;
  const auto start = clock::now();
  auto last_log = start;
  impl_->loop.run(kBatchPeriod, [&](dds::Wake) {
    impl_->drain_all();
    const auto now = clock::now();
    if (now - last_log > std::chrono::seconds(5)) {
      last_log = now;
      spdlog::info("recorded {} samples ({} sequence gaps)", impl_->counters.samples, impl_->counters.sequence_gaps);
    }
    return duration_s <= 0 || std::chrono::duration<double>(now - start).count() < duration_s;
  });
  // What arrived while stopping is still written.
  impl_->drain_all();
  std::string per_topic;
  for (const auto& [topic, n] : impl_->counters.samples_per_topic) per_topic += fmt::format(" {}={}", topic, n);
  const RecorderCounters& c = impl_->counters;
  const std::string end = fmt::format("samples={} sequence_gaps={} batches={} batch_gaps={} malformed_batches={} "
                                      "malformed_entries={} foreign_entries={} unbound_batches={}{}",
                                      c.samples, c.sequence_gaps, c.batches, c.batch_gaps, c.malformed_batches,
                                      c.malformed_entries, c.foreign_entries, c.unbound_batches, per_topic);
  if (impl_->mcap) {
    // As the text format's "# end" line: recording.cpp reads it back as Recording::end_summary.
    impl_->mcap->add_metadata(std::string(kMcapEndMetadata), {{"end", end}});
    impl_->mcap->close();   // throws std::runtime_error on a write error
  } else {
    impl_->out << "# end " << end << "\n";
    impl_->out.flush();
    if (!impl_->out) throw std::runtime_error("recorder: writing the recording failed (disk full?)");
  }
  if (c.sequence_gaps > 0) spdlog::warn("{} samples were lost on the way (sequence gaps)", c.sequence_gaps);
  if (c.batch_gaps > 0) spdlog::warn("{} record batches were lost on the way", c.batch_gaps);
  if (c.malformed_batches + c.malformed_entries + c.foreign_entries + c.unbound_batches > 0)
    spdlog::warn("not recorded: {} malformed record batches, {} malformed entries, {} entries of a topic their "
                 "source does not write, {} batches under another writer's source id", c.malformed_batches,
                 c.malformed_entries, c.foreign_entries, c.unbound_batches);
  spdlog::info("recording closed: {} samples", impl_->counters.samples);
}

}  // namespace cdcr::recording
