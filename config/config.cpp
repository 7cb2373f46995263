#include "config/config.hpp"

#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

namespace cdcr::config {

namespace {

/// A configuration's root from `load` (which parses a file or a text), checked and with the rig's
/// constants applied. `what` says which: "read" (a file) or "parse" (a text).
template <class Load>
YAML::Node checked_root(Load&& load, const std::string& origin, std::string_view what) {
  YAML::Node root;
  try {
    root = load();
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument(fmt::format("{}: cannot {} the configuration: {}", origin, what, e.what()));
  }
  if (root.IsNull()) root = YAML::Node(YAML::NodeType::Map);
  if (!root.IsMap())
    throw std::invalid_argument(fmt::format("{}: the configuration's root must be a map of sections", origin));
  apply_rig_constants(root, origin);
  return root;
}

}  // namespace

YAML::Node load_config_file(const std::filesystem::path& path) {
  if (path.empty()) return YAML::Node(YAML::NodeType::Map);
  return checked_root([&] { return YAML::LoadFile(path.string()); }, path.string(), "read");
}

ConfigFile ConfigFile::load(const std::filesystem::path& path) {
  return ConfigFile(load_config_file(path), path.empty() ? "defaults" : path.string());
}

ConfigFile ConfigFile::parse(std::string_view text, std::string origin) {
  YAML::Node root = checked_root([&] { return YAML::Load(std::string(text)); }, origin, "parse");
  return ConfigFile(std::move(root), std::move(origin));
}

ConfigSection ConfigFile::section(std::string_view name) const { return ConfigSection(root_, std::string(name), origin_); }

bool ConfigFile::has(std::string_view name) const { return root_.IsMap() && root_[std::string(name)]; }

const std::array<RigConstant, 1> kRigConstants{{
    {"spool_radius_m", {"model", "plant.motors", "estimator", "motor_bridge"}, 1e-4, 0.1,
     "m, the motors' cable spools: model, plant.motors, estimator, motor_bridge"},
}};

namespace {

/// The node of a dotted section path ("plant.motors") under `root`. With `create`, missing or empty
/// sections on the way are made maps; without, an absent one gives an undefined node. A section that
/// is not a map ends the walk there (its own reader names it). Rebinds with reset(): a YAML::Node's
/// operator= would assign into the node it refers to.
YAML::Node section_node(YAML::Node& root, std::string_view path, bool create) {
  YAML::Node node;
  node.reset(root);
  while (!path.empty() && node.IsMap()) {
    const std::size_t dot = path.find('.');
    const std::string part(path.substr(0, dot));
    path = dot == std::string_view::npos ? std::string_view{} : path.substr(dot + 1);
    if (create && (!node[part] || node[part].IsNull())) node[part] = YAML::Node(YAML::NodeType::Map);
    if (!node[part]) return YAML::Node(YAML::NodeType::Undefined);
    node.reset(node[part]);
  }
  return path.empty() ? node : YAML::Node(YAML::NodeType::Undefined);
}

}  // namespace

void apply_rig_constants(YAML::Node& root, const std::string& origin) {
  const ConfigSection rig(root, "rig", origin);
  for (const RigConstant& c : kRigConstants) {
    std::string where_list;
    for (const std::string_view section : c.sections)
      where_list += fmt::format("{}{}", where_list.empty() ? "" : ", ", section);
    // A section that declares the constant itself: refused, whether or not rig: sets it.
    for (const std::string_view section : c.sections) {
      const YAML::Node node = section_node(root, section, false);
      if (node.IsMap() && node[std::string(c.key)])
        throw std::invalid_argument(fmt::format(
            "{}: {}.{}: a rig constant, declared once as rig.{} (it applies to {}); remove it here", origin, section,
            c.key, c.key, where_list));
    }
    const bool given = rig.has(c.key);
    const double value = rig.number(c.key, 0.0, c.min, c.max);   // also marks the key known for finish()
    if (!given) continue;
    for (const std::string_view section : c.sections) {
      YAML::Node node = section_node(root, section, true);
      if (node.IsMap()) node[std::string(c.key)] = value;
    }
  }
  rig.finish();
}

ConfigSection::ConfigSection(const YAML::Node& root, std::string name, std::string origin)
    : name_(std::move(name)), origin_(std::move(origin)) {
  if (root && root.IsMap() && root[name_]) section_ = root[name_];
  if (section_ && !section_.IsNull() && !section_.IsMap())
    throw std::invalid_argument(fmt::format("{}: section '{}' must be a map", origin_, name_));
}

ConfigSection ConfigSection::of(const YAML::Node& section, std::string name, std::string origin) {
  ConfigSection s;
  s.name_ = std::move(name);
  s.origin_ = std::move(origin);
  if (section && !section.IsNull()) {
    if (!section.IsMap())
      throw std::invalid_argument(fmt::format("{}{} must be a map of parameters",
                                              s.origin_.empty() ? "" : s.origin_ + ": ", s.name_));
    s.section_ = section;
  }
  return s;
}

ConfigSection ConfigSection::parse(std::string_view text, std::string name) {
  YAML::Node node;
  try {
    node = YAML::Load(std::string(text));
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument(fmt::format("{}: cannot parse: {}", name, e.what()));
  }
  return of(node, std::move(name));
}

std::string ConfigSection::where(std::string_view key) const {
  if (origin_.empty()) return fmt::format("{}.{}", name_, key);
  return fmt::format("{}: {}.{}", origin_, name_, key);
}

void ConfigSection::mark(std::string_view key) const {
  for (const std::string& k : known_)
    if (k == key) return;
  known_.emplace_back(key);
}

void ConfigSection::finish() const {
  if (!section_ || !section_.IsMap()) return;
  for (const auto& entry : section_) {
    const std::string key = entry.first.as<std::string>();
    bool known = false;
    for (const std::string& k : known_) known = known || key == k;
    if (!known) {
      std::string list;
      for (const std::string& k : known_) list += fmt::format("{}{}", list.empty() ? "" : ", ", k);
      throw std::invalid_argument(fmt::format("{}: unknown key (known: {})", where(key), list));
    }
  }
}

void ConfigSection::read_numbers(std::string_view key, std::vector<double>& field) const {
  mark(key);
  if (!has(key)) return;
  const YAML::Node list = section_[std::string(key)];
  if (!list.IsSequence()) throw std::invalid_argument(fmt::format("{} must be a list of numbers", where(key)));
  std::vector<double> values(list.size());
  read_list(key, values.data(), values.size(), "a list of numbers");
  field = std::move(values);
}

void ConfigSection::read_strings(std::string_view key, std::vector<std::string>& field) const {
  mark(key);
  if (!has(key)) return;
  const YAML::Node list = section_[std::string(key)];
  // `key:` is no value, as for every parameter; no names is `key: []`.
  if (!list.IsSequence()) throw std::invalid_argument(fmt::format("{} must be a list of names ([] for none)", where(key)));
  std::vector<std::string> values;
  for (std::size_t i = 0; i < list.size(); ++i) {
    if (!list[i].IsScalar())
      throw std::invalid_argument(fmt::format("{}[{}] = '{}' is not a name", where(key), i, YAML::Dump(list[i])));
    values.push_back(list[i].as<std::string>());
  }
  field = std::move(values);
}

ConfigSection ConfigSection::section(std::string_view key) const {
  mark(key);
  return of(has(key) ? section_[std::string(key)] : YAML::Node(), fmt::format("{}.{}", name_, key), origin_);
}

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
  mark(key);
  if (!has(key)) return YAML::Node();
  return section_[std::string(key)];
}

double ConfigSection::number(std::string_view key, double fallback, double min, double max) const {
  mark(key);
  if (!has(key)) return fallback;
  double value = 0;
  try {
    value = section_[std::string(key)].as<double>();
  } catch (const YAML::Exception&) {
    throw std::invalid_argument(fmt::format("{} = '{}' is not a number", where(key),
                                            YAML::Dump(section_[std::string(key)])));
  }
  if (!std::isfinite(value)) throw std::invalid_argument(fmt::format("{} = {} is not a finite number", where(key), value));
  if (value < min || value > max)
    throw std::invalid_argument(fmt::format("{} = {} is outside [{}, {}]", where(key), value, min, max));
  return value;
}

long long ConfigSection::integer(std::string_view key, long long fallback, long long min, long long max) const {
  mark(key);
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
  mark(key);
  if (!has(key)) return fallback;
  try {
    return section_[std::string(key)].as<bool>();
  } catch (const YAML::Exception&) {
    throw std::invalid_argument(fmt::format("{} = '{}' is not true or false", where(key),
                                            YAML::Dump(section_[std::string(key)])));
  }
}

std::string ConfigSection::text(std::string_view key, const std::string& fallback) const {
  mark(key);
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

}  // namespace cdcr::config
