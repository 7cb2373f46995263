#pragma once
/// @file
/// One declaration per parameter struct, read from a file and printed back. A struct lists its keys
/// once, in a member template (Drake's Serialize(Archive*) visitor, without macros):
///
///     template <class Archive>
///     void serialize(Archive& a) {
///       a.visit("k_m", k_m, "linear reaching gain, 1/s (paper)");
///       a.choice("rbf_input", input, {{"error", Input::kError}, {"state", Input::kState}}, "what the net sees");
///       a.section("allocation", allocation, "tension allocation");   // a struct with its own serialize
///     }
///
/// and a `validate()` (const, throws std::invalid_argument naming key, value and limit) for its
/// bounds. The same declaration parses (ReadArchive: a missing key keeps the default, an unknown one is
/// an error), prints the values with their documentation (PrintArchive: `--print-config` and the preset
/// files, which a test compares with the code) and so lists every key in one place. The struct's header
/// needs no include for it: only the .cpp files that read or print include this one.

#include <algorithm>
#include <array>
#include <cstddef>
#include <initializer_list>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include "config/config.hpp"

namespace cdcr::config {

/// Reads a section into a struct through its serialize(). Not real-time safe.
class ReadArchive {
 public:
  /// A serialize() may ask (if constexpr) whether it is being read or printed.
  static constexpr bool kReads = true;

  explicit ReadArchive(const ConfigSection& section) : section_(section) {}

  template <class T>
  void visit(std::string_view key, T& field, std::string_view /*doc*/ = {}) {
    section_.read(key, field);
  }
  /// A number that the file may set only within [min, max] (a setting no code builds: its bounds need
  /// no validate()). The message names "file: section.key = value is outside [min, max]".
  template <class T>
    requires std::is_arithmetic_v<T>
  void visit(std::string_view key, T& field, std::string_view /*doc*/, T min, T max) {
    if constexpr (std::is_floating_point_v<T>)
      field = static_cast<T>(section_.number(key, field, min, max));
    else
      field = static_cast<T>(section_.integer(key, field, min, max));
  }
  template <class E>
  void choice(std::string_view key, E& field, std::initializer_list<std::pair<std::string_view, E>> choices,
              std::string_view /*doc*/ = {}) {
    section_.read_choice(key, field, choices);
  }
  /// `key`'s map into `sub` (absent: `sub` keeps its values); its unknown keys are errors.
  template <class S>
  void section(std::string_view key, S& sub, std::string_view /*doc*/ = {}) {
    const ConfigSection s = section_.section(key);
    ReadArchive a(s);
    sub.serialize(a);
    s.finish();
  }

 private:
  const ConfigSection& section_;
};

/// What `section` holds into `p` (its serialize()), unknown keys refused; no validate(). For a
/// service section whose checks need more than its own keys.
template <class P>
void read_into(const ConfigSection& section, P& p) {
  ReadArchive archive(section);
  p.serialize(archive);
  section.finish();
}

/// `P`'s defaults overwritten by what `section` holds, then validated. Throws std::invalid_argument:
/// a bad or unknown key names "file: section.key" (ConfigSection), a value out of its bounds names
/// what P::validate() names, prefixed with the file (as is an error of the YAML tree itself).
template <class P>
P read_params(const ConfigSection& section) {
  const std::string prefix = section.origin().empty() ? std::string() : section.origin() + ": ";
  P p;
  try {
    read_into(section, p);
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument(prefix + section.name() + ": " + e.what());
  }
  if constexpr (requires { p.validate(); }) {
    try {
      p.validate();
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(prefix + e.what());
    }
  }
  return p;
}

/// A number as YAML reads it back to the same double: the shortest exact form, with ".0" on an
/// integral value so that it still reads as a real number to a person.
std::string format_number(double value);

/// A rig constant met while printing (config::kRigConstants): printed once, under `rig:`.
struct PrintedRigConstant {
  std::string key, value, doc;
};

/// Writes a struct's keys, values and documentation as YAML, one key a line, comments aligned. A rig
/// constant (rig.spool_radius_m) is not printed in the sections that receive it (a file may not set
/// it there) but collected for the `rig:` section (ConfigPrinter).
class PrintArchive {
 public:
  /// Column where the comments start (a longer line moves its comment right).
  static constexpr std::size_t kCommentColumn = 28;
  /// Longest line: a comment that would run past it goes above its key, wrapped (not a top-level
  /// section's: it stays on the section's line).
  static constexpr std::size_t kLineWidth = 110;
  static constexpr bool kReads = false;

