#include "services/wait_loop.hpp"

#include <stdexcept>
#include <vector>

#include <fastdds/dds/core/condition/GuardCondition.hpp>
#include <fastdds/dds/core/condition/StatusCondition.hpp>
#include <fastdds/dds/core/condition/WaitSet.hpp>

namespace cdcr::dds {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;

std::string_view to_string(Wake wake) noexcept {
  switch (wake) {
    case Wake::kData: return "data";
    case Wake::kTimeout: return "timeout";
    case Wake::kStop: return "stop";
    case Wake::kError: return "error";
  }
  return "unknown";
}

struct WaitLoop::Impl {
  fdds::WaitSet wait_set;
  fdds::GuardCondition stop_guard;
  std::vector<fdds::StatusCondition*> attached;
  fdds::ConditionSeq active;   // reused by every wait(): no allocation once it has grown
};

WaitLoop::WaitLoop() : impl_(std::make_unique<Impl>()) {
  if (impl_->wait_set.attach_condition(impl_->stop_guard) != ReturnCode_t::RETCODE_OK) {
    throw std::runtime_error("dds: cannot attach the stop guard condition to the wait set");
  }
  impl_->active.reserve(8);
}

WaitLoop::~WaitLoop() {
  for (fdds::StatusCondition* condition : impl_->attached) impl_->wait_set.detach_condition(*condition);
  impl_->wait_set.detach_condition(impl_->stop_guard);
}

void WaitLoop::attach(detail::ReaderCore& reader) {
  fdds::StatusCondition& condition = reader.data_condition();
  if (impl_->wait_set.attach_condition(condition) != ReturnCode_t::RETCODE_OK) {
    throw std::runtime_error("dds: cannot attach the reader of '" + reader.topic_name() +
                             "' to the wait set");
  }
  impl_->attached.push_back(&condition);
  impl_->active.reserve(impl_->attached.size() + 1);
}

Wake WaitLoop::wait(std::chrono::nanoseconds timeout) noexcept {
  if (stop_requested()) return Wake::kStop;
  try {
    const auto ns = timeout.count() < 0 ? 0 : timeout.count();
    const eprosima::fastrtps::Duration_t dds_timeout(static_cast<std::int32_t>(ns / 1'000'000'000),
                                                     static_cast<std::uint32_t>(ns % 1'000'000'000));
    const ReturnCode_t rc = impl_->wait_set.wait(impl_->active, dds_timeout);
    if (stop_requested()) return Wake::kStop;
    if (rc == ReturnCode_t::RETCODE_TIMEOUT) return Wake::kTimeout;
    if (rc != ReturnCode_t::RETCODE_OK) return Wake::kError;
    return Wake::kData;
  } catch (...) {
    return Wake::kError;
  }
}

void WaitLoop::request_stop() noexcept {
  stop_.store(true, std::memory_order_release);
  impl_->stop_guard.set_trigger_value(true);
}

}  // namespace cdcr::dds
