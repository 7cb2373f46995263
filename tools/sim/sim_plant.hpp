#pragma once
/// @file
/// What the study's closed loop needs from a plant, so that one run loop drives either the physical
/// plant (plant::Plant) or the controllers' own nominal model (NominalPlant, tools/sim/nominal_plant.hpp).

#include <cstdint>
#include <memory>
#include <optional>

#include "model/types.hpp"
#include "plant/plant.hpp"
#include "plant/plant_params.hpp"

namespace cdcr::study {

/// Which plant a run closes the loop on.
enum class PlantKind { kPhysical, kNominal };

/// A plant as the study sees it: torque in, sensors and truth out. A value: clone() is a snapshot of
/// the full state (the study warms up once and starts every run of a group from the same state).
class SimPlant {
 public:
  virtual ~SimPlant() = default;
  virtual std::unique_ptr<SimPlant> clone() const = 0;

  /// Output-shaft torque command per motor (positive winds the cable in), held until changed.
  virtual void set_torque_command(const Vec4& torque_Nm) noexcept = 0;
  virtual void step(double dt_s) noexcept = 0;

  virtual TipState tip_truth() const noexcept = 0;
  virtual Vec4 cable_tension_N() const noexcept = 0;
  virtual MotorReading read_motors() noexcept = 0;
  /// Empty when the plant has no IMU (the nominal plant): estimate feedback needs one.
  virtual std::optional<ImuSample> read_imu() noexcept = 0;
  virtual bool diverged() const noexcept = 0;

  virtual double spool_radius_m() const noexcept = 0;
  virtual double torque_limit_Nm() const noexcept = 0;
};

/// plant::Plant behind SimPlant, call for call (the physical runs are bit for bit what they were).
class PhysicalPlant final : public SimPlant {
 public:
  PhysicalPlant(const plant::PlantParams& params, std::uint64_t seed) : plant_(params, seed) { plant_.reset(); }
  std::unique_ptr<SimPlant> clone() const override { return std::make_unique<PhysicalPlant>(*this); }
  void set_torque_command(const Vec4& torque_Nm) noexcept override { plant_.set_torque_command(torque_Nm); }
  void step(double dt_s) noexcept override { plant_.step(dt_s); }
  TipState tip_truth() const noexcept override { return plant_.tip_truth(); }
  Vec4 cable_tension_N() const noexcept override { return plant_.cable_tension_N(); }
  MotorReading read_motors() noexcept override { return plant_.read_motors(); }
  std::optional<ImuSample> read_imu() noexcept override { return plant_.read_imu(); }
  bool diverged() const noexcept override { return plant_.diverged(); }
  double spool_radius_m() const noexcept override { return plant_.params().motors.spool_radius_m; }
  double torque_limit_Nm() const noexcept override { return plant_.params().motors.torque_limit_Nm; }
  const plant::Plant& plant() const noexcept { return plant_; }

 private:
  plant::Plant plant_;
};

}  // namespace cdcr::study
