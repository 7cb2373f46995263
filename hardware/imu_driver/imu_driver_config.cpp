#include "hardware/imu_driver/imu_driver_config.hpp"

#include <array>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <string_view>
#include <utility>

#include <fmt/format.h>

#include "config/archive.hpp"
#include "hardware/xbus/serial_port.hpp"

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

/// Calls `f(key, q)` for each quaternion of a Mounting, through Mounting::serialize (which names them).
template <class F>
struct EachQuaternion {
  F f;
  void visit(std::string_view key, std::array<double, 4>& q, std::string_view /*doc*/ = {}) { f(key, q); }
};
template <class F>
void each_quaternion(Mounting& m, F f) {
  EachQuaternion<F> visitor{std::move(f)};
  m.serialize(visitor);
}

double norm(const std::array<double, 4>& q) { return std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]); }

}  // namespace

void ImuDriverConfig::validate() const {
  if (device.empty()) throw std::invalid_argument("imu_driver.device is empty");
  if (!xbus::is_supported_baud_rate(baud_rate))
    throw std::invalid_argument(fmt::format("imu_driver.baud_rate = {} is not a termios rate (e.g. 115200, 230400, "
                                            "460800, 921600, 2000000)", baud_rate));
  // Hand-typed values: a unit norm within 1e-3 (from_config normalises them).
  Mounting m = mounting;
  each_quaternion(m, [](std::string_view key, const std::array<double, 4>& q) {
    if (!std::isfinite(norm(q)) || std::abs(norm(q) - 1.0) > 1e-3)
      throw std::invalid_argument(fmt::format("imu_driver.mounting.{} = [{}, {}, {}, {}] has norm {}, not 1 (within "
                                              "1e-3)", key, q[0], q[1], q[2], q[3], norm(q)));
  });
  const double needed_baud = 1.1 * 10.0 * static_cast<double>(frame_bytes()) * output_rate_hz;
  if (baud_rate < needed_baud)
    throw std::invalid_argument(fmt::format("imu_driver.baud_rate = {} cannot carry output_rate_hz = {} ({} bytes per "
                                            "sample need at least {:.0f} baud)",
                                            baud_rate, output_rate_hz, frame_bytes(), needed_baud));
  if (read_timeout_s * output_rate_hz < 2.0)
    throw std::invalid_argument(fmt::format("imu_driver.read_timeout_s = {} s is shorter than two sample periods at "
                                            "{} Hz", read_timeout_s, output_rate_hz));
}

ImuDriverConfig ImuDriverConfig::from_config(const config::ConfigFile& file) {
  const config::ConfigSection s = file.section("imu_driver");
  // The quaternions' shape in the words of the file's comments (ReadArchive says "a list of 4 numbers").
  const config::ConfigSection m = s.section("mounting");
  Mounting shape;
  each_quaternion(shape, [&](std::string_view key, std::array<double, 4>& q) {
    q = m.list<double, 4>(key, q, "four numbers [w, x, y, z]");
  });
  ImuDriverConfig c = config::read_params<ImuDriverConfig>(s);
  // Normalised once: a unit quaternion (a printed one) is kept as it is, so that a print reads back
  // to itself (dividing by a norm of 1 +- 1 ulp moves the last digit).
  each_quaternion(c.mounting, [](std::string_view, std::array<double, 4>& q) {
    const double n = norm(q);
    if (std::abs(n - 1.0) > 1e-12)
      for (double& v : q) v /= n;
  });
  return c;
}

std::string ImuDriverConfig::print() const {
  return config::print_params("imu_driver", *this, "cdcr-imu-driver (hardware/imu_driver/, docs/hardware_imu.md)");
}

}  // namespace cdcr::imu_driver
