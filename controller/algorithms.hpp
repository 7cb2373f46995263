#pragma once
/// @file
/// The four tracking laws. Each computes a commanded tip acceleration in the paper's cm/s^2 from the
/// errors e = (a_d - a) in cm and e_dot in cm/s; the shared base turns it into T0 and tensions.
/// Prefer make_controller(); the concrete types are public for tests and studies.

#include "controller/controller_params.hpp"
#include "controller/rbf_network.hpp"
#include "controller/sliding_math.hpp"
#include "controller/task_space_controller.hpp"

namespace cdcr::control {

/// Conventional TSMC (eq. 10) with the discontinuous reaching law s_dot = -k_m s - k_n sgn(s).
class TsmcController final : public TaskSpaceController {
 public:
  std::string_view name() const noexcept override { return "tsmc"; }
  const TsmcParams& params() const noexcept { return params_; }

  /// The law without the handover offset (also used by tests): returns a_ddot_cmd, writes s.
  Vec3 law(const Vec3& e_cm, const Vec3& e_dot_cmps, const Vec3& a_d_ddot_cmps2, Vec3& s_cmps) const noexcept;

 protected:
  void configure_algorithm(const ControllersParams& controllers) override;
  void reset_state(const CycleState& c) noexcept override;
  void take_over(const ControllerState& handover, const CycleState& c, const Vec3& target_force_N) noexcept override;
  AlgorithmCommand step(const CycleState& c, double dt_s) noexcept override;
  void export_algorithm_state(ControllerState& state) const noexcept override;

 private:
  TsmcParams params_;
  Vec3 offset_cmps2_ = Vec3::Zero();  ///< decaying handover offset (TSMC has no integrator to set)
  bool decay_armed_ = false;
};

/// The FNITSMC law with its integral state, shared by FNITSMC and ANN-FNITSMC.
/// s = e_dot + z, z = int(phi1 lambda1(e) + phi2 lambda2(e_dot)) dt (eq. 11), integrated by forward
/// Euler: advance(dt) adds dt times the integrand of the previous evaluate().
class FnitsmcLaw {
 public:
  FnitsmcLaw() = default;
  explicit FnitsmcLaw(const FnitsmcParams& params) noexcept
      : params_(params), lambda1_(params.gamma1(), params.rho1, params.eps1_cm),
        lambda2_(params.gamma2, params.rho2, params.eps2_cmps) {}

  /// s(t0) = 0: z = -e_dot(t0), no pending integrand.
  void reset(const Vec3& e_dot_cmps) noexcept;
  void advance(double dt_s) noexcept { integral_cmps_ += dt_s * pending_cmps2_; }
  /// Anti-windup (directional conditional integration): the next advance() drops the part of the
  /// integrand that would move the command further from what the clamped tensions delivered
  /// (`shortfall_cmps2` = delivered - commanded acceleration); the rest integrates as usual, so a
  /// floor raise that only changes the axial force does not stop the lateral integral.
  void hold_integral_along(const Vec3& shortfall_cmps2) noexcept { remove_windup(pending_cmps2_, shortfall_cmps2); }
  /// Removes from `drive` its component along -shortfall (the part that winds up), if any.
  static void remove_windup(Vec3& drive, const Vec3& shortfall) noexcept {
    const double norm = shortfall.norm();
    if (!(norm > 0.0)) return;
    const Vec3 u = shortfall / norm;
    const double along = drive.dot(u);
    if (along < 0.0) drive -= along * u;
  }
  /// Eq. 16's acceleration: a_d_ddot + phi1 lambda1(e) + phi2 lambda2(e_dot) + k_m s + k_n sigmoid(s);
  /// writes s and remembers the integrand for the next advance().
  Vec3 evaluate(const Vec3& e_cm, const Vec3& e_dot_cmps, const Vec3& a_d_ddot_cmps2, Vec3& s_cmps) noexcept;
  /// Sets z so that evaluate() at these errors returns a_target (per axis the monotone equation
  /// k_m s + k_n sigmoid(s) = r is solved in closed form), and clears the pending integrand.
  void back_calculate(const Vec3& e_cm, const Vec3& e_dot_cmps, const Vec3& a_d_ddot_cmps2,
                      const Vec3& a_target_cmps2) noexcept;

