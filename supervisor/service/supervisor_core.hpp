#pragma once
/// @file
/// The supervisor's logic without DDS: the state machine (idle, running, hold, fault, e-stop), the
/// trajectory sequencing (approach -> track -> hold), the switch planning and its confirmation, the
/// fallback record and the health table. The DDS node (supervisor_node.hpp) feeds it samples and
/// publishes what it produces; tests drive it directly.
///
/// Decisions this class implements (docs/services.md, "Supervisor", and the notes below):
/// - Trajectory time (Reference.t_s, SystemStatus.trajectory_time_s) is the time along the tracked
///   trajectory: negative during the approach (it reaches 0 where SEGMENT_TRACK starts), beyond the
///   duration while holding the end point, frozen by a `hold` command, 0 when idle.
/// - FAULT: the motor bridge or the estimator LOST (liveliness or silence) for `fault_after_lost_s`
///   while a trajectory is active, or the bridge in failsafe for `fault_failsafe_s` of plant time
///   after it had been applying (the active controller died and no standby took over). In FAULT the
///   reference keeps the last position with trajectory_id 0: controllers stop commanding and the
///   bridge's failsafe holds, then ramps to pretension. Only `reset` leaves FAULT (to IDLE).
///   Also in any state: a drive reporting MOTOR_DRIVE_FAULT or MOTOR_ENCODER_STALE in motor_state (on the
///   rig: an alarm, a lost heartbeat, no position replies; motor_bridge hardware backend); while
///   it persists, `reset` re-enters FAULT on the next cycle (one cable less cannot be controlled, frozen
///   encoders would feed the estimator a wrong tip).
/// - FAULT too when the loop starves (a host that cannot keep the rate): more than
///   fault_starved_fraction of the cycles of the last fault_starved_window_s without a command at the
///   bridge, while running. The stand-ins cover single late cycles; this many is no longer control.
/// - FAULT when the tip is farther than fault_tracking_error_m from the reference for
///   fault_tracking_error_s while running (the following-error limit), when the bridge sits in an
///   e-stop this supervisor did not order for fault_failsafe_s (a forged decision), and when the plant
///   restarts (cycle 1) during a run.
/// - E-stop: active_controller carries ACTIVE_ESTOP, reference trajectory_id 0; only `reset` leaves.

#include <array>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>

#include "idl/cdcr_msgs.h"
#include "model/nominal_model.hpp"
#include "services/cycle_guard.hpp"
#include "supervisor/trajectory.hpp"

namespace cdcr::config { class ConfigFile; }

namespace cdcr::supervisor {

/// The `supervisor:` section (deploy/config/supervisor.yaml documents every key).
struct SupervisorSettings {
  double approach_ramp_s = 4.0;            ///< minimum-jerk blend to the trajectory's start ...
  double approach_hold_s = 2.0;            ///< ... then a hold there (the offline study's warm-up)
  std::uint64_t switch_lead_cycles = 50;   ///< `switch` without --at-s takes effect this many cycles ahead
  std::uint64_t switch_min_lead_cycles = 2;  ///< --at-s closer than this is refused
  double switch_reply_timeout_s = 2.0;     ///< plant time after the effective cycle before RESULT_FAILED
  double status_period_s = 0.1;            ///< cdcr/system_status period (wall)
  double trajectory_duration_s = 5.0;      ///< circle/spiral duration when the request names none
  /// Where `run NAME.csv` finds waypoint files: a request names a file in this folder, never a path
  /// (a remote request must not open /etc/passwd). Empty: only circle and spiral can be run.
  /// From a file, a relative value is relative to that file's folder.
  std::filesystem::path trajectory_dir;
  std::string default_active;              ///< "" : the first controller seen
  std::string default_standby;             ///< "" : the second controller seen
  double controller_alive_s = 1.0;         ///< a controller without status this long cannot be switched to
  double lost_after_s = 1.0;               ///< health.lost_after_s: nothing received this long -> LOST
  double deadline_window_s = 1.0;          ///< health.deadline_window_s: a miss within it -> DEGRADED
  double fault_after_lost_s = 5.0;         ///< bridge or estimator LOST this long while running -> FAULT
  /// Bridge failsafe this long (plant time) while running -> FAULT; also a bridge e-stop this
  /// supervisor did not order (another writer of cdcr/active_controller), in any state.
  double fault_failsafe_s = 0.5;
  /// The loop starved: over the last fault_starved_window_s of plant time while running, more than
  /// this fraction of the cycles had no command of the applied controller within the pipeline
  /// delay at the bridge (MotorState.commands_missing_total; commands it sent as not applicable, a
  /// sensing outage, do not count) -> FAULT. 0 disables.
  double fault_starved_fraction = 0.05;
  double fault_starved_window_s = 1.0;
  /// The following-error limit: the estimator's tip farther than this from the reference for
  /// fault_tracking_error_s of plant time while a trajectory runs -> FAULT (a gain that pins the
  /// tensions, a cable off its spool: health said "ok" 18 cm off, issue 14). 0 disables.
  double fault_tracking_error_m = 0.08;
  double fault_tracking_error_s = 1.0;
  double min_arc_length_m = 0.15;          ///< workspace: reachable tips have a nominal arc length ...
  double max_arc_length_m = 0.305;         ///< ... within these bounds (cables only shorten the backbone)
  double reachability_step_s = 0.001;      ///< trajectories are checked at this time step

