#pragma once
/// @file
/// MTData2 (MID 0x36) payloads: a sequence of [data id u16 BE][size u8][data], big-endian.
/// The low nibble of a data id: bits 0-1 precision (float32, fixed 12.20, fixed 16.32, double),
/// bits 2-3 the local frame (ENU, NED, NWU); the type is id & 0xFFF0. Fixed-point layouts as in
/// Xsens' XsMessage code (XsMessage_getDataF1220 / XsMessage_getDataFP1632): 12.20 is an int32
/// divided by 2^20; 16.32 is 6 bytes, a u32 fraction then an int16 integer part, value =
/// ((int16 << 32) | fraction) / 2^32.
/// Everything the decoder returns is in ENU: orientation outputs (quaternion, Euler angles) and
/// free acceleration are expressed in the local frame L the frame bits name and are rotated to ENU;
/// outputs in the sensor frame S (acceleration, rate of turn, delta V, delta q, magnetic field) do
/// not depend on L (MTi manual: calibrated readings are body-fixed) and are passed unchanged.

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace cdcr::xbus {

/// Data ids (type part, low nibble 0) of hardware.md's table.
namespace xdi {
inline constexpr std::uint16_t kTemperature = 0x0810;
inline constexpr std::uint16_t kPacketCounter = 0x1020;
inline constexpr std::uint16_t kSampleTimeFine = 0x1060;
inline constexpr std::uint16_t kQuaternion = 0x2010;
inline constexpr std::uint16_t kEulerAngles = 0x2030;
inline constexpr std::uint16_t kDeltaV = 0x4010;
inline constexpr std::uint16_t kAcceleration = 0x4020;
inline constexpr std::uint16_t kFreeAcceleration = 0x4030;
inline constexpr std::uint16_t kRateOfTurn = 0x8020;
inline constexpr std::uint16_t kDeltaQ = 0x8030;
inline constexpr std::uint16_t kMagneticField = 0xC020;
inline constexpr std::uint16_t kStatusWord = 0xE020;

inline constexpr std::uint16_t kTypeMask = 0xFFF0;
inline constexpr std::uint16_t kPrecisionMask = 0x0003;
inline constexpr std::uint16_t kFrameMask = 0x000C;
}  // namespace xdi

enum class Precision : std::uint8_t { kFloat32 = 0, kFixed1220 = 1, kFixed1632 = 2, kFloat64 = 3 };
enum class LocalFrame : std::uint8_t { kEnu = 0, kNed = 1, kNwu = 2 };

/// Bytes of one value of `precision` (4, 4, 6, 8).
constexpr std::size_t value_size(Precision precision) noexcept {
  switch (precision) {
    case Precision::kFloat32: return 4;
    case Precision::kFixed1220: return 4;
    case Precision::kFixed1632: return 6;
    case Precision::kFloat64: return 8;
  }
  return 0;
}

/// Bits of MtData2Sample::present.
namespace field {
inline constexpr std::uint32_t kPacketCounter = 1u << 0;
inline constexpr std::uint32_t kSampleTimeFine = 1u << 1;
inline constexpr std::uint32_t kQuaternion = 1u << 2;
inline constexpr std::uint32_t kEuler = 1u << 3;
inline constexpr std::uint32_t kAcceleration = 1u << 4;
inline constexpr std::uint32_t kFreeAcceleration = 1u << 5;
inline constexpr std::uint32_t kDeltaV = 1u << 6;
inline constexpr std::uint32_t kRateOfTurn = 1u << 7;
inline constexpr std::uint32_t kDeltaQ = 1u << 8;
inline constexpr std::uint32_t kMagneticField = 1u << 9;
inline constexpr std::uint32_t kTemperature = 1u << 10;
inline constexpr std::uint32_t kStatusWord = 1u << 11;
}  // namespace field

/// One decoded MTData2 packet; a field is meaningful only when its bit is in `present`.
struct MtData2Sample {
  std::uint32_t present = 0;
  std::uint16_t packet_counter = 0;
  std::uint32_t sample_time_fine = 0;           ///< 10 kHz ticks
  std::array<double, 4> q_EnuS{1, 0, 0, 0};     ///< w, x, y, z: sensor S -> ENU
  std::array<double, 3> euler_rpy_deg{};        ///< roll, pitch, yaw (ZYX) of S in ENU
  std::array<double, 3> acceleration_S_mps2{};  ///< specific force, sensor frame
  std::array<double, 3> free_acceleration_Enu_mps2{};
  std::array<double, 3> delta_v_S_mps{};
  std::array<double, 3> rate_of_turn_S_radps{};
  std::array<double, 4> delta_q{1, 0, 0, 0};
  std::array<double, 3> magnetic_field_S_au{};  ///< arbitrary units, normalised to the local field
  double temperature_degC = 0.0;
  std::uint32_t status_word = 0;
  LocalFrame orientation_frame = LocalFrame::kEnu;   ///< frame the device sent orientation in

  bool has(std::uint32_t bit) const noexcept { return (present & bit) != 0; }
};

enum class DecodeStatus : std::uint8_t {
  kOk = 0,
  kCorrupt,   ///< an item runs past the payload, or its size does not match its id's precision
};

/// Result of decode_mtdata2.
struct DecodeResult {
  DecodeStatus status = DecodeStatus::kOk;
  std::uint32_t unknown_items = 0;   ///< items skipped by their size (id not decoded here, or frame bits 0xC)
};

/// Decodes `payload` into `out` (reset first). Never reads outside `payload`; noexcept and
/// allocation-free. On kCorrupt, `out` holds the items decoded before the bad one.
DecodeResult decode_mtdata2(std::span<const std::uint8_t> payload, MtData2Sample& out) noexcept;

/// Quaternion of the rotation from `frame` to ENU (v_Enu = R v_frame), w, x, y, z.
std::array<double, 4> q_enu_from(LocalFrame frame) noexcept;

/// Builder of MTData2 payloads (the emulator, tests, the fuzz corpus): appends one item with the
/// precision and frame of `data_id`'s low nibble. Not real-time.
class MtData2Writer {
 public:
  void u16(std::uint16_t data_id, std::uint16_t value);
  void u32(std::uint16_t data_id, std::uint32_t value);
  /// `values` encoded with data_id's precision bits.
  void reals(std::uint16_t data_id, std::span<const double> values);
  /// An item with raw bytes (for unknown ids and broken items).
  void raw(std::uint16_t data_id, std::span<const std::uint8_t> bytes);
  const std::vector<std::uint8_t>& payload() const noexcept { return payload_; }
  void clear() noexcept { payload_.clear(); }

 private:
  std::vector<std::uint8_t> payload_;
};

/// Big-endian helpers (also used by the message builders).
inline std::uint16_t read_u16(const std::uint8_t* p) noexcept {
  return static_cast<std::uint16_t>((p[0] << 8) | p[1]);
}
inline std::uint32_t read_u32(const std::uint8_t* p) noexcept {
  return (static_cast<std::uint32_t>(p[0]) << 24) | (static_cast<std::uint32_t>(p[1]) << 16) |
         (static_cast<std::uint32_t>(p[2]) << 8) | p[3];
}
/// One value of `precision` at p (value_size(precision) bytes).
double read_real(const std::uint8_t* p, Precision precision) noexcept;
/// Appends `value` in `precision` (fixed point rounds to nearest).
void append_real(std::vector<std::uint8_t>& out, double value, Precision precision);
void append_u16(std::vector<std::uint8_t>& out, std::uint16_t value);
void append_u32(std::vector<std::uint8_t>& out, std::uint32_t value);

}  // namespace cdcr::xbus
