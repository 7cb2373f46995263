#pragma once
/// @file
/// `cdcr-supervisor serve`: the SupervisorCore behind DDS. One thread: a WaitLoop on every input
/// reader; each cdcr/motor_state(k) is answered at once with cdcr/reference(k) and, in lockstep, the
/// step acknowledgement; replies, the active_controller decision (latched, on change) and
/// cdcr/system_status (latched, every status_period_s) follow.

#include <atomic>
#include <cstdint>
#include <optional>
#include <memory>
#include <string>

#include "model/nominal_model.hpp"
#include "services/controller_names.hpp"
#include "services/node.hpp"
#include "config/rate_limit.hpp"
#include "services/record_batch.hpp"
#include "services/topics.hpp"
#include "services/wait_loop.hpp"
#include "supervisor/service/supervisor_core.hpp"

namespace cdcr::supervisor {

class SupervisorNode {
 public:
  /// Creates the endpoints (not real-time safe; throws as Writer/Reader and SupervisorCore do).
  SupervisorNode(const dds::Participant& participant, SupervisorSettings settings,
                 const model::NominalParams& model, dds::ClockMode clock);
  ~SupervisorNode();
  SupervisorNode(const SupervisorNode&) = delete;
  SupervisorNode& operator=(const SupervisorNode&) = delete;

  /// Serves until request_stop() (or a signal through StopOnSignals on loop()). Returns false if the
  /// WaitSet failed.
  bool run();
  /// Thread-safe.
  void request_stop() noexcept { loop_.request_stop(); }
  dds::WaitLoop& loop() noexcept { return loop_; }
  /// The logic; read it from the serving thread only (or after run() returned).
  const SupervisorCore& core() const noexcept { return core_; }
  /// Wall clock: record-batch entries refused (another source's samples, or not whole samples).
  /// Thread-safe.
  /// Record batches (wall clock) and cable commands (lockstep) under an id their writer's partition
  /// does not name: not counted for anyone.
  std::uint64_t unbound_batches_total() const noexcept { return unbound_batches_total_.load(std::memory_order_relaxed); }
  std::uint64_t batch_entries_refused_total() const noexcept {
    return batch_entries_refused_total_.load(std::memory_order_relaxed);
  }

  /// One pass over every reader and timer (what run() does after each wake). Real-time path except
  /// for requests (see SupervisorCore::handle_request).
  void poll(std::uint64_t now_ns) noexcept;

 private:
  void publish_outputs() noexcept;
  /// Wall clock: a record batch's cable commands (from the controller that wrote them) and ground
  /// truth (from the plant) to the core; any other entry or source is not read.
  void on_batch(const msg::RecordBatch& batch, std::uint64_t now_ns) noexcept;
  TopicLiveness plant_batch_liveness(std::uint64_t now_ns) noexcept;
  void count_write(dds::Result result, const char* topic) noexcept;

  SupervisorCore core_;
  dds::Reader<msg::MotorState> motor_state_;
  // Wall clock only: the plant's cycles (on the rig the bridge's drive ticks), so the reference of
  // cycle k goes out without waiting for the bridge's motor_state(k) (one hop less on the path).
  std::optional<dds::Reader<msg::MotorRaw>> motor_raw_;
  dds::Reader<msg::TipState> tip_state_;
  // Lockstep: every controller's commands and the plant's ground truth as they come. Wall clock:
  // the same samples from the services' record batches (services/record_batch.hpp): every source's
  // batches, its own included, about 120 deliveries a second instead of 3 000 samples on the 1 kHz
  // path; they only feed the health table.
  std::optional<dds::Reader<msg::CableCmd>> cable_cmd_;
  std::optional<dds::Reader<msg::GroundTruth>> ground_truth_;
  dds::WriterIds batch_writers_;   // a batch (a command) counts only under its writer's partition's id
  std::optional<dds::Reader<msg::RecordBatch>> batches_;
  dds::EndpointGuid batch_writer_{};
  dds::Reader<msg::ControllerStatus> controller_status_;
  dds::Reader<msg::SupervisorRequest> requests_;
  dds::RecordBatcher batcher_;   // before the writer recorded into it
  dds::Writer<msg::Reference> reference_;
  dds::Writer<msg::ActiveController> active_controller_;
  dds::Writer<msg::SystemStatus> system_status_;
  dds::Writer<msg::SupervisorReply> replies_;
  dds::StepAcker acker_;
  dds::WaitLoop loop_;   // after the readers it waits on

  // Preallocated samples: the loop never allocates to receive or publish.
  msg::MotorState motor_state_sample_;
  msg::MotorRaw motor_raw_sample_;
  std::uint64_t motor_raw_writer_changes_ = 0;   // motor_raw_->writer_changes_total() last seen
  msg::TipState tip_state_sample_;
  msg::CableCmd cable_cmd_sample_;
  msg::ControllerStatus controller_status_sample_;
  msg::SupervisorRequest request_sample_;
  msg::GroundTruth ground_truth_sample_;
  std::unique_ptr<msg::RecordBatch> batch_sample_;   // 32 kB, allocated once

  // The plant's batches stand in for its ground-truth reader's liveliness in wall clock.
  std::uint64_t plant_batch_ns_ = 0;                 // last arrival; 0: none yet
  bool plant_batches_alive_ = false;
  std::uint64_t plant_batch_losses_total_ = 0;       // alive -> silent for kBatchLease
  /// The period of sim/ground_truth's QoS deadline (control_reader), which its batches stand in for.
  static constexpr std::uint64_t kPlantDeadlineNs = 5'000'000;
  std::uint64_t ground_truth_seq_ = 0;
  std::uint64_t ground_truth_stamp_ns_ = 0;
  std::uint64_t ground_truth_misses_total_ = 0;      // a sample missing, or more than the deadline apart
  std::atomic<std::uint64_t> batch_entries_refused_total_{0};   // another source's, or not whole samples
  std::uint64_t malformed_batches_total_ = 0;
  std::atomic<std::uint64_t> unbound_batches_total_{0};   // batches / commands under an id not their writer's
  RateLimit refusal_log_;
  msg::Reference reference_sample_;
  msg::ActiveController active_sample_;
  msg::SystemStatus status_sample_;
  msg::SupervisorReply reply_sample_;

  std::uint64_t status_period_ns_;
  std::uint64_t next_status_ns_ = 0;
  std::uint64_t next_health_ns_ = 0;
  std::uint64_t write_failures_total_ = 0;
  std::uint64_t last_write_failure_log_ns_ = 0;
};

/// `serve`: configuration, participant, node, signals; returns an exit code (throws
/// std::invalid_argument for a bad configuration, which run_guarded maps to kUsage).
/// `active` / `standby`: controller names that override the configuration's defaults ("" keeps them).
/// `print_config`: print the configuration it would run with (--print-config) and return kOk.
int serve(const dds::NodeOptions& options, const std::string& active = {}, const std::string& standby = {},
          bool print_config = false);

}  // namespace cdcr::supervisor