  /// The sub-sections' keys, stored flat above (supervisor.health.lost_after_s is lost_after_s).
  struct HealthKeys {
    SupervisorSettings& s;
    template <class Archive>
    void serialize(Archive& a) {
      a.visit("lost_after_s", s.lost_after_s, "s, nothing received this long (or liveliness lost): LOST", 0.01, 60.0);
      a.visit("deadline_window_s", s.deadline_window_s,
              "s, a deadline miss (or a skipped cable_cmd cycle) within this: DEGRADED", 0.01, 600.0);
    }
  };
  struct FaultKeys {
    SupervisorSettings& s;
    template <class Archive>
    void serialize(Archive& a) {
      a.visit("after_lost_s", s.fault_after_lost_s, "s, motor bridge or estimator LOST this long while running: FAULT",
              0.0, 600.0);
      a.visit("failsafe_s", s.fault_failsafe_s,
              "s of plant time the bridge in failsafe after applying (or an e-stop not ordered): FAULT", 0.0, 600.0);
      a.visit("starved_fraction", s.fault_starved_fraction,
              "more than this fraction of a window's cycles without a command in time: FAULT; 0: off", 0.0, 1.0);
      a.visit("starved_window_s", s.fault_starved_window_s, "s of plant time: that window", 0.01, 600.0);
      a.visit("tracking_error_m", s.fault_tracking_error_m, "m, the estimator's tip this far from the reference ...",
              0.0, 1.0);
      a.visit("tracking_error_s", s.fault_tracking_error_s,
              "s, ... for this long (plant time) while a trajectory runs: FAULT; 0 m: off", 0.0, 600.0);
    }
  };
  struct WorkspaceKeys {
    SupervisorSettings& s;
    template <class Archive>
    void serialize(Archive& a) {
      a.visit("min_arc_length_m", s.min_arc_length_m, "m, a reachable tip has a nominal arc length ...", 0.0, 10.0);
      a.visit("max_arc_length_m", s.max_arc_length_m,
              "m, ... within these bounds: the cables only shorten the backbone", 0.0, 10.0);
    }
  };

