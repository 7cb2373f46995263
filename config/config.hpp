#pragma once
/// @file
/// Reading a section of a YAML configuration file (DDS-free: drivers, tools and services share it). One file may configure the whole
/// system (deploy/config/system.yaml): each service reads its own sections and ignores the others;
/// within its own section an unknown key is an error (a typo must not silently keep a default).

#include <array>
#include <cmath>
#include <cstddef>
#include <filesystem>
#include <initializer_list>
#include <limits>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include <yaml-cpp/yaml.h>

namespace cdcr::config {

/// The root of `path` (an empty map for an empty path), with the rig's constants applied
/// (apply_rig_constants). Throws std::invalid_argument naming the file if it cannot be read or parsed,
/// or its root is not a map, and as apply_rig_constants.
YAML::Node load_config_file(const std::filesystem::path& path);

/// Runs `read` (a validate(), whose errors name section.key but not the file) and
/// prefixes "origin: " to the std::invalid_argument it throws; a yaml-cpp error becomes one too.
template <class F>
decltype(auto) in_file(const std::string& origin, F&& read) {
  try {
    return read();
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(origin + ": " + e.what());
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument(origin + ": " + e.what());
  }
}

/// A physical constant of the rig that several sections use: declared once, as rig.<key>, in a file
/// (the default: model/rig_constants.hpp).
struct RigConstant {
  std::string_view key;                          ///< "spool_radius_m"
  std::array<std::string_view, 4> sections;      ///< where it applies: "model", "plant.motors", ...
  double min, max;                               ///< its bounds, in its unit
  std::string_view doc;                          ///< its comment in a printed `rig:` section
};
/// spool_radius_m, m: the model, the plant's motors, the estimator and the motor bridge.
extern const std::array<RigConstant, 1> kRigConstants;

/// Copies each of `root`'s rig.<key> values into every section of its RigConstant (creating the
/// section if the file has none), so that every service reads the one value. Throws
/// std::invalid_argument naming "origin: section.key" when a section sets a rig constant itself (even
/// to the same value: it would drift), and for an unknown rig key or a value outside its bounds.
void apply_rig_constants(YAML::Node& root, const std::string& origin);

class ConfigSection;

/// A configuration file, read and parsed once, its rig constants applied (load_config_file): what a
/// service's configuration is built from. Headers that take one forward-declare it, so that only
/// config/ and the .cpp files that read a file see yaml-cpp.
class ConfigFile {
 public:
  /// `path`'s configuration; an empty path is the built-in defaults (origin "defaults"). Throws as
  /// load_config_file.
  static ConfigFile load(const std::filesystem::path& path);
  /// A file's text (tests, tools), its rig constants applied; `origin` names it in messages. Throws
  /// std::invalid_argument for a syntax error or a root that is not a map.
  static ConfigFile parse(std::string_view text, std::string origin);

  /// The top-level section `name` (undefined when absent: its reads keep their defaults).
  ConfigSection section(std::string_view name) const;
  bool has(std::string_view name) const;
  /// The file's path, or "defaults".
  const std::string& origin() const noexcept { return origin_; }
  /// The parsed tree (config/ and the launcher only).
  const YAML::Node& root() const noexcept { return root_; }

 private:
  ConfigFile(YAML::Node root, std::string origin) : root_(std::move(root)), origin_(std::move(origin)) {}
  YAML::Node root_;
  std::string origin_;
};

/// A service's configuration from its --config file (built-in defaults without one):
/// Config::from_config(ConfigFile::load(config_file)). Throws as from_config.
template <class Config>
Config load_service_config(const std::string& config_file) {
  return Config::from_config(ConfigFile::load(config_file));
}

/// One section of a configuration (may be undefined: every getter then returns its default), the
/// project's one YAML reader. Two styles, mixable:
/// - getters with a fallback and bounds (number(key, fallback, min, max), ...), with allow_only();
/// - read(key, field), which keeps the field's value (its default) when the key is absent, and
///   finish(), which rejects every key no getter or read() asked for.
/// Every getter throws std::invalid_argument naming "file: section.key" ("section.key" without a
/// file), the value and the limit. Not real-time safe (configuration time only).
class ConfigSection {
 public:
  /// The section `name` of `root` (a file's root map). `name` is used in messages ("motor_bridge");
  /// `origin` is the file (or "defaults").
  ConfigSection(const YAML::Node& root, std::string name, std::string origin);
  /// `section` itself, named `name` in messages ("controllers.tsmc"); `origin` may be empty.
  static ConfigSection of(const YAML::Node& section, std::string name, std::string origin = {});
  /// A section from its text (its keys as YAML), named `name`, of no file: tests and tools. Throws
  /// std::invalid_argument for a syntax error or a text that is not a map.
  static ConfigSection parse(std::string_view text, std::string name);
  ConfigSection(const ConfigSection&) = default;
  ConfigSection(ConfigSection&&) = default;
  /// No assignment: YAML::Node's operator= writes into the node it refers to, not rebinding it, so
  /// assigning a section would overwrite part of the file's tree.
  ConfigSection& operator=(const ConfigSection&) = delete;
  ConfigSection& operator=(ConfigSection&&) = delete;

