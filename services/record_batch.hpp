#pragma once
/// @file
/// cdcr/record_batch: the 1 kHz samples a service writes, batched off the control path for the
/// recorder and the wall-clock supervisor (idl/cdcr_msgs.idl, RecordBatch, gives the layout).
///
/// Writer side: a service owns one RecordBatcher and ties its recorded writers to it with
/// record_into(); every sample such a writer writes is appended, serialised as on the wire, and the
/// batch goes out when it is RecordBatcher::kPeriod old or full. Reader side: for_each_entry() walks
/// a received batch and decode() turns an entry back into its sample; both bound every field, since
/// a batch is as untrusted as any sample.

#include <chrono>
#include <cstdint>
#include <cstring>
#include <memory>
#include <string_view>

#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>
#include <fastcdr/exceptions/Exception.h>

#include "services/endpoint.hpp"
#include "config/rate_limit.hpp"
#include "services/topics.hpp"

namespace cdcr::dds {

/// The bytes of one entry's header: topic, 0, byte count (u16, little endian).
inline constexpr std::size_t kRecordEntryHeaderBytes = 4;
/// Bytes of the CDR encapsulation header in front of each sample (as in an RTPS DATA payload).
inline constexpr std::size_t kCdrEncapsulationBytes = 4;

/// The recorded topic code of a sample type (RECORD_TOPIC_*), 0 for a type that is not recorded.
template <class T>
constexpr std::uint8_t record_topic_of() noexcept {
  if constexpr (std::is_same_v<T, msg::GroundTruth>) return msg::RECORD_TOPIC_GROUND_TRUTH;
  else if constexpr (std::is_same_v<T, msg::MotorTorqueCmd>) return msg::RECORD_TOPIC_MOTOR_TORQUE_CMD;
  else if constexpr (std::is_same_v<T, msg::TipState>) return msg::RECORD_TOPIC_TIP_STATE;
  else if constexpr (std::is_same_v<T, msg::MotorState>) return msg::RECORD_TOPIC_MOTOR_STATE;
  else if constexpr (std::is_same_v<T, msg::Reference>) return msg::RECORD_TOPIC_REFERENCE;
  else if constexpr (std::is_same_v<T, msg::CableCmd>) return msg::RECORD_TOPIC_CABLE_CMD;
  else return 0;
}

/// The serialised size of every sample of a recorded type (they are all fixed-size, @final): an
/// entry of another size is malformed.
template <class T>
std::size_t record_sample_bytes() noexcept {
  static const std::size_t bytes = kCdrEncapsulationBytes + T::getCdrSerializedSize(T{});
  return bytes;
}

/// Serialises `sample` as Fast DDS puts it on the wire (CDR with its 4-byte encapsulation header)
/// into `out`; returns the byte count, or 0 when `room` is too small. Real-time safe.
template <class T>
std::size_t serialise_cdr(const T& sample, char* out, std::size_t room) noexcept {
  try {
    eprosima::fastcdr::FastBuffer buffer(out, room);
    eprosima::fastcdr::Cdr cdr(buffer, eprosima::fastcdr::Cdr::DEFAULT_ENDIAN, eprosima::fastcdr::Cdr::DDS_CDR);
    cdr.serialize_encapsulation();
    sample.serialize(cdr);
    return cdr.getSerializedDataLength();
  } catch (...) {
    return 0;   // fastcdr throws NotEnoughMemoryException when the room is too small
  }
}

/// Deserialises exactly `size` bytes of wire CDR (serialise_cdr's output) into `out`. False when
/// they are not one whole sample of T. Real-time safe.
template <class T>
bool deserialise_cdr(const char* bytes, std::size_t size, T& out) noexcept {
  // The encapsulation first (CDR, big or little endian, no options), so bytes forged to make
  // fastcdr throw cost a comparison, not an exception, on the loop's thread.
  if (size < kCdrEncapsulationBytes || bytes[0] != 0 || (bytes[1] != 0 && bytes[1] != 1) || bytes[2] != 0 ||
      bytes[3] != 0)
    return false;
  try {
    // FastBuffer takes a mutable pointer but deserialising only reads.
    eprosima::fastcdr::FastBuffer buffer(const_cast<char*>(bytes), size);
    eprosima::fastcdr::Cdr cdr(buffer, eprosima::fastcdr::Cdr::DEFAULT_ENDIAN, eprosima::fastcdr::Cdr::DDS_CDR);
    cdr.read_encapsulation();
    out.deserialize(cdr);
    return cdr.getSerializedDataLength() == size;
  } catch (...) {
    return false;
  }
}

/// Appends `sample` to `batch` as one entry (serialised as on the wire, padded to 4 bytes). False,
/// with `batch` unchanged, when it does not fit. Real-time safe: noexcept, no allocation.
template <class T>
bool append_entry(msg::RecordBatch& batch, const T& sample) noexcept {
  static_assert(record_topic_of<T>() != 0, "not a recorded topic's type");
  const std::size_t at = batch.size_bytes();
  if (at + kRecordEntryHeaderBytes >= msg::RECORD_BATCH_BYTES) return false;
  auto* data = reinterpret_cast<char*>(batch.data().data());
  const std::size_t room = msg::RECORD_BATCH_BYTES - at - kRecordEntryHeaderBytes;
  // Every recorded type has one size: a full batch is found here, not by fastcdr's exception.
  if (((record_sample_bytes<T>() + 3) & ~std::size_t{3}) > room) return false;
  const std::size_t bytes = serialise_cdr(sample, data + at + kRecordEntryHeaderBytes, room);
  if (bytes == 0) return false;
  const std::size_t padded = (bytes + 3) & ~std::size_t{3};
  if (at + kRecordEntryHeaderBytes + padded > msg::RECORD_BATCH_BYTES) return false;
  data[at] = static_cast<char>(record_topic_of<T>());
  data[at + 1] = 0;
  data[at + 2] = static_cast<char>(bytes & 0xff);
  data[at + 3] = static_cast<char>(bytes >> 8);
  std::memset(data + at + kRecordEntryHeaderBytes + bytes, 0, padded - bytes);
  batch.size_bytes(static_cast<std::uint32_t>(at + kRecordEntryHeaderBytes + padded));
  batch.entries(batch.entries() + 1);
  return true;
}

/// Collects what a service's recorded writers write and publishes it on cdcr/record_batch. Not
/// copyable or movable (its writers point at it).
class RecordBatcher {
 public:
  /// A batch goes out when its first entry is this old (or when the next sample would not fit).
  static constexpr std::chrono::milliseconds kPeriod{50};

