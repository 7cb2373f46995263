#include "estimator/tip_ekf.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "config/archive.hpp"
#include "estimator/test/param_keys.hpp"

namespace cdcr::estimation {
namespace {

bool same(const EkfParams& a, const EkfParams& b) {
  return a.accel_noise_density_mps2_rthz == b.accel_noise_density_mps2_rthz &&
         a.accel_bias_random_walk_mps3_rthz == b.accel_bias_random_walk_mps3_rthz &&
         a.orientation_noise_rad == b.orientation_noise_rad && a.cable_length_noise_m == b.cable_length_noise_m &&
         a.spool_radius_m == b.spool_radius_m && a.gate_chi2 == b.gate_chi2 &&
         a.initial_position_sigma_m == b.initial_position_sigma_m &&
         a.initial_velocity_sigma_mps == b.initial_velocity_sigma_mps &&
         a.initial_bias_sigma_mps2 == b.initial_bias_sigma_mps2 && a.max_consecutive_gated == b.max_consecutive_gated;
}

EkfParams from_text(const std::string& text) { return config::params_from_text<EkfParams>(text, "estimator"); }

/// Expects from_text(text) to throw std::invalid_argument whose message contains every fragment.
void expect_invalid(const std::string& text, std::initializer_list<std::string> fragments) {
  try {
    from_text(text);
    ADD_FAILURE() << "no exception for: " << text;
  } catch (const std::invalid_argument& e) {
    for (const auto& f : fragments) EXPECT_NE(std::string(e.what()).find(f), std::string::npos) << e.what();
  }
}

TEST(TipEkfParams, PresetFileParsesToTheDefaults) {
  const auto path = std::filesystem::path(CDCR_SOURCE_DIR) / "deploy/config/estimator.yaml";
  const config::ConfigFile file = config::ConfigFile::load(path);
  ASSERT_TRUE(file.has("estimator")) << path;
  const config::ConfigSection section = file.section("estimator");
  const EkfParams p = config::read_params<EkfParams>(section);   // and no unknown key
  EXPECT_TRUE(same(p, EkfParams{}));
  // Every field is present in the preset (so the file documents all of them), but spool_radius_m: a
  // rig constant, declared in rig.yaml (config/config.hpp).
  const std::vector<std::string> keys = test::param_keys<EkfParams>();
  EXPECT_EQ(keys.size(), 10u);
  for (const std::string& key : keys) EXPECT_EQ(section.has(key), key != "spool_radius_m") << key;
}

TEST(TipEkfParams, MissingKeysKeepDefaultsAndGivenOnesAreRead) {
  EXPECT_TRUE(same(from_text(""), EkfParams{}));
  EXPECT_TRUE(same(from_text("{}"), EkfParams{}));
  const EkfParams p = from_text("cable_length_noise_m: 0.005\ngate_chi2: 40");
  EXPECT_DOUBLE_EQ(p.cable_length_noise_m, 0.005);
  EXPECT_DOUBLE_EQ(p.gate_chi2, 40.0);
  EXPECT_DOUBLE_EQ(p.spool_radius_m, EkfParams{}.spool_radius_m);
  EXPECT_EQ(from_text("max_consecutive_gated: 0").max_consecutive_gated, 0);
}

TEST(TipEkfParams, UnknownKeyIsNamed) {
  expect_invalid("cable_lenght_noise_m: 0.002", {"estimator.cable_lenght_noise_m", "unknown"});
  expect_invalid("gate_chi2: 30\nextra: 1", {"estimator.extra", "unknown"});
}

TEST(TipEkfParams, BadValuesAreNamed) {
  expect_invalid("gate_chi2: abc", {"estimator.gate_chi2", "abc", "not a number"});
  expect_invalid("spool_radius_m: [1, 2]", {"estimator.spool_radius_m", "number"});
  expect_invalid("cable_length_noise_m: -0.001", {"estimator.cable_length_noise_m", "-0.001", "minimum 0"});
  expect_invalid("orientation_noise_rad: 0", {"estimator.orientation_noise_rad", "minimum 0"});
  expect_invalid("initial_bias_sigma_mps2: .nan", {"estimator.initial_bias_sigma_mps2", "nan"});
  expect_invalid("[1, 2]", {"estimator", "map"});
  expect_invalid("max_consecutive_gated: 2.5", {"estimator.max_consecutive_gated", "2.5", "integer"});
  expect_invalid("max_consecutive_gated: -1", {"estimator.max_consecutive_gated = -1", "minimum 0"});
}

TEST(TipEkfParams, ValidateIsCalledByTheFilter) {
  EkfParams p;
  p.accel_noise_density_mps2_rthz = 0.0;
  const model::NominalModel model{model::NominalParams{}};
  try {
    TipEkf ekf(p, model);
    ADD_FAILURE();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("estimator.accel_noise_density_mps2_rthz = 0"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace cdcr::estimation