  /// The `supervisor:` section's keys (config/archive.hpp), bounds included; from_config reads them,
  /// `cdcr-supervisor serve --print-config` prints them.
  template <class Archive>
  void serialize(Archive& a) {
    a.visit("approach_ramp_s", approach_ramp_s, "s, run: minimum-jerk blend in configuration space to the start ...",
            0.0, 600.0);
    a.visit("approach_hold_s", approach_hold_s, "s, ... then hold it (as the offline study's warm-up)", 0.0, 600.0);
    a.visit("switch_lead_cycles", switch_lead_cycles,
            "`switch NAME` without --at-s takes effect this many cycles ahead", std::uint64_t{1},
            std::uint64_t{1'000'000});
    a.visit("switch_min_lead_cycles", switch_min_lead_cycles, "`switch --at-s T` refused when T is closer than this",
            std::uint64_t{1}, std::uint64_t{1'000'000});
    a.visit("switch_reply_timeout_s", switch_reply_timeout_s,
            "s of plant time after the effective cycle without the bridge applying it: RESULT_FAILED", 0.01, 600.0);
    a.visit("status_period_s", status_period_s, "s, cdcr/system_status period (wall clock)", 0.001, 10.0);
    a.visit("trajectory_duration_s", trajectory_duration_s, "s, circle/spiral duration without `run --duration-s`",
            0.001, 86400.0);
    // from_config resolves it against the file's folder and checks it; printed absolute, so that a
    // printed file reads back to the same folder wherever it is saved.
    std::string dir = Archive::kReads || trajectory_dir.empty() ? trajectory_dir.string()
                                                                 : std::filesystem::absolute(trajectory_dir).lexically_normal().string();
    a.visit("trajectory_dir", dir, "`run NAME.csv` reads NAME.csv from this folder (relative to the file; \"\": none)");
    trajectory_dir = dir;
    a.visit("default_active", default_active, "controller name; \"\": the first controller seen becomes active ...");
    a.visit("default_standby", default_standby, "... and the second standby");
    a.visit("controller_alive_s", controller_alive_s, "s, `switch` only to a controller whose status is younger", 0.01,
            60.0);
    a.visit("reachability_step_s", reachability_step_s, "s, `run` checks every trajectory point at this time step",
            1e-4, 1.0);
    HealthKeys health{*this};
    a.section("health", health, "the inputs' health");
    FaultKeys fault{*this};
    a.section("fault", fault, "when a run becomes FAULT");
    WorkspaceKeys workspace{*this};
    a.section("workspace", workspace, "the tips a trajectory may reach");
  }
  /// What the bounds above cannot say: max_arc_length_m above min_arc_length_m, a default standby
  /// other than the default active. Throws std::invalid_argument naming "supervisor.key" and the value.
  void validate() const;

  /// From the `supervisor:` section of `file` (missing keys keep the defaults); a relative
  /// trajectory_dir is relative to the file's folder and must exist. Throws std::invalid_argument
  /// naming "file: supervisor.key", the value and the limit.
  static SupervisorSettings from_config(const config::ConfigFile& file);
};

/// What the DDS node knows about one single-writer input topic (Reader status polls).
struct TopicLiveness {
  bool matched = false;                    ///< a writer is matched
  std::int32_t alive = 0;
  std::int32_t not_alive = 0;
  std::uint64_t losses_total = 0;
  std::uint64_t deadline_missed_total = 0;
};
struct HealthInputs {
  TopicLiveness motor_state;               ///< the motor bridge
  TopicLiveness tip_state;                 ///< the estimator
  TopicLiveness ground_truth;              ///< the plant (simulation); else the plant is judged by motor_state
};

/// The supervisor's state machine and bookkeeping. Not copyable or movable (trajectories refer to
/// the model it owns). Sample handlers are real-time safe (noexcept, no allocation) except
/// handle_request(), which may build a trajectory.
class SupervisorCore {
 public:
  static constexpr std::size_t kMaxControllers = msg::MAX_SERVICES - 3;   // plant, bridge, estimator first
  static constexpr std::size_t kMaxClients = 32;
  static constexpr std::size_t kReplyQueue = 32;

  /// Throws std::invalid_argument for an inconsistent setting.
  SupervisorCore(SupervisorSettings settings, const model::NominalParams& model);
  SupervisorCore(const SupervisorCore&) = delete;
  SupervisorCore& operator=(const SupervisorCore&) = delete;

