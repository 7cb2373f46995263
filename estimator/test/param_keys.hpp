#pragma once
// The keys a parameter struct's serialize() declares (config/archive.hpp), for the preset tests:
// with read_params refusing unknown keys, "the preset has every key" is "it has each of these".
#include <initializer_list>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace cdcr::test {

/// An archive that only records the keys it is shown, in order.
struct KeyList {
  std::vector<std::string> keys;
  template <class T>
  void visit(std::string_view key, T& /*field*/, std::string_view /*doc*/ = {}) {
    keys.emplace_back(key);
  }
  template <class E>
  void choice(std::string_view key, E& /*field*/, std::initializer_list<std::pair<std::string_view, E>> /*choices*/,
              std::string_view /*doc*/ = {}) {
    keys.emplace_back(key);
  }
  template <class S>
  void section(std::string_view key, S& /*sub*/, std::string_view /*doc*/ = {}) {
    keys.emplace_back(key);
  }
};

/// P's top-level keys, in serialize()'s order.
template <class P>
std::vector<std::string> param_keys() {
  P p;
  KeyList list;
  p.serialize(list);
  return list.keys;
}

}  // namespace cdcr::test
