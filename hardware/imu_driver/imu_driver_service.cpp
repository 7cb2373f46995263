#include "hardware/imu_driver/imu_driver_service.hpp"

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <stdexcept>
#include <thread>

#include <spdlog/spdlog.h>

#include "hardware/imu_driver/imu_driver_logic.hpp"
#include "config/rate_limit.hpp"
#include "services/topics.hpp"
#include "services/wait_loop.hpp"

namespace cdcr::imu_driver {
namespace {

using namespace std::chrono_literals;

std::chrono::nanoseconds seconds_ns(double s) {
  return std::chrono::nanoseconds(static_cast<std::int64_t>(s * 1e9));
}

// Checked before the participant exists: a refused configuration creates no DDS entity.
const dds::NodeOptions& wall_clock_only(const dds::NodeOptions& options) {
  if (options.clock != dds::ClockMode::kWall)
    throw std::invalid_argument("cdcr-imu-driver reads a real device: --clock must be wall, not " +
                                std::string(dds::to_string(options.clock)));
  return options;
}

}  // namespace

struct ImuDriverService::Impl {
  Impl(const dds::NodeOptions& options, const ImuDriverConfig& c)
      : config(c),
        participant(dds::make_participant(wall_clock_only(options))),
        motor_reader(participant, dds::topics::kMotorRaw),
        imu_writer(participant, dds::topics::kImuRaw),
        device(c.device_config()),
        outputs(xbus::default_outputs(c.output_rate_hz)) {
    loop.attach(motor_reader);
  }

  void serial_thread() noexcept;
  bool wait_stop(std::chrono::nanoseconds d) {
    std::unique_lock lock(stop_mutex);
    return stop_cv.wait_for(lock, d, [&] { return stop.load(); });
  }
  void on_motor_raw(const msg::MotorRaw& m) noexcept;
  void log_stats(bool force) noexcept;
  void disconnect(const char* why) noexcept;

  ImuDriverConfig config;
  DeviceClock device_clock;   // serial thread only
  dds::Participant participant;
  dds::Reader<msg::MotorRaw> motor_reader;
  dds::Writer<msg::ImuRaw> imu_writer;
  dds::WaitLoop loop;   // after the reader it waits on
  xbus::MtiDevice device;   // the serial thread's only
  std::vector<xbus::OutputSetting> outputs;
  SampleSlot slot;

  std::atomic<bool> stop{false};
  std::mutex stop_mutex;
  std::condition_variable stop_cv;

  mutable std::mutex stats_mutex;
  ImuDriverStats s;   // under stats_mutex