  /// Throws if the section holds a key not in `allowed`, or is not a map.
  void allow_only(std::initializer_list<std::string_view> allowed) const;
  /// Throws for the first key of the section that no getter, read() or section() asked for.
  void finish() const;

  double number(std::string_view key, double fallback, double min, double max) const;
  long long integer(std::string_view key, long long fallback, long long min, long long max) const;
  bool flag(std::string_view key, bool fallback) const;
  std::string text(std::string_view key, const std::string& fallback) const;
  /// A string that must be one of `choices`.
  std::string choice(std::string_view key, const std::string& fallback,
                     std::initializer_list<std::string_view> choices) const;
  /// One of `choices` ({name, value} pairs) into `field`; absent: `field` kept.
  template <class E>
  void read_choice(std::string_view key, E& field, std::initializer_list<std::pair<std::string_view, E>> choices) const {
    mark(key);
    if (!has(key)) return;
    const std::string value = text(key, {});
    std::string list;
    for (const auto& [name, e] : choices) {
      if (value == name) {
        field = e;
        return;
      }
      list += (list.empty() ? "" : ", ") + std::string(name);
    }
    throw std::invalid_argument(where(key) + " = '" + value + "' is not one of " + list);
  }
  /// Exactly N values of type T under `key` (`fallback` when absent). Throws "file: section.key must
  /// be <what>" for another shape and "file: section.key[i] = 'v' is not a number" for a bad entry.
  template <class T, std::size_t N>
  std::array<T, N> list(std::string_view key, const std::array<T, N>& fallback, std::string_view what) const {
    std::array<T, N> out = fallback;
    read_list(key, out.data(), N, what);
    return out;
  }
  /// `key` into `field` when present; absent, `field` keeps its value. T: bool, an integer type (not
  /// an unsigned 64-bit one: integer() with its bounds), a floating-point type, std::string,
  /// std::vector<double> or std::vector<std::string> (any length), or a fixed-size list of numbers (std::array, a fixed Eigen
  /// vector: anything with data() and size()). Numbers must be finite; bounds are the caller's.
  template <class T>
  void read(std::string_view key, T& field) const {
    if constexpr (std::is_same_v<T, bool>) {
      field = flag(key, field);
    } else if constexpr (std::is_integral_v<T>) {
      static_assert(sizeof(T) < sizeof(long long) || std::is_signed_v<T>, "read(): an unsigned 64-bit field needs its own bounds");
      field = static_cast<T>(integer(key, static_cast<long long>(field), std::numeric_limits<T>::min(),
                                     std::numeric_limits<T>::max()));
    } else if constexpr (std::is_floating_point_v<T>) {
      field = static_cast<T>(number(key, field, -std::numeric_limits<double>::max(), std::numeric_limits<double>::max()));
    } else if constexpr (std::is_same_v<T, std::string>) {
      field = text(key, field);
    } else if constexpr (std::is_same_v<T, std::vector<double>>) {
      read_numbers(key, field);
    } else if constexpr (std::is_same_v<T, std::vector<std::string>>) {
      read_strings(key, field);
    } else {
      read_list(key, field.data(), static_cast<std::size_t>(field.size()),
                "a list of " + std::to_string(field.size()) + " numbers");
    }
  }
  /// A list of any length of finite numbers under `key` into `field`; absent: `field` kept.
  void read_numbers(std::string_view key, std::vector<double>& field) const;
  /// A list of any length of strings under `key` (`[]`: none); absent: `field` kept.
  void read_strings(std::string_view key, std::vector<std::string>& field) const;
  /// The map under `key`, as a section named "section.key" of the same file (marks `key` known).
  ConfigSection section(std::string_view key) const;
  /// The raw node of `key` (undefined when absent), for nested structures (marks `key` known).
  YAML::Node node(std::string_view key) const;
  bool has(std::string_view key) const;

  const std::string& name() const noexcept { return name_; }
  const std::string& origin() const noexcept { return origin_; }   ///< the file, "defaults" or empty
  std::string where(std::string_view key) const;   ///< "file: section.key" ("section.key" without a file)

 private:
  ConfigSection() = default;
  void mark(std::string_view key) const;
  template <class T>
  void read_list(std::string_view key, T* values, std::size_t n, std::string_view what) const {
    mark(key);
    if (!has(key)) return;
    const YAML::Node list = section_[std::string(key)];
    if (!list.IsSequence() || list.size() != n) throw std::invalid_argument(where(key) + " must be " + std::string(what));
    for (std::size_t i = 0; i < n; ++i) {
      const std::string at = where(key) + "[" + std::to_string(i) + "] = '" + YAML::Dump(list[i]) + "'";
      try {
        values[i] = list[i].template as<T>();
      } catch (const YAML::Exception&) {
        throw std::invalid_argument(at + " is not a number");
      }
      if constexpr (std::is_floating_point_v<T>)
        if (!std::isfinite(values[i])) throw std::invalid_argument(at + " is not a finite number");
    }
  }

  YAML::Node section_;
  std::string name_;
  std::string origin_;
  mutable std::vector<std::string> known_;   // keys asked for, for finish()
};

}  // namespace cdcr::config
