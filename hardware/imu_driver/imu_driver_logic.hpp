#pragma once
/// @file
/// The IMU driver's decisions without DDS: the t_s rule, the MTi sample -> rig/imu_raw mapping, and
/// the slot that hands the newest sample from the serial thread to the DDS loop.

#include <array>
#include <cstdint>
#include <mutex>

#include "hardware/xbus/mti_device.hpp"
#include "idl/cdcr_msgs.h"

namespace cdcr::imu_driver {

/// Status word bits (Xsens XsStatusFlag, as in Scottapotamas/xsens-mti xsens_constants.h).
namespace status {
inline constexpr std::uint32_t kFilterValid = 1u << 1;
inline constexpr std::uint32_t kClipAccGyr = 0x3Fu << 8;   ///< clipping of acc x, y, z and gyr x, y, z
}  // namespace status

/// t_s of an IMU sample on the motor bridge's clock: motor_raw(k).t_s plus the monotonic time from
/// motor_raw(k)'s stamp to the host's receive time of the sample (negative when the sample came first).
inline double bridge_time_s(double motor_t_s, std::uint64_t motor_stamp_ns, std::uint64_t receive_ns) noexcept {
  return motor_t_s + static_cast<double>(static_cast<std::int64_t>(receive_ns - motor_stamp_ns)) * 1e-9;
}

/// IMU_* flags of a sample: IMU_CLIPPING for any acc/gyr clipping bit, IMU_FILTER_INVALID when the
/// filter-valid bit is clear or the sample has no status word.
std::uint32_t imu_flags(const xbus::MtData2Sample& sample) noexcept;

/// True when the sample carries what imu_raw needs (acceleration, rate of turn, quaternion).
bool complete(const xbus::MtData2Sample& sample) noexcept;

/// How the MTi sits on the robot. The MTi gives its vectors in its sensor frame S (the case's axes)
/// and its orientation from S to ENU (local East-North-Up); rig/imu_raw carries them in the IMU body
/// frame B the estimator expects (the tip disk's frame: z along the backbone) and the orientation
/// from B to the world W (the backbone's base). Quaternions w, x, y, z, unit norm.
struct Mounting {
  std::array<double, 4> q_WE{1.0, 0.0, 0.0, 0.0};   ///< ENU -> W: the base frame's heading and tilt
  std::array<double, 4> q_BS{1.0, 0.0, 0.0, 0.0};   ///< S -> B: the sensor on the tip disk

  /// Its keys (config/archive.hpp), the section imu_driver.mounting (ImuDriverConfig checks the norms).
  template <class Archive>
  void serialize(Archive& a) {
    a.visit("q_WE", q_WE, "ENU -> W (the base frame): its heading from east and its tilt");
    a.visit("q_BS", q_BS, "sensor S (the case's axes) -> B (the tip disk: z along the backbone)");
  }
};

/// Fills `out` (all but the header) from `sample`, with t_s by bridge_time_s: f_B = R_BS f_S,
/// w_B = R_BS w_S, q_WB = q_WE q_ES q_BS^-1.
void fill_imu_raw(const xbus::MtiSample& sample, double t_s, const Mounting& mounting, msg::ImuRaw& out) noexcept;

/// Maps the MTi's SampleTimeFine (u32, 10 kHz ticks) onto the host's monotonic clock. A USB-serial
/// adapter hands samples over in bursts (an FTDI's latency timer: up to 16 ms), so a sample's receive
/// time can be late by a burst; its device time is not. The host time of a sample is its unwrapped
/// device time plus the smallest receive delay seen over the current and the previous window (the
/// earliest arrivals are the closest to the transmit time; two windows follow the clocks' drift).
/// Never later than the receive time. Real-time safe.
class DeviceClock {
 public:
  explicit DeviceClock(std::uint64_t window_ns = 2'000'000'000) noexcept : window_ns_(window_ns) {}
  /// Host time of a sample of device time `ticks` received at `receive_ns`.
  std::uint64_t host_ns(std::uint32_t ticks, std::uint64_t receive_ns) noexcept;
  /// A new connection: the device's time starts again.
  void reset() noexcept { started_ = false; }

 private:
  std::uint64_t window_ns_;
  bool started_ = false;
  std::uint32_t last_ticks_ = 0;
  std::int64_t device_ns_ = 0;          // unwrapped, from the first sample of the connection
  std::int64_t previous_min_ns_ = 0;    // smallest receive - device delay of the previous window
  std::int64_t current_min_ns_ = 0;     // ... of the current one
  std::uint64_t window_start_ns_ = 0;
};

/// The newest sample, written by the serial thread, read by the DDS loop. Mutex-protected (the
/// critical sections are a copy of ~300 bytes); no allocation.
class SampleSlot {
 public:
  /// Stores a sample; returns true when it replaced one nobody took (superseded).
  bool put(const xbus::MtiSample& sample) noexcept {
    std::lock_guard lock(mutex_);
    const bool superseded = seq_ != taken_seq_;
    sample_ = sample;
    ++seq_;
    return superseded;
  }
  /// Copies the sample into `out` if one arrived since the last take (true).
  bool take_fresh(xbus::MtiSample& out) noexcept {
    std::lock_guard lock(mutex_);
    if (seq_ == taken_seq_) return false;
    out = sample_;
    taken_seq_ = seq_;
    return true;
  }

 private:
  std::mutex mutex_;
  xbus::MtiSample sample_;
  std::uint64_t seq_ = 0;
  std::uint64_t taken_seq_ = 0;
};

}  // namespace cdcr::imu_driver
