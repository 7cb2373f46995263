// The YAML configuration reader: values, limits, unknown keys, unreadable files, and the system file
// against its presets.
#include <array>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <unistd.h>

#include "config/config.hpp"

namespace cdcr::config {
namespace {

std::filesystem::path write_yaml(const std::string& text) {
  static int written = 0;
  const auto path = std::filesystem::temp_directory_path() /
                    ("cdcr_config_test_" + std::to_string(::getpid()) + "_" + std::to_string(++written) + ".yaml");
  std::ofstream(path) << text;
  return path;
}

TEST(Config, SectionValuesLimitsAndUnknownKeys) {
  const auto path = write_yaml("motor_bridge:\n  torque_limit_Nm: 7.5\n  mode: sim\n  typo_key: 1\nother: {x: 1}\n");
  const YAML::Node root = load_config_file(path);
  const ConfigSection s(root, "motor_bridge", path.string());
  EXPECT_DOUBLE_EQ(s.number("torque_limit_Nm", 6.0, 0.0, 10.0), 7.5);
  EXPECT_DOUBLE_EQ(s.number("absent", 6.0, 0.0, 10.0), 6.0);
  EXPECT_EQ(s.choice("mode", "hw", {"sim", "hw"}), "sim");
  try {
    s.number("torque_limit_Nm", 6.0, 0.0, 6.0);
    FAIL();
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("motor_bridge.torque_limit_Nm"), std::string::npos) << what;
    EXPECT_NE(what.find("7.5"), std::string::npos) << what;
    EXPECT_NE(what.find("[0, 6]"), std::string::npos) << what;
  }
  try {
    s.allow_only({"torque_limit_Nm", "mode"});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("typo_key"), std::string::npos) << e.what();
  }
  EXPECT_THROW(s.choice("mode", "hw", {"hw", "can"}), std::invalid_argument);
  EXPECT_THROW(s.integer("mode", 1, 0, 2), std::invalid_argument);
  // Another service's section is not this one's business; an absent section gives the defaults.
  const ConfigSection absent(root, "supervisor", path.string());
  absent.allow_only({});
  EXPECT_EQ(absent.integer("n", 3, 0, 5), 3);
  std::filesystem::remove(path);
}

TEST(Config, UnreadableFilesAreNamed) {
  EXPECT_THROW(load_config_file("/nonexistent/cdcr.yaml"), std::invalid_argument);
  const auto path = write_yaml("- a list\n- not a map\n");
  try {
    load_config_file(path);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos);
  }
  std::filesystem::remove(path);
  EXPECT_TRUE(load_config_file("").IsMap());
}


