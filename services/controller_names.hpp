#pragma once
/// @file
/// Controller names for log lines, learnt from samples that carry them (ActiveController's names).
/// A controller's wire id is controller_id_of(name), so a name can be checked against its id: one
/// that is not its id's name, or has characters outside letters, digits and "_-.:", is not taken, so
/// a forged sample cannot inject text, and cannot name a controller by another's name short of
/// searching a 31-bit FNV-1a collision (seconds of brute force): names are labels, not authentication.

#include <array>
#include <cstdint>
#include <string>
#include <string_view>

#include <fmt/format.h>

#include "idl/cdcr_msgs.h"
#include "services/node.hpp"
#include "services/topics.hpp"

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
    return id != 0 && is_valid_name(name) && controller_id_of(name) == id;
  }
  /// Non-empty, at most 32 characters of letters, digits and "_-.:".
  static bool is_valid_name(std::string_view name) noexcept {
    if (name.empty() || name.size() > 32) return false;
    for (const char c : name) {
      const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
                      c == '-' || c == '.' || c == ':';
      if (!ok) return false;
    }
    return true;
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

/// The DDS partition controller `name` writes its cdcr/cable_cmd in: "controller-<name>". Under the
/// secure profile the permissions of identity "controller-<name>" grant it this partition alone
/// (deploy/security/make_pki.sh). Not real-time safe (allocates).
inline std::string controller_partition(std::string_view name) {
  return std::string(topics::kControllerPartitionPrefix) + std::string(name);
}

/// controller_id_of(name) of a partition "controller-<name>" with a valid name, else 0.
inline std::uint32_t controller_id_of_partition(std::string_view partition) noexcept {
  const std::string_view prefix = topics::kControllerPartitionPrefix;
  if (partition.substr(0, prefix.size()) != prefix) return 0;
  const std::string_view name = partition.substr(prefix.size());
  return ControllerNames::is_valid_name(name) ? controller_id_of(name) : 0;
}

/// The DDS partition service `service_id` (a SERVICE_ID_*) writes its cdcr/record_batch in: the name
/// of its identity under the secure profile ("plant", "motor_bridge", "imu_estimator", "supervisor");
/// empty for any other id (a controller's is controller_partition of its name).
inline std::string_view service_partition(std::uint32_t service_id) noexcept {
  switch (service_id) {
    case msg::SERVICE_ID_PLANT: return "plant";
    case msg::SERVICE_ID_MOTOR_BRIDGE: return "motor_bridge";
    case msg::SERVICE_ID_IMU_ESTIMATOR: return "imu_estimator";
    case msg::SERVICE_ID_SUPERVISOR: return "supervisor";
    default: return {};
  }
}

/// The source id a partition names: a controller's id for "controller-<name>" (controller_id_of_partition),
/// a SERVICE_ID_* for a service's partition (service_partition); 0 for any other.
inline std::uint32_t source_id_of_partition(std::string_view partition) noexcept {
  if (const std::uint32_t id = controller_id_of_partition(partition); id != 0) return id;
  for (const std::uint32_t id : {msg::SERVICE_ID_PLANT, msg::SERVICE_ID_MOTOR_BRIDGE, msg::SERVICE_ID_IMU_ESTIMATOR,
                                 msg::SERVICE_ID_SUPERVISOR})
    if (partition == service_partition(id)) return id;
  return 0;
}

/// Whom a writer of a topic written in partitions of their own (cdcr/cable_cmd, cdcr/record_batch)
/// speaks for: the source its partition names (source_id_of_partition), so a sample is taken only
/// under its writer's own id. With DDS Security that binds the id to the identity (each identity
/// may write only in its own partition); without, it only keeps a writer to one id.
/// Real-time safe: the first sample of a writer looks its partition up in the participant's
/// discovery table (a mutex, no allocation), later ones find it in a fixed cache.
class WriterIds {
 public:
  static constexpr std::size_t kCapacity = 32;
  /// `participant` (the commands' reader's) must outlive this.
  explicit WriterIds(const Participant& participant) noexcept : participant_(&participant) {}

  /// The id `writer` speaks for: source_id_of_partition of its partition; 0 for a writer in another
  /// partition, in several, or not discovered yet (looked up again next time).
  std::uint32_t id_of(const EndpointGuid& writer) noexcept {
    for (const Entry& e : entries_)
      if (e.used && e.writer == writer) return e.id;
    std::array<char, 64> partition{};
    const std::size_t n = participant_->writer_partition(writer, partition);
    if (n == 0) return 0;
    Entry& e = entries_[next_];
    next_ = (next_ + 1) % kCapacity;
    e = Entry{true, writer, source_id_of_partition({partition.data(), n})};
    return e.id;
  }

 private:
  struct Entry {
    bool used = false;
    EndpointGuid writer{};
    std::uint32_t id = 0;
  };
  const Participant* participant_;
  std::array<Entry, kCapacity> entries_{};
  std::size_t next_ = 0;
};

}  // namespace cdcr::dds
