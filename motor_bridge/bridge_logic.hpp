#pragma once
/// @file
/// The motor bridge's decisions (docs/services.md, "Controllers: shadow, active, switch, fallback"),
/// free of DDS: cable commands and the supervisor's decision in, one torque setpoint per control cycle
/// out. The service (motor_bridge_service.hpp) only moves samples between DDS and this class.

#include <array>
#include <cstdint>

#include "model/rig_constants.hpp"

namespace cdcr::bridge {

inline constexpr int kCables = 4;
using Cable4 = std::array<double, kCables>;
using Task3 = std::array<double, 3>;

/// The `motor_bridge:` parameters the decisions need (validated by BridgeConfig, bridge_config.hpp).
struct BridgeParams {
  double spool_radius_m = kSpoolRadius_m;
  double motor_efficiency = 0.9;     ///< torque = tension * spool_radius_m / motor_efficiency
  double torque_limit_Nm = 6.0;      ///< |torque| above it is clamped (and counted)
  double pretension_N = kPretension_N;   ///< failsafe target: the controllers' allocation floor
  double max_tension_N = 360.0;      ///< commands with a tension outside [0, max] are refused
  /// An applied command moves each cable's tension by at most this much from the last cycle's (0:
  /// off). The controllers' largest step in a lockstep run is 1.4 N (a switch included), so 10 N
  /// never acts on them; a forged 300 N command becomes a 10 N step (issue 14). Counted.
  double max_tension_step_N = 10.0;
  /// The applied tensions' highest is at most this above their lowest (0: off), clamped and counted:
  /// what the robot survives. On the simulated robot under water (failsafe_test.cpp) one cable 40 N
  /// above the others diverges it and 15 N curls its tip below the base; the lockstep demo's largest
  /// spread, its approach included, is 12.6 N. A forged or wound-up command cannot go beyond it.
  double max_tension_spread_N = 20.0;
  int fallback_after_cycles = 3;     ///< consecutive missing cycles of the applied controller
  /// Wall clock only (the service sets 0 in lockstep): when the applied controller's command of cycle k
  /// is not there when k is given up, its newest command of the last this-many cycles is applied
  /// instead (counted as stale). A 1 kHz chain of four hops on a shared 2-core host often misses
  /// the one-period budget by a cycle; holding that command is what the motors would do anyway, and
  /// it keeps such a miss from counting towards a fallback.
  int command_max_age_cycles = 2;
  double failsafe_hold_s = 0.5;      ///< hold the pose this long (plant time) ...
  double failsafe_ramp_s = 20.0;     ///< ... then ramp linearly to the pretension over this long
  /// The failsafe holds the pose, not only the tensions: on top of the last tensions, a collocated
  /// spring and damper on each cable's length, about its motor's angle at the failsafe's start
  /// (set_motor_feedback), so a cable that pays out is pulled back; during the ramp the set point
  /// follows the pose at failsafe_relax_mps, so the robot relaxes no faster. 0: the tensions alone.
  double failsafe_stiffness_N_per_m = 10000.0;   ///< 1 mm paid out: +10 N
  double failsafe_damping_N_s_per_m = 100.0;      ///< 1 cm/s paying out: +1 N
  double failsafe_max_spring_N = 10.0;            ///< what the spring and damper add at most, per cable
  double failsafe_relax_mps = 1e-3;               ///< after the hold a cable pays out at most this fast
};

/// Mirrors msg::BRIDGE_* (kept numerically equal; checked by a static_assert in the service).
enum class Mode : std::uint32_t {
  kFailsafePretension = 0,
  kApplying = 1,
  kFailsafeHold = 2,
  kFailsafeRamp = 3,
  kEstop = 4,
};

/// Mirrors msg::UPDATE_* and msg::ROLE_* (same values).
inline constexpr std::uint32_t kUpdateOk = 0;
inline constexpr std::uint32_t kUpdateTensionSaturated = 1;
inline constexpr std::uint32_t kUpdateUnreachable = 2;
inline constexpr std::uint32_t kUpdateInvalidInput = 3;
inline constexpr std::uint32_t kUpdateNotActive = 4;
inline constexpr std::uint32_t kRoleActive = 2;

/// One controller's cable command, as far as the bridge cares.
struct CableCommand {
  std::uint32_t controller_id = 0;
  std::uint64_t cycle = 0;
  std::uint32_t update_status = kUpdateOk;
  std::uint32_t role = 0;
  Cable4 tension_N{};
  Task3 task_force_N{};
  /// False when any other double of the sample (nn estimate, sliding surface) is not finite.
  bool other_fields_finite = true;
  std::uint64_t origin_stamp_ns = 0;   ///< carried to the torque command (latency measurement)
};

/// The supervisor's latched decision (cdcr/active_controller).
struct Decision {
  std::uint32_t active_id = 0;
  std::uint32_t standby_id = 0;
  std::uint64_t effective_cycle = 0;
  bool estop = false;
};

/// What offer() did with a command.
enum class Offer : std::uint8_t {
  kStored = 0,   ///< kept for its cycle (applied controller, standby or the switch's candidate)
  kRejected,     ///< non-finite value or tension outside [0, max_tension_N]
  kIgnored,      ///< valid, but from an id that is neither applied, standby nor about to be
  kStale,        ///< for a cycle already decided
  kDropped,      ///< every slot holds a nearer cycle (a flood of commands ahead): not kept
};

/// Counters of MotorState plus the bridge's own.
struct BridgeCounters {
  std::uint64_t estop_cycles_total = 0;
  std::uint64_t commands_applied_total = 0;
  std::uint64_t commands_rejected_total = 0;
  std::uint64_t commands_ignored_total = 0;
  std::uint64_t cycles_without_command_total = 0;
  std::uint64_t commands_missing_total = 0;   ///< of those: the applied controller's command did not come
  std::uint64_t fallbacks_total = 0;
  std::uint64_t switches_total = 0;
  std::uint64_t torque_clamps_total = 0;    ///< setpoints (one per motor) clamped at the limit
  std::uint64_t late_handovers_total = 0;   ///< cycles >= effective_cycle still on the old controller
  std::uint64_t stale_applied_total = 0;    ///< wall clock: a previous cycle's command applied (command_max_age_cycles)
  std::uint64_t stale_commands_total = 0;   ///< commands that arrived after their cycle was decided
  std::uint64_t not_applicable_total = 0;   ///< applied controller said NOT_ACTIVE/INVALID_INPUT/UNREACHABLE
  std::uint64_t commands_dropped_full_total = 0;   ///< every slot held a nearer cycle: the farthest one dropped
  std::uint64_t tension_spread_clamps_total = 0;   ///< tensions limited to max_tension_spread_N above the lowest
  std::uint64_t tension_step_clamps_total = 0;     ///< tensions limited to max_tension_step_N from the last
};

/// The outcome of one cycle.
struct CycleOutput {
  std::uint64_t cycle = 0;
  Cable4 torque_Nm{};                 ///< finite, |torque| <= torque_limit_Nm, always
  Cable4 tension_N{};                 ///< the tensions behind torque_Nm (before clamping)
  Task3 task_force_N{};               ///< T0 of the command applied last
  std::uint32_t source_controller_id = 0;   ///< whose command produced it (0: failsafe / e-stop)
  std::uint32_t applied_controller_id = 0;  ///< whose commands are being applied (0: none)
  std::uint64_t applied_cycle = 0;    ///< cycle of the cable command applied last
  Mode mode = Mode::kFailsafePretension;
  std::uint64_t origin_stamp_ns = 0;  ///< of the command applied this cycle (0: none applied)
  std::uint32_t clamped_mask = 0;     ///< bit c: cable c's torque was clamped this cycle
  std::uint32_t limited_mask = 0;     ///< bit c: cable c's tension was limited (step or spread) this cycle
  bool fell_back = false;             ///< this cycle switched to the standby
  bool switched = false;              ///< this cycle carried out a supervisor-ordered switch
};

/// The bridge's state machine. Every method is real-time safe (noexcept, no allocation).
///
/// Per cycle k: offer() every cable command as it arrives (any order, any cycle), set_decision() on
/// every active_controller sample, then complete(k, t_s) once, either when ready(k) or on giving up.
class BridgeLogic {
 public:
  /// Commands kept, one per (controller, cycle): the applied controller, the standby and a switch's
  /// candidate, each for the open cycle, a few ahead and the stale ones that may stand in. One per
  /// cycle, not one per controller: a command for a later cycle (forged, or a controller ahead of
  /// the bridge) must not displace the commands of the cycles before it.
  static constexpr int kSlots = 16;