// The read()/finish() style the parameter structs use: each field keeps its default when its key is
// absent, every shape and value error names section.key, and a key nobody read is rejected.
TEST(Config, FieldsKeepTheirDefaultsBadValuesAreNamedAndUnreadKeysAreRejected) {
  enum class Mode { kFast, kSafe };
  struct {
    double gain = 1.0;
    int n = 1;
    bool on = true;
    std::string name = "none";
    std::array<double, 3> v{0.0, 0.0, 0.0};
    std::array<int, 2> ids{7, 8};
    Mode mode = Mode::kSafe;
    double absent = 4.5;
    double nested = 0.0;
  } p;
  const YAML::Node root = YAML::Load(
      "ctl:\n  gain: 2.5\n  n: 3\n  on: false\n  name: x\n  v: [1, 2, 3]\n  ids: [1, 2]\n  mode: fast\n"
      "  sub: {a: 9.5}\n");
  const auto s = ConfigSection::of(root["ctl"], "ctl");
  auto read_all = [&p](const ConfigSection& section) {
    section.read("gain", p.gain);
    section.read("n", p.n);
    section.read("on", p.on);
    section.read("name", p.name);
    section.read("v", p.v);
    section.read("ids", p.ids);
    section.read_choice("mode", p.mode, {{"fast", Mode::kFast}, {"safe", Mode::kSafe}});
    section.read("absent", p.absent);
    const ConfigSection sub = section.section("sub");
    sub.read("a", p.nested);
    sub.finish();
    section.finish();
  };
  read_all(s);
  EXPECT_DOUBLE_EQ(p.gain, 2.5);
  EXPECT_EQ(p.n, 3);
  EXPECT_FALSE(p.on);
  EXPECT_EQ(p.name, "x");
  EXPECT_EQ(p.v, (std::array<double, 3>{1.0, 2.0, 3.0}));
  EXPECT_EQ(p.ids, (std::array<int, 2>{1, 2}));
  EXPECT_EQ(p.mode, Mode::kFast);
  EXPECT_DOUBLE_EQ(p.absent, 4.5);
  EXPECT_DOUBLE_EQ(p.nested, 9.5);

  auto error_of = [&](const std::string& ctl_yaml) -> std::string {
    try {
      read_all(ConfigSection::of(YAML::Load(ctl_yaml), "ctl", "f.yaml"));
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_EQ(error_of("{gain: 2}"), "");
  EXPECT_EQ(error_of("{typo: 1}").rfind("f.yaml: ctl.typo: unknown key (known: gain, n, on, name, v, ids, mode, absent, sub)", 0), 0u)
      << error_of("{typo: 1}");
  EXPECT_EQ(error_of("{sub: {b: 1}}").rfind("f.yaml: ctl.sub.b: unknown key (known: a)", 0), 0u) << error_of("{sub: {b: 1}}");
  EXPECT_EQ(error_of("{gain: abc}"), "f.yaml: ctl.gain = 'abc' is not a number");
  EXPECT_EQ(error_of("{gain: .inf}"), "f.yaml: ctl.gain = inf is not a finite number");
  EXPECT_EQ(error_of("{n: 2.5}"), "f.yaml: ctl.n = '2.5' is not an integer");
  EXPECT_EQ(error_of("{n: 3000000000}"), "f.yaml: ctl.n = 3000000000 is outside [-2147483648, 2147483647]");
  EXPECT_EQ(error_of("{on: maybe}"), "f.yaml: ctl.on = 'maybe' is not true or false");
  EXPECT_EQ(error_of("{v: [1, 2]}"), "f.yaml: ctl.v must be a list of 3 numbers");
  EXPECT_EQ(error_of("{v: [1, x, 3]}"), "f.yaml: ctl.v[1] = 'x' is not a number");
  EXPECT_EQ(error_of("{v: [1, .nan, 3]}"), "f.yaml: ctl.v[1] = '.nan' is not a finite number");
  EXPECT_EQ(error_of("{ids: [1.5, 2]}"), "f.yaml: ctl.ids[0] = '1.5' is not a number");
  EXPECT_EQ(error_of("{mode: slow}"), "f.yaml: ctl.mode = 'slow' is not one of fast, safe");
  EXPECT_EQ(error_of("{sub: 3}"), "f.yaml: ctl.sub must be a map of parameters");
  EXPECT_EQ(error_of("[1, 2]"), "f.yaml: ctl must be a map of parameters");
  // An absent or empty section: every field keeps its value.
  EXPECT_EQ(error_of("~"), "");
  EXPECT_NO_THROW(ConfigSection::of(YAML::Node(), "ctl").finish());
}

// A rig constant is declared once, in rig:, and reaches every section that uses it; a section that
// declares it itself is refused, so two services can no longer disagree on it.
TEST(Config, ARigConstantIsDeclaredOnceAndReachesEverySectionThatUsesIt) {
  const auto path = write_yaml("rig:\n  spool_radius_m: 0.02\nplant:\n  rod: {length_m: 0.3}\n  motors: {gear_ratio: 6}\n");
  const YAML::Node root = load_config_file(path);
  EXPECT_DOUBLE_EQ(root["model"]["spool_radius_m"].as<double>(), 0.02);
  EXPECT_DOUBLE_EQ(root["plant"]["motors"]["spool_radius_m"].as<double>(), 0.02);
  EXPECT_DOUBLE_EQ(root["estimator"]["spool_radius_m"].as<double>(), 0.02);
  EXPECT_DOUBLE_EQ(root["motor_bridge"]["spool_radius_m"].as<double>(), 0.02);
  EXPECT_DOUBLE_EQ(root["plant"]["motors"]["gear_ratio"].as<double>(), 6.0);   // the rest untouched
  EXPECT_DOUBLE_EQ(root["plant"]["rod"]["length_m"].as<double>(), 0.3);
  EXPECT_EQ(root["rig"]["spool_radius_m"].as<double>(), 0.02);
  // Without rig: nothing is added (each section keeps its code default, model/rig_constants.hpp).
  const auto plain = write_yaml("plant:\n  rod: {length_m: 0.3}\n");
  EXPECT_FALSE(load_config_file(plain)["model"]);
  auto error_of = [](const std::string& yaml) -> std::string {
    const auto p = write_yaml(yaml);
    try {
      (void)load_config_file(p);
    } catch (const std::invalid_argument& e) {
      std::filesystem::remove(p);
      return e.what();
    }
    std::filesystem::remove(p);
    return "";
  };
  for (const char* declared : {"plant: {motors: {spool_radius_m: 0.015}}", "model: {spool_radius_m: 0.015}",
                               "estimator: {spool_radius_m: 0.02}", "motor_bridge: {spool_radius_m: 0.02}"}) {
    const std::string e = error_of(std::string("rig: {spool_radius_m: 0.02}\n") + declared);
    EXPECT_NE(e.find(".spool_radius_m: a rig constant, declared once as rig.spool_radius_m"), std::string::npos) << e;
    EXPECT_NE(error_of(declared).find("a rig constant"), std::string::npos) << declared;   // without rig: too
  }
  EXPECT_NE(error_of("rig: {spool_radius_m: 5}").find("rig.spool_radius_m = 5 is outside [0.0001, 0.1]"),
            std::string::npos) << error_of("rig: {spool_radius_m: 5}");
  EXPECT_NE(error_of("rig: {spool_radius: 0.02}").find("rig.spool_radius: unknown key (known: spool_radius_m)"),
            std::string::npos) << error_of("rig: {spool_radius: 0.02}");
  EXPECT_NE(error_of("rig: [1]").find("section 'rig' must be a map"), std::string::npos);
  std::filesystem::remove(path);
  std::filesystem::remove(plain);
}

// deploy/config/system.yaml is the presets of its folder in one file: every section equal to its source.
TEST(Config, SystemFileHoldsEveryPresetSectionUnchanged) {
  const std::filesystem::path dir = std::filesystem::path(CDCR_SOURCE_DIR) / "deploy" / "config";
  // As written (YAML::LoadFile): load_config_file would copy rig's constants into the sections.
  const YAML::Node system = YAML::LoadFile((dir / "system.yaml").string());
  int sections = 0;
  for (const char* preset : {"rig", "plant_rig", "model", "controllers", "estimator", "plant_service", "motor_bridge",
                             "imu_estimator", "controller_service", "supervisor"}) {
    const YAML::Node source = YAML::LoadFile((dir / (std::string(preset) + ".yaml")).string());
    for (const auto& entry : source) {
      const std::string key = entry.first.as<std::string>();
      ASSERT_TRUE(system[key]) << "system.yaml lacks section " << key << " of " << preset << ".yaml";
      EXPECT_EQ(YAML::Dump(system[key]), YAML::Dump(entry.second)) << "section " << key << " of " << preset << ".yaml";
      ++sections;
    }
  }
  EXPECT_EQ(static_cast<int>(system.size()), sections) << "system.yaml has a section no preset has";
}

}  // namespace
}  // namespace cdcr::config
