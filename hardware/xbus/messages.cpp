#include "hardware/xbus/messages.hpp"

#include <cstdio>
#include <stdexcept>
#include <string>

#include "hardware/xbus/mtdata2.hpp"

namespace cdcr::xbus {

std::vector<std::uint8_t> go_to_config() { return encode_frame(mid::kGoToConfig); }
std::vector<std::uint8_t> go_to_measurement() { return encode_frame(mid::kGoToMeasurement); }
std::vector<std::uint8_t> req_device_id() { return encode_frame(mid::kReqDid); }
std::vector<std::uint8_t> wake_up_ack() { return encode_frame(mid::kWakeUpAck); }

std::vector<std::uint8_t> set_output_configuration(std::span<const OutputSetting> outputs) {
  if (outputs.size() > kMaxStandardPayload / 4)
    throw std::invalid_argument("SetOutputConfiguration: " + std::to_string(outputs.size()) +
                                " outputs, the limit is " + std::to_string(kMaxStandardPayload / 4));
  std::vector<std::uint8_t> payload;
  for (const OutputSetting& o : outputs) {
    append_u16(payload, o.data_id);
    append_u16(payload, o.rate_hz);
  }
  return encode_frame(mid::kSetOutputConfiguration, payload);
}

std::optional<std::vector<OutputSetting>> parse_output_configuration(std::span<const std::uint8_t> payload) {
  if (payload.size() % 4 != 0) return std::nullopt;
  std::vector<OutputSetting> out;
  for (std::size_t i = 0; i < payload.size(); i += 4)
    out.push_back({read_u16(payload.data() + i), read_u16(payload.data() + i + 2)});
  return out;
}

std::optional<std::uint32_t> parse_device_id(std::span<const std::uint8_t> payload) noexcept {
  if (payload.size() != 4) return std::nullopt;
  return read_u32(payload.data());
}

ErrorMessage parse_error(std::span<const std::uint8_t> payload) noexcept {
  return ErrorMessage{payload.empty() ? std::uint8_t{0} : payload[0]};
}

std::string describe(const ErrorMessage& error) {
  char code[8];
  std::snprintf(code, sizeof code, "0x%02X", error.code);
  return std::string("error ") + code + " (" + std::string(error.text()) + ")";
}

}  // namespace cdcr::xbus
