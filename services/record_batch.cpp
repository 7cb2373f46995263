#include "services/record_batch.hpp"

#include <stdexcept>
#include <string>

#include <spdlog/spdlog.h>

#include "services/controller_names.hpp"

namespace cdcr::dds {

namespace {
std::string_view checked_partition(std::uint32_t source_id, std::string_view partition) {
  if (source_id_of_partition(partition) != source_id)
    throw std::invalid_argument("cdcr/record_batch: partition '" + std::string(partition) +
                                "' does not name source " + std::to_string(source_id));
  return partition;
}
}  // namespace

RecordBatcher::RecordBatcher(const Participant& participant, std::uint32_t source_id, std::string_view partition)
    : writer_(participant, topics::kRecordBatch, checked_partition(source_id, partition)),
      batch_(std::make_unique<msg::RecordBatch>()) {
  batch_->source_id(source_id);
}

RecordBatcher::RecordBatcher(const Participant& participant, std::uint32_t service_id)
    : RecordBatcher(participant, service_id, service_partition(service_id)) {}

RecordBatcher::~RecordBatcher() {
  flush();
  // The writer goes with the batcher: an unacknowledged last batch would never be repaired (a lost
  // datagram on a loaded host). A recorder that is already gone is unmatched and costs no wait.
  if (!writer_.wait_for_acknowledgments(kFinalAckTimeout))
    spdlog::warn("cdcr/record_batch: the last batch was not acknowledged within {} ms; a recorder may miss it",
                 kFinalAckTimeout.count());
  spdlog::info("cdcr/record_batch: {} samples in {} batches ({} batches not written, {} samples not serialised)",
               entries_total_, batches_sent_total_, write_failures_total_, serialise_failures_total_);
}

void RecordBatcher::send() noexcept {
  if (writer_.write_stamped(*batch_) == Result::kOk) {
    ++batches_sent_total_;
  } else {
    ++write_failures_total_;
    if (failure_log_.allow(monotonic_ns())) {
      spdlog::warn("cdcr/record_batch: a batch of {} samples was not written ({} batches lost so far)",
                   batch_->entries(), write_failures_total_);
    }
  }
  // Only the counts are reset: the bytes beyond size_bytes still go out (the array is fixed-size) but
  // are never read.
  batch_->entries(0);
  batch_->size_bytes(0);
}

}  // namespace cdcr::dds
