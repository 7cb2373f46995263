#include "supervisor/trajectory.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <fstream>
#include <numbers>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace cdcr::supervisor {
namespace {

constexpr double kMPerCm = 1.0 / kCmPerM;

void require_duration(double duration_s, std::string_view what) {
  if (!std::isfinite(duration_s) || duration_s <= 0.0) {
    throw std::invalid_argument(std::string(what) + ".duration_s = " + std::to_string(duration_s) +
                                " must be finite and above the minimum 0");
  }
}

/// Clamps time to [0, duration]; outside it the reference holds (zero velocity and acceleration).
/// NaN counts as "before the start".
struct ClampedTime {
  double t_s;
  bool holding;
};
ClampedTime clamp_time(double t_s, double duration_s) noexcept {
  if (!(t_s > 0.0)) return {0.0, t_s != 0.0};
  if (t_s > duration_s) return {duration_s, true};
  return {t_s, false};
}

/// Position, velocity and acceleration in cm, cm/s, cm/s^2 (the paper's units) at time t_s.
using CurveCm = ReferenceSample (*)(double t_s) noexcept;

/// Analytic trajectory given in the paper's cm, converted to metres on the way out.
class AnalyticTrajectory final : public Trajectory {
 public:
  AnalyticTrajectory(std::string_view name, double duration_s, CurveCm curve)
      : name_(name), duration_s_(duration_s), curve_(curve) {}

  std::string_view name() const noexcept override { return name_; }
  double duration_s() const noexcept override { return duration_s_; }

  ReferenceSample sample(double t_s) const noexcept override {
    const ClampedTime tc = clamp_time(t_s, duration_s_);
    ReferenceSample cm = curve_(tc.t_s);
    ReferenceSample out;
    out.p_m = cm.p_m * kMPerCm;
    if (!tc.holding) {
      out.v_mps = cm.v_mps * kMPerCm;
      out.a_mps2 = cm.a_mps2 * kMPerCm;
    }
    return out;
  }

 private:
  std::string_view name_;
  double duration_s_;
  CurveCm curve_;
};

/// Eq. 35, in cm: radius 20, angular rate pi/50 rad/s, height 10.
ReferenceSample circle_cm(double t) noexcept {
  constexpr double r = 20.0;
  constexpr double w = std::numbers::pi / 50.0;
  const double c = std::cos(w * t);
  const double s = std::sin(w * t);
  ReferenceSample out;
  out.p_m = Vec3(r * c, r * s, 10.0);
  out.v_mps = Vec3(-r * w * s, r * w * c, 0.0);
  out.a_mps2 = Vec3(-r * w * w * c, -r * w * w * s, 0.0);
  return out;
}

/// Eq. 36, in cm: x = k (t + 20) cos(w t), y = 5 + k (t + 15) sin(w t), z = 25 - 0.1 (t + 20).
ReferenceSample spiral_cm(double t) noexcept {
  constexpr double k = 2.0 / 11.0;
  constexpr double w = 0.8;
  const double c = std::cos(w * t);
  const double s = std::sin(w * t);
  const double ux = t + 20.0;
  const double uy = t + 15.0;
  ReferenceSample out;
  out.p_m = Vec3(k * ux * c, 5.0 + k * uy * s, 25.0 - 0.1 * ux);
  out.v_mps = Vec3(k * c - k * ux * w * s, k * s + k * uy * w * c, -0.1);
  out.a_mps2 = Vec3(-2.0 * k * w * s - k * ux * w * w * c, 2.0 * k * w * c - k * uy * w * w * s, 0.0);
  return out;
}

class HoldTrajectory final : public Trajectory {
 public:
  HoldTrajectory(const Vec3& p_m, double duration_s) : p_m_(p_m), duration_s_(duration_s) {}
  std::string_view name() const noexcept override { return "hold"; }
  double duration_s() const noexcept override { return duration_s_; }
  ReferenceSample sample(double /*t_s*/) const noexcept override {
    ReferenceSample out;
    out.p_m = p_m_;
    return out;
  }