  const Vec3& integral_cmps() const noexcept { return integral_cmps_; }
  const FnitsmcParams& params() const noexcept { return params_; }

 private:
  Vec3 power_terms(const Vec3& e_cm, const Vec3& e_dot_cmps) const noexcept;

  FnitsmcParams params_;
  FnitsmcLambda lambda1_{FnitsmcParams{}.gamma1(), FnitsmcParams{}.rho1, FnitsmcParams{}.eps1_cm};  ///< of e
  FnitsmcLambda lambda2_{FnitsmcParams{}.gamma2, FnitsmcParams{}.rho2, FnitsmcParams{}.eps2_cmps};  ///< of e_dot
  Vec3 integral_cmps_ = Vec3::Zero();
  Vec3 pending_cmps2_ = Vec3::Zero();
};

/// FNITSMC (eqs. 11-16). The integral holds while the allocation saturates (anti-windup).
class FnitsmcController final : public TaskSpaceController {
 public:
  std::string_view name() const noexcept override { return "fnitsmc"; }
  const FnitsmcParams& params() const noexcept { return law_.params(); }

 protected:
  void configure_algorithm(const ControllersParams& controllers) override;
  void reset_state(const CycleState& c) noexcept override;
  void take_over(const ControllerState& handover, const CycleState& c, const Vec3& target_force_N) noexcept override;
  AlgorithmCommand step(const CycleState& c, double dt_s) noexcept override;
  void after_allocation(const Shortfall& shortfall) noexcept override;
  void export_algorithm_state(ControllerState& state) const noexcept override;

 private:
  FnitsmcLaw law_;
};

using ControlRbf = RbfNetwork<6, kRbfNodes, 3>;

/// ANN-FNITSMC (eqs. 17-26): FNITSMC plus T_nn = W^T h(x), W_dot = eta_f h s^T, ||W|| <= w_max.
/// Both the integral and the adaptation hold while the allocation saturates (anti-windup).
class AnnFnitsmcController final : public TaskSpaceController {
 public:
  std::string_view name() const noexcept override { return "ann-fnitsmc"; }
  const AnnFnitsmcParams& params() const noexcept { return params_; }
  const RbfWeights& weights() const noexcept { return network_.weights(); }

 protected:
  void configure_algorithm(const ControllersParams& controllers) override;
  void reset_state(const CycleState& c) noexcept override;
  void take_over(const ControllerState& handover, const CycleState& c, const Vec3& target_force_N) noexcept override;
  AlgorithmCommand step(const CycleState& c, double dt_s) noexcept override;
  void after_allocation(const Shortfall& shortfall) noexcept override;
  void export_algorithm_state(ControllerState& state) const noexcept override;

 private:
  ControlRbf::Input network_input(const CycleState& c) const noexcept;

  AnnFnitsmcParams params_;
  FnitsmcLaw law_;
  ControlRbf network_;
  ControlRbf::Hidden pending_h_ = ControlRbf::Hidden::Zero();  ///< h and s of the previous cycle
  Vec3 pending_s_cmps_ = Vec3::Zero();
};

/// PID baseline on the same computed-torque structure, with a clamped integral that also freezes
/// while the allocation saturates (anti-windup).
class PidController final : public TaskSpaceController {
 public:
  std::string_view name() const noexcept override { return "pid"; }
  const PidParams& params() const noexcept { return params_; }

 protected:
  void configure_algorithm(const ControllersParams& controllers) override;
  void reset_state(const CycleState& c) noexcept override;
  void take_over(const ControllerState& handover, const CycleState& c, const Vec3& target_force_N) noexcept override;
  AlgorithmCommand step(const CycleState& c, double dt_s) noexcept override;
  void after_allocation(const Shortfall& shortfall) noexcept override;
  void export_algorithm_state(ControllerState& state) const noexcept override;

 private:
  PidParams params_;
  Vec3 integral_cm_s_ = Vec3::Zero();
  Vec3 pending_cm_ = Vec3::Zero();  ///< e of the previous cycle, integrated by the next step
};

}  // namespace cdcr::control