  /// `path`: the dotted name of the section being printed ("plant.motors"), for the rig constants.
  PrintArchive(std::string& out, int indent, std::string path, std::vector<PrintedRigConstant>& rig)
      : out_(out), indent_(indent), path_(std::move(path)), rig_(rig) {}

  template <class T>
  void visit(std::string_view key, const T& field, std::string_view doc = {}) {
    if (is_rig_constant(key)) return rig_constant(key, value_text(field));
    line(key, value_text(field), doc);
  }
  template <class T>
  void visit(std::string_view key, const T& field, std::string_view doc, T min, T max) {
    if (is_rig_constant(key)) return rig_constant(key, value_text(field));
    line(key, value_text(field), std::string(doc) + " [" + value_text(min) + ", " + value_text(max) + "]");
  }
  template <class E>
  void choice(std::string_view key, const E& field, std::initializer_list<std::pair<std::string_view, E>> choices,
              std::string_view doc = {}) {
    std::string names;
    std::string_view current;
    for (const auto& [name, e] : choices) {
      names += (names.empty() ? "" : " | ") + std::string(name);
      if (e == field) current = name;
    }
    // A value no file can name would print as no value: a bug of the struct, not of a file.
    if (current.empty()) throw std::logic_error(path_ + "." + std::string(key) + " holds a value not among " + names);
    line(key, std::string(current), doc.empty() ? names : std::string(doc) + " (" + names + ")");
  }
  template <class S>
  void section(std::string_view key, const S& sub, std::string_view doc = {}) {
    line(key, {}, doc);
    S copy = sub;   // serialize() is not const: it also reads
    PrintArchive a(out_, indent_ + 2, path_.empty() ? std::string(key) : path_ + "." + std::string(key), rig_);
    copy.serialize(a);
  }

 private:
  void line(std::string_view key, const std::string& value, std::string_view doc);
  bool is_rig_constant(std::string_view key) const;
  void rig_constant(std::string_view key, const std::string& value);   // its doc: kRigConstants'

  template <class T>
  static std::string value_text(const T& field) {
    if constexpr (std::is_same_v<T, bool>) {
      return field ? "true" : "false";
    } else if constexpr (std::is_integral_v<T>) {
      return std::to_string(field);
    } else if constexpr (std::is_floating_point_v<T>) {
      return format_number(static_cast<double>(field));
    } else if constexpr (std::is_same_v<T, std::string>) {
      return quoted(field);
    } else if constexpr (std::is_same_v<T, std::vector<std::string>>) {
      return flow_list(field);
    } else {
      std::string list = "[";
      for (std::size_t i = 0; i < static_cast<std::size_t>(field.size()); ++i)
        list += (i == 0 ? "" : ", ") + value_text(field.data()[i]);
      return list + "]";
    }
  }
  static std::string quoted(const std::string& text);
  static std::string flow_list(const std::vector<std::string>& names);   // quoted as each needs

  std::string& out_;
  int indent_;
  std::string path_;
  std::vector<PrintedRigConstant>& rig_;
};

/// A configuration file's text from typed sections, each key with its documentation as a comment:
/// what `--print-config` prints, and what a preset file holds. The rig constants the sections hold
/// come first, once, as `rig:`. Reading the text back gives the same values. Not real-time safe.
class ConfigPrinter {
 public:
  /// Appends `p` as the top-level section `name` ("controllers:" and its keys, indented).
  template <class P>
  ConfigPrinter& add(std::string_view name, const P& p, std::string_view doc = {}) {
    PrintArchive archive(body_, 0, {}, rig_);
    archive.section(name, p, doc);
    return *this;
  }
  std::string text() const;

 private:
  std::string body_;
  std::vector<PrintedRigConstant> rig_;
};

/// One section's text (ConfigPrinter with one add()).
template <class P>
std::string print_params(std::string_view name, const P& p, std::string_view doc = {}) {
  return ConfigPrinter().add(name, p, doc).text();
}

/// `text` (a section's keys as YAML, "k_m: 5\nk_n: 1") read into P as section `name` ("controllers.tsmc")
/// of no file: for tests and tools that hold a section's text. Throws as read_params.
template <class P>
P params_from_text(std::string_view text, std::string name) {
  return read_params<P>(ConfigSection::parse(text, std::move(name)));
}

}  // namespace cdcr::config