  // DDS loop only.
  msg::MotorRaw motor_sample;
  msg::ImuRaw imu_sample;
  xbus::MtiSample taken;
  std::uint64_t imu_seq = 0;
  std::uint64_t next_stats_ns = 0;
  RateLimit no_sample_log, write_log;
  // Serial thread only.
  RateLimit connect_log, timeout_log;
};

void ImuDriverService::Impl::disconnect(const char* why) noexcept {
  spdlog::warn("MTi {}: {}; closing, reopening every {:.3f} s", config.device, why, config.reconnect_period_s);
  device.close();
  std::lock_guard lock(stats_mutex);
  ++s.disconnects;
  s.connected = false;
  s.device = device.counters();
}

void ImuDriverService::Impl::serial_thread() noexcept {
  xbus::MtiSample sample;
  const auto read_timeout = seconds_ns(config.read_timeout_s);
  while (!stop.load()) {
    if (!device.is_open()) {
      try {
        device.open();
        device.configure(outputs);
        device_clock.reset();
        spdlog::info("MTi {} at {} baud: configured (device id {:08X}), measuring at {} Hz", config.device,
                     config.baud_rate, device.device_id().value_or(0), config.output_rate_hz);
        std::lock_guard lock(stats_mutex);
        ++s.connects;
        s.connected = true;
      } catch (const std::exception& e) {
        device.close();
        std::uint64_t suppressed = 0;
        if (connect_log.should_log(monotonic_ns(), suppressed))
          spdlog::warn("{} ({} more failed attempts not logged); retrying every {:.3f} s", e.what(), suppressed,
                       config.reconnect_period_s);
        {
          std::lock_guard lock(stats_mutex);
          ++s.connect_failures;
        }
        wait_stop(seconds_ns(config.reconnect_period_s));
        continue;
      }
    }
    const xbus::ReadStatus r = device.read_sample(read_timeout, sample);
    switch (r) {
      case xbus::ReadStatus::kOk: {
        if (sample.data.has(xbus::field::kSampleTimeFine))
          sample.receive_ns = device_clock.host_ns(sample.data.sample_time_fine, sample.receive_ns);
        const bool ok = complete(sample.data);
        const bool superseded = ok && slot.put(sample);
        std::lock_guard lock(stats_mutex);
        if (ok) ++s.samples_received; else ++s.incomplete_samples;
        if (superseded) ++s.samples_superseded;
        s.device = device.counters();
        break;
      }
      case xbus::ReadStatus::kTimeout: {
        {
          std::lock_guard lock(stats_mutex);
          ++s.read_timeouts;
        }
        // A measuring MTi streams without pause: silence means it lost power or its mode.
        disconnect("no sample within read_timeout_s");
        break;
      }
      case xbus::ReadStatus::kDeviceGone: disconnect("device gone"); break;
      case xbus::ReadStatus::kIoError: {
        const std::string why = "I/O error: " + device.last_error();
        disconnect(why.c_str());
        break;
      }
      case xbus::ReadStatus::kDeviceError: {
        const std::string why = "the device sent " + xbus::describe(device.last_device_error());
        disconnect(why.c_str());
        break;
      }
      case xbus::ReadStatus::kNotOpen: break;
    }
    if (!device.is_open()) wait_stop(seconds_ns(config.reconnect_period_s));
  }
  device.close();
}

void ImuDriverService::Impl::on_motor_raw(const msg::MotorRaw& m) noexcept {
  const std::uint64_t k = m.header().cycle();
  {
    std::lock_guard lock(stats_mutex);
    if (k > s.last_cycle + 1) s.cycles_missed_total += k - s.last_cycle - 1;
    s.last_cycle = k;   // a restarted bridge numbers from 1 again: follow it
  }
  if (!slot.take_fresh(taken)) {
    std::uint64_t total = 0;
    {
      std::lock_guard lock(stats_mutex);
      ++s.cycles_received;
      total = ++s.cycles_without_sample_total;
    }
    std::uint64_t suppressed = 0;
    if (no_sample_log.should_log(monotonic_ns(), suppressed))
      spdlog::warn("cycle {}: no fresh IMU sample since the last cycle, rig/imu_raw({}) not published ({} in total)",
                   k, k, total);
    return;
  }
  fill_imu_raw(taken, bridge_time_s(m.t_s(), m.header().stamp_ns(), taken.receive_ns), config.mounting,
               imu_sample);
  const std::uint64_t now = monotonic_ns();
  imu_sample.header().stamp_ns(now);
  imu_sample.header().seq(++imu_seq);
  imu_sample.header().cycle(k);
  imu_sample.header().origin_stamp_ns(now);
  const dds::Result r = imu_writer.write(imu_sample);
  {
    std::lock_guard lock(stats_mutex);
    ++s.cycles_received;
    if (r == dds::Result::kOk) ++s.cycles_published; else ++s.write_failures;
  }
  if (r != dds::Result::kOk && write_log.allow(now))
    spdlog::warn("cycle {}: writing rig/imu_raw failed: {}", k, dds::to_string(r));
}

void ImuDriverService::Impl::log_stats(bool force) noexcept {
  const std::uint64_t now = monotonic_ns();
  if (!force && now < next_stats_ns) return;
  next_stats_ns = now + static_cast<std::uint64_t>(config.stats_period_s * 1e9);
  ImuDriverStats t;
  {
    std::lock_guard lock(stats_mutex);
    t = s;
  }
  const xbus::MtiCounters& d = t.device;
  spdlog::info("MTi {} {}: cycles {} missed {} published {} without sample {} write failures {}; samples {} superseded {} "
               "incomplete {} dropped (counter gaps) {} repeats {}; frames {} checksum errors {} oversized {} "
               "garbage bytes {} resyncs {} corrupt {} unknown items {} device errors {}; connects {} failed {} "
               "disconnects {} read timeouts {}",
               config.device, t.connected ? "connected" : "NOT connected", t.cycles_received, t.cycles_missed_total,
               t.cycles_published,
               t.cycles_without_sample_total, t.write_failures, t.samples_received, t.samples_superseded,
               t.incomplete_samples, d.samples_dropped, d.counter_repeats, d.parser.frames_ok,
               d.parser.checksum_errors, d.parser.oversized, d.parser.garbage_bytes, d.parser.resyncs,
               d.corrupt_packets, d.unknown_items, d.device_errors, t.connects, t.connect_failures, t.disconnects,
               t.read_timeouts);
  // The newest sample's own orientation (S -> ENU): what the mounting's q_WE is measured from.
  const auto& q = taken.data.q_EnuS;
  spdlog::info("MTi {}: newest orientation q_ES [{:.5f}, {:.5f}, {:.5f}, {:.5f}] (w x y z; imu_driver.mounting in "
               "docs/hardware.md)", config.device, q[0], q[1], q[2], q[3]);
}

ImuDriverService::ImuDriverService(const dds::NodeOptions& options, const ImuDriverConfig& config)
    : impl_(std::make_unique<Impl>(options, config)) {}

ImuDriverService::~ImuDriverService() { request_stop(); }

void ImuDriverService::request_stop() noexcept {
  {
    std::lock_guard lock(impl_->stop_mutex);
    impl_->stop.store(true);
  }
  impl_->stop_cv.notify_all();
  impl_->loop.request_stop();
}

ImuDriverStats ImuDriverService::stats() const {
  std::lock_guard lock(impl_->stats_mutex);
  return impl_->s;
}

int ImuDriverService::run() {
  Impl& m = *impl_;
  spdlog::info("cdcr-imu-driver: {} at {} baud, {} Hz; rig/motor_raw(k) -> rig/imu_raw(k)", m.config.device,
               m.config.baud_rate, m.config.output_rate_hz);
  m.next_stats_ns = monotonic_ns() + static_cast<std::uint64_t>(m.config.stats_period_s * 1e9);
  std::thread serial([&m] { m.serial_thread(); });
  const dds::Wake end = m.loop.run(100ms, [&m](dds::Wake) {
    while (m.motor_reader.take(m.motor_sample) == dds::Result::kOk) m.on_motor_raw(m.motor_sample);
    m.log_stats(false);
    return true;
  });
  {
    std::lock_guard lock(m.stop_mutex);
    m.stop.store(true);
  }
  m.stop_cv.notify_all();
  serial.join();
  m.log_stats(true);
  if (end == dds::Wake::kError) {
    spdlog::error("the WaitSet failed");
    return cdcr::exit_code::kRuntimeError;
  }
  return cdcr::exit_code::kOk;
}

}  // namespace cdcr::imu_driver