  // ---- inputs (now_ns: the supervisor's monotonic clock) ----------------------------------------
  /// One control cycle (lockstep): on_bridge_state(sample), then `out`, cdcr/reference of the same
  /// cycle, from the state that left. False (nothing done, `out` untouched): the cycle was refused
  /// by the cycle rule (see on_plant_cycle).
  bool on_motor_state(const msg::MotorState& sample, std::uint64_t now_ns, msg::Reference& out) noexcept;
  /// Wall clock, the reference half: cdcr/reference of `cycle` at plant time t_s into `out`, as soon
  /// as the plant's cycle is known (rig/motor_raw), without waiting for the bridge's motor_state.
  /// False (`out` untouched, counted in plant_cycles_refused_total): a cycle the cycle rule
  /// (services/cycle_guard.hpp) refuses, or a plant time that is not finite, goes back, or runs more
  /// than kMaxPlantTimeLead_s ahead of the cycles (a forged sample must not jump the trajectory). A
  /// restarted plant (cycle 1) during a run is a FAULT.
  bool on_plant_cycle(std::uint64_t cycle, double t_s, std::uint64_t origin_stamp_ns, msg::Reference& out) noexcept;
  /// Wall clock: rig/motor_raw has a new writer (services/endpoint.hpp, Writers::kOne), so the plant
  /// restarted whatever cycle it is heard at first: the cycles start over, and during a run a FAULT.
  void on_plant_writer_changed() noexcept;
  /// Plant time a cycle may run ahead of its count times the measured period.
  static constexpr double kMaxPlantTimeLead_s = 0.1;
  std::uint64_t plant_cycles_refused_total() const noexcept { return plant_cycles_refused_total_; }
  /// Wall clock, the bridge half: confirms switches, records fallbacks, detects the failsafe, drive
  /// and starvation faults (in cycle order; a cycle after the reference of it went out).
  void on_bridge_state(const msg::MotorState& sample, std::uint64_t now_ns) noexcept;
  void on_tip_state(const msg::TipState& sample, std::uint64_t now_ns) noexcept;
  void on_controller_status(const msg::ControllerStatus& sample, std::uint64_t now_ns) noexcept;
  void on_cable_cmd(const msg::CableCmd& sample, std::uint64_t now_ns) noexcept;
  void on_ground_truth(std::uint64_t now_ns) noexcept;
  /// A client request; the reply (if any yet) goes to the reply queue. Never throws: a failure is a
  /// reply. May allocate (trajectory construction).
  void handle_request(const msg::SupervisorRequest& request, std::uint64_t now_ns) noexcept;
  /// Health table, standby upkeep and the lost-service fault. Call at least every status period.
  void update_health(const HealthInputs& inputs, std::uint64_t now_ns) noexcept;

  /// In lockstep simulated time runs at whatever pace the host allows, so the DDS deadlines (wall
  /// time) are missed without anything being wrong: the node turns them off there, neither counted
  /// (the health table's misses stay 0) nor degrading; the lockstep acks' timeouts watch the services
  /// instead. Skipped cable_cmd cycles still count and degrade a controller.
  void set_deadline_misses_watched(bool watched) noexcept { deadline_misses_watched_ = watched; }

  // ---- outputs ------------------------------------------------------------------------------------
  /// The active_controller decision when it changed since the last call (then true).
  bool take_active_controller(msg::ActiveController& out) noexcept;
  /// The oldest queued reply (then true).
  bool take_reply(msg::SupervisorReply& out) noexcept;
  /// Everything but the header's stamp and seq.
  void fill_status(msg::SystemStatus& out) const noexcept;

  // ---- introspection ------------------------------------------------------------------------------
  std::uint32_t state() const noexcept { return state_; }
  std::uint32_t segment() const noexcept { return segment_; }
  std::uint32_t trajectory_id() const noexcept { return reference_id_; }
  std::uint32_t active_id() const noexcept { return active_id_; }
  std::uint32_t standby_id() const noexcept { return standby_id_; }
  std::uint64_t effective_cycle() const noexcept { return effective_cycle_; }
  std::uint64_t cycle() const noexcept { return cycle_; }
  double trajectory_time_s() const noexcept { return trajectory_time_s_; }
  std::uint64_t fallbacks_total() const noexcept { return fallbacks_total_; }
  std::uint64_t faults_total() const noexcept { return faults_total_; }
  std::uint64_t switches_total() const noexcept { return switches_total_; }
  std::string_view last_event() const noexcept;
  /// The name a controller reported, or "" if unknown.
  std::string_view controller_name(std::uint32_t id) const noexcept;
  /// A name for logs and messages: the reported name, or the id in hex.
  std::string display_name(std::uint32_t id) const;
  /// The name of `id` from its status or the configured defaults; empty if none (real-time safe).
  std::string_view known_name(std::uint32_t id) const noexcept;
  bool switch_pending() const noexcept { return pending_.active; }
  /// A run accepted with SupervisorRequest.at_cycle that has not started yet, and its start cycle.
  bool run_pending() const noexcept { return pending_run_.active; }
  std::uint64_t pending_run_cycle() const noexcept { return pending_run_.start_cycle; }
  /// Runs whose start cycle k was planned from a tip estimate older than cycle k-1 (the approach then
  /// depends on message timing: logged).
  std::uint64_t runs_started_from_old_tip_total() const noexcept { return runs_started_from_old_tip_total_; }
  std::uint64_t pending_switch_cycle() const noexcept { return pending_.effective_cycle; }
  const SupervisorSettings& settings() const noexcept { return settings_; }
  const model::NominalModel& model() const noexcept { return model_; }
  static std::string_view state_name(std::uint32_t state) noexcept;
  static std::string_view segment_name(std::uint32_t segment) noexcept;
  static std::string_view health_name(std::uint32_t health) noexcept;

