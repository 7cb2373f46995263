#pragma once
/// @file
/// Typed DDS endpoints: Writer<T> and Reader<T> over a fastddsgen type T and its PubSubType.
/// Created with a topic name and a named QoS profile of the participant's XML file. The loop-side
/// calls (write, take, the status polls) are noexcept and report failures as a Result.

#include <array>
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <utility>

#include "config/clock.hpp"
#include "config/rate_limit.hpp"
#include "services/participant.hpp"

namespace eprosima::fastdds::dds {
class DataReader;
class Publisher;
class Subscriber;
class DataWriter;
class StatusCondition;
class TopicDataType;
}  // namespace eprosima::fastdds::dds

namespace cdcr::dds {

/// Outcome of a loop-side call.
enum class Result : std::uint8_t {
  kOk = 0,
  kNoData,    ///< take: nothing new in the reader's history
  kTimeout,   ///< a reliable write blocked longer than the profile's max_blocking_time
  kError,     ///< DDS refused the call (entity deleted, resources exhausted, ...)
};
std::string_view to_string(Result result) noexcept;

/// What a reader knows about the liveliness of the writers it is matched with.
struct LivelinessCounts {
  std::int32_t alive = 0;       ///< matched writers whose liveliness lease is current
  std::int32_t not_alive = 0;   ///< matched writers whose lease expired (process dead or hung)
  /// Writers that went from alive to not alive since the reader was created. Exact as long as the
  /// status is polled more often than the participant lease (a lost writer is unmatched after it).
  std::uint64_t losses_total = 0;
};

/// Maps a generated type to its PubSubType; specialised for the project's types in topics.hpp.
template <class T>
struct PubSubTypeOf;

/// Who may write a topic: anyone (commands of several controllers, requests of several clients) or
/// one writer at a time (a 1 kHz topic of the loop, written by one service).
enum class Writers : std::uint8_t { kAny = 0, kOne };

/// A reader of a Writers::kOne topic takes the samples of one writer (the first it hears) and drops
/// another's, counted, until its writer has been silent this long: a forged sample of a second
/// writer cannot displace the real one, a restarted service (a new writer) is taken after it.
/// 0.5 s: hundreds of periods at 1 kHz, shorter than any restart of a service measured here.
inline constexpr std::uint64_t kWriterHandoverSilenceNs = 500'000'000;

/// A topic of the architecture's table: its name, its sample type and the QoS profiles (of
/// deploy/qos/cdcr_qos.xml) its writers and readers use. Constants in topics.hpp.
template <class T>
struct TopicSpec {
  std::string_view name;
  std::string_view writer_profile;
  std::string_view reader_profile;
  Writers writers = Writers::kAny;
  /// Non-empty: each writer of the topic writes in a DDS partition of its own, and its readers read
  /// this pattern of them (cdcr/cable_cmd: "controller-*", a partition a controller; under the secure
  /// profile only that controller's identity may write in its partition).
  std::string_view reader_partition{};
};

namespace detail {
/// `partition`, or throws std::invalid_argument if `topic` wants one of its own for each writer.
std::string_view writer_partition_of(std::string_view topic_name, std::string_view reader_partition,
                                     std::string_view partition);
}  // namespace detail

namespace detail {

/// Untyped writer; Writer<T> is a thin typed shell over it.
class WriterCore {
 public:
  WriterCore(const Participant& participant, std::unique_ptr<eprosima::fastdds::dds::TopicDataType> type,
             std::string_view topic_name, std::string_view qos_profile, std::string_view partition);
  ~WriterCore();
  WriterCore(const WriterCore&) = delete;
  WriterCore& operator=(const WriterCore&) = delete;

  Result write(const void* sample) noexcept;
  std::int32_t matched_readers() const noexcept;
  /// Readers matched since creation (PublicationMatchedStatus.total_count): grows when a new one comes.
  std::int32_t matched_readers_total() const noexcept;
  std::uint64_t offered_deadline_missed_total() const noexcept;
  bool wait_for_acknowledgments(std::chrono::milliseconds timeout) const noexcept;
  const std::string& topic_name() const noexcept { return topic_name_; }

 private:
  std::shared_ptr<ParticipantCore> participant_;
  std::string topic_name_;
  eprosima::fastdds::dds::Publisher* publisher_ = nullptr;   // of the writer's partition
  eprosima::fastdds::dds::DataWriter* writer_ = nullptr;
};

/// Untyped reader; Reader<T> is a thin typed shell over it.
class ReaderCore {
 public:
  ReaderCore(const Participant& participant, std::unique_ptr<eprosima::fastdds::dds::TopicDataType> type,
             std::string_view topic_name, std::string_view qos_profile, std::string_view partition);
  ~ReaderCore();
  ReaderCore(const ReaderCore&) = delete;
  ReaderCore& operator=(const ReaderCore&) = delete;