 private:
  Vec3 p_m_;
  double duration_s_;
};

/// Clamped cubic spline (zero velocity at both ends), all three axes sharing the knots. Stores the
/// knot values and second derivatives; evaluation is a binary search plus the cubic's closed form.
class SplineTrajectory final : public Trajectory {
 public:
  SplineTrajectory(std::string name, std::vector<double> t_s, std::vector<Vec3> p_m)
      : name_(std::move(name)), t_s_(std::move(t_s)), p_m_(std::move(p_m)), m_(p_m_.size()) {
    solve_second_derivatives();
  }

  std::string_view name() const noexcept override { return name_; }
  double duration_s() const noexcept override { return t_s_.back(); }

  ReferenceSample sample(double t_s) const noexcept override {
    const ClampedTime tc = clamp_time(t_s, duration_s());
    // Segment i covers [t_i, t_{i+1}]; upper_bound finds the first knot after t.
    const auto it = std::upper_bound(t_s_.begin(), t_s_.end(), tc.t_s);
    std::size_t i = static_cast<std::size_t>(std::distance(t_s_.begin(), it));
    i = std::clamp<std::size_t>(i, 1, t_s_.size() - 1) - 1;
    const double h = t_s_[i + 1] - t_s_[i];
    const double a = (t_s_[i + 1] - tc.t_s) / h;
    const double b = (tc.t_s - t_s_[i]) / h;
    const Vec3& y0 = p_m_[i];
    const Vec3& y1 = p_m_[i + 1];
    const Vec3& m0 = m_[i];
    const Vec3& m1 = m_[i + 1];
    ReferenceSample out;
    out.p_m = a * y0 + b * y1 + ((a * a * a - a) * m0 + (b * b * b - b) * m1) * (h * h / 6.0);
    if (!tc.holding) {
      out.v_mps = (y1 - y0) / h - (3.0 * a * a - 1.0) / 6.0 * h * m0 + (3.0 * b * b - 1.0) / 6.0 * h * m1;
      out.a_mps2 = a * m0 + b * m1;
    }
    return out;
  }

 private:
  /// Tridiagonal system for the knot second derivatives M with clamped ends y'(t_0) = y'(t_n) = 0
  /// (Thomas algorithm; the matrix is strictly diagonally dominant, so no pivoting is needed).
  void solve_second_derivatives() {
    const std::size_t n = t_s_.size();
    std::vector<double> diag(n), upper(n), lower(n);
    std::vector<Vec3> rhs(n);
    for (std::size_t i = 0; i < n; ++i) {
      const double h_prev = i > 0 ? t_s_[i] - t_s_[i - 1] : 0.0;
      const double h_next = i + 1 < n ? t_s_[i + 1] - t_s_[i] : 0.0;
      lower[i] = h_prev;
      upper[i] = h_next;
      diag[i] = 2.0 * (h_prev + h_next);
      const Vec3 slope_prev = i > 0 ? Vec3((p_m_[i] - p_m_[i - 1]) / h_prev) : Vec3::Zero();  // end velocity 0
      const Vec3 slope_next = i + 1 < n ? Vec3((p_m_[i + 1] - p_m_[i]) / h_next) : Vec3::Zero();
      rhs[i] = 6.0 * (slope_next - slope_prev);
    }
    for (std::size_t i = 1; i < n; ++i) {
      const double w = lower[i] / diag[i - 1];
      diag[i] -= w * upper[i - 1];
      rhs[i] -= w * rhs[i - 1];
    }
    m_[n - 1] = rhs[n - 1] / diag[n - 1];
    for (std::size_t i = n - 1; i-- > 0;) m_[i] = (rhs[i] - upper[i] * m_[i + 1]) / diag[i];
  }

