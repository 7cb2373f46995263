#pragma once
/// @file
/// Builders and decoders of the Xbus configuration messages (hardware.md): GoToConfig,
/// GoToMeasurement, SetOutputConfiguration, ReqDID / DeviceID, WakeUp ack, Error.

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "hardware/xbus/xbus.hpp"

namespace cdcr::xbus {

/// One entry of SetOutputConfiguration: a data id (with its precision/frame nibble) and its rate.
struct OutputSetting {
  std::uint16_t data_id = 0;
  std::uint16_t rate_hz = 0;   ///< kEveryPacket: in every packet
  friend bool operator==(const OutputSetting&, const OutputSetting&) = default;
};
inline constexpr std::uint16_t kEveryPacket = 0xFFFF;

std::vector<std::uint8_t> go_to_config();        ///< FA FF 30 00 D1
std::vector<std::uint8_t> go_to_measurement();   ///< FA FF 10 00 F1
std::vector<std::uint8_t> req_device_id();       ///< FA FF 00 00 01
std::vector<std::uint8_t> wake_up_ack();         ///< FA FF 3F 00 C2
/// SetOutputConfiguration: N x (data id u16 BE, rate u16 BE). Throws std::invalid_argument for
/// more than 63 entries (the payload would need the extended length; no MTi takes that many).
std::vector<std::uint8_t> set_output_configuration(std::span<const OutputSetting> outputs);

/// The settings of a SetOutputConfiguration (or its ack) payload; nullopt if the size is not a
/// multiple of 4.
std::optional<std::vector<OutputSetting>> parse_output_configuration(std::span<const std::uint8_t> payload);
/// DeviceID payload (u32 BE); nullopt for another size.
std::optional<std::uint32_t> parse_device_id(std::span<const std::uint8_t> payload) noexcept;

/// An Error message: its code (first payload byte; 0 for an empty payload) and text.
struct ErrorMessage {
  std::uint8_t code = 0;
  std::string_view text() const noexcept { return error_text(code); }
};
ErrorMessage parse_error(std::span<const std::uint8_t> payload) noexcept;
/// "error 0x21 (parameter out of range)".
std::string describe(const ErrorMessage& error);

}  // namespace cdcr::xbus