  explicit BridgeLogic(const BridgeParams& params) noexcept;

  /// A new supervisor decision. The e-stop flag acts at once; active/standby from effective_cycle on.
  void set_decision(const Decision& decision) noexcept;
  /// Validates and keeps `cmd` for its cycle. Rejected and ignored commands are counted here.
  Offer offer(const CableCommand& cmd) noexcept;
  /// The plant restarted (its cycles count from 1 again): forgets the cycles, the commands and the
  /// failsafe's time base, keeps the counters and the supervisor's decision (in force at once; the
  /// first command of its active controller takes over as at the start).
  void restart() noexcept;
  /// A writer of cdcr/cable_cmd lost its liveliness (the reader cannot say which): if the applied
  /// controller's command of the next decided cycle is missing, fall back at once.
  void note_liveliness_lost() noexcept { liveliness_lost_pending_ = true; }

  /// The drives' output angles and speeds of the cycle about to be completed (motor_raw), for the
  /// failsafe's hold of the pose. A non-finite value makes the failsafe hold the tensions alone.
  void set_motor_feedback(const Cable4& angle_rad, const Cable4& speed_radps) noexcept;

  /// True when every command cycle k can use is in, so waiting longer cannot change the outcome.
  bool ready(std::uint64_t k) const noexcept;
  /// Decides cycle k (> the last decided one) at plant time t_s.
  const CycleOutput& complete(std::uint64_t k, double t_s) noexcept;

