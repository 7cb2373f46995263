#pragma once
/// @file
/// The feedback the controllers close their loop on: collocated and fast, corrected slowly.
///
/// Why: the tip sensor sees the backbone's lightly damped modes (a second bending mode near 14 rad/s,
/// a twist mode near 8-9 rad/s at the circle's pose, both about 1 % damped) that the cables barely act
/// on and the nominal model does not contain. A loop closed on the tip alone drives them into a
/// limit cycle (docs/feedback.md). The motors' encoders sit at the other end of the cables: what they
/// measure is what the controller commands, so a loop closed through them cannot excite a mode it
/// cannot see. They are only as right as the nominal kinematics, though; an absolute tip measurement
/// (the IMU's drift-free orientation, an EKF, or a tracker) corrects that error slowly.
///
///   fast:  l = L0 - r_spool * angle,  q_k = A^+ l,  p_k = f(q_k),  v_k = J(q_k) A^+ l_dot,
///          l_dot = -r_spool * speed  (A = dl/dq, the nominal model's constant cable Jacobian)
///   slow:  m = p_abs - p_k,  c = low-pass(m)  (first order, time constant tau; or second order with a
///          ramp state, so a mismatch that changes at a constant rate is followed without lag)
///   out:   p = p_k + c,  v = v_k (+ the ramp state's rate, second order)
///
/// The correction's bandwidth (1 / tau) sits well below the modes, so they reach the loop only
/// attenuated by the filter.

#include <cstdint>

#include "model/nominal_model.hpp"
#include "model/types.hpp"

namespace cdcr::estimation {

/// The `feedback:` section.
struct CollocatedParams {
  /// false: the controllers see the absolute tip measurement itself (the loop of the paper, and of
  /// this project before docs/feedback.md); kept to measure the difference.
  bool collocated = true;
  double correction_time_constant_s = 0.5;  ///< tau of the slow path
  /// 1: first-order low-pass of the mismatch. 2: critically damped second order with a rate state
  /// (a type-2 loop: no lag behind a mismatch that ramps, e.g. along the spiral's growing bend).
  int correction_order = 1;
  /// An absolute measurement farther than this from the kinematic tip is refused and counted: the
  /// nominal model is never that wrong inside the workspace, a forged or broken sensor may be.
  double max_mismatch_m = 0.03;
  /// Where the absolute tip comes from when the tip is estimated (on the rig, `estimate` runs):
  /// kEkf: the EKF's position (IMU accelerations, corrected by the cable lengths); kOrientation: the
  /// IMU's drift-free orientation and the cables' arc length under constant curvature
  /// (tip_from_orientation).
  /// kFused (the default): both, (1 - orientation_weight) x EKF + orientation_weight x the
  /// orientation's tip (one of them alone when the other has nothing valid). Their errors differ in
  /// kind (the EKF's double integral and encoder gate, the orientation's noise times the length and
  /// its constant-curvature shape), and the mean beats either on our plant (docs/feedback.md).
  enum class AbsoluteSource : std::uint8_t { kOrientation, kEkf, kFused };
  AbsoluteSource absolute_source = AbsoluteSource::kFused;
  double orientation_weight = 0.5;   ///< kFused only, in [0, 1]
  /// Throws std::invalid_argument naming the value and its limit.
  void validate() const;
  /// Its keys (config/archive.hpp): config::read_params<CollocatedParams>(section) reads them,
  /// print_params prints them.
  template <class Archive>
  void serialize(Archive& a) {
    a.visit("collocated", collocated, "false: on the absolute tip alone (the loop before docs/feedback.md) (ours)");
    a.visit("correction_time_constant_s", correction_time_constant_s,
            "tau of the slow correction (absolute tip - encoders' kinematic tip), s (ours)");
    a.visit("correction_order", correction_order,
            "1: first-order low-pass; 2: with a ramp state (no lag behind a ramping mismatch) (ours)");
    a.visit("max_mismatch_m", max_mismatch_m,
            "an absolute tip farther than this from the kinematic one is refused, m (ours)");
    a.visit("orientation_weight", orientation_weight, "fused: the orientation's share, in [0, 1] (ours)");
    a.choice("absolute_source", absolute_source,
             {{"orientation", AbsoluteSource::kOrientation}, {"ekf", AbsoluteSource::kEkf},
              {"fused", AbsoluteSource::kFused}},
             "the absolute tip of estimate feedback; fused: the mean of both (ours)");
  }
};

enum class FeedbackStatus : std::uint8_t {
  kOk,              ///< fast path computed (and the slow measurement, if any, taken)
  kMismatchRefused, ///< fast path computed; the absolute measurement was refused (beyond max_mismatch_m)
  kInvalidInput,    ///< non-finite encoders or dt <= 0: nothing changed
};

/// Collocated tip feedback (see the file comment). Parameters immutable after construction; the
/// state is a few vectors: copy it freely (a snapshot).
class CollocatedFeedback {
 public:
  /// Not real-time safe: validates (throws std::invalid_argument). Keeps a reference to model.
  CollocatedFeedback(const CollocatedParams& params, const model::NominalModel& model);

