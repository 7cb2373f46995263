// Configuration: bad gains throw with messages naming key, value and limit; the shipped preset holds
// every gain at its default.

#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "config/archive.hpp"

#include "controller/algorithms.hpp"
#include "controller/controller_params.hpp"

namespace cdcr::control {
namespace {

/// Parsing and configuring with `yaml` must throw std::invalid_argument whose message contains every
/// fragment.
void expect_rejected(std::string_view algorithm, const std::string& yaml, std::initializer_list<std::string> parts) {
  static const model::NominalModel model{model::NominalParams{}};
  auto ctrl = make_controller(algorithm);
  try {
    ctrl->configure(model, config::params_from_text<ControllersParams>(yaml, "controllers"));
    ADD_FAILURE() << "accepted: " << yaml;
  } catch (const std::invalid_argument& e) {
    const std::string msg = e.what();
    for (const auto& part : parts) EXPECT_NE(msg.find(part), std::string::npos) << "'" << msg << "' lacks '" << part << "'";
  }
}

TEST(ControllerConfig, BadGainsAreRejectedWithKeyValueAndLimit) {
  expect_rejected("fnitsmc", "fnitsmc: {gamma2: 1.5}", {"controllers.fnitsmc.gamma2", "1.5", "(0, 1)"});
  expect_rejected("fnitsmc", "fnitsmc: {gamma2: 0}", {"gamma2", "0", "(0, 1)"});
  expect_rejected("ann-fnitsmc", "ann-fnitsmc: {rho1: 0.5}", {"controllers.ann-fnitsmc.rho1", "0.5", "minimum 1"});
  expect_rejected("fnitsmc", "fnitsmc: {eps1_cm: 0}", {"eps1_cm", "0", "> 0"});
  expect_rejected("fnitsmc", "fnitsmc: {eps2_cmps: -0.1}", {"eps2_cmps", "-0.1", "> 0"});
  expect_rejected("fnitsmc", "fnitsmc: {k_n: -5}", {"k_n", "-5", "minimum 0"});
  expect_rejected("fnitsmc", "fnitsmc: {phi1: -15}", {"phi1", "-15", "> 0"});
  expect_rejected("tsmc", "tsmc: {beta1: -1}", {"controllers.tsmc.beta1", "-1", "> 0"});
  expect_rejected("tsmc", "tsmc: {p: 7, q: 3}", {"p/q", "2.333333", "(1, 2)"});
  expect_rejected("tsmc", "tsmc: {p: 3, q: 3}", {"p/q", "1", "(1, 2)"});
  expect_rejected("tsmc", "tsmc: {m: 5, n: 3}", {"m/n", "1.666666", "exceed p/q = 1.666666"});
  expect_rejected("pid", "pid: {kp_per_s2: -3}", {"controllers.pid.kp_per_s2", "-3", "> 0"});
  expect_rejected("pid", "pid: {ki_per_s3: 10000}", {"ki_per_s3", "10000", "576", "Routh-Hurwitz"});  // limit kd kp = 12 * 48 (defaults)
  expect_rejected("ann-fnitsmc", "ann-fnitsmc: {eta_f: -1}", {"eta_f", "-1", "minimum 0"});
  expect_rejected("ann-fnitsmc", "ann-fnitsmc: {w_max: 0}", {"w_max", "0", "> 0"});
  expect_rejected("ann-fnitsmc", "ann-fnitsmc: {rbf_centres: [1, 2]}", {"rbf_centres", "list of 7"});
  expect_rejected("pid", "allocation: {pretension_N: 400}", {"controllers.allocation.max_tension_N", "360", "400"});
  // Upper bounds (issue 14: phi1 1e12 and k_m 1e9 were accepted and pinned every tension).
  expect_rejected("fnitsmc", "fnitsmc: {phi1: 1e12}", {"controllers.fnitsmc.phi1", "1e+12", "maximum 1000"});
  expect_rejected("ann-fnitsmc", "ann-fnitsmc: {k_m: 1e9}", {"controllers.ann-fnitsmc.k_m", "maximum 1000"});
  expect_rejected("tsmc", "tsmc: {k_n: 5000}", {"controllers.tsmc.k_n", "5000", "maximum 1000"});
  expect_rejected("pid", "pid: {kp_per_s2: 1e6}", {"controllers.pid.kp_per_s2", "maximum 30000"});
  expect_rejected("ann-fnitsmc", "ann-fnitsmc: {eta_f: 50}", {"eta_f", "maximum 10"});
}

TEST(ControllerConfig, UnknownKeysAndSectionsAreErrors) {
  expect_rejected("fnitsmc", "fnitsmc: {k_mm: 3}", {"controllers.fnitsmc.k_mm", "unknown key"});
  // eta_f belongs to ann-fnitsmc only.
  expect_rejected("fnitsmc", "fnitsmc: {eta_f: 3}", {"controllers.fnitsmc.eta_f", "unknown key"});
  expect_rejected("tsmc", "tsmcc: {beta1: 3}", {"controllers.tsmcc", "unknown key (known: allocation, tsmc, fnitsmc, ann-fnitsmc, pid)"});
  expect_rejected("pid", "pid: {kp_per_s2: fast}", {"controllers.pid.kp_per_s2", "fast"});
}

// The typed parameters are parsed once, at the edge; configure() still refuses a bad value built in
// code, naming it as the file's would be named.
TEST(ControllerConfig, ParametersBuiltInCodeAreValidatedByConfigure) {
  const model::NominalModel model{model::NominalParams{}};
  ControllersParams p;
  p.fnitsmc.gamma2 = 1.5;
  FnitsmcController c;
  try {
    c.configure(model, p);
    ADD_FAILURE() << "gamma2 = 1.5 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("controllers.fnitsmc.gamma2 = 1.5"), std::string::npos) << e.what();
  }
  p = ControllersParams{};
  p.allocation.max_tension_N = 1.0;   // below the pretension
  EXPECT_THROW(c.configure(model, p), std::invalid_argument);
  p = ControllersParams{};
  p.fnitsmc.k_m = 12.0;
  c.configure(model, p);
  EXPECT_EQ(c.params().k_m, 12.0);
}

TEST(ControllerConfig, MissingKeysKeepDefaultsAndGivenOnesApply) {
  const model::NominalModel model{model::NominalParams{}};
  FnitsmcController c;
  c.configure(model, config::params_from_text<ControllersParams>("fnitsmc: {k_m: 12}", "controllers"));
  EXPECT_EQ(c.params().k_m, 12.0);
  EXPECT_EQ(c.params().phi1, FnitsmcParams{}.phi1);
  EXPECT_NEAR(c.params().gamma1(), 1.0 / 9.0, 1e-15);
  c.configure(model, config::params_from_text<ControllersParams>("", "controllers"));  // empty section: all defaults
  EXPECT_EQ(c.params().k_m, FnitsmcParams{}.k_m);
}

std::string file_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

// The preset is the code's print of the defaults (cdcr-controller --print-config) below its
// opening comment: a gain added, renamed or changed in the code without the preset fails here.
TEST(ControllerConfig, PresetIsTheCodesPrintOfEveryDefaultAndConfiguresEveryAlgorithm) {
  const std::string text = file_text("deploy/config/controllers.yaml");
  const std::size_t body = text.find("\ncontrollers:\n");
  ASSERT_NE(body, std::string::npos);
  EXPECT_EQ(text.substr(body + 1), config::print_params("controllers", ControllersParams{}))
      << "regenerate the section with: build/bin/cdcr-controller --print-config";

  const auto section = config::ConfigFile::load("deploy/config/controllers.yaml").section("controllers");
  const auto read = config::read_params<ControllersParams>(section);
  // Read back, the print gives the defaults again (every key, exactly).
  EXPECT_EQ(config::print_params("controllers", read), config::print_params("controllers", ControllersParams{}));
  const model::NominalModel model{model::NominalParams{}};
  for (std::string_view algo : kAlgorithms) EXPECT_NO_THROW(make_controller(algo)->configure(model, read)) << algo;
}

TEST(ControllerConfig, MakeControllerKnowsEveryNameAndListsThemOtherwise) {
  for (std::string_view algo : kAlgorithms) EXPECT_EQ(make_controller(algo)->name(), algo);
  try {
    make_controller("lqr");
    ADD_FAILURE();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'lqr'"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("ann-fnitsmc"), std::string::npos);
  }
}

TEST(ControllerConfig, FirstMotionPresetIsValidSlowerAndWeakerThanTheDefaults) {
  // docs/hardware.md, step 6: the rig's first closed-loop move.
  const auto file = config::ConfigFile::load("deploy/config/controllers_first_motion.yaml");
  const ControllersParams c = config::read_params<ControllersParams>(file.section("controllers"));
  const PidParams& p = c.pid;
  const PidParams d;
  // A triple real pole at -w: kp = 3 w^2, kd = 3 w, ki = w^3 with one w, smaller than the default's.
  const double w = p.kd_per_s / 3.0, w_default = d.kd_per_s / 3.0;
  EXPECT_NEAR(p.kp_per_s2, 3.0 * w * w, 1e-12);
  EXPECT_NEAR(p.ki_per_s3, w * w * w, 1e-12);
  EXPECT_LE(w, w_default / 4.0);
  const AllocationParams& a = c.allocation;
  const AllocationParams ad;
  EXPECT_EQ(a.pretension_N, ad.pretension_N);   // the bridge's pretension is unchanged
  EXPECT_LE(a.max_tension_N, ad.max_tension_N / 10.0);
}

}  // namespace
}  // namespace cdcr::control