  /// Creates the writer (not real-time safe; throws as Writer). `source_id`: the service's id
  /// (SERVICE_ID_* or a controller id), the batch's key; the writer writes in `partition`, the one
  /// that names the source (source_id_of_partition, services/controller_names.hpp): readers take a
  /// batch only under its writer's partition's id. Throws std::invalid_argument if it names another.
  RecordBatcher(const Participant& participant, std::uint32_t source_id, std::string_view partition);
  /// A service's batcher (SERVICE_ID_*), in its service_partition. Throws std::invalid_argument for
  /// another id.
  RecordBatcher(const Participant& participant, std::uint32_t service_id);
  /// Longest wait of the destructor for the recorder's acknowledgement of the last batch.
  static constexpr std::chrono::milliseconds kFinalAckTimeout{500};
  /// Sends what is left and waits (at most kFinalAckTimeout) until the readers have it.
  ~RecordBatcher();
  RecordBatcher(const RecordBatcher&) = delete;
  RecordBatcher& operator=(const RecordBatcher&) = delete;

  /// Appends `sample`, serialised as on the wire, under its RECORD_TOPIC_* code. Sends nothing
  /// unless the sample would not fit (then the full batch goes first): the age is poll()'s, called
  /// after the cycle's writes, so a batch never goes out between two samples of one cycle.
  /// Real-time safe: noexcept, no allocation.
  template <class T>
  void append(const T& sample) noexcept {
    static_assert(record_topic_of<T>() != 0, "not a recorded topic's type");
    bool appended = append_entry(*batch_, sample);
    if (!appended && batch_->entries() > 0) {
      send();   // full: an empty batch holds any one sample (the largest is < 1 kB)
      appended = append_entry(*batch_, sample);
    }
    if (!appended) {
      ++serialise_failures_total_;
      return;
    }
    ++entries_total_;
    if (batch_->entries() == 1) first_entry_ns_ = monotonic_ns();
    batch_->header().cycle(sample.header().cycle());
  }
  /// Sends the batch if its first entry is kPeriod old. Every service calls it after each pass of
  /// its loop (the cycle's writes done), idle passes included, so the last samples of a run go out.
  /// Real-time safe.
  void poll(std::uint64_t now_ns) noexcept {
    // now_ns may be older than the first entry (read before the loop's writes).
    if (batch_->entries() > 0 && now_ns >= first_entry_ns_ + period_ns()) send();
  }
  /// Sends the batch now (if it holds anything). Real-time safe.
  void flush() noexcept {
    if (batch_->entries() > 0) send();
  }

