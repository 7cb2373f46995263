#include "services/endpoint.hpp"

#include <stdexcept>
#include <string>

#include <spdlog/spdlog.h>

#include <fastdds/dds/common/InstanceHandle.hpp>
#include <fastdds/dds/core/condition/StatusCondition.hpp>
#include <fastdds/dds/core/status/StatusMask.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TopicDataType.hpp>
#include <fastdds/rtps/common/Locator.h>
#include <fastrtps/utils/IPLocator.h>

#include "services/participant_core.hpp"

namespace cdcr::dds {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;

std::string_view to_string(Result result) noexcept {
  switch (result) {
    case Result::kOk: return "ok";
    case Result::kNoData: return "no data";
    case Result::kTimeout: return "timeout";
    case Result::kError: return "error";
  }
  return "unknown";
}

namespace detail {

namespace {

Result from_return_code(const ReturnCode_t& rc) noexcept {
  switch (rc()) {
    case ReturnCode_t::RETCODE_OK: return Result::kOk;
    case ReturnCode_t::RETCODE_NO_DATA: return Result::kNoData;
    case ReturnCode_t::RETCODE_TIMEOUT: return Result::kTimeout;
    default: return Result::kError;
  }
}

std::string unknown_profile(std::string_view kind, std::string_view profile, std::string_view topic,
                            const std::string& file) {
  return "dds: " + std::string(kind) + " profile '" + std::string(profile) + "' for topic '" +
         std::string(topic) + "' is not in '" + file + "'";
}

}  // namespace

std::string_view writer_partition_of(std::string_view topic_name, std::string_view reader_partition,
                                     std::string_view partition) {
  if (!reader_partition.empty() && partition.empty())
    throw std::invalid_argument("dds: a writer of '" + std::string(topic_name) +
                                "' needs a partition of its own (its readers read the partitions '" +
                                std::string(reader_partition) + "')");
  return partition;
}

WriterCore::WriterCore(const Participant& participant, std::unique_ptr<fdds::TopicDataType> type,
                       std::string_view topic_name, std::string_view qos_profile, std::string_view partition)
    : participant_(participant.core()), topic_name_(topic_name), publisher_(participant_->publisher(partition)) {
  fdds::Topic* topic = participant_->topic(topic_name, std::move(type));
  fdds::DataWriterQos qos;
  if (publisher_->get_datawriter_qos_from_profile(std::string(qos_profile), qos) !=
      ReturnCode_t::RETCODE_OK) {
    throw std::invalid_argument(
        unknown_profile("data_writer", qos_profile, topic_name, participant_->profiles_file()));
  }
  writer_ = publisher_->create_datawriter(topic, qos);
  if (writer_ == nullptr) {
    throw std::runtime_error("dds: cannot create the writer of topic '" + topic_name_ + "' with profile '" +
                             std::string(qos_profile) + "' (inconsistent QoS? Fast DDS logged why)");
  }
}

WriterCore::~WriterCore() {
  if (writer_ != nullptr) publisher_->delete_datawriter(writer_);
}

Result WriterCore::write(const void* sample) noexcept {
  try {
    // Fast DDS takes a non-const pointer but only serialises from it.
    return from_return_code(writer_->write(const_cast<void*>(sample), fdds::HANDLE_NIL));
  } catch (...) {
    return Result::kError;
  }
}

std::int32_t WriterCore::matched_readers() const noexcept {
  fdds::PublicationMatchedStatus status;
  if (writer_->get_publication_matched_status(status) != ReturnCode_t::RETCODE_OK) return 0;
  return status.current_count;
}

bool WriterCore::wait_for_acknowledgments(std::chrono::milliseconds timeout) const noexcept {
  try {
    const auto ns = std::chrono::nanoseconds(timeout).count();
    const eprosima::fastrtps::Duration_t max_wait(static_cast<std::int32_t>(ns / 1'000'000'000),
                                        static_cast<std::uint32_t>(ns % 1'000'000'000));
    return writer_->wait_for_acknowledgments(max_wait) == ReturnCode_t::RETCODE_OK;
  } catch (...) {
    return false;
  }
}

std::int32_t WriterCore::matched_readers_total() const noexcept {
  fdds::PublicationMatchedStatus status;
  if (writer_->get_publication_matched_status(status) != ReturnCode_t::RETCODE_OK) return 0;
  return status.total_count;
}

std::uint64_t WriterCore::offered_deadline_missed_total() const noexcept {
  fdds::OfferedDeadlineMissedStatus status;
  if (writer_->get_offered_deadline_missed_status(status) != ReturnCode_t::RETCODE_OK) return 0;
  return status.total_count;
}

ReaderCore::ReaderCore(const Participant& participant, std::unique_ptr<fdds::TopicDataType> type,
                       std::string_view topic_name, std::string_view named_profile, std::string_view partition)
    : participant_(participant.core()), topic_name_(topic_name), subscriber_(participant_->subscriber(partition)) {
  fdds::Topic* topic = participant_->topic(topic_name, std::move(type));
  const std::string_view qos_profile = participant_->reader_profile(named_profile);
  newest_profile_ = participant_->newest_only(qos_profile);
  fdds::DataReaderQos qos;
  if (subscriber_->get_datareader_qos_from_profile(std::string(qos_profile), qos) !=
      ReturnCode_t::RETCODE_OK) {
    throw std::invalid_argument(
        unknown_profile("data_reader", qos_profile, topic_name, participant_->profiles_file()));
  }
  // Best-effort readers of a participant with a data multicast group listen on the topic's own port of
  // it: the writer then sends a sample once for all the host's readers instead of once per reader
  // (docs/performance.md, "Cheaper hops"). One port per topic, so no reader receives other topics.
  if (const auto& group = participant_->data_multicast_group();
      !group.empty() && qos.reliability().kind == fdds::BEST_EFFORT_RELIABILITY_QOS) {
    eprosima::fastrtps::rtps::Locator_t locator;
    locator.kind = LOCATOR_KIND_UDPv4;
    eprosima::fastrtps::rtps::IPLocator::setIPv4(locator, group);
    locator.port = data_multicast_port(participant_->domain_id(), topic_name_);
    qos.endpoint().multicast_locator_list.push_back(locator);
  }
  // No listener, ever: statuses are polled (the 2.9.1 deadline listener path crashes).
  reader_ = subscriber_->create_datareader(topic, qos, nullptr, fdds::StatusMask::none());
  if (reader_ == nullptr) {
    throw std::runtime_error("dds: cannot create the reader of topic '" + topic_name_ + "' with profile '" +
                             std::string(qos_profile) + "' (inconsistent QoS? Fast DDS logged why)");
  }
  reader_->get_statuscondition().set_enabled_statuses(fdds::StatusMask::data_available());
}

ReaderCore::~ReaderCore() {
  if (reader_ != nullptr) subscriber_->delete_datareader(reader_);
}

void ReaderCore::take_one_writer(std::uint64_t handover_silence_ns) noexcept {
  one_writer_ = true;
  handover_silence_ns_ = handover_silence_ns;
}

namespace {
constexpr std::uint64_t kBurstGapNs = 100'000'000;
}  // namespace

bool ReaderCore::from_the_writer(const EndpointGuid& writer) noexcept {
  const std::uint64_t now = monotonic_ns();
  if (!have_writer_ || writer == writer_) {
    have_writer_ = true;
    writer_ = writer;
    writer_heard_ns_ = now;
    return true;
  }
  const std::uint64_t silent_ns = now - writer_heard_ns_;
  if (silent_ns >= handover_silence_ns_) {
    ++writer_changes_total_;
    spdlog::warn("{}: a new writer after {:.3f} s of silence of the previous one: taken from now on ({} changes; "
                 "{} samples of other writers dropped so far)",
                 topic_name_, static_cast<double>(silent_ns) * 1e-9, writer_changes_total_, foreign_samples_total_);
    writer_ = writer;
    writer_heard_ns_ = now;
    return true;
  }
  ++foreign_samples_total_;
  // The first of each burst (an attack, a restart) is logged, a flood once a second.
  const bool new_burst = now - foreign_heard_ns_ > kBurstGapNs;
  foreign_heard_ns_ = now;
  std::uint64_t suppressed = 0;
  if (new_burst || foreign_log_.should_log(now, suppressed))
    spdlog::warn("{}: a sample of a second writer dropped: the topic has one writer and its own was heard {:.3f} s "
                 "ago (forged, or a restart within {:.1f} s; {} dropped so far, {} more not logged)",
                 topic_name_, static_cast<double>(silent_ns) * 1e-9,
                 static_cast<double>(handover_silence_ns_) * 1e-9, foreign_samples_total_, suppressed);
  return false;
}

Result ReaderCore::take_next(void* sample, bool& valid, EndpointGuid* writer_out) noexcept {
  try {
    fdds::SampleInfo info;
    const Result result = from_return_code(reader_->take_next_sample(sample, &info));
    valid = result == Result::kOk && info.valid_data;
    if (valid && (one_writer_ || writer_out != nullptr)) {
      EndpointGuid writer{};
      for (std::size_t i = 0; i < writer.size(); ++i) writer[i] = info.publication_handle.value[i];
      if (writer_out != nullptr) *writer_out = writer;
      if (one_writer_) valid = from_the_writer(writer);
    }
    return result;
  } catch (...) {
    valid = false;
    return Result::kError;
  }
}

std::uint64_t ReaderCore::deadline_missed_total() noexcept {
  fdds::RequestedDeadlineMissedStatus status;
  if (reader_->get_requested_deadline_missed_status(status) != ReturnCode_t::RETCODE_OK) return 0;
  return status.total_count;
}

LivelinessCounts ReaderCore::liveliness() noexcept {
  fdds::LivelinessChangedStatus status;
  if (reader_->get_liveliness_changed_status(status) != ReturnCode_t::RETCODE_OK) {
    return {0, 0, liveliness_losses_total_};
  }
  // *_change is the difference since the previous poll: a positive not_alive change counts writers
  // that lost their lease in between.
  if (status.not_alive_count_change > 0) {
    liveliness_losses_total_ += static_cast<std::uint64_t>(status.not_alive_count_change);
  }
  return {status.alive_count, status.not_alive_count, liveliness_losses_total_};
}

std::int32_t ReaderCore::matched_writers() const noexcept {
  fdds::SubscriptionMatchedStatus status;
  if (reader_->get_subscription_matched_status(status) != ReturnCode_t::RETCODE_OK) return 0;
  return status.current_count;
}

bool ReaderCore::reliable() const noexcept {
  return reader_->get_qos().reliability().kind == fdds::RELIABLE_RELIABILITY_QOS;
}

std::uint16_t ReaderCore::multicast_port() const noexcept {
  for (const auto& locator : reader_->get_qos().endpoint().multicast_locator_list)
    return static_cast<std::uint16_t>(locator.port);
  return 0;
}

fdds::StatusCondition& ReaderCore::data_condition() noexcept { return reader_->get_statuscondition(); }

}  // namespace detail
}  // namespace cdcr::dds
