#pragma once
/// @file
/// The closed loop measured end to end (issue 5): the real service processes at 1 kHz wall clock on
/// one DDS domain, the raw Fast DDS one hop (cdcr-dds-latency ping-pong) beside it, a switch and a
/// kill -9 of the active controller; every figure computed from cdcr-recorder's recording (stamps on
/// CLOCK_MONOTONIC of this host) and the services' own counters. docs/performance.md explains each.

#include <array>
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace cdcr::bench {

/// Order statistics of a sample (nearest rank); NaN when empty.
struct Distribution {
  std::size_t n = 0;
  double p50 = 0, p90 = 0, p99 = 0, p999 = 0, max = 0, mean = 0;
};
Distribution distribution_of(std::vector<double> values);

struct LoopOptions {
  std::filesystem::path bin_dir;      ///< where cdcr-plant, cdcr-controller, ... cdcr-dds-latency are
  std::filesystem::path source_dir;   ///< the source tree (QoS file; working directory of the services)
  std::filesystem::path work_dir;     ///< logs and the recording (replaced)
  std::uint32_t domain = 80;
  double loop_s = 60.0;               ///< the measured window of the loop, wall time
  std::size_t hop_samples = 10000;    ///< ping-pong samples of the raw one hop (at 1 kHz)
  /// > 0: every process of the loop (and of the ping-pong) runs under `chrt -f rt_priority`
  /// (SCHED_FIFO); 0: normal scheduling, as the services ship.
  int rt_priority = 0;
  /// The QoS profiles file every process of the loop loads (FASTRTPS_DEFAULT_PROFILES_FILE); empty:
  /// the source tree's deploy/qos/cdcr_qos.xml. With qos_profile, so one knob is measured at a time.
  std::filesystem::path qos_file;
  std::string qos_profile = "cdcr_local_udp";   ///< the participant profile (CDCR_QOS_PROFILE)
};

/// The figures of one run. Cycle counts are plant cycles (1 ms).
struct LoopResult {
  // --- the loop window -------------------------------------------------------------------------
  double window_s = 0;                       ///< wall time measured
  std::uint64_t first_cycle = 0, last_cycle = 0;
  /// IMU sample stamp (plant, at publication) -> the bridge's rig/motor_torque_cmd stamp, for the
  /// commands of the window that came from a controller, in microseconds.
  Distribution latency_us;
  /// Time since the IMU sample at which each stage of cycle k wrote its sample (header.stamp_ns -
  /// the IMU stamp of k), for the cycles whose applied command used their own sample: where the
  /// latency accumulates. Keys: "1 motor_state (bridge)", "2 reference (supervisor)", ...
  std::map<std::string, Distribution> stage_us;
  std::uint64_t commands = 0;                ///< torque commands of the window in the recording
  std::uint64_t commands_from_controller = 0;
  std::uint64_t commands_same_cycle = 0;     ///< origin = the IMU stamp of the command's own cycle
  std::uint64_t commands_older_sample = 0;   ///< origin = the IMU stamp of an earlier cycle (stale command)
  std::uint64_t commands_unmatched_origin = 0;  ///< origin matches no recorded plant cycle
  std::uint64_t tip_origin_checked = 0, tip_origin_mismatch = 0;   ///< tip_state origin == IMU stamp of its cycle
  std::uint64_t cycles_not_recorded = 0;     ///< plant cycles of the window without a recorded torque command
  /// Plant period from its cycle stamps (motor_state origin = motor_raw stamp), microseconds.
  Distribution period_us;
  Distribution period_error_us;              ///< |period - 1000 us|
  // Deadline misses in the window.
  std::uint64_t slot_misses = 0;             ///< plant: cycle k's command not in by its tick ("torque missing")
  std::uint64_t late_commands = 0;           ///< plant: commands that arrived after their cycle's tick
  std::uint64_t overruns = 0;                ///< plant: timer more than a period behind
  /// The plant's pipeline-delay count (plant/service/command_age.hpp): steps by the age (0, 1, 2,
  /// 3+ cycles) of the sample behind their command, the ones beyond the documented delay, the ones
  /// on a failsafe command.
  bool command_age_measured = false;
  std::array<std::uint64_t, 4> steps_by_command_age{};
  std::uint64_t steps_beyond_pipeline_delay = 0;
  std::uint64_t steps_on_failsafe = 0;
  std::uint64_t pipeline_delay_cycles = 0;
  std::uint64_t cycles_without_command = 0;  ///< bridge counter
  std::uint64_t fallbacks = 0;               ///< bridge counter (none expected without a kill)
  std::map<std::string, std::uint64_t> dds_deadline_misses;   ///< topic -> QoS deadline misses (5 ms)
  // --- anchor ------------------------------------------------------------------------------------
  Distribution raw_one_hop_us;               ///< ping-pong round trip / 2, same transport and profile
  std::uint64_t raw_one_hop_lost = 0;
  /// DDS hops from the IMU sample to the torque command: plant -> estimator (bridge, supervisor: in
  /// parallel) -> controller -> bridge (docs/services.md, "Cycles"; 4 before the estimator and the
  /// supervisor read rig/motor_raw).
  int path_hops = 3;
  // --- switch ------------------------------------------------------------------------------------
  bool switch_reply_ok = false;              ///< cdcr-supervisor switch answered OK
  bool switch_measured = false;              ///< the recording holds the decision and its first command
  std::uint32_t switch_from_id = 0, switch_to_id = 0;   ///< from the active controller to the other one
  std::uint64_t switch_request_cycle = 0;    ///< the decision's header.cycle (when the supervisor decided)
  std::uint64_t switch_effective_cycle = 0;
  std::uint64_t switch_first_cycle = 0;      ///< first torque command from the new controller
  std::uint64_t switch_missed_cycles = 0;    ///< cycles without a controller command in [effective - 1, first + 1]
  std::uint64_t switch_window_missed = 0;    ///< the same over [decision, first + 200] (includes the load's misses)
  double loop_missed_per_window = 0;         ///< the loop window's rate of such cycles, per the same span
  std::uint64_t switch_late_cycles = 0;      ///< cycles >= effective still on the old controller
  // --- kill -9 -----------------------------------------------------------------------------------
  bool fallback_measured = false;
  std::uint32_t killed_id = 0, standby_id = 0;   ///< the active controller when killed, and the standby
  std::uint64_t killed_last_command_cycle = 0;
  std::uint64_t fallback_first_cycle = 0;    ///< first torque command from the standby
  std::uint64_t fallback_cycles = 0;         ///< first standby command - last command of the killed one
  std::uint64_t fallback_failsafe_cycles = 0;   ///< cycles between them not held by the bridge
  // --- where ---------------------------------------------------------------------------------------
  /// CPU time and context switches of each process over the loop window (from /proc), per second.
  struct ProcessLoad {
    double cpu_ms_per_s = 0;               ///< user + system
    double voluntary_switches_per_s = 0;   ///< waits (one or more per cycle per input)
    double involuntary_switches_per_s = 0; ///< preempted: the core was wanted by someone else
  };
  std::map<std::string, ProcessLoad> process_load;
  double machine_busy_fraction = 0;        ///< of both cores over the window (/proc/stat), every process of the host
  unsigned host_cores = 0;                 ///< online cores (sysconf), for the fractions above
  /// The loop's processes together, ms of CPU per second of the window; and per plant cycle run, in
  /// us: the cost of a cycle, which does not saturate when the host does (a starved loop runs fewer
  /// cycles on the same CPU).
  double loop_cpu_ms_per_s() const noexcept;
  double loop_cpu_us_per_cycle() const noexcept;
  /// Cores busy with everything else on the host (other users, builds) over the window.
  double other_cores_busy() const noexcept;
  std::filesystem::path recording;
  std::string loadavg_before, loadavg_after;   ///< /proc/loadavg when the run started and ended
  std::vector<std::string> notes;            ///< anything that did not go as planned
};

/// Runs the measurement. Throws std::runtime_error naming the step and the log to read when a
/// process does not start, a client command fails, or the recording lacks what a figure needs.
LoopResult run_loop(const LoopOptions& options);

}  // namespace cdcr::bench