  std::string name_;
  std::vector<double> t_s_;
  std::vector<Vec3> p_m_;
  std::vector<Vec3> m_;
};

std::string_view trim(std::string_view s) noexcept {
  const auto first = s.find_first_not_of(" \t\r");
  if (first == std::string_view::npos) return {};
  const auto last = s.find_last_not_of(" \t\r");
  return s.substr(first, last - first + 1);
}

std::vector<std::string_view> split_fields(std::string_view line) {
  std::vector<std::string_view> fields;
  std::size_t start = 0;
  while (true) {
    const auto comma = line.find(',', start);
    fields.push_back(trim(line.substr(start, comma == std::string_view::npos ? comma : comma - start)));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return fields;
}

class ConfigurationBlend final : public supervisor::Trajectory {
 public:
  ConfigurationBlend(const model::NominalModel& model, const Vec3& q_from, const Vec3& q_to, double ramp_s,
                     double hold_s)
      : model_(model), q_from_(q_from), q_to_(q_to), ramp_s_(ramp_s), hold_s_(hold_s) {}
  std::string_view name() const noexcept override { return "approach"; }
  double duration_s() const noexcept override { return ramp_s_ + hold_s_; }
  ReferenceSample sample(double t_s) const noexcept override {
    // Derivatives by central differences of an analytic, smooth path: accurate to ~1e-8 here.
    constexpr double h = 1e-4;
    const Vec3 p0 = position(t_s - h), p1 = position(t_s), p2 = position(t_s + h);
    return {p1, (p2 - p0) / (2 * h), (p2 - 2 * p1 + p0) / (h * h)};
  }

 private:
  Vec3 position(double t_s) const noexcept {
    const double x = ramp_s_ > 0 ? std::clamp(t_s / ramp_s_, 0.0, 1.0) : 1.0;
    const double blend = x * x * x * (10 - 15 * x + 6 * x * x);
    return model_.tip_position(q_from_ + blend * (q_to_ - q_from_));
  }
  const model::NominalModel& model_;
  Vec3 q_from_, q_to_;
  double ramp_s_, hold_s_;
};

}  // namespace

std::unique_ptr<Trajectory> make_circle(double duration_s) {
  require_duration(duration_s, "circle");
  return std::make_unique<AnalyticTrajectory>("circle", duration_s, &circle_cm);
}

std::unique_ptr<Trajectory> make_spiral(double duration_s) {
  require_duration(duration_s, "spiral");
  return std::make_unique<AnalyticTrajectory>("spiral", duration_s, &spiral_cm);
}

std::unique_ptr<Trajectory> make_hold(const Vec3& p_m, double duration_s) {
  require_duration(duration_s, "hold");
  if (!p_m.allFinite()) throw std::invalid_argument("hold.p_m is not finite");
  return std::make_unique<HoldTrajectory>(p_m, duration_s);
}

std::unique_ptr<Trajectory> load_waypoints_csv(const std::filesystem::path& path) {
  const std::string file = path.string();
  std::ifstream in(path);
  if (!in) throw std::runtime_error(file + ": cannot open the waypoint file");

  const auto fail = [&file](int line_no, const std::string& what) {
    return std::runtime_error(file + ":" + std::to_string(line_no) + ": " + what);
  };
  static constexpr std::string_view kHeader[] = {"t_s", "x_m", "y_m", "z_m"};
  static constexpr std::string_view kColumn[] = {"t_s", "x_m", "y_m", "z_m"};

  std::vector<double> t_s;
  std::vector<Vec3> p_m;
  bool have_header = false;
  int line_no = 0;
  std::string raw;
  while (std::getline(in, raw)) {
    ++line_no;
    std::string_view line = raw;
    if (const auto hash = line.find('#'); hash != std::string_view::npos) line = line.substr(0, hash);
    line = trim(line);
    if (line.empty()) continue;
    const auto fields = split_fields(line);
    if (!have_header) {
      if (fields.size() != 4 || !std::equal(fields.begin(), fields.end(), std::begin(kHeader))) {
        throw fail(line_no, "expected the header 't_s,x_m,y_m,z_m', got '" + std::string(line) + "'");
      }
      have_header = true;
      continue;
    }
    if (fields.size() != 4) {
      throw fail(line_no, "expected 4 columns, got " + std::to_string(fields.size()));
    }
    double v[4];
    for (int c = 0; c < 4; ++c) {
      const std::string_view f = fields[static_cast<std::size_t>(c)];
      const auto [ptr, ec] = std::from_chars(f.data(), f.data() + f.size(), v[c]);
      if (f.empty() || ec != std::errc() || ptr != f.data() + f.size()) {
        throw fail(line_no, "column " + std::string(kColumn[c]) + " = '" + std::string(f) + "' is not a number");
      }
      if (!std::isfinite(v[c])) {
        throw fail(line_no, "column " + std::string(kColumn[c]) + " = '" + std::string(f) + "' is not finite");
      }
    }
    if (t_s.empty() && v[0] != 0.0) {
      throw fail(line_no, "the first waypoint's t_s = " + std::string(fields[0]) + " must be 0");
    }
    if (!t_s.empty() && !(v[0] > t_s.back())) {
      throw fail(line_no, "t_s = " + std::string(fields[0]) + " does not increase (previous " +
                              std::to_string(t_s.back()) + ")");
    }
    t_s.push_back(v[0]);
    p_m.emplace_back(v[1], v[2], v[3]);
  }
  if (!have_header) throw fail(std::max(line_no, 1), "missing the header 't_s,x_m,y_m,z_m'");
  if (t_s.size() < 2) {
    throw fail(line_no, "only " + std::to_string(t_s.size()) + " waypoint(s), at least 2 are needed");
  }
  return std::make_unique<SplineTrajectory>(path.stem().string(), std::move(t_s), std::move(p_m));
}

std::unique_ptr<Trajectory> make_trajectory(std::string_view name_or_file, double duration_s) {
  if (name_or_file == "circle") return make_circle(duration_s);
  if (name_or_file == "spiral") return make_spiral(duration_s);
  const std::filesystem::path path(name_or_file);
  if (path.extension() == ".csv" || std::filesystem::is_regular_file(path)) return load_waypoints_csv(path);
  throw std::invalid_argument("trajectory = '" + std::string(name_or_file) +
                              "' is neither 'circle', 'spiral' nor a CSV file");
}

std::unique_ptr<Trajectory> make_requested_trajectory(std::string_view name, const std::filesystem::path& dir,
                                                      double duration_s) {
  if (name == "circle" || name == "spiral") return make_trajectory(name, duration_s);
  constexpr std::size_t kMaxNameLength = 64;
  constexpr std::string_view kSuffix = ".csv";
  const bool allowed_chars = std::all_of(name.begin(), name.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '_' || c == '-' || c == '.';
  });
  // The name is echoed only once it passed the character rule (no control characters in a reply).
  if (!allowed_chars || name.size() > kMaxNameLength || name.size() <= kSuffix.size() || name.front() == '.' ||
      !name.ends_with(kSuffix)) {
    throw std::invalid_argument(
        allowed_chars ? "trajectory = '" + std::string(name) + "' is neither 'circle', 'spiral' nor the name of a " +
                            "CSV file in the supervisor's trajectory_dir (a name like 'square.csv': letters, digits, " +
                            "'_', '-', '.', at most " + std::to_string(kMaxNameLength) + " characters, no folder)"
                      : std::string("the trajectory name holds a character other than letters, digits, '_', '-', "
                                    "'.': a request names circle, spiral or a CSV file in the supervisor's "
                                    "trajectory_dir, never a path"));
  }
  if (dir.empty()) {
    throw std::invalid_argument("trajectory = '" + std::string(name) +
                                "' refused: supervisor.trajectory_dir is not set, so only circle and spiral can run");
  }
  std::error_code ec;
  const std::filesystem::path folder = std::filesystem::canonical(dir, ec);
  if (ec) throw std::invalid_argument("supervisor.trajectory_dir = '" + dir.string() + "' is not a folder: " + ec.message());
  const std::filesystem::path file = std::filesystem::weakly_canonical(folder / std::string(name), ec);
  if (ec || file.parent_path() != folder) {
    throw std::invalid_argument("trajectory = '" + std::string(name) + "' leads out of supervisor.trajectory_dir");
  }
  if (!std::filesystem::is_regular_file(file, ec)) {
    throw std::invalid_argument("trajectory = '" + std::string(name) + "' is not a file in supervisor.trajectory_dir");
  }
  return load_waypoints_csv(file);
}

std::unique_ptr<Trajectory> make_configuration_blend(const model::NominalModel& model, const Vec3& q_from,
                                                     const Vec3& q_to, double ramp_s, double hold_s) {
  return std::make_unique<ConfigurationBlend>(model, q_from, q_to, ramp_s, hold_s);
}

}  // namespace cdcr::supervisor
