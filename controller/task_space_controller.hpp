#pragma once
/// @file
/// The cycle every task-space algorithm shares: feedback -> nominal configuration and dynamics ->
/// (algorithm) commanded tip acceleration -> T0 = I_hat a_ddot_cmd + K_hat a_dot + G_hat (+ T_nn) ->
/// cable tensions. Also the lifecycle, the input checks and the bumpless activation.

#include <cstdint>

#include "controller/controller.hpp"
#include "controller/controller_params.hpp"
#include "controller/nominal_dynamics.hpp"
#include "controller/tension_allocator.hpp"

namespace cdcr::control {

/// One cycle's feedback in the nominal model, with the errors in the paper's units.
struct CycleState {
  Vec3 q = Vec3::Zero();          ///< (theta_x, theta_y, L) of the nominal model
  Vec3 q_dot = Vec3::Zero();      ///< J^-1 v_WT
  Mat3 tip_jacobian = Mat3::Identity();
  model::TaskDynamics dyn;
  Vec3 e_cm = Vec3::Zero();             ///< a_d - a
  Vec3 e_dot_cmps = Vec3::Zero();       ///< a_d_dot - a_dot
  Vec3 a_d_ddot_cmps2 = Vec3::Zero();   ///< reference acceleration
};

/// What an algorithm asks for in one cycle.
struct AlgorithmCommand {
  Vec3 a_ddot_cmd_cmps2 = Vec3::Zero();  ///< commanded tip acceleration, cm/s^2
  Vec3 nn_estimate_N = Vec3::Zero();     ///< T_nn, added to T0 as is
  Vec3 s_cmps = Vec3::Zero();            ///< sliding variable (zero for PID)
};

/// Base of the four algorithms. Derived classes implement only their law and its state.
class TaskSpaceController : public Controller {
 public:
  void configure(const model::NominalModel& model, const ControllersParams& controllers) final;
  void activate(const ControlInput& first, const ControllerState* handover) noexcept final;
  UpdateStatus update(const ControlInput& in, double dt_s, ControlOutput& out) noexcept final;
  void deactivate() noexcept final { active_ = false; }
  ControllerState export_state() const noexcept final;
  std::uint64_t saturation_count() const noexcept final { return saturation_count_; }

  bool active() const noexcept { return active_; }
  const TensionAllocator& allocator() const noexcept { return allocator_; }

 protected:
  /// Not real-time safe: take the algorithm's own gains of `controllers` (validated by configure()).
  virtual void configure_algorithm(const ControllersParams& controllers) = 0;
  /// Activation without a handover: the algorithm's "s(t0) = 0" start.
  virtual void reset_state(const CycleState& c) noexcept = 0;
  /// Activation with a handover: take over what can be taken over (weights), then set the internal
  /// state so that the next step() at c yields T0 == target_force_N.
  virtual void take_over(const ControllerState& handover, const CycleState& c, const Vec3& target_force_N) noexcept = 0;
  /// One cycle: advance the internal state over dt_s with the previous cycle's integrand (explicit
  /// Euler; the first step after activation therefore evaluates exactly the activated state), then
  /// evaluate the law at c.
  virtual AlgorithmCommand step(const CycleState& c, double dt_s) noexcept = 0;
  /// What one allocation could not deliver: the task-space force the clamped tensions produce minus
  /// the T0 asked for (zero when nothing was clamped), N, and the same as the tip acceleration it
  /// stands for, cm/s^2 (I_hat^-1 of it).
  struct Shortfall {
    bool saturated = false;
    Vec3 force_N = Vec3::Zero();
    Vec3 acceleration_cmps2 = Vec3::Zero();
  };
  /// Called after the allocation of every successful cycle, for anti-windup.
  virtual void after_allocation(const Shortfall& /*shortfall*/) noexcept {}
  /// Fill integral_cmps, has_weights and weights.
  virtual void export_algorithm_state(ControllerState& state) const noexcept = 0;

  /// The model configure() was given (valid from configure() on).
  const model::NominalModel& model() const noexcept { return *model_; }

  /// The commanded acceleration (cm/s^2) that makes T0 (without T_nn) equal force_N at c.
  static Vec3 acceleration_for_force(const CycleState& c, const Vec3& force_N) noexcept;

 private:
  bool prepare(const ControlInput& in, CycleState& c) const noexcept;
  void initialise(const CycleState& c) noexcept;

  const model::NominalModel* model_ = nullptr;
  NominalDynamics dynamics_;  ///< the model's task-space dynamics in closed form (one sin/cos per cycle)
  TensionAllocator allocator_;
  bool active_ = false;
  bool initialised_ = false;
  bool has_handover_ = false;
  bool has_output_ = false;  ///< last_output_ holds a command of this activation (or the handover's)
  ControllerState handover_;
  ControlOutput last_output_;
  std::uint64_t saturation_count_ = 0;
};

}  // namespace cdcr::control