  /// Real-time safe. Forgets the correction: the next absolute measurement sets it outright.
  void reset() noexcept;

  /// Real-time safe. Cable lengths and their rates from the motors' output angles and speeds
  /// (positive winds cable in: l = L0 - r_spool angle, the EKF's and the bridge's convention).
  Vec4 cable_lengths_m(const Vec4& motor_angle_rad) const noexcept;
  Vec4 cable_rates_mps(const Vec4& motor_speed_radps) const noexcept;

  /// Real-time safe. The fast path only: the tip the cable lengths and their rates give through the
  /// nominal kinematics. Returns false (outputs untouched) for non-finite or non-positive lengths,
  /// non-finite rates, or a configuration the model cannot place.
  bool kinematic_tip(const Vec4& cable_length_m, const Vec4& cable_rate_mps, Vec3& p_WT_m,
                     Vec3& v_WT_mps) const noexcept;

  /// Real-time safe. One sensor period: the fast path from the cables, the slow path from
  /// `p_abs_WT_m` (nullptr: no absolute measurement this period; the correction is held). dt_s is
  /// the time since the previous update (the second-order filter integrates at most 0.1 tau of it).
  FeedbackStatus update(const Vec4& cable_length_m, const Vec4& cable_rate_mps, const Vec3* p_abs_WT_m,
                        double dt_s) noexcept;

  /// The control feedback p_k + c and v_k (+ the ramp rate) (valid once update() returned other than kInvalidInput).
  Vec3 position_m() const noexcept { return p_kin_m_ + correction_m_; }
  Vec3 velocity_mps() const noexcept { return v_kin_mps_ + correction_rate_mps_; }
  const Vec3& kinematic_position_m() const noexcept { return p_kin_m_; }
  const Vec3& correction_m() const noexcept { return correction_m_; }
  bool has_correction() const noexcept { return has_correction_; }
  bool has_fast_path() const noexcept { return has_fast_; }
  std::uint64_t refused_count() const noexcept { return refused_; }
  std::uint64_t invalid_count() const noexcept { return invalid_; }
  const CollocatedParams& params() const noexcept { return params_; }

 private:
  CollocatedParams params_;
  const model::NominalModel* model_;
  Vec3 p_kin_m_ = Vec3::Zero(), v_kin_mps_ = Vec3::Zero();
  Vec3 correction_m_ = Vec3::Zero(), correction_rate_mps_ = Vec3::Zero();
  bool has_correction_ = false, has_fast_ = false;
  std::uint64_t refused_ = 0, invalid_ = 0;
};

/// Real-time safe. The tip under constant curvature from the tip's orientation and the backbone's
/// arc length: the tip tangent R_WB e_z gives the bending angle theta = acos(z_z) and its plane
/// atan2(z_y, z_x); twist about the tangent changes neither. Returns false for a non-finite or
/// non-unit quaternion, a tangent bent by pi or more, or a non-positive length.
bool tip_from_orientation(const model::NominalModel& model, const Quat& q_WB, double arc_length_m,
                          Vec3& p_WT_m) noexcept;
/// Real-time safe. As above, with the arc length the cable lengths give (the nominal configuration's
/// L); false also for non-finite lengths.
bool tip_from_orientation(const model::NominalModel& model, const Quat& q_WB, const Vec4& cable_length_m,
                          Vec3& p_WT_m) noexcept;

/// Real-time safe. The absolute tip `params.absolute_source` asks for, from the EKF's position
/// (`p_ekf_m`, valid or not) and, when `q_WB` is given, the IMU's orientation under constant
/// curvature with the cable lengths. False when the source it needs has nothing valid.
bool absolute_tip(const CollocatedParams& params, const model::NominalModel& model, const Vec3& p_ekf_m,
                  bool ekf_valid, const Quat* q_WB, const Vec4& cable_length_m, Vec3& p_WT_m) noexcept;

}  // namespace cdcr::estimation