 private:
  struct ControllerEntry {
    std::uint32_t id = 0;                  // 0: free slot
    std::array<char, 32> name{};
    std::uint32_t lifecycle = 0;
    std::uint32_t role = 0;
    std::uint64_t last_status_ns = 0;
    std::uint64_t last_cmd_ns = 0;
    std::uint64_t last_cmd_cycle = 0;
    std::uint64_t gaps_total = 0;          // cable_cmd cycles skipped (the controller's deadline misses)
    std::uint64_t last_gap_ns = 0;
    std::uint64_t invalid_inputs_total = 0;
    std::uint64_t losses_total = 0;
    std::uint32_t health = msg::HEALTH_UNKNOWN;
    bool pinned = false;                   // the bridge limits most of its commands (check_pinned)
  };
  struct TopicService {
    std::uint32_t id = 0;
    bool seen = false;
    std::uint64_t last_seen_ns = 0;
    std::uint64_t misses_total = 0;
    std::uint64_t last_miss_ns = 0;
    std::uint64_t losses_total = 0;
    std::uint64_t lost_since_ns = 0;       // 0: not lost
    std::uint32_t health = msg::HEALTH_UNKNOWN;
  };
  struct ClientEntry {
    std::uint32_t client_id = 0;
    std::uint64_t request_id = 0;
    bool answered = false;
    msg::SupervisorReply reply;
  };
  // A run accepted for a later cycle (SupervisorRequest.at_cycle). Its approach is planned at the
  // start cycle k from the tip estimate of cycle k-1, so in lockstep the whole run is a function of
  // k only, not of when the request arrived.
  struct PendingRun {
    bool active = false;
    std::uint64_t start_cycle = 0;
    std::unique_ptr<Trajectory> track;
    double approach_s = 0.0;               // the approach's duration (ramp + hold, whatever the tip)
  };
  struct PendingSwitch {
    bool active = false;
    std::uint32_t client_id = 0;
    std::uint64_t request_id = 0;
    std::uint32_t target_id = 0;
    std::uint64_t effective_cycle = 0;
    double fail_at_t_s = 0.0;              // plant time; set when the effective cycle is reached
    bool deadline_set = false;
    // Planned against a pending run: the decision goes out once the bridge applies the current
    // active controller (see request_switch), with this standby.
    bool published = true;
    std::uint32_t standby_id = 0;
  };

  // requests
  void handle_new_request(const msg::SupervisorRequest& request, ClientEntry& client, std::uint64_t now_ns);
  void reply(ClientEntry& client, std::uint32_t result, std::string_view message) noexcept;
  void request_run(ClientEntry& client, std::string_view argument, double duration_s, std::uint64_t at_cycle);
  /// Plans the approach from the current tip and makes `track` the running trajectory; empty on
  /// success, else why not (nothing changed then).
  std::string start_run(std::unique_ptr<Trajectory>& track);
  void start_pending_run(std::uint64_t k) noexcept;
  void cancel_pending_run(std::string_view why) noexcept;
  void request_switch(ClientEntry& client, std::string_view name, double at_s, std::uint64_t now_ns);
  void request_hold(ClientEntry& client);
  void request_estop(ClientEntry& client);
  void request_reset(ClientEntry& client);
  std::string status_summary() const;
  /// Empty when every sample of `trajectory` is reachable; else what is not.
  std::string check_reachable(const Trajectory& trajectory) const;
  bool reachable(const Vec3& p_WT_m, Vec3& q) const noexcept;

