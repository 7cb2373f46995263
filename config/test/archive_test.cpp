// A parameter struct's one declaration (serialize) read from YAML, bounded, printed and read back.
#include <array>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "config/archive.hpp"

namespace cdcr::config {
namespace {

enum class Mode { kSlow, kFast };

struct Inner {
  double gain = 2.5;
  std::array<double, 3> offsets{0.1, -0.2, 3.0};
  template <class Archive>
  void serialize(Archive& a) {
    a.visit("gain", gain, "a gain, 1/s");
    a.visit("offsets", offsets, "three offsets, m");
  }
};

struct Outer {
  int count = 3;
  double period_s = 0.01;
  bool enabled = true;
  std::string label = "a: b";   // needs quoting in YAML
  Mode mode = Mode::kSlow;
  Inner inner;
  template <class Archive>
  void serialize(Archive& a) {
    a.visit("count", count, "how many", 0, 10);
    a.visit("period_s", period_s, "the period, s", 1e-3, 1.0);
    a.visit("enabled", enabled);
    a.visit("label", label, "a name");
    a.choice("mode", mode, {{"slow", Mode::kSlow}, {"fast", Mode::kFast}}, "how to go");
    a.section("inner", inner, "the inner part");
  }
  void validate() const {
    if (inner.gain <= 0) throw std::invalid_argument("outer.inner.gain = " + std::to_string(inner.gain) + " must be > 0");
  }
};

std::string error_of(const std::string& text) {
  try {
    (void)read_params<Outer>(ConfigFile::parse(text, "f.yaml").section("outer"));
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "accepted";
}

TEST(ConfigArchive, ReadsGivenKeysKeepsDefaultsAndNamesEveryBadValue) {
  const Outer o = read_params<Outer>(ConfigFile::parse("outer: {count: 7, mode: fast, inner: {gain: 4}}", "f.yaml").section("outer"));
  EXPECT_EQ(o.count, 7);
  EXPECT_EQ(o.mode, Mode::kFast);
  EXPECT_EQ(o.inner.gain, 4.0);
  EXPECT_EQ(o.period_s, Outer{}.period_s);
  EXPECT_EQ(o.inner.offsets, Inner{}.offsets);

  EXPECT_EQ(error_of("outer: {count: 11}"), "f.yaml: outer.count = 11 is outside [0, 10]");
  EXPECT_EQ(error_of("outer: {period_s: 0}"), "f.yaml: outer.period_s = 0 is outside [0.001, 1]");
  EXPECT_EQ(error_of("outer: {mode: medium}"), "f.yaml: outer.mode = 'medium' is not one of slow, fast");
  EXPECT_EQ(error_of("outer: {inner: {gains: 1}}"), "f.yaml: outer.inner.gains: unknown key (known: gain, offsets)");
  EXPECT_EQ(error_of("outer: {countt: 1}"),
            "f.yaml: outer.countt: unknown key (known: count, period_s, enabled, label, mode, inner)");
  EXPECT_EQ(error_of("outer: {inner: {offsets: [1, 2]}}"), "f.yaml: outer.inner.offsets must be a list of 3 numbers");
  EXPECT_EQ(error_of("outer: {inner: {gain: -1}}"), "f.yaml: outer.inner.gain = -1.000000 must be > 0");   // validate()
  EXPECT_EQ(error_of("outer: {inner: 5}"), "f.yaml: outer.inner must be a map of parameters");
}

TEST(ConfigArchive, PrintsEveryKeyWithItsDocumentationAndReadsBackTheSame) {
  Outer o;
  o.count = 9;
  o.period_s = 0.1 + 0.2;   // not a short decimal: the print must still read back exactly
  o.mode = Mode::kFast;
  o.inner.offsets = {1.0, 1e-9, -2.5};
  const std::string text = print_params("outer", o, "the outer part");
  EXPECT_EQ(text,
            "outer:                      # the outer part\n"
            "  count: 9                  # how many [0, 10]\n"
            "  period_s: 0.30000000000000004  # the period, s [0.001, 1.0]\n"
            "  enabled: true\n"
            "  label: \"a: b\"             # a name\n"
            "  mode: fast                # how to go (slow | fast)\n"
            "  inner:                    # the inner part\n"
            "    gain: 2.5               # a gain, 1/s\n"
            "    offsets: [1.0, 1.0e-9, -2.5]  # three offsets, m\n");
  const Outer back = read_params<Outer>(ConfigFile::parse(text, "printed").section("outer"));
  EXPECT_EQ(back.count, o.count);
  EXPECT_EQ(back.period_s, o.period_s);
  EXPECT_EQ(back.label, o.label);
  EXPECT_EQ(back.mode, o.mode);
  EXPECT_EQ(back.inner.offsets, o.inner.offsets);
  EXPECT_EQ(print_params("outer", back, "the outer part"), text);
}

// A rig constant is printed once, under rig:, never in a section that receives it (a file that set it
// there would be refused): the print of two such sections reads back.
struct WithSpool {
  double spool_radius_m = 0.02;
  double other = 1.0;
  template <class Archive>
  void serialize(Archive& a) {
    a.visit("spool_radius_m", spool_radius_m, "spool radius, m");
    a.visit("other", other);
  }
};

// What a print must never do: write a name list that reads back as other names, a choice as no
// value, or one rig constant with two values.
struct Names {
  std::vector<std::string> names{"a, b", "c]", "plain"};
  template <class Archive>
  void serialize(Archive& a) {
    a.visit("names", names);
  }
};
struct BadChoice {
  Mode mode = static_cast<Mode>(7);
  template <class Archive>
  void serialize(Archive& a) {
    a.choice("mode", mode, {{"slow", Mode::kSlow}, {"fast", Mode::kFast}});
  }
};

TEST(ConfigArchive, PrintsNamesExactlyAndRefusesWhatNoFileCouldHold) {
  const Names n;
  const std::string text = print_params("n", n);
  EXPECT_EQ(read_params<Names>(ConfigFile::parse(text, "printed").section("n")).names, n.names) << text;
  EXPECT_THROW((void)print_params("b", BadChoice{}), std::logic_error);
}

TEST(ConfigArchive, ARigConstantIsPrintedOnceUnderRig) {
  WithSpool model, bridge;
  model.spool_radius_m = bridge.spool_radius_m = 0.0175;
  const std::string text = ConfigPrinter().add("model", model).add("motor_bridge", bridge).text();
  EXPECT_EQ(text,
            "rig:                        # physical constants, declared once: each reaches every section that uses it\n"
            "  spool_radius_m: 0.0175    # m, the motors' cable spools: model, plant.motors, estimator, motor_bridge\n"
            "model:\n"
            "  other: 1.0\n"
            "motor_bridge:\n"
            "  other: 1.0\n");
  const ConfigFile file = ConfigFile::parse(text, "printed");
  EXPECT_EQ(read_params<WithSpool>(file.section("model")).spool_radius_m, 0.0175);
  EXPECT_EQ(read_params<WithSpool>(file.section("motor_bridge")).spool_radius_m, 0.0175);
  bridge.spool_radius_m = 0.02;   // two values cannot come from one file
  EXPECT_THROW((void)ConfigPrinter().add("model", model).add("motor_bridge", bridge).text(), std::invalid_argument);
}

// Short, exact, and numbers to a YAML 1.1 reader too (PyYAML takes "1e-04" for a string).
TEST(ConfigArchive, NumbersPrintShortExactAndAsNumbersToEveryYamlReader) {
  EXPECT_EQ(format_number(2.0), "2.0");
  EXPECT_EQ(format_number(0.005), "0.005");
  EXPECT_EQ(format_number(-360.0), "-360.0");
  EXPECT_EQ(format_number(1e12), "1.0e+12");
  EXPECT_EQ(format_number(206e9), "2.06e+11");
  EXPECT_EQ(format_number(1e-4), "1.0e-4");
  EXPECT_EQ(format_number(-6e-4), "-6.0e-4");
  EXPECT_EQ(format_number(0.0), "0.0");
  EXPECT_EQ(format_number(1.5707963267948966), "1.5707963267948966");
  for (const double v : {0.1 + 0.2, 1e-300, 123456.789, 2.8e-5 * 36, 1e6, 0.001})
    EXPECT_EQ(ConfigSection::parse("v: " + format_number(v), "t").number("v", 0, -1e308, 1e308), v) << format_number(v);
}

}  // namespace
}  // namespace cdcr::config