  /// Takes the oldest sample of the history into `sample`. kOk with valid = false for a sample
  /// that carries no data (an instance disposed or left without writers) or, with
  /// take_one_writer(), one of a writer that is not the reader's.
  Result take_next(void* sample, bool& valid, EndpointGuid* writer = nullptr) noexcept;
  /// From now on, samples of one writer only (see kWriterHandoverSilenceNs). Set before the loop.
  void take_one_writer(std::uint64_t handover_silence_ns) noexcept;
  /// take_one_writer() on a profile of ParticipantConfig::newest_only_reader_profiles: Reader<T>::take
  /// then gives only the newest sample of the writer.
  bool newest_only() const noexcept { return one_writer_ && newest_profile_; }
  /// Samples of another writer dropped (take_one_writer), and the times a new writer was taken after
  /// its predecessor's silence (the first writer not counted).
  std::uint64_t foreign_samples_total() const noexcept { return foreign_samples_total_; }
  std::uint64_t writer_changes_total() const noexcept { return writer_changes_total_; }
  std::uint64_t deadline_missed_total() noexcept;
  LivelinessCounts liveliness() noexcept;
  std::int32_t matched_writers() const noexcept;
  /// The reliability the reader requested (its profile after the participant's overrides).
  bool reliable() const noexcept;
  /// The UDP port of the data multicast locator the reader listens on; 0 when it has none.
  std::uint16_t multicast_port() const noexcept;
  const std::string& topic_name() const noexcept { return topic_name_; }
  /// The reader's status condition, enabled for DATA_AVAILABLE only (for WaitLoop).
  eprosima::fastdds::dds::StatusCondition& data_condition() noexcept;

 private:
  std::shared_ptr<ParticipantCore> participant_;
  std::string topic_name_;
  eprosima::fastdds::dds::Subscriber* subscriber_ = nullptr;   // of the reader's partition
  eprosima::fastdds::dds::DataReader* reader_ = nullptr;
  std::uint64_t liveliness_losses_total_ = 0;
  // take_one_writer(): the writer's GUID, when it was last heard (take time), what was dropped.
  bool from_the_writer(const EndpointGuid& writer) noexcept;
  bool one_writer_ = false;
  bool newest_profile_ = false;
  std::uint64_t handover_silence_ns_ = 0;
  bool have_writer_ = false;
  EndpointGuid writer_{};
  std::uint64_t writer_heard_ns_ = 0;
  std::uint64_t foreign_samples_total_ = 0;
  std::uint64_t foreign_heard_ns_ = 0;
  std::uint64_t writer_changes_total_ = 0;
  RateLimit foreign_log_;
};

}  // namespace detail

/// Publishes samples of T on one topic. Not copyable, movable.
template <class T, class PubSubType = typename PubSubTypeOf<T>::type>
class Writer {
 public:
  /// Throws std::invalid_argument for an unknown QoS profile or a topic already used with another
  /// type, std::runtime_error if DDS refuses the writer (e.g. an inconsistent profile).
  /// `partition`: the DDS partition it writes in ("": the default one); only readers of the same
  /// partition (or of a pattern matching it) receive its samples.
  Writer(const Participant& participant, std::string_view topic_name, std::string_view qos_profile,
         std::string_view partition = {})
      : core_(std::make_unique<detail::WriterCore>(participant, std::make_unique<PubSubType>(),
                                                   topic_name, qos_profile, partition)) {}
  /// The topic's name and writer profile.
  /// A topic with a reader_partition needs the writer's own partition (throws without one).
  Writer(const Participant& participant, const TopicSpec<T>& topic, std::string_view partition = {})
      : Writer(participant, topic.name, topic.writer_profile,
               detail::writer_partition_of(topic.name, topic.reader_partition, partition)) {}

  /// Real-time path: never throws; a sample no reader receives is still kOk (best effort). A written
  /// sample also goes to the writer's tap, if it has one (record_into, record_batch.hpp).
  Result write(const T& sample) noexcept {
    const Result result = core_->write(&sample);
    if (result == Result::kOk && tap_.copy != nullptr) tap_.copy(tap_.context, &sample);
    return result;
  }

  /// Something that keeps a copy of every sample written (a RecordBatcher). Set once, before the loop.
  struct Tap {
    void (*copy)(void* context, const void* sample) noexcept = nullptr;
    void* context = nullptr;
  };
  void set_tap(Tap tap) noexcept { tap_ = tap; }

  /// Sets sample.header() (stamp_ns = monotonic_ns(), seq = 1, 2, ... per writer) and writes it.
  /// The sequence number advances even if the write fails, so readers see the gap.
  Result write_stamped(T& sample) noexcept
    requires requires(T& s) { s.header().stamp_ns(std::uint64_t{}); }
  {
    sample.header().stamp_ns(monotonic_ns());
    sample.header().seq(++seq_);
    return write(sample);
  }

