#pragma once
// Test rig for ControllerCycle: the nominal model as an ideal plant (controller/test/test_support.hpp)
// and the motor bridge's side of the contract (applied id, tensions and T0 reported in motor_state).

#include <cstdint>

#include "controller/service/controller_service.hpp"
#include "controller/test/test_support.hpp"

namespace cdcr::control::service_test {

inline const model::NominalModel& nominal() {
  static const model::NominalModel m{model::NominalParams{}};
  return m;
}

inline Vec3 start_configuration() {
  Vec3 q0 = Vec3::Zero();
  nominal().configuration_from_tip(test::circle(0.0).p_m + Vec3(0.003, -0.002, 0.001), q0);
  return q0;
}

/// Plays the plant, the estimator and the supervisor's reference, and reports what the "bridge"
/// applied in the previous cycle in motor_state, as cdcr-motor-bridge does.
class Rig {
 public:
  Rig() : plant_(nominal(), start_configuration()) {
    // A constant task-space disturbance so integrals (and weights) carry real state into a handover.
    plant_.disturbance_N = [](double) { return Vec3(0.15, 0.3, -0.15); };
    active_.active_id(0);
  }

  static constexpr double kDt_s = 1e-3;

  /// Cycle k's inputs (k = 1, 2, ...; t = (k - 1) dt).
  void inputs(std::uint64_t k, msg::TipState& tip, msg::Reference& ref, msg::MotorState& motor) const {
    const double t = static_cast<double>(k - 1) * kDt_s;
    const Vec3 p = plant_.tip(), v = plant_.tip_velocity();
    tip = msg::TipState{};
    tip.header().cycle(k);
    tip.header().origin_stamp_ns(1000 + k);
    tip.t_s(t);
    for (int i = 0; i < 3; ++i) {
      tip.p_WT_m()[i] = p(i);
      tip.v_WT_mps()[i] = v(i);
    }
    tip.status_flags(msg::TIP_VALID);
    const ReferenceSample r = test::circle(t);
    ref = msg::Reference{};
    ref.header().cycle(k);
    ref.t_s(t);
    for (int i = 0; i < 3; ++i) {
      ref.p_WT_m()[i] = r.p_m(i);
      ref.v_WT_mps()[i] = r.v_mps(i);
      ref.a_WT_mps2()[i] = r.a_mps2(i);
    }
    ref.trajectory_id(trajectory_id);
    ref.segment(msg::SEGMENT_TRACK);
    motor = msg::MotorState{};
    motor.header().cycle(k);
    motor.t_s(t);
    motor.applied_controller_id(applied_id);
    motor.bridge_mode(applied_id != 0 ? msg::BRIDGE_APPLYING : msg::BRIDGE_FAILSAFE_PRETENSION);
    for (int i = 0; i < 4; ++i) motor.applied_tension_N()[i] = applied_tension_N(i);
    for (int i = 0; i < 3; ++i) motor.applied_task_force_N()[i] = applied_task_force_N(i);
  }

  /// The bridge applies `cmd` over [t_k, t_k+1].
  void apply(std::uint64_t k, const msg::CableCmd& cmd) {
    applied_id = cmd.controller_id();
    for (int i = 0; i < 4; ++i) applied_tension_N(i) = cmd.tension_N()[i];
    for (int i = 0; i < 3; ++i) applied_task_force_N(i) = cmd.task_force_N()[i];
    step(k);
  }
  /// The bridge holds the last tensions (a missing command); applied_id may be changed by the caller.
  void hold(std::uint64_t k) { step(k); }

  Vec3 tip() const { return plant_.tip(); }
  double error_m(std::uint64_t k) const {
    return (test::circle(static_cast<double>(k - 1) * kDt_s).p_m - plant_.tip()).norm();
  }

  msg::ActiveController& active() { return active_; }
  std::uint32_t applied_id = 0;
  std::uint32_t trajectory_id = 1;
  Vec4 applied_tension_N = Vec4::Constant(2.0);
  Vec3 applied_task_force_N = Vec3::Zero();

 private:
  void step(std::uint64_t k) {
    plant_.step(applied_tension_N, static_cast<double>(k - 1) * kDt_s, kDt_s);
  }
  test::IdealPlant plant_;
  msg::ActiveController active_;
};

inline Vec3 task_force(const msg::CableCmd& c) {
  return Vec3(c.task_force_N()[0], c.task_force_N()[1], c.task_force_N()[2]);
}
inline Vec4 tensions(const msg::CableCmd& c) {
  return Vec4(c.tension_N()[0], c.tension_N()[1], c.tension_N()[2], c.tension_N()[3]);
}

}  // namespace cdcr::control::service_test