  /// The state after the last complete() (what motor_state(k + 1) reports).
  const CycleOutput& last() const noexcept { return out_; }
  const BridgeCounters& counters() const noexcept { return counters_; }
  std::uint64_t last_decided_cycle() const noexcept { return out_.cycle; }
  /// The decision in force for cycle k (pending ones promoted when k reaches their effective cycle).
  Decision decision_for(std::uint64_t k) const noexcept;
  const BridgeParams& params() const noexcept { return params_; }

  /// tension -> torque with the clamp; exposed for tests. Sets bit c of clamped_mask on a clamp.
  Cable4 torque_of(const Cable4& tension_N, std::uint32_t& clamped_mask) const noexcept;
  /// True for a command the bridge may apply: finite, tensions within [0, max_tension_N].
  bool valid(const CableCommand& cmd) const noexcept;

 private:
  struct Slot {
    bool used = false;
    CableCommand cmd;
  };
  const CableCommand* command_of(std::uint32_t id, std::uint64_t k) const noexcept;
  /// The command of cycle k, else the newest of cycles [k - max_age, k) (nullptr if none).
  const CableCommand* recent_command_of(std::uint32_t id, std::uint64_t k, int max_age) const noexcept;
  static bool applicable(const CableCommand& cmd) noexcept;
  bool known_id(std::uint32_t id) const noexcept;
  void promote(std::uint64_t k) noexcept;
  void apply(const CableCommand& cmd) noexcept;
  void failsafe(double t_s) noexcept;

  BridgeParams params_;
  std::array<Slot, kSlots> slots_{};
  Decision current_{};
  Decision pending_{};
  bool has_pending_ = false;
  bool estop_ = false;
  /// After a fallback, the decision that named the dead controller no longer switches back to it:
  /// only a newer decision does (the supervisor republishes one with the standby active).
  bool decision_overridden_ = false;
  bool liveliness_lost_pending_ = false;
  bool awaiting_takeover_ = false;   ///< fell back: holding until the standby says ROLE_ACTIVE
  int missing_cycles_ = 0;           ///< consecutive cycles without the applied controller's command
  bool failsafe_active_ = false;
  double failsafe_start_t_s_ = 0.0;
  Cable4 failsafe_from_N_{};
  bool have_feedback_ = false;
  Cable4 angle_rad_{}, speed_radps_{};
  bool hold_angles_ = false;       ///< the failsafe has a set point (feedback at its start)
  Cable4 set_point_rad_{};         ///< the spring's: the angles at the start, then following the pose
  double set_point_t_s_ = 0.0;
  /// The failsafe's tensions `fraction` (0: the hold, 1: the end) down the ramp: from the last ones to
  /// the pretension, plus the collocated spring and damper about the set point.
  Cable4 held_tension_N(double fraction) const noexcept;
  /// During the ramp: moves the set point towards the pose at failsafe_relax_mps.
  void follow_pose(double t_s) noexcept;
  Cable4 last_tension_N_{};
  CycleOutput out_{};
  BridgeCounters counters_{};
};

}  // namespace cdcr::bridge