  /// Readers of cdcr/record_batch currently matched (the recorder, the wall-clock supervisor).
  std::int32_t matched_readers() const noexcept { return writer_.matched_readers(); }
  std::uint64_t batches_sent_total() const noexcept { return batches_sent_total_; }
  std::uint64_t entries_total() const noexcept { return entries_total_; }
  /// Batches whose write failed (their samples are missing from the recording; counted, logged).
  std::uint64_t write_failures_total() const noexcept { return write_failures_total_; }
  /// Samples that could not be serialised (never expected: every type is far below a batch).
  std::uint64_t serialise_failures_total() const noexcept { return serialise_failures_total_; }

 private:
  static constexpr std::uint64_t period_ns() noexcept {
    return static_cast<std::uint64_t>(std::chrono::nanoseconds(kPeriod).count());
  }

  void send() noexcept;

  Writer<msg::RecordBatch> writer_;
  std::unique_ptr<msg::RecordBatch> batch_;   // 32 kB: on the heap, allocated once
  std::uint64_t first_entry_ns_ = 0;
  std::uint64_t batches_sent_total_ = 0;
  std::uint64_t entries_total_ = 0;
  std::uint64_t write_failures_total_ = 0;
  std::uint64_t serialise_failures_total_ = 0;
  RateLimit failure_log_;
};

/// Every sample `writer` writes is appended to `batcher` too. Set up once, before the loop; the
/// batcher must outlive the writer's use.
template <class T>
void record_into(Writer<T>& writer, RecordBatcher& batcher) noexcept {
  typename Writer<T>::Tap tap;
  tap.copy = [](void* context, const void* sample) noexcept {
    static_cast<RecordBatcher*>(context)->append(*static_cast<const T*>(sample));
  };
  tap.context = &batcher;
  writer.set_tap(tap);
}

/// One entry of a received batch: its topic code and its serialised sample (encapsulation included).
struct RecordEntry {
  std::uint8_t topic = 0;
  const char* bytes = nullptr;
  std::size_t size = 0;
};

/// Calls visit(const RecordEntry&) for each entry of `batch`, in order. Returns false, having
/// visited the well-formed entries before it, at the first malformed one: size_bytes beyond the
/// array, an entry running past size_bytes, a non-zero second header byte, or an entry count that
/// differs from `entries`. Real-time safe.
template <class F>
bool for_each_entry(const msg::RecordBatch& batch, F&& visit) noexcept {
  const std::size_t size = batch.size_bytes();
  if (size > msg::RECORD_BATCH_BYTES) return false;
  const auto* data = reinterpret_cast<const char*>(batch.data().data());
  std::size_t at = 0;
  std::uint32_t seen = 0;
  while (at < size) {
    if (size - at < kRecordEntryHeaderBytes || data[at + 1] != 0) return false;
    const std::size_t bytes = static_cast<std::uint8_t>(data[at + 2]) |
                              (static_cast<std::size_t>(static_cast<std::uint8_t>(data[at + 3])) << 8);
    const std::size_t padded = (bytes + 3) & ~std::size_t{3};
    if (padded > size - at - kRecordEntryHeaderBytes || seen == batch.entries()) return false;
    visit(RecordEntry{static_cast<std::uint8_t>(data[at]), data + at + kRecordEntryHeaderBytes, bytes});
    ++seen;
    at += kRecordEntryHeaderBytes + padded;
  }
  return seen == batch.entries();
}

/// Whether a batch from `source_id` may carry `sample`: each recorded topic has one writing service
/// (ground truth: the plant; torque commands and motor state: the motor bridge; tip state: the
/// estimator; reference: the supervisor) and a controller batches only its own commands. A forged
/// batch cannot put words into another service's mouth. Real-time safe.
template <class T>
bool source_may_batch(std::uint32_t source_id, const T& sample) noexcept {
  if constexpr (std::is_same_v<T, msg::GroundTruth>) return source_id == msg::SERVICE_ID_PLANT;
  else if constexpr (std::is_same_v<T, msg::MotorTorqueCmd> || std::is_same_v<T, msg::MotorState>)
    return source_id == msg::SERVICE_ID_MOTOR_BRIDGE;
  else if constexpr (std::is_same_v<T, msg::TipState>) return source_id == msg::SERVICE_ID_IMU_ESTIMATOR;
  else if constexpr (std::is_same_v<T, msg::Reference>) return source_id == msg::SERVICE_ID_SUPERVISOR;
  else if constexpr (std::is_same_v<T, msg::CableCmd>) return source_id == sample.controller_id();
  else return false;
}

/// Decodes `entry` into `out`. False (`out` in an unspecified state) when the entry is not a whole
/// sample of T: another topic code, another size, or bytes that do not deserialise. Real-time safe.
template <class T>
bool decode(const RecordEntry& entry, T& out) noexcept {
  if (entry.topic != record_topic_of<T>() || entry.size != record_sample_bytes<T>()) return false;
  return deserialise_cdr(entry.bytes, entry.size, out);
}

}  // namespace cdcr::dds
