#include "config/archive.hpp"

#include <charconv>
#include <cmath>

#include <yaml-cpp/yaml.h>

namespace cdcr::config {

std::string format_number(double value) {
  if (std::isnan(value)) return ".nan";
  if (std::isinf(value)) return value > 0 ? ".inf" : "-.inf";
  // Scientific for the very large and the very small (3.0e+6, 6.0e-4), fixed otherwise (0.005); both
  // the shortest form that reads back to the same double.
  const double magnitude = std::abs(value);
  const bool scientific = magnitude >= 1e6 || (magnitude > 0.0 && magnitude < 1e-3);
  std::array<char, 48> buffer{};
  const auto [end, ec] = std::to_chars(buffer.data(), buffer.data() + buffer.size(), value,
                                       scientific ? std::chars_format::scientific : std::chars_format::fixed);
  std::string text(buffer.data(), ec == std::errc() ? end : buffer.data());
  // The forms YAML 1.1 readers (PyYAML) take as numbers too: a '.' in the mantissa, a signed exponent
  // without leading zeros ("1e-04" would be a string there).
  const std::size_t e = text.find('e');
  std::string mantissa = text.substr(0, e);
  if (mantissa.find('.') == std::string::npos) mantissa += ".0";
  if (e == std::string::npos) return mantissa;
  const char sign = text[e + 1];
  std::string digits = text.substr(e + 2);
  digits.erase(0, std::min(digits.find_first_not_of('0'), digits.size() - 1));
  return mantissa + "e" + sign + digits;
}

std::string PrintArchive::quoted(const std::string& text) {
  YAML::Emitter emitter;
  emitter << text;
  return emitter.c_str();
}

std::string PrintArchive::flow_list(const std::vector<std::string>& names) {
  YAML::Emitter emitter;
  emitter << YAML::Flow << YAML::BeginSeq;
  for (const std::string& name : names) emitter << name;
  emitter << YAML::EndSeq;
  return emitter.c_str();
}

namespace {
/// `doc` as comment lines of at most kLineWidth characters at `indent`, words kept whole.
void append_comment_block(std::string& out, int indent, std::string_view doc) {
  const std::string lead = std::string(static_cast<std::size_t>(indent), ' ') + "#";
  std::string line = lead;
  while (!doc.empty()) {
    const std::size_t space = doc.find(' ');
    const std::string_view word = doc.substr(0, space);
    doc = space == std::string_view::npos ? std::string_view{} : doc.substr(space + 1);
    if (line.size() > lead.size() && line.size() + 1 + word.size() > PrintArchive::kLineWidth) {
      out += line + '\n';
      line = lead;
    }
    line += ' ';
    line += word;
  }
  out += line + '\n';
}

void append_line(std::string& out, int indent, std::string_view key, const std::string& value, std::string_view doc) {
  std::string text(static_cast<std::size_t>(indent), ' ');
  text += key;
  text += ':';
  if (!value.empty()) text += ' ' + value;
  if (!doc.empty()) {
    const std::size_t column = std::max(text.size() + 2, PrintArchive::kCommentColumn);
    // A top-level section keeps its comment on its line: a comment block at column 0 would read as
    // the end of the section before it (cdcr-presets splits a print at its top-level lines).
    if (column + 2 + doc.size() <= PrintArchive::kLineWidth || indent == 0) {
      text.resize(column, ' ');
      text += "# ";
      text += doc;
    } else {
      append_comment_block(out, indent, doc);   // a long one above its key, as a paragraph
    }
  }
  out += text;
  out += '\n';
}
}  // namespace

void PrintArchive::line(std::string_view key, const std::string& value, std::string_view doc) {
  append_line(out_, indent_, key, value, doc);
}

namespace {
const RigConstant* rig_constant_of(std::string_view path, std::string_view key) {
  for (const RigConstant& c : kRigConstants)
    if (c.key == key)
      for (const std::string_view section : c.sections)
        if (section == path) return &c;
  return nullptr;
}
}  // namespace

bool PrintArchive::is_rig_constant(std::string_view key) const { return rig_constant_of(path_, key) != nullptr; }

void PrintArchive::rig_constant(std::string_view key, const std::string& value) {
  for (const PrintedRigConstant& c : rig_) {
    if (c.key != key) continue;
    // Every section read from one file holds the one value of rig:; two values cannot be one file.
    if (c.value != value)
      throw std::invalid_argument("rig." + std::string(key) + " is " + c.value + " in one section and " + value +
                                  " in " + path_ + ": a file declares it once");
    return;
  }
  rig_.push_back({std::string(key), value, std::string(rig_constant_of(path_, key)->doc)});
}

std::string ConfigPrinter::text() const {
  if (rig_.empty()) return body_;
  std::string rig;
  append_line(rig, 0, "rig", {}, "physical constants, declared once: each reaches every section that uses it");
  for (const PrintedRigConstant& c : rig_) append_line(rig, 2, c.key, c.value, c.doc);
  return rig + body_;
}

}  // namespace cdcr::config
