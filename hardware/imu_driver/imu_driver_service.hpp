#pragma once
/// @file
/// cdcr-imu-driver's DDS side: a serial thread reads the MTi (reconnecting when it disappears) and
/// hands the newest sample to the DDS loop; for each rig/motor_raw(k) of the motor bridge the loop
/// publishes rig/imu_raw(k) with the newest sample not yet published (none fresh: nothing, counted).

#include <cstdint>
#include <memory>

#include "hardware/imu_driver/imu_driver_config.hpp"
#include "services/node.hpp"

namespace cdcr::imu_driver {

/// Counters since construction (a snapshot).
struct ImuDriverStats {
  std::uint64_t cycles_received = 0;              ///< rig/motor_raw samples taken
  /// Cycle numbers skipped between two motor_raw taken (replaced in the depth-1 reader history before
  /// the loop took them, or lost): no imu_raw for them.
  std::uint64_t cycles_missed_total = 0;
  std::uint64_t last_cycle = 0;                   ///< cycle of the newest motor_raw taken
  std::uint64_t cycles_published = 0;             ///< rig/imu_raw written
  std::uint64_t cycles_without_sample_total = 0;  ///< motor_raw(k) with no fresh IMU sample: no imu_raw(k)
  std::uint64_t write_failures = 0;
  std::uint64_t samples_received = 0;             ///< complete MTData2 samples from the device
  std::uint64_t samples_superseded = 0;           ///< replaced by a newer one before a cycle took it
  std::uint64_t incomplete_samples = 0;           ///< MTData2 without acceleration, rate of turn or quaternion
  std::uint64_t connects = 0;                     ///< successful open + configure
  std::uint64_t connect_failures = 0;             ///< failed attempts (retried every reconnect_period_s)
  std::uint64_t disconnects = 0;                  ///< device gone, I/O error, error message or silence
  std::uint64_t read_timeouts = 0;                ///< no sample within read_timeout_s while connected
  bool connected = false;
  xbus::MtiCounters device;                       ///< parser and decoder counters of every connection
};

class ImuDriverService {
 public:
  /// Creates the participant and the endpoints (the serial thread starts in run()). Throws
  /// std::invalid_argument for lockstep (the driver reads real hardware: wall clock only) and as
  /// dds::Participant and the endpoints do.
  ImuDriverService(const dds::NodeOptions& options, const ImuDriverConfig& config);
  ~ImuDriverService();
  ImuDriverService(const ImuDriverService&) = delete;
  ImuDriverService& operator=(const ImuDriverService&) = delete;

  /// Serves until request_stop(); returns cdcr::exit_code::kOk, or kRuntimeError if the WaitSet fails.
  /// A missing or failing device never ends it.
  int run();
  /// Thread-safe.
  void request_stop() noexcept;
  /// Thread-safe.
  ImuDriverStats stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cdcr::imu_driver
