#pragma once
/// @file
/// Reading a service's section of a YAML configuration file. One file may configure the whole
/// system (deploy/config/system.yaml): each service reads its own sections and ignores the others;
/// within its own section an unknown key is an error (a typo must not silently keep a default).

#include <array>
#include <cstddef>
#include <filesystem>
#include <initializer_list>
#include <stdexcept>
#include <string>
#include <string_view>

#include <yaml-cpp/yaml.h>

namespace cdcr::dds {

/// The root of `path` (an empty map for an empty path). Throws std::invalid_argument naming the file
/// if it cannot be read or parsed, or its root is not a map.
YAML::Node load_config_file(const std::filesystem::path& path);

/// A service's configuration from its --config file (built-in defaults without one):
/// Config::from_yaml(root, source), source being the file's path or "defaults". Throws as from_yaml.
template <class Config>
Config load_service_config(const std::string& config_file) {
  return Config::from_yaml(load_config_file(config_file), config_file.empty() ? "defaults" : config_file);
}

/// One section of a configuration (may be undefined: every getter then returns its default).
/// Every getter throws std::invalid_argument naming "file: section.key", the value and the limit.
class ConfigSection {
 public:
  /// `name` is used in messages ("motor_bridge"); `origin` is the file (or "defaults").
  ConfigSection(const YAML::Node& root, std::string name, std::string origin);

  /// Throws if the section holds a key not in `allowed`, or is not a map.
  void allow_only(std::initializer_list<std::string_view> allowed) const;

  double number(std::string_view key, double fallback, double min, double max) const;
  long long integer(std::string_view key, long long fallback, long long min, long long max) const;
  bool flag(std::string_view key, bool fallback) const;
  std::string text(std::string_view key, const std::string& fallback) const;
  /// A string that must be one of `choices`.
  std::string choice(std::string_view key, const std::string& fallback,
                     std::initializer_list<std::string_view> choices) const;
  /// Exactly N values of type T under `key` (`fallback` when absent). Throws "file: section.key must
  /// be <what>" for another shape and "file: section.key[i] = 'v' is not a number" for a bad entry.
  template <class T, std::size_t N>
  std::array<T, N> list(std::string_view key, const std::array<T, N>& fallback, std::string_view what) const {
    if (!has(key)) return fallback;
    const YAML::Node n = node(key);
    if (!n.IsSequence() || n.size() != N) throw std::invalid_argument(where(key) + " must be " + std::string(what));
    std::array<T, N> out{};
    for (std::size_t i = 0; i < N; ++i) {
      try {
        out[i] = n[i].as<T>();
      } catch (const YAML::Exception&) {
        throw std::invalid_argument(where(key) + "[" + std::to_string(i) + "] = '" + YAML::Dump(n[i]) +
                                    "' is not a number");
      }
    }
    return out;
  }
  /// The raw node of `key` (undefined when absent), for nested structures.
  YAML::Node node(std::string_view key) const;
  bool has(std::string_view key) const;

  const std::string& name() const noexcept { return name_; }
  std::string where(std::string_view key) const;   ///< "file: section.key"

 private:
  YAML::Node section_;
  std::string name_;
  std::string origin_;
};

}  // namespace cdcr::dds
