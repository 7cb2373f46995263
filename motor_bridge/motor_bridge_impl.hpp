#pragma once
// MotorBridgeService's state, shared by its two files: motor_bridge_service.cpp (the cycle: decisions,
// commands, motor_raw, the loop) and motor_bridge_hardware.cpp (backend hardware: the drives' clock
// and currents). Private to the service.
#include <array>
#include <cstdint>
#include <memory>
#include <optional>

#include <spdlog/spdlog.h>

#include "config/rate_limit.hpp"
#include "motor_bridge/motor_bridge_service.hpp"
#include "services/controller_names.hpp"
#include "services/cycle_guard.hpp"
#include "services/record_batch.hpp"
#include "services/wait_loop.hpp"

namespace cdcr::bridge {

inline constexpr std::uint64_t kSecondNs = 1'000'000'000;

/// "At most once a second per controller id" for rejected commands, in a fixed table.
class PerIdRateLimit {
 public:
  bool allow(std::uint32_t id, std::uint64_t now_ns) noexcept {
    Entry* oldest = &entries_[0];
    for (Entry& e : entries_) {
      if (e.id == id && e.last_ns != 0) {
        if (now_ns - e.last_ns < kSecondNs) return false;
        e.last_ns = now_ns;
        return true;
      }
      if (e.last_ns < oldest->last_ns) oldest = &e;
    }
    oldest->id = id;
    oldest->last_ns = now_ns;
    return true;
  }

 private:
  struct Entry {
    std::uint32_t id = 0;
    std::uint64_t last_ns = 0;
  };
  std::array<Entry, 16> entries_{};
};

struct MotorBridgeService::Impl {  /// Creates the participant, the endpoints and (backend hardware) enables the drives. Throws.
  Impl(const dds::NodeOptions& options, const BridgeConfig& cfg);
  ~Impl() {
    if (drives) dds::WaitLoop::set_hang_hook(nullptr, nullptr);   // before the drives go
  }
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;

  int run();
  void take_decisions() noexcept;
  void take_commands(std::uint64_t now_ns) noexcept;
  void on_motor_raw(const msg::MotorRaw& raw, std::uint64_t now_ns) noexcept;
  /// A restarted plant: the cycles start over (the counters and the decision stay).
  void start_over(const char* why, std::uint64_t cycle) noexcept;
  void finish_cycle(std::uint64_t now_ns, bool gave_up) noexcept;
  void log_status(std::uint64_t now_ns) noexcept;
  void hardware_tick(std::uint64_t now_ns) noexcept;
  /// Backend hardware: the drives in current mode, and the loop's hang hook disabling them. Throws as
  /// MotorGroup::enable_current_mode.
  void arm_drives();
  void apply_to_drives(const CycleOutput& out, std::uint64_t now_ns) noexcept;

  BridgeConfig config;
  bool lockstep;
  bool hardware;
  dds::Participant participant;
  std::optional<dds::Reader<msg::MotorRaw>> motor_raw;         // backend sim
  std::optional<dds::Writer<msg::MotorRaw>> motor_raw_writer;  // backend hardware
  std::unique_ptr<innfos::MotorGroup> drives;                   // backend hardware
  dds::WriterIds command_writers;
  dds::Reader<msg::CableCmd> cable_cmd;
  dds::Reader<msg::ActiveController> active;
  dds::RecordBatcher batcher;   // before the writers recorded into it
  dds::Writer<msg::MotorTorqueCmd> torque_writer;
  dds::Writer<msg::MotorState> state_writer;
  dds::StepAcker acker;
  dds::WaitLoop loop;   // after the readers it waits on
  BridgeLogic logic;

  // Samples reused every cycle (no allocation in the loop).
  msg::MotorRaw raw_sample;
  msg::CableCmd cmd_sample;
  dds::EndpointGuid cmd_writer{};
  msg::ActiveController active_sample;
  msg::MotorTorqueCmd torque_sample;
  msg::MotorState state_sample;

  bool cycle_open = false;          // motor_raw(open_cycle) seen, torque of it not yet written
  std::uint64_t open_cycle = 0;
  double open_t_s = 0.0;
  std::uint64_t open_raw_stamp_ns = 0;
  std::uint64_t opened_ns = 0;
  std::uint64_t last_raw_cycle = 0;
  dds::CycleGuard raw_guard;
  std::uint64_t liveliness_losses_seen = 0;

  std::uint64_t give_ups_total = 0;       // cycles written without waiting for the applied command
  // Lockstep: after kSilentAfterTimeouts cycles in a row timed out without the command, the controllers
  // are silent (dead): a cycle is written without waiting input_timeout_s until a command is heard
  // again. Otherwise the loop would run at 1 / input_timeout_s cycles a second through the failsafe.
  static constexpr std::uint32_t kSilentAfterTimeouts = 3;
  std::uint32_t timeouts_in_a_row = 0;
  bool commands_silent = false;
  std::uint64_t raw_out_of_order_total = 0;
  std::uint64_t raw_gaps_total = 0;       // motor_raw cycles never seen (KEEP_LAST 1 overwrote them)
  Mode last_mode = Mode::kFailsafePretension;
  std::uint32_t last_applied_id = 0;

  // Backend hardware: the cycle clock and the drives' state.
  std::uint64_t hw_start_ns = 0;
  std::uint64_t hw_next_tick_ns = 0;
  std::uint64_t hw_cycle = 0;
  std::uint64_t hw_overruns_total = 0;
  std::uint64_t hw_reenable_failures_total = 0;
  std::uint64_t hw_last_reenable_ns = 0;
  std::uint32_t hw_last_faults = 0;
  bool hw_estop_disabled = false;
  std::uint64_t plant_restarts_total = 0;    // motor_raw started over at cycle 1
  std::uint64_t raw_writer_changes = 0;     // motor_raw->writer_changes_total() last seen
  std::uint64_t commands_ahead_total = 0;   // cable_cmd for a cycle the drives have not reached
  std::uint64_t commands_unbound_total = 0; // cable_cmd under an id not its writer's partition's

  RateLimit give_up_log, clamp_log, gap_log, status_log, mode_log, hw_log;
  PerIdRateLimit rejected_log, unbound_log;
  dds::ControllerNames names;   // from the decisions, for the log lines
};

}  // namespace cdcr::bridge