  /// Readers currently matched (0: nobody listens).
  std::int32_t matched_readers() const noexcept { return core_->matched_readers(); }
  std::int32_t matched_readers_total() const noexcept { return core_->matched_readers_total(); }
  /// Blocks until every matched reliable reader acknowledged what was written, or `timeout` passed
  /// (false then). Not real-time safe: for a service stopping, before the writer goes (a reliable
  /// sample still unacknowledged when its writer is deleted is never repaired).
  bool wait_for_acknowledgments(std::chrono::milliseconds timeout) const noexcept {
    return core_->wait_for_acknowledgments(timeout);
  }
  /// Times this writer failed to write within its offered deadline, since creation.
  std::uint64_t offered_deadline_missed_total() const noexcept {
    return core_->offered_deadline_missed_total();
  }
  const std::string& topic_name() const noexcept { return core_->topic_name(); }

 private:
  std::unique_ptr<detail::WriterCore> core_;
  std::uint64_t seq_ = 0;
  Tap tap_;
};

/// Receives samples of T from one topic. Not copyable, movable.
template <class T, class PubSubType = typename PubSubTypeOf<T>::type>
class Reader {
 public:
  /// Throws as Writer's constructor.
  /// `partition`: the DDS partition, or a pattern of them ("controller-*"), it reads ("": the default one).
  Reader(const Participant& participant, std::string_view topic_name, std::string_view qos_profile,
         std::string_view partition = {})
      : core_(std::make_unique<detail::ReaderCore>(participant, std::make_unique<PubSubType>(),
                                                   topic_name, qos_profile, partition)),
        scratch_(std::make_unique<T>()) {}
  /// The topic's name and reader profile; a Writers::kOne topic is read from one writer at a time.
  Reader(const Participant& participant, const TopicSpec<T>& topic) : Reader(participant, topic, topic.reader_profile) {}
  /// The same with another reader profile (and the topic's reader_partition).
  Reader(const Participant& participant, const TopicSpec<T>& topic, std::string_view reader_profile)
      : Reader(participant, topic.name, reader_profile, topic.reader_partition) {
    if (topic.writers == Writers::kOne) core_->take_one_writer(kWriterHandoverSilenceNs);
    newest_only_ = core_->newest_only();
  }

  /// Oldest unread sample with data into `out` (kOk), or kNoData; the newest one, the history
  /// drained, for a reader of ReaderCore::newest_only(). Samples without data (instance state
  /// changes) and a one-writer topic's samples of another writer are skipped. `out` is untouched
  /// unless kOk.
  Result take(T& out) noexcept { return take(out, nullptr); }
  /// The same, with the GUID of the sample's writer into `writer` (Participant::writer_partition).
  Result take(T& out, EndpointGuid& writer) noexcept { return take(out, &writer); }
  Result take(T& out, EndpointGuid* writer) noexcept {
    bool taken = false;
    for (;;) {
      bool valid = false;
      EndpointGuid from{};
      const Result r = core_->take_next(scratch_.get(), valid, writer != nullptr ? &from : nullptr);
      if (r != Result::kOk) return taken ? Result::kOk : r;
      if (!valid) continue;
      out = *scratch_;
      if (writer != nullptr) *writer = from;
      if (!newest_only_) return Result::kOk;
      taken = true;
    }
  }

  /// Drains the history and leaves the newest sample with data in `out` (kOk), or kNoData.
  Result take_latest(T& out) noexcept {
    Result result = Result::kNoData;
    while (take(out) == Result::kOk) result = Result::kOk;
    return result;
  }

  /// Deadline periods (of any instance) that passed without a sample, since creation. Polled, not a
  /// listener: the Debian Fast DDS 2.9.1 crashes in the deadline listener path.
  std::uint64_t deadline_missed_total() noexcept { return core_->deadline_missed_total(); }
  LivelinessCounts liveliness() noexcept { return core_->liveliness(); }
  /// Writers currently matched (the matched-publication count).
  std::int32_t matched_writers() const noexcept { return core_->matched_writers(); }
  /// True when the reader requested RELIABLE delivery (false: best effort).
  bool reliable() const noexcept { return core_->reliable(); }
  /// The port of the participant's data multicast group this reader listens on; 0: unicast only.
  std::uint16_t multicast_port() const noexcept { return core_->multicast_port(); }
  const std::string& topic_name() const noexcept { return core_->topic_name(); }
  /// A Writers::kOne topic: samples of a second writer dropped, and the times a new writer was taken
  /// (a restarted source: a service that numbers its samples starts over with the next one).
  std::uint64_t foreign_samples_total() const noexcept { return core_->foreign_samples_total(); }
  std::uint64_t writer_changes_total() const noexcept { return core_->writer_changes_total(); }

  /// For WaitLoop.
  detail::ReaderCore& core() noexcept { return *core_; }

 private:
  std::unique_ptr<detail::ReaderCore> core_;
  std::unique_ptr<T> scratch_;   // a sample without data must not clobber the caller's
  bool newest_only_ = false;
};

}  // namespace cdcr::dds
