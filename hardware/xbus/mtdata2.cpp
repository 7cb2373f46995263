#include "hardware/xbus/mtdata2.hpp"

#include <bit>
#include <cmath>
#include <stdexcept>
#include <string>

namespace cdcr::xbus {
namespace {

using Quat = std::array<double, 4>;
using Vec3 = std::array<double, 3>;

Quat multiply(const Quat& a, const Quat& b) noexcept {
  return {a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
          a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
          a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
          a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]};
}

// v_Enu from v_frame: the fixed axis permutations of NED and NWU.
Vec3 to_enu(const Vec3& v, LocalFrame frame) noexcept {
  switch (frame) {
    case LocalFrame::kEnu: return v;
    case LocalFrame::kNed: return {v[1], v[0], -v[2]};
    case LocalFrame::kNwu: return {-v[1], v[0], v[2]};
  }
  return v;
}

// ZYX (yaw about z, then pitch about y, then roll about x) Euler angles <-> quaternion.
Quat quat_from_rpy_deg(const Vec3& rpy_deg) noexcept {
  constexpr double kDeg = M_PI / 180.0;
  const double cr = std::cos(0.5 * rpy_deg[0] * kDeg), sr = std::sin(0.5 * rpy_deg[0] * kDeg);
  const double cp = std::cos(0.5 * rpy_deg[1] * kDeg), sp = std::sin(0.5 * rpy_deg[1] * kDeg);
  const double cy = std::cos(0.5 * rpy_deg[2] * kDeg), sy = std::sin(0.5 * rpy_deg[2] * kDeg);
  return {cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
          cr * cp * sy - sr * sp * cy};
}

Vec3 rpy_deg_from_quat(const Quat& q) noexcept {
  constexpr double kRad = 180.0 / M_PI;
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  const double roll = std::atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y));
  const double s = std::fmax(-1.0, std::fmin(1.0, 2 * (w * y - z * x)));
  const double pitch = std::asin(s);
  const double yaw = std::atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z));
  return {roll * kRad, pitch * kRad, yaw * kRad};
}

template <std::size_t N>
void read_reals(const std::uint8_t* p, Precision precision, std::array<double, N>& out) noexcept {
  const std::size_t step = value_size(precision);
  for (std::size_t i = 0; i < N; ++i) out[i] = read_real(p + i * step, precision);
}

}  // namespace

std::array<double, 4> q_enu_from(LocalFrame frame) noexcept {
  const double h = std::sqrt(0.5);
  switch (frame) {
    case LocalFrame::kEnu: return {1, 0, 0, 0};
    case LocalFrame::kNed: return {0, h, h, 0};   // 180 deg about (x + y) / sqrt(2)
    case LocalFrame::kNwu: return {h, 0, 0, h};   // +90 deg about z
  }
  return {1, 0, 0, 0};
}

double read_real(const std::uint8_t* p, Precision precision) noexcept {
  switch (precision) {
    case Precision::kFloat32: return static_cast<double>(std::bit_cast<float>(read_u32(p)));
    case Precision::kFixed1220:
      return static_cast<double>(static_cast<std::int32_t>(read_u32(p))) / 1048576.0;
    case Precision::kFixed1632: {
      const std::uint32_t fraction = read_u32(p);
      const auto integer = static_cast<std::int16_t>(read_u16(p + 4));
      const std::int64_t fixed = static_cast<std::int64_t>(integer) * 4294967296LL + fraction;
      return static_cast<double>(fixed) / 4294967296.0;
    }
    case Precision::kFloat64: {
      const std::uint64_t bits = (static_cast<std::uint64_t>(read_u32(p)) << 32) | read_u32(p + 4);
      return std::bit_cast<double>(bits);
    }
  }
  return 0.0;
}

