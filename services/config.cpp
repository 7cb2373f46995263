#include "services/config.hpp"

#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

namespace cdcr::dds {

YAML::Node load_config_file(const std::filesystem::path& path) {
  if (path.empty()) return YAML::Node(YAML::NodeType::Map);
  YAML::Node root;
  try {
    root = YAML::LoadFile(path.string());
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument(fmt::format("{}: cannot read the configuration: {}", path.string(), e.what()));
  }
  if (root.IsNull()) return YAML::Node(YAML::NodeType::Map);
  if (!root.IsMap())
    throw std::invalid_argument(fmt::format("{}: the configuration's root must be a map of sections", path.string()));
  return root;
}

ConfigSection::ConfigSection(const YAML::Node& root, std::string name, std::string origin)
    : name_(std::move(name)), origin_(std::move(origin)) {
  if (root && root.IsMap() && root[name_]) section_ = root[name_];
  if (section_ && !section_.IsNull() && !section_.IsMap())
    throw std::invalid_argument(fmt::format("{}: section '{}' must be a map", origin_, name_));
}

std::string ConfigSection::where(std::string_view key) const { return fmt::format("{}: {}.{}", origin_, name_, key); }

void ConfigSection::allow_only(std::initializer_list<std::string_view> allowed) const {
  if (!section_ || !section_.IsMap()) return;
  for (const auto& entry : section_) {
    const std::string key = entry.first.as<std::string>();
    bool known = false;
    for (const std::string_view a : allowed) known = known || key == a;
    if (!known) {
      std::string list;
      for (const std::string_view a : allowed) list += fmt::format("{}{}", list.empty() ? "" : ", ", a);
      throw std::invalid_argument(fmt::format("{}: unknown key (known: {})", where(key), list));
    }
  }
}

bool ConfigSection::has(std::string_view key) const {
  return section_ && section_.IsMap() && section_[std::string(key)];
}

YAML::Node ConfigSection::node(std::string_view key) const {
  if (!has(key)) return YAML::Node();
  return section_[std::string(key)];
}

double ConfigSection::number(std::string_view key, double fallback, double min, double max) const {
  if (!has(key)) return fallback;
  double value = 0;
  try {
    value = section_[std::string(key)].as<double>();
  } catch (const YAML::Exception&) {
    throw std::invalid_argument(fmt::format("{} = '{}' is not a number", where(key),
                                            YAML::Dump(section_[std::string(key)])));
  }
  if (!std::isfinite(value) || value < min || value > max)
    throw std::invalid_argument(fmt::format("{} = {} is outside [{}, {}]", where(key), value, min, max));
  return value;
}

long long ConfigSection::integer(std::string_view key, long long fallback, long long min, long long max) const {
  if (!has(key)) return fallback;
  long long value = 0;
  try {
    value = section_[std::string(key)].as<long long>();
  } catch (const YAML::Exception&) {
    throw std::invalid_argument(fmt::format("{} = '{}' is not an integer", where(key),
                                            YAML::Dump(section_[std::string(key)])));
  }
  if (value < min || value > max)
    throw std::invalid_argument(fmt::format("{} = {} is outside [{}, {}]", where(key), value, min, max));
  return value;
}

bool ConfigSection::flag(std::string_view key, bool fallback) const {
  if (!has(key)) return fallback;
  try {
    return section_[std::string(key)].as<bool>();
  } catch (const YAML::Exception&) {
    throw std::invalid_argument(fmt::format("{} = '{}' is not true or false", where(key),
                                            YAML::Dump(section_[std::string(key)])));
  }
}

std::string ConfigSection::text(std::string_view key, const std::string& fallback) const {
  if (!has(key)) return fallback;
  const YAML::Node value = section_[std::string(key)];
  if (!value.IsScalar()) throw std::invalid_argument(fmt::format("{} must be a string", where(key)));
  return value.as<std::string>();
}

std::string ConfigSection::choice(std::string_view key, const std::string& fallback,
                                  std::initializer_list<std::string_view> choices) const {
  const std::string value = text(key, fallback);
  std::string list;
  for (const std::string_view c : choices) {
    if (value == c) return value;
    list += fmt::format("{}{}", list.empty() ? "" : ", ", c);
  }
  throw std::invalid_argument(fmt::format("{} = '{}' is not one of {}", where(key), value, list));
}

}  // namespace cdcr::dds
