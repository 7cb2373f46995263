#pragma once
/// @file
/// Reference trajectories for the tip: the paper's circle (eq. 35) and spiral (eq. 36), a hold, and
/// timed waypoints from a CSV file. All evaluate analytically (position, velocity, acceleration).

#include <filesystem>
#include <memory>
#include <string>
#include <string_view>

#include "model/nominal_model.hpp"
#include "model/types.hpp"

namespace cdcr::supervisor {

class Trajectory {
 public:
  virtual ~Trajectory() = default;
  virtual std::string_view name() const noexcept = 0;
  /// Real-time safe. t_s is time since the trajectory started; beyond duration_s() it holds the end.
  virtual ReferenceSample sample(double t_s) const noexcept = 0;
  virtual double duration_s() const noexcept = 0;
};

/// Eq. 35: x = 20 cos(pi t / 50), y = 20 sin(pi t / 50), z = 10 (cm, s), returned in metres.
std::unique_ptr<Trajectory> make_circle(double duration_s = 5.0);
/// Eq. 36: x = 2/11 (t + 20) cos(0.8 t), y = 5 + 2/11 (t + 15) sin(0.8 t), z = 25 - 0.1 (t + 20) (cm).
std::unique_ptr<Trajectory> make_spiral(double duration_s = 5.0);
/// Constant position.
std::unique_ptr<Trajectory> make_hold(const Vec3& p_m, double duration_s);
/// CSV with a header line `t_s,x_m,y_m,z_m` and one waypoint per line, times strictly increasing from
/// 0. Interpolated by a C2 cubic spline with zero velocity at both ends. Throws std::runtime_error
/// naming the file and line for every malformed line, non-finite value or non-increasing time.
std::unique_ptr<Trajectory> load_waypoints_csv(const std::filesystem::path& path);

/// A minimum-jerk blend in the nominal configuration space from q_from to q_to over ramp_s, then a
/// hold of hold_s: a path the robot can follow (a straight line in task space may leave the
/// workspace). Positions through model.tip_position(); derivatives by central differences (~1e-8).
/// The model must outlive the trajectory. Used for the offline warm-up and the supervisor's approach.
std::unique_ptr<Trajectory> make_configuration_blend(const model::NominalModel& model, const Vec3& q_from,
                                                     const Vec3& q_to, double ramp_s, double hold_s);

/// "circle", "spiral", or a path to a CSV file. Throws std::invalid_argument / std::runtime_error.
/// For names from the local command line; a remote request goes through make_requested_trajectory.
std::unique_ptr<Trajectory> make_trajectory(std::string_view name_or_file, double duration_s = 5.0);

/// A trajectory a remote request names: "circle", "spiral", or the name of a CSV file inside `dir`
/// (letters, digits, '_', '-', '.', ending in ".csv", at most 64 characters, no folder, not
/// starting with '.'; a symbolic link leading out of `dir` is refused too). Empty `dir`: files are
/// refused. Throws std::invalid_argument naming the request and the rule, std::runtime_error for a
/// malformed file (its message names the file and line).
std::unique_ptr<Trajectory> make_requested_trajectory(std::string_view name, const std::filesystem::path& dir,
                                                      double duration_s);

}  // namespace cdcr::supervisor
