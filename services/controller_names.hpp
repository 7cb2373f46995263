#pragma once
/// @file
/// Controller names for log lines, learnt from samples that carry them (ActiveController's names).
/// A controller's wire id is controller_id_of(name), so a name can be checked against its id: one
/// that is not its id's name, or has characters outside letters, digits and "_-.:", is not taken, so
/// a forged sample cannot inject text, and cannot name a controller by another's name short of
/// searching a 31-bit FNV-1a collision (seconds of brute force): names are labels, not authentication.

#include <array>
#include <cstdint>
#include <string_view>

#include <fmt/format.h>

#include "idl/cdcr_msgs.h"
#include "services/node.hpp"

namespace cdcr::dds {

/// A name or "0x%08x" of the id, by value (no allocation): valid for the whole log call.
struct ControllerLabel {
  std::array<char, 33> text{};
  std::uint8_t size = 0;
  std::string_view view() const noexcept { return {text.data(), size}; }
};

/// Real-time safe: fixed capacity, no allocation.
class ControllerNames {
 public:
  static constexpr std::size_t kCapacity = 16;

  /// Whether `name` is the name of `id`: non-empty, at most 32 characters of letters, digits and
  /// "_-.:", and controller_id_of(name) == id.
  static bool is_name_of(std::uint32_t id, std::string_view name) noexcept {
    if (id == 0 || name.empty() || name.size() > 32) return false;
    for (const char c : name) {
      const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
                      c == '-' || c == '.' || c == ':';
      if (!ok) return false;
    }
    return controller_id_of(name) == id;
  }

  /// Takes `name` for `id` if it is its name (is_name_of); the oldest entry makes room when full.
  bool learn(std::uint32_t id, std::string_view name) noexcept {
    if (!is_name_of(id, name)) return false;
    for (const Entry& e : entries_)
      if (e.id == id) return true;
    Entry& e = entries_[next_];
    next_ = (next_ + 1) % kCapacity;
    e.id = id;
    e.label.size = static_cast<std::uint8_t>(name.size());
    for (std::size_t i = 0; i < name.size(); ++i) e.label.text[i] = name[i];
    return true;
  }
  template <std::size_t N>
  bool learn(std::uint32_t id, const std::array<char, N>& field) noexcept {
    return learn(id, field_view(field));
  }

  /// The name learnt for `id`; a SERVICE_ID_*'s name (plant, motor_bridge, ...); "none" for 0; else
  /// the id as 0x%08x.
  ControllerLabel label(std::uint32_t id) const noexcept {
    for (const Entry& e : entries_)
      if (id != 0 && e.id == id) return e.label;
    const char* service = id == msg::SERVICE_ID_NONE            ? "none"
                          : id == msg::SERVICE_ID_PLANT         ? "plant"
                          : id == msg::SERVICE_ID_MOTOR_BRIDGE  ? "motor_bridge"
                          : id == msg::SERVICE_ID_IMU_ESTIMATOR ? "imu_estimator"
                          : id == msg::SERVICE_ID_SUPERVISOR    ? "supervisor"
                          : id == msg::SERVICE_ID_RECORDER      ? "recorder"
                                                                : nullptr;
    ControllerLabel l;
    const auto r = service != nullptr ? fmt::format_to_n(l.text.data(), l.text.size() - 1, "{}", service)
                                      : fmt::format_to_n(l.text.data(), l.text.size() - 1, "0x{:08x}", id);
    l.size = static_cast<std::uint8_t>(r.size);
    return l;
  }

 private:
  struct Entry {
    std::uint32_t id = 0;
    ControllerLabel label;
  };
  std::array<Entry, kCapacity> entries_{};
  std::size_t next_ = 0;
};

}  // namespace cdcr::dds
