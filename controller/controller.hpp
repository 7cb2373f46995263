#pragma once
/// @file
/// The one interface every tracking controller implements (TSMC, FNITSMC, ANN-FNITSMC, PID), with a
/// ros2_control-like lifecycle. Inputs and outputs are SI; each algorithm converts to the paper's cm
/// at its own boundary so the paper's gains keep their meaning.

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include <Eigen/Core>

#include "model/nominal_model.hpp"
#include "model/types.hpp"


namespace cdcr::control {

struct ControllersParams;   // controller_params.hpp

/// What one control cycle sees. p/v_WT are the feedback (truth + noise, or the EKF's estimate).
struct ControlInput {
  double t_s = 0.0;
  Vec3 p_WT_m = Vec3::Zero();
  Vec3 v_WT_mps = Vec3::Zero();
  ReferenceSample reference;
};

enum class UpdateStatus : std::uint8_t {
  kOk = 0,
  kTensionSaturated,   ///< allocation hit the pretension floor or the tension ceiling; output is the clamped value
  kUnreachable,        ///< feedback outside the nominal model's chart; output holds the last good tensions
  kInvalidInput,       ///< NaN/Inf in the input or a non-positive dt; output holds the last good tensions
  kNotActive,          ///< update() before activate()
};
std::string_view to_string(UpdateStatus status) noexcept;

inline constexpr int kRbfNodes = 7;
using RbfWeights = Eigen::Matrix<double, kRbfNodes, 3>;

/// What one cycle produced, for the motors and for logging.
struct ControlOutput {
  Vec4 tension_N = Vec4::Zero();        ///< cable tension command, always within [pretension, max]
  Vec3 task_force_N = Vec3::Zero();     ///< T0 asked of the allocation (before clamping)
  Vec3 nn_estimate_N = Vec3::Zero();    ///< T_nn = W_hat^T h(x), zero for algorithms without a network
  Vec3 sliding_surface_cmps = Vec3::Zero();  ///< s, in the paper's cm/s (zero for PID)
  UpdateStatus status = UpdateStatus::kNotActive;
};

/// Plain state that can be exported from one controller and imported by another for a bumpless
/// switch (same or different algorithm). Fixed size: it crosses process boundaries later.
struct ControllerState {
  bool valid = false;
  Vec3 integral_cmps = Vec3::Zero();    ///< FNITSMC/ANN integral term of s, cm/s; PID: integral of e, cm s
  bool has_weights = false;
  RbfWeights weights = RbfWeights::Zero();
  Vec3 last_task_force_N = Vec3::Zero();   ///< T0 of the last cycle: the new controller starts from it
  Vec4 last_tension_N = Vec4::Zero();
};

/// Lumped lifecycle: configure (not RT-safe) -> activate (RT-safe) -> update* (RT-safe) -> deactivate.
class Controller {
 public:
  virtual ~Controller() = default;

  /// Algorithm name as used on the command line: "tsmc", "fnitsmc", "ann-fnitsmc", "pid".
  virtual std::string_view name() const noexcept = 0;

  /// Not real-time safe: may allocate; throws std::invalid_argument naming the bad value and its limit.
  /// The algorithm takes its own gains of `controllers` and the shared allocation (parsed and validated
  /// at the edge: config::read_params<ControllersParams>; validated again here). The model must outlive the
  /// controller.
  virtual void configure(const model::NominalModel& model, const ControllersParams& controllers) = 0;

  /// Real-time safe. Initialises internal state from the first input so that the first command is
  /// continuous: with `handover` (another controller's export_state()), the integral and weights are
  /// taken over or back-calculated so T0 matches handover->last_task_force_N; without it, s(t0) = 0.
  virtual void activate(const ControlInput& first, const ControllerState* handover) noexcept = 0;

  /// Real-time safe: noexcept, allocation-free. dt_s is the time since the previous update.
  virtual UpdateStatus update(const ControlInput& in, double dt_s, ControlOutput& out) noexcept = 0;

  /// Real-time safe.
  virtual void deactivate() noexcept = 0;

  /// Real-time safe.
  virtual ControllerState export_state() const noexcept = 0;

  /// Real-time safe. Number of update() cycles since configure() that returned kTensionSaturated
  /// (the allocation raised the tensions to the pretension floor or clamped one at the ceiling).
  virtual std::uint64_t saturation_count() const noexcept = 0;
};

/// Not real-time safe. Throws std::invalid_argument for an unknown name (listing the known ones).
std::unique_ptr<Controller> make_controller(std::string_view algorithm);

/// The algorithm names make_controller() knows, in the paper's order, then the PID baseline.
inline constexpr std::string_view kAlgorithms[] = {"tsmc", "fnitsmc", "ann-fnitsmc", "pid"};

}  // namespace cdcr::control