  // cycles
  bool begin_cycle(std::uint64_t cycle, double t_s) noexcept;
  void plant_restarted(const std::string& how) noexcept;
  /// The bridge's first state: keep the decision (or the e-stop) a supervisor before this one left it.
  void adopt_bridge_decision(const msg::MotorState& sample) noexcept;
  /// E-stop state: no trajectory, pending run and switch cancelled, the decision said again.
  void enter_estop() noexcept;
  void check_pinned(const msg::MotorState& sample, std::uint64_t now_ns) noexcept;
  void set_pinned(std::uint32_t id, bool pinned) noexcept;
  // check_pinned's window: the applied controller, its cycles, those the bridge limited.
  std::uint32_t pinned_window_id_ = 0;
  std::uint64_t pinned_window_start_ns_ = 0;
  std::uint64_t pinned_window_cycles_ = 0;
  std::uint64_t pinned_window_limited_ = 0;
  void fill_reference(std::uint64_t cycle, std::uint64_t origin_stamp_ns, double t_s, msg::Reference& out) noexcept;
  void check_switch(const msg::MotorState& sample) noexcept;
  void check_fallback(const msg::MotorState& sample, std::uint64_t now_ns) noexcept;
  void check_failsafe(const msg::MotorState& sample) noexcept;
  void check_starvation(const msg::MotorState& sample) noexcept;
  /// The bridge in e-stop although this supervisor's decision says otherwise: another participant
  /// wrote cdcr/active_controller. Re-publishes the decision once, FAULT if it lasts.
  void check_unordered_estop(const msg::MotorState& sample) noexcept;
  /// The following-error limit (SupervisorSettings::fault_tracking_error_m), on each valid tip.
  void check_tracking_error(const Vec3& p_WT_m) noexcept;
  void check_drive_faults(const msg::MotorState& sample) noexcept;
  void record_fallback(std::uint32_t from_id, std::uint32_t to_id, std::uint64_t now_ns) noexcept;
  void enter_fault(std::string_view why) noexcept;
  void fail_pending_switch(std::string_view why) noexcept;
  /// Ends the pending switch with this reply to its client (or an orphan reply if it left).
  void reply_pending_switch(std::uint32_t result, const std::string& text) noexcept;
  bool trajectory_active() const noexcept;

  // controllers
  ControllerEntry* find_controller(std::uint32_t id) noexcept;
  const ControllerEntry* find_controller(std::uint32_t id) const noexcept;
  ControllerEntry* controller_slot(std::uint32_t id, std::uint64_t now_ns) noexcept;
  bool controller_alive(std::uint32_t id, std::uint64_t now_ns) const noexcept;
  std::uint32_t pick_standby(std::uint32_t exclude_a, std::uint32_t exclude_b, std::uint64_t now_ns) const noexcept;
  void set_decision(std::uint32_t active, std::uint32_t standby, std::uint64_t effective_cycle) noexcept;
  void update_topic_service(TopicService& service, const TopicLiveness& in, std::uint64_t now_ns) noexcept;

  void set_event(std::string_view text) noexcept;
  void queue_reply(const msg::SupervisorReply& reply) noexcept;

  SupervisorSettings settings_;
  model::NominalModel model_;

  std::uint32_t state_ = msg::SYSTEM_IDLE;
  std::uint32_t segment_ = msg::SEGMENT_NONE;
  std::uint32_t reference_id_ = 0;         // trajectory_id of the published reference
  std::uint32_t run_id_ = 0;               // id of the current run (kept through FAULT for the record)
  std::uint32_t last_trajectory_id_ = 0;   // ids are never reused
  std::unique_ptr<Trajectory> approach_;
  std::unique_ptr<Trajectory> track_;
  bool run_started_ = false;               // the first cycle of the run fixed track_start_s_
  double track_start_s_ = 0.0;             // plant time where SEGMENT_TRACK starts
  bool hold_frozen_ = false;               // a `hold` command froze the trajectory time
  double trajectory_time_s_ = 0.0;
  Vec3 hold_p_m_ = Vec3::Zero();
  Vec3 last_reference_p_m_ = Vec3::Zero();
  bool have_reference_p_ = false;

