#pragma once
/// @file
/// cdcr-controller (docs/services.md, "Controllers"): one tracking controller as a service. Every
/// cycle k it computes cable_cmd(k) from tip_state(k), reference(k) and motor_state(k), in the role
/// cdcr/active_controller and motor_state(k).applied_controller_id give it (active or shadow), with
/// a bumpless re-activation on becoming active and after any gap.
///
/// ControllerCycle is that cycle logic without DDS (unit tested); ControllerService adds the readers,
/// the cycle join (input rule), the writers and the lockstep acknowledgement.

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "controller/controller.hpp"
#include "controller/controller_params.hpp"
#include "services/cycle_guard.hpp"
#include "services/cycle_join.hpp"
#include "config/rate_limit.hpp"
#include "idl/cdcr_msgs.h"
#include "model/nominal_model.hpp"
#include "services/node.hpp"
#include "services/wait_loop.hpp"

namespace cdcr::config { class ConfigFile; }

namespace cdcr::control {

/// Largest t_s step taken as a real control interval; beyond it (or <= 0) the nominal period is used.
inline constexpr double kMaxDt_s = 0.1;

/// The `controller_service:` section.
struct ControllerServiceSettings {
  double input_timeout_s = 0.05;   ///< lockstep give-up, wall time since the cycle's first input
  double status_period_s = 0.05;   ///< cdcr/controller_status period, wall time
  /// Nominal control period: the dt used when consecutive motor_state t_s differ by a value outside
  /// (0, 0.1] s (counted), and on the first update after an activation.
  double period_s = 1e-3;
  /// Wall clock only (the service sets 0 in lockstep): an input of cycle k that did not come in time
  /// (lost, or superseded in its newest-only reader while the process was descheduled) is stood in for
  /// by the newest one received if it is at most this many cycles old (counted in
  /// stale_inputs_total); older, the cycle is held as before. A late hop then costs a cycle of
  /// staleness instead of a held command, a fallback or the bridge's failsafe.
  int stale_input_max_cycles = 2;

  template <class Archive>
  void serialize(Archive& a) {
    a.visit("input_timeout_s", input_timeout_s,
            "lockstep: give up on a cycle this long (wall time) after its first input arrived, and publish "
            "UPDATE_INVALID_INPUT with the last tensions (docs/services.md, \"the input rule\"), s",
            1e-4, 10.0);
    a.visit("status_period_s", status_period_s, "cdcr/controller_status period, wall time, s", 1e-3, 10.0);
    a.visit("period_s", period_s,
            "nominal control period: the dt of the first update after an activation, and of any cycle whose "
            "motor_state t_s step is outside (0, 0.1] s (counted), s",
            1e-5, kMaxDt_s);
    a.visit("stale_input_max_cycles", stale_input_max_cycles,
            "wall clock only (0 in lockstep): an input of the cycle that did not come is stood in for by the "
            "newest one received if at most this many cycles old (counted: stale_inputs_total), cycles",
            0, 20);
  }
};

/// Everything the service reads from a configuration file.
struct ControllerServiceConfig {
  ControllerServiceSettings settings;
  model::NominalParams model;
  ControllersParams controllers;   ///< the `controllers:` section (absent: the defaults)
  /// Missing sections keep the defaults; throws std::invalid_argument naming "file: section.key", the
  /// value and the limit (the `controllers:` section included: parsed and validated here, once).
  static ControllerServiceConfig from_config(const config::ConfigFile& file);
  /// Every section the service reads (controller_service, model, controllers), as YAML with each key's
  /// documentation: `cdcr-controller --print-config`.
  std::string print() const;
};

/// ALGORITHM_* of an algorithm name; throws std::invalid_argument listing the known names.
std::uint32_t algorithm_code(std::string_view algorithm);

/// Counters of one controller service (ControllerStatus carries most of them).
struct ControllerCounters {
  std::uint64_t cycles_total = 0;            ///< cable_cmd samples produced
  std::uint64_t updates_total = 0;           ///< Controller::update() calls
  std::uint64_t saturations_total = 0;       ///< updates that returned kTensionSaturated
  std::uint64_t invalid_inputs_total = 0;    ///< cycles answered UPDATE_INVALID_INPUT or UPDATE_UNREACHABLE
  std::uint64_t rejected_references_total = 0;   ///< of those: non-finite or unreachable references
  std::uint64_t input_deadline_misses_total = 0; ///< of those: cycles given up with an input missing
  std::uint64_t stale_inputs_total = 0;      ///< inputs stood in for by an older one (stale_input_max_cycles)
  std::uint64_t not_active_total = 0;        ///< cycles with reference.trajectory_id == 0
  std::uint64_t dt_fallbacks_total = 0;      ///< t_s differences outside (0, 0.1] s: period_s used
  std::uint64_t activations_total = 0;       ///< activate() calls (fresh or with a handover)
  std::uint64_t handovers_total = 0;         ///< of those: with a handover from motor_state
  std::uint64_t last_cycle = 0;              ///< cycle of the last cable_cmd
};

/// The cycle logic of one controller, without DDS. Real-time safe after construction: step() is
/// noexcept and allocation-free.
class ControllerCycle {
 public:
  /// Not real-time safe: makes and configures the controller (throws std::invalid_argument for an
  /// unknown algorithm or a bad configuration value). `wire_id` = controller_id_of(--id).
  ControllerCycle(std::string_view algorithm, std::uint32_t wire_id, const ControllerServiceConfig& config);
  ControllerCycle(const ControllerCycle&) = delete;
  ControllerCycle& operator=(const ControllerCycle&) = delete;

