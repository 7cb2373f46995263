#include "hardware/imu_driver/imu_driver_config.hpp"

#include <chrono>
#include <cmath>
#include <string_view>
#include <stdexcept>

#include <fmt/format.h>

#include "hardware/xbus/serial_port.hpp"
#include "config/config.hpp"

namespace cdcr::imu_driver {

xbus::MtiDeviceConfig ImuDriverConfig::device_config() const {
  xbus::MtiDeviceConfig c;
  c.device_path = device;
  c.baud_rate = baud_rate;
  c.output_rate_hz = output_rate_hz;
  c.ack_timeout = std::chrono::nanoseconds(static_cast<std::int64_t>(std::llround(ack_timeout_s * 1e9)));
  c.configure_retries = configure_retries;
  c.max_payload = max_payload_bytes;
  return c;
}

std::size_t ImuDriverConfig::frame_bytes() {
  // Each MTData2 item: id (2) + size (1) + data; frame: 4 header bytes + payload + checksum.
  std::size_t payload = 0;
  for (const xbus::OutputSetting& o : xbus::default_outputs(100)) {
    switch (o.data_id & xbus::xdi::kTypeMask) {
      case xbus::xdi::kPacketCounter: payload += 3 + 2; break;
      case xbus::xdi::kQuaternion: payload += 3 + 16; break;
      case xbus::xdi::kAcceleration:
      case xbus::xdi::kRateOfTurn: payload += 3 + 12; break;
      default: payload += 3 + 4; break;   // SampleTimeFine, StatusWord
    }
  }
  return xbus::frame_size(payload);
}

namespace {
/// Four numbers w, x, y, z of norm 1 (within 1e-3, then normalised: hand-typed values).
std::array<double, 4> unit_quaternion(const config::ConfigSection& s, std::string_view key,
                                      const std::array<double, 4>& fallback) {
  if (!s.has(key)) return fallback;
  std::array<double, 4> q = s.list<double, 4>(key, fallback, "four numbers [w, x, y, z]");
  const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (!std::isfinite(norm) || std::abs(norm - 1.0) > 1e-3)
    throw std::invalid_argument(fmt::format("{} = [{}, {}, {}, {}] has norm {}, not 1 (within 1e-3)", s.where(key), q[0],
                                            q[1], q[2], q[3], norm));
  for (double& v : q) v /= norm;
  return q;
}
}  // namespace

ImuDriverConfig ImuDriverConfig::from_yaml(const YAML::Node& root, const std::string& origin) {
  const config::ConfigSection s(root, "imu_driver", origin);
  s.allow_only({"device", "baud_rate", "output_rate_hz", "reconnect_period_s", "read_timeout_s", "ack_timeout_s",
                "configure_retries", "max_payload_bytes", "stats_period_s", "mounting"});
  ImuDriverConfig c;
  c.device = s.text("device", c.device);
  if (c.device.empty()) throw std::invalid_argument(s.where("device") + " is empty");
  c.baud_rate = static_cast<std::uint32_t>(s.integer("baud_rate", c.baud_rate, 50, 4000000));
  if (!xbus::is_supported_baud_rate(c.baud_rate))
    throw std::invalid_argument(fmt::format("{} = {} is not a termios rate (e.g. 115200, 230400, 460800, 921600, "
                                            "2000000)", s.where("baud_rate"), c.baud_rate));
  c.output_rate_hz = static_cast<std::uint16_t>(s.integer("output_rate_hz", c.output_rate_hz, 1, 2000));
  c.reconnect_period_s = s.number("reconnect_period_s", c.reconnect_period_s, 0.01, 600.0);
  c.read_timeout_s = s.number("read_timeout_s", c.read_timeout_s, 0.01, 60.0);
  c.ack_timeout_s = s.number("ack_timeout_s", c.ack_timeout_s, 0.01, 10.0);
  c.configure_retries = static_cast<int>(s.integer("configure_retries", c.configure_retries, 1, 100));
  c.max_payload_bytes = static_cast<std::uint32_t>(s.integer("max_payload_bytes", c.max_payload_bytes, 64, 65535));
  c.stats_period_s = s.number("stats_period_s", c.stats_period_s, 0.1, 3600.0);
  // mounting: {q_WE, q_BS} as a section of its own, so messages read "imu_driver.mounting.q_BS".
  YAML::Node wrapper(YAML::NodeType::Map);
  if (s.has("mounting")) wrapper["imu_driver.mounting"] = s.node("mounting");
  const config::ConfigSection m(wrapper, "imu_driver.mounting", origin);
  m.allow_only({"q_WE", "q_BS"});
  c.mounting.q_WE = unit_quaternion(m, "q_WE", c.mounting.q_WE);
  c.mounting.q_BS = unit_quaternion(m, "q_BS", c.mounting.q_BS);
  const double needed_baud = 1.1 * 10.0 * static_cast<double>(frame_bytes()) * c.output_rate_hz;
  if (c.baud_rate < needed_baud)
    throw std::invalid_argument(fmt::format("{} = {} cannot carry output_rate_hz = {} ({} bytes per "
                                            "sample need at least {:.0f} baud)",
                                            s.where("baud_rate"), c.baud_rate, c.output_rate_hz, frame_bytes(),
                                            needed_baud));
  if (c.read_timeout_s * c.output_rate_hz < 2.0)
    throw std::invalid_argument(fmt::format("{} = {} s is shorter than two sample periods at {} Hz",
                                            s.where("read_timeout_s"), c.read_timeout_s, c.output_rate_hz));
  return c;
}

}  // namespace cdcr::imu_driver