  // cycles
  std::uint64_t cycle_ = 0;
  double cycle_t_s_ = 0.0;
  dds::CycleGuard plant_cycle_guard_;
  std::uint64_t plant_cycles_refused_total_ = 0;
  int time_refusals_in_a_row_ = 0;
  double period_s_ = 0.0;                  // plant period from consecutive motor_state cycles
  bool have_cycle_ = false;
  bool have_bridge_state_ = false;
  std::uint64_t bridge_first_seen_ns_ = 0;
  std::uint64_t last_motor_ns_ = 0;
  std::uint32_t last_applied_id_ = 0;
  std::uint64_t bridge_fallbacks_seen_ = 0;
  std::uint64_t bridge_commands_rejected_total_ = 0;
  bool seen_applying_in_run_ = false;
  bool in_failsafe_ = false;
  bool off_track_ = false;                 // the tip beyond fault_tracking_error_m of the reference
  double off_track_since_t_s_ = 0.0;
  double off_track_peak_m_ = 0.0;
  bool unordered_estop_ = false;           // the bridge reports an e-stop this supervisor did not order
  double unordered_estop_since_t_s_ = 0.0;
  double last_unordered_estop_t_s_ = 0.0;
  bool estop_left_in_episode_ = false;
  double estop_released_t_s_ = -1.0;       // plant time of the last reset out of e-stop (-1: none)     // the bridge left the unordered e-stop since it began
  double failsafe_since_t_s_ = 0.0;
  std::uint64_t failsafe_entries_total_ = 0;   // logged, rate-limited
  // The bridge's commands_missing_total sampled every tenth of the starvation window: the
  // oldest of them is about a window ago.
  struct StarvationSnapshot {
    double t_s = 0.0;
    std::uint64_t cycle = 0;
    std::uint64_t missing_total = 0;
  };
  static constexpr std::size_t kStarvationSnapshots = 11;
  std::array<StarvationSnapshot, kStarvationSnapshots> starvation_{};
  std::size_t starvation_count_ = 0;
  std::size_t starvation_next_ = 0;
  double last_failsafe_log_t_s_ = 0.0;

  // tip
  bool have_tip_ = false;
  Vec3 tip_p_m_ = Vec3::Zero();
  std::uint64_t tip_cycle_ = 0;            // header.cycle of the tip estimate in tip_p_m_
  // The last valid estimates by cycle: a run planned at cycle k starts from the one of k-1, though
  // the estimator may already have sent k's (it runs in parallel with this process).
  struct TipRecord {
    std::uint64_t cycle = 0;
    Vec3 p_m = Vec3::Zero();
  };
  static constexpr std::size_t kTipHistory = 16;
  std::array<TipRecord, kTipHistory> tip_history_{};
  std::size_t tip_history_next_ = 0;
  std::uint64_t last_tip_ns_ = 0;

  // decision
  std::uint32_t active_id_ = 0;
  std::uint32_t standby_id_ = 0;
  std::uint64_t effective_cycle_ = 0;
  bool decision_dirty_ = false;
  bool auto_assign_ = true;                // no default_active: first seen controllers are assigned
  PendingSwitch pending_;
  PendingRun pending_run_;
  std::uint64_t runs_started_from_old_tip_total_ = 0;

  // controllers and services
  std::array<ControllerEntry, kMaxControllers> controllers_{};
  std::uint64_t controllers_dropped_total_ = 0;
  TopicService plant_;
  TopicService bridge_;
  TopicService estimator_;
  bool plant_has_ground_truth_ = false;
  bool deadline_misses_watched_ = true;

  // clients
  std::array<ClientEntry, kMaxClients> clients_{};
  std::size_t next_client_slot_ = 0;
  std::array<msg::SupervisorReply, kReplyQueue> replies_{};
  std::size_t reply_head_ = 0;
  std::size_t reply_count_ = 0;
  std::uint64_t replies_dropped_total_ = 0;

  // counters
  std::uint64_t faults_total_ = 0;
  std::uint64_t estops_total_ = 0;
  std::uint64_t switches_total_ = 0;
  std::uint64_t requests_total_ = 0;
  std::uint64_t rejected_requests_total_ = 0;
  std::uint64_t fallbacks_total_ = 0;
  std::array<char, 128> last_event_{};
};

}  // namespace cdcr::supervisor