DecodeResult decode_mtdata2(std::span<const std::uint8_t> payload, MtData2Sample& out) noexcept {
  out = MtData2Sample{};
  DecodeResult result;
  std::size_t at = 0;
  while (at < payload.size()) {
    if (payload.size() - at < 3) {
      result.status = DecodeStatus::kCorrupt;
      return result;
    }
    const std::uint16_t id = read_u16(payload.data() + at);
    const std::size_t size = payload[at + 2];
    at += 3;
    if (payload.size() - at < size) {
      result.status = DecodeStatus::kCorrupt;
      return result;
    }
    const std::uint8_t* d = payload.data() + at;
    at += size;

    const std::uint16_t type = id & xdi::kTypeMask;
    const auto precision = static_cast<Precision>(id & xdi::kPrecisionMask);
    const unsigned frame_bits = (id & xdi::kFrameMask) >> 2;
    const std::size_t vs = value_size(precision);
    auto sized = [&](std::size_t n) { return size == n * vs; };

    // Integer items: exact ids only.
    if (id == xdi::kPacketCounter || id == xdi::kSampleTimeFine || id == xdi::kStatusWord) {
      const std::size_t expect = id == xdi::kPacketCounter ? 2 : 4;
      if (size != expect) {
        result.status = DecodeStatus::kCorrupt;
        return result;
      }
      if (id == xdi::kPacketCounter) {
        out.packet_counter = read_u16(d);
        out.present |= field::kPacketCounter;
      } else if (id == xdi::kSampleTimeFine) {
        out.sample_time_fine = read_u32(d);
        out.present |= field::kSampleTimeFine;
      } else {
        out.status_word = read_u32(d);
        out.present |= field::kStatusWord;
      }
      continue;
    }
    const bool real_type = type == xdi::kTemperature || type == xdi::kQuaternion || type == xdi::kEulerAngles ||
                           type == xdi::kDeltaV || type == xdi::kAcceleration || type == xdi::kFreeAcceleration ||
                           type == xdi::kRateOfTurn || type == xdi::kDeltaQ || type == xdi::kMagneticField;
    if (!real_type || frame_bits == 3) {
      ++result.unknown_items;
      continue;
    }
    const auto frame = static_cast<LocalFrame>(frame_bits);
    const std::size_t n = type == xdi::kTemperature                                   ? 1
                          : (type == xdi::kQuaternion || type == xdi::kDeltaQ) ? 4
                                                                                : 3;
    if (!sized(n)) {
      result.status = DecodeStatus::kCorrupt;
      return result;
    }
    switch (type) {
      case xdi::kTemperature:
        out.temperature_degC = read_real(d, precision);
        out.present |= field::kTemperature;
        break;
      case xdi::kQuaternion: {
        Quat q;
        read_reals(d, precision, q);
        out.q_EnuS = multiply(q_enu_from(frame), q);
        out.orientation_frame = frame;
        out.present |= field::kQuaternion;
        break;
      }
      case xdi::kEulerAngles: {
        Vec3 rpy;
        read_reals(d, precision, rpy);
        out.euler_rpy_deg = frame == LocalFrame::kEnu ? rpy
                                                      : rpy_deg_from_quat(multiply(q_enu_from(frame), quat_from_rpy_deg(rpy)));
        out.orientation_frame = frame;
        out.present |= field::kEuler;
        break;
      }
      case xdi::kFreeAcceleration: {
        Vec3 v;
        read_reals(d, precision, v);
        out.free_acceleration_Enu_mps2 = to_enu(v, frame);
        out.present |= field::kFreeAcceleration;
        break;
      }
      case xdi::kAcceleration:
        read_reals(d, precision, out.acceleration_S_mps2);
        out.present |= field::kAcceleration;
        break;
      case xdi::kDeltaV:
        read_reals(d, precision, out.delta_v_S_mps);
        out.present |= field::kDeltaV;
        break;
      case xdi::kRateOfTurn:
        read_reals(d, precision, out.rate_of_turn_S_radps);
        out.present |= field::kRateOfTurn;
        break;
      case xdi::kDeltaQ:
        read_reals(d, precision, out.delta_q);
        out.present |= field::kDeltaQ;
        break;
      case xdi::kMagneticField:
        read_reals(d, precision, out.magnetic_field_S_au);
        out.present |= field::kMagneticField;
        break;
      default: break;
    }
  }
  return result;
}

void append_u16(std::vector<std::uint8_t>& out, std::uint16_t value) {
  out.push_back(static_cast<std::uint8_t>(value >> 8));
  out.push_back(static_cast<std::uint8_t>(value & 0xFF));
}

void append_u32(std::vector<std::uint8_t>& out, std::uint32_t value) {
  append_u16(out, static_cast<std::uint16_t>(value >> 16));
  append_u16(out, static_cast<std::uint16_t>(value & 0xFFFF));
}

void append_real(std::vector<std::uint8_t>& out, double value, Precision precision) {
  switch (precision) {
    case Precision::kFloat32: append_u32(out, std::bit_cast<std::uint32_t>(static_cast<float>(value))); break;
    case Precision::kFixed1220:
      append_u32(out, static_cast<std::uint32_t>(static_cast<std::int32_t>(std::llround(value * 1048576.0))));
      break;
    case Precision::kFixed1632: {
      const auto fixed = static_cast<std::int64_t>(std::llround(value * 4294967296.0));
      append_u32(out, static_cast<std::uint32_t>(fixed & 0xFFFFFFFFLL));
      append_u16(out, static_cast<std::uint16_t>(static_cast<std::int16_t>(fixed >> 32)));
      break;
    }
    case Precision::kFloat64: {
      const auto bits = std::bit_cast<std::uint64_t>(value);
      append_u32(out, static_cast<std::uint32_t>(bits >> 32));
      append_u32(out, static_cast<std::uint32_t>(bits & 0xFFFFFFFFu));
      break;
    }
  }
}

void MtData2Writer::u16(std::uint16_t data_id, std::uint16_t value) {
  append_u16(payload_, data_id);
  payload_.push_back(2);
  append_u16(payload_, value);
}

void MtData2Writer::u32(std::uint16_t data_id, std::uint32_t value) {
  append_u16(payload_, data_id);
  payload_.push_back(4);
  append_u32(payload_, value);
}

void MtData2Writer::reals(std::uint16_t data_id, std::span<const double> values) {
  const auto precision = static_cast<Precision>(data_id & xdi::kPrecisionMask);
  const std::size_t size = values.size() * value_size(precision);
  if (size > 255) throw std::invalid_argument("MTData2 item of " + std::to_string(size) + " bytes (limit 255)");
  append_u16(payload_, data_id);
  payload_.push_back(static_cast<std::uint8_t>(size));
  for (double v : values) append_real(payload_, v, precision);
}

void MtData2Writer::raw(std::uint16_t data_id, std::span<const std::uint8_t> bytes) {
  if (bytes.size() > 255) throw std::invalid_argument("MTData2 item of " + std::to_string(bytes.size()) + " bytes");
  append_u16(payload_, data_id);
  payload_.push_back(static_cast<std::uint8_t>(bytes.size()));
  payload_.insert(payload_.end(), bytes.begin(), bytes.end());
}

}  // namespace cdcr::xbus