  /// Cycle k. tip/reference/motor are cycle k's inputs, null when the cycle was given up without
  /// them; `active` the latest cdcr/active_controller (null: none received yet). Fills `out`
  /// completely (controller id, status, role, header.cycle = k, origin_stamp_ns from the tip state).
  void step(std::uint64_t cycle, const msg::TipState* tip, const msg::Reference* reference,
            const msg::MotorState* motor, const msg::ActiveController* active, msg::CableCmd& out) noexcept;

  std::uint32_t wire_id() const noexcept { return wire_id_; }
  std::uint32_t role() const noexcept { return role_; }            ///< ROLE_* of the last cycle
  std::uint32_t lifecycle() const noexcept { return lifecycle_; }  ///< LIFECYCLE_*
  std::uint32_t algorithm() const noexcept { return algorithm_; }  ///< ALGORITHM_*
  const ControllerCounters& counters() const noexcept { return counters_; }
  const Controller& controller() const noexcept { return *controller_; }
  const model::NominalModel& model() const noexcept { return model_; }
  /// Why the last cycle's reference was rejected ("" when it was not); a static string.
  const char* last_rejection() const noexcept { return last_rejection_; }

 private:
  const char* check_reference(const msg::Reference& r) const noexcept;
  /// `in`, remembered as the newest of its input; or, when null, that newest one if it is at most
  /// stale_input_max_cycles older than `cycle` (counted); else null.
  template <class T>
  const T* stand_in(std::uint64_t cycle, const T* in, T& newest, bool& have_newest) noexcept;
  void hold(std::uint64_t cycle, std::uint32_t status, msg::CableCmd& out) noexcept;

  std::uint32_t wire_id_;
  std::uint32_t algorithm_;
  ControllerServiceSettings settings_;
  model::NominalModel model_;   // before controller_: configure() keeps a reference
  std::unique_ptr<Controller> controller_;
  ControlOutput out_;
  std::uint32_t role_ = msg::ROLE_NONE;
  std::uint32_t lifecycle_ = msg::LIFECYCLE_UNCONFIGURED;
  bool activated_ = false;      // activate() called since the last idle reference
  bool after_idle_ = false;     // an idle reference came since the last activation
  bool was_active_ = false;     // role of the last computed cycle
  bool continuity_ = false;     // the last cycle was computed (update() ran), so the next one continues it
  std::uint64_t last_computed_cycle_ = 0;
  bool have_last_t_ = false;
  double last_t_s_ = 0.0;
  const char* last_rejection_ = "";
  ControllerCounters counters_;
  // The newest input of each kind (stand-ins), preallocated: plain bounded types, copied without allocating.
  msg::TipState newest_tip_{};
  msg::Reference newest_reference_{};
  msg::MotorState newest_motor_{}, stale_motor_{};
  bool have_tip_ = false, have_reference_ = false, have_motor_ = false;
};

/// The DDS service around a ControllerCycle.
class ControllerService {
 public:
  /// Not real-time safe: configures the controller, creates the participant and endpoints.
  ControllerService(const dds::NodeOptions& options, std::string name, std::string_view algorithm,
                    const ControllerServiceConfig& config);
  ~ControllerService();
  ControllerService(const ControllerService&) = delete;
  ControllerService& operator=(const ControllerService&) = delete;

  /// Runs until request_stop() (or a signal through StopOnSignals on loop()); returns an exit code.
  int run();
  void request_stop() noexcept;
  dds::WaitLoop& loop() noexcept;
  std::uint32_t wire_id() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cdcr::control
