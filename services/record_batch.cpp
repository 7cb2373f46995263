#include "services/record_batch.hpp"

#include <spdlog/spdlog.h>

namespace cdcr::dds {

RecordBatcher::RecordBatcher(const Participant& participant, std::uint32_t source_id)
    : writer_(participant, topics::kRecordBatch), batch_(std::make_unique<msg::RecordBatch>()) {
  batch_->source_id(source_id);
}

RecordBatcher::~RecordBatcher() {
  flush();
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
