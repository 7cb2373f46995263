#include "controller/controller_params.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace cdcr::control {
namespace {

std::string number(double value) {
  std::ostringstream out;
  out.precision(12);
  out << value;
  return out.str();
}

[[noreturn]] void fail(std::string_view section, std::string_view key, double value, std::string_view limit) {
  throw std::invalid_argument(std::string(section) + "." + std::string(key) + " = " + number(value) + " " +
                              std::string(limit));
}

void require_finite(std::string_view section, std::string_view key, double value) {
  if (!std::isfinite(value)) fail(section, key, value, "is not a finite number");
}
void require_positive(std::string_view section, std::string_view key, double value) {
  require_finite(section, key, value);
  if (!(value > 0.0)) fail(section, key, value, "must be > 0");
}
void require_non_negative(std::string_view section, std::string_view key, double value) {
  require_finite(section, key, value);
  if (value < 0.0) fail(section, key, value, "is below the minimum 0");
}
/// An upper bound: a gain of 1e12 was accepted and pinned every tension at its limit (issue 14).
void require_at_most(std::string_view section, std::string_view key, double value, double max, std::string_view why) {
  if (value > max) fail(section, key, value, "is above the maximum " + number(max) + " (" + std::string(why) + ")");
}

// Gains far beyond any tuning (the paper's are 5-20): at the 1 kHz loop a reaching gain k_m above
// 1000 1/s leaves k_m * dt >= 1, half-way to the explicit update's stability limit of 2.
constexpr double kMaxGain = 1000.0;
constexpr std::string_view kGainWhy = "more than 50 x the paper's gains; the loop could not follow it";

}  // namespace

void AllocationParams::validate() const {
  constexpr std::string_view sec = "controllers.allocation";
  require_positive(sec, "pretension_N", pretension_N);
  require_finite(sec, "max_tension_N", max_tension_N);
  if (!(max_tension_N > pretension_N))
    fail(sec, "max_tension_N", max_tension_N, "must exceed pretension_N = " + number(pretension_N));
}

void TsmcParams::validate() const {
  constexpr std::string_view sec = "controllers.tsmc";
  require_positive(sec, "beta1", beta1);
  require_positive(sec, "beta2", beta2);
  // The paper asks for odd integers so that x^(p/q) is real for negative x; with sig() any positive
  // integers work, so only positivity and the ratio limits are enforced.
  const std::pair<const char*, int> exponents[] = {{"p", p}, {"q", q}, {"m", m}, {"n", n}};
  for (const auto& [key, v] : exponents)
    if (v <= 0) fail(sec, key, v, "is below the minimum 1");
  const double pq = static_cast<double>(p) / q, mn = static_cast<double>(m) / n;
  if (!(pq > 1.0 && pq < 2.0)) fail(sec, "p/q", pq, "is outside the open interval (1, 2)");
  if (!(mn > pq)) fail(sec, "m/n", mn, "must exceed p/q = " + number(pq));
  require_positive(sec, "k_m", k_m);
  require_non_negative(sec, "k_n", k_n);
  require_positive(sec, "handover_decay_s", handover_decay_s);
  for (const auto& [key, v] : {std::pair<const char*, double>{"beta1", beta1}, {"beta2", beta2}, {"k_m", k_m}, {"k_n", k_n}})
    require_at_most(sec, key, v, kMaxGain, kGainWhy);
  require_at_most(sec, "handover_decay_s", handover_decay_s, 60.0, "a handover longer than a minute");
}

void FnitsmcParams::validate(std::string_view sec) const {
  require_positive(sec, "phi1", phi1);
  require_positive(sec, "phi2", phi2);
  require_finite(sec, "gamma2", gamma2);
  if (!(gamma2 > 0.0 && gamma2 < 1.0)) fail(sec, "gamma2", gamma2, "is outside the open interval (0, 1)");
  require_finite(sec, "rho1", rho1);
  require_finite(sec, "rho2", rho2);
  if (rho1 < 1.0) fail(sec, "rho1", rho1, "is below the minimum 1");
  if (rho2 < 1.0) fail(sec, "rho2", rho2, "is below the minimum 1");
  require_positive(sec, "eps1_cm", eps1_cm);
  require_positive(sec, "eps2_cmps", eps2_cmps);
  require_positive(sec, "k_m", k_m);
  require_non_negative(sec, "k_n", k_n);
  require_positive(sec, "sigmoid_delta_cmps", sigmoid_delta_cmps);
  for (const auto& [key, v] : {std::pair<const char*, double>{"phi1", phi1}, {"phi2", phi2}, {"k_m", k_m}, {"k_n", k_n}})
    require_at_most(sec, key, v, kMaxGain, kGainWhy);
  for (const auto& [key, v] : {std::pair<const char*, double>{"rho1", rho1}, {"rho2", rho2}})
    require_at_most(sec, key, v, 100.0, "a power beyond 100 under- or overflows near the switch point");
  for (const auto& [key, v] : {std::pair<const char*, double>{"eps1_cm", eps1_cm}, {"eps2_cmps", eps2_cmps},
                               {"sigmoid_delta_cmps", sigmoid_delta_cmps}})
    require_at_most(sec, key, v, 100.0, "beyond the 30 cm robot's whole range");
}

void RbfParams::validate(std::string_view sec) const {
  for (double c : centres) require_finite(sec, "rbf_centres", c);
  require_positive(sec, "rbf_width", width);
  require_non_negative(sec, "eta_f", eta_f);
  require_positive(sec, "w_max", w_max);
  for (double scale : input_scale) require_positive(sec, "rbf_input_scale", scale);
  require_at_most(sec, "eta_f", eta_f, 10.0, "2000 x the paper's learning rate; docs/study.md sweeps up to 2");
  require_at_most(sec, "w_max", w_max, kMaxGain, "the network's output would dwarf the controller's");
}

void AnnFnitsmcParams::validate() const {
  smc.validate("controllers.ann-fnitsmc");
  rbf.validate("controllers.ann-fnitsmc");
}

void PidParams::validate() const {
  constexpr std::string_view sec = "controllers.pid";
  require_positive(sec, "kp_per_s2", kp_per_s2);
  require_positive(sec, "kd_per_s", kd_per_s);
  require_non_negative(sec, "ki_per_s3", ki_per_s3);
  require_non_negative(sec, "integral_limit_cm_s", integral_limit_cm_s);
  // Routh-Hurwitz for s^3 + Kd s^2 + Kp s + Ki: gains that destabilise even the nominal double
  // integrator are a configuration error, not a tuning choice.
  // omega = 100 rad/s (25 x the default bandwidth, a tenth of the loop rate) at most.
  require_at_most(sec, "kp_per_s2", kp_per_s2, 3.0e4, "3 omega^2 for omega = 100 rad/s");
  require_at_most(sec, "kd_per_s", kd_per_s, 300.0, "3 omega for omega = 100 rad/s");
  require_at_most(sec, "ki_per_s3", ki_per_s3, 1.0e6, "omega^3 for omega = 100 rad/s");
  if (!(kd_per_s * kp_per_s2 > ki_per_s3))
    fail(sec, "ki_per_s3", ki_per_s3,
         "must be below kd_per_s * kp_per_s2 = " + number(kd_per_s * kp_per_s2) + " (Routh-Hurwitz)");
}

void ControllersParams::validate() const {
  allocation.validate();
  tsmc.validate();
  fnitsmc.validate("controllers.fnitsmc");
  ann_fnitsmc.validate();
  pid.validate();
}

}  // namespace cdcr::control
