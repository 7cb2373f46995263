#pragma once
/// @file
/// cdcr-plant: the simulated rig as a service. Each cycle k = 1, 2, ... it publishes rig/imu_raw,
/// sim/ground_truth, rig/motor_raw and sim/clock of the plant's state, then applies the torque
/// command of cycle k for one period: on a 1 ms wall timer (wall clock), or once the motor bridge's
/// rig/motor_torque_cmd(k) and every member's sim/step_ack(k) are in (lockstep, docs/services.md).

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>

#include "plant/service/plant_service_config.hpp"
#include "services/node.hpp"

namespace cdcr::plant_service {

/// Counters of the service (the plant's own are plant::PlantCounters).
struct PlantServiceStats {
  std::uint64_t cycle = 0;                 ///< last cycle published
  double sim_time_s = 0.0;                 ///< plant time of that cycle
  std::uint64_t overruns_total = 0;        ///< wall: ticks that started late by more than a period
  std::uint64_t torque_missing_total = 0;  ///< wall: ticks without the command of the cycle (newest applied)
  std::uint64_t torque_late_total = 0;     ///< commands that arrived after their cycle was stepped
  std::uint64_t torque_ahead_total = 0;    ///< commands for a cycle not yet published: ignored (forged)
  std::uint64_t torque_timeouts_total = 0; ///< lockstep: cycles stepped with the previous torque
  std::uint64_t member_drops_total = 0;    ///< lockstep: members dropped after ack_timeout_s
  std::uint64_t member_joins_total = 0;    ///< lockstep: hellos/acks of non-members (including rejoins)
  std::uint64_t non_finite_torque_total = 0;  ///< plant::PlantCounters::non_finite_commands
  std::uint64_t torque_clamped_total = 0;     ///< plant::PlantCounters::torque_commands_clamped
  /// Steps by the age of the sample behind their command (CommandAgeCounters::steps_by_age).
  std::array<std::uint64_t, 4> steps_by_command_age{};
  std::uint64_t commands_beyond_delay_total = 0;  ///< steps whose command is older than pipeline_delay_cycles
};

/// One plant. Construct (not real-time safe), run() on one thread, request_stop() from any thread.
class PlantService {
 public:
  /// Creates the plant, the participant and every endpoint; throws std::invalid_argument /
  /// std::runtime_error as plant::Plant and dds::Participant do.
  PlantService(const dds::NodeOptions& options, const PlantServiceConfig& config);
  ~PlantService();
  PlantService(const PlantService&) = delete;
  PlantService& operator=(const PlantService&) = delete;

  /// Runs until stopped (kOk), until duration_s of simulated time (kOk), or a DDS failure.
  int run();
  /// Thread-safe.
  void request_stop() noexcept;
  /// Thread-safe snapshot (updated once per cycle).
  PlantServiceStats stats() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cdcr::plant_service
