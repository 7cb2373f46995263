#include "hardware/xbus/emulator/mti_emulator.hpp"

#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <system_error>

#include "hardware/xbus/mti_device.hpp"
#include "hardware/xbus/mtdata2.hpp"
#include "hardware/xbus/xbus.hpp"

namespace cdcr::xbus {
namespace {

using Quat = std::array<double, 4>;

Quat conj(const Quat& q) { return {q[0], -q[1], -q[2], -q[3]}; }
Quat mul(const Quat& a, const Quat& b) {
  return {a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3], a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
          a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1], a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]};
}

}  // namespace

MtiEmulator::MtiEmulator(EmulatorOptions options) : options_(std::move(options)), rng_(options_.seed) {
  if (options_.link_path.empty()) throw std::invalid_argument("MTi emulator: the link path is empty");
  if (options_.base_rate_hz == 0 || options_.initial_rate_hz == 0 ||
      options_.base_rate_hz % options_.initial_rate_hz != 0)
    throw std::invalid_argument("MTi emulator: initial_rate_hz = " + std::to_string(options_.initial_rate_hz) +
                                " must divide base_rate_hz = " + std::to_string(options_.base_rate_hz));
  outputs_ = default_outputs(options_.initial_rate_hz);
  stats_.rate_hz = options_.initial_rate_hz;
  stats_.measuring = options_.start_measuring;
}

MtiEmulator::~MtiEmulator() { stop(); }

void MtiEmulator::open_pty() {
  const int master = ::posix_openpt(O_RDWR | O_NOCTTY | O_CLOEXEC);
  if (master < 0) throw std::system_error(errno, std::generic_category(), "MTi emulator: posix_openpt");
  if (::grantpt(master) != 0 || ::unlockpt(master) != 0) {
    const int e = errno;
    ::close(master);
    throw std::system_error(e, std::generic_category(), "MTi emulator: grantpt/unlockpt");
  }
  char name[128];
  if (::ptsname_r(master, name, sizeof name) != 0) {
    const int e = errno;
    ::close(master);
    throw std::system_error(e, std::generic_category(), "MTi emulator: ptsname");
  }
  const int slave = ::open(name, O_RDWR | O_NOCTTY | O_CLOEXEC);
  if (slave < 0) {
    const int e = errno;
    ::close(master);
    throw std::system_error(e, std::generic_category(), std::string("MTi emulator: open ") + name);
  }
  // Raw line discipline from the start: no echo of our own bytes before the driver sets it.
  termios tio{};
  ::tcgetattr(slave, &tio);
  ::cfmakeraw(&tio);
  ::tcsetattr(slave, TCSANOW, &tio);
  const int flags = ::fcntl(master, F_GETFL);
  ::fcntl(master, F_SETFL, flags | O_NONBLOCK);

  std::error_code ec;
  const auto status = std::filesystem::symlink_status(options_.link_path, ec);
  if (std::filesystem::exists(status) && !std::filesystem::is_symlink(status)) {
    ::close(slave);
    ::close(master);
    throw std::invalid_argument("MTi emulator: " + options_.link_path + " exists and is not a symlink");
  }
  std::filesystem::remove(options_.link_path, ec);
  std::filesystem::create_symlink(name, options_.link_path, ec);
  if (ec) {
    ::close(slave);
    ::close(master);
    throw std::system_error(ec, "MTi emulator: symlink " + options_.link_path + " -> " + name);
  }
  master_fd_ = master;
  slave_keep_fd_ = slave;
  slave_path_ = name;
  ++stats_.connections;
}

void MtiEmulator::close_pty() noexcept {
  std::error_code ec;
  if (std::filesystem::is_symlink(std::filesystem::symlink_status(options_.link_path, ec)))
    std::filesystem::remove(options_.link_path, ec);
  if (master_fd_ >= 0) ::close(master_fd_);
  if (slave_keep_fd_ >= 0) ::close(slave_keep_fd_);
  master_fd_ = slave_keep_fd_ = -1;
  slave_path_.clear();
}

void MtiEmulator::start() {
  std::lock_guard lock(mutex_);
  if (running_) return;
  open_pty();
  running_ = true;
  thread_ = std::thread([this] { run(); });
}

void MtiEmulator::stop() noexcept {
  // The flag is cleared without mutex_: a stream that nobody reads stalls in write_bytes() holding
  // it, packet after packet, and a lock taken here first starved (SIGINT never stopped the emulator).
  if (!running_.exchange(false)) return;
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
  std::lock_guard lock(mutex_);
  close_pty();
  cv_.notify_all();   // a do_request() that read running_ just before the exchange
}

void MtiEmulator::do_request(Request r) {
  std::unique_lock lock(mutex_);
  if (!running_) throw std::logic_error("MTi emulator: not started");
  const std::uint64_t target = requests_done_ + 1;
  request_ = r;
  cv_.notify_all();
  cv_.wait(lock, [&] { return requests_done_ >= target || !running_; });
}

void MtiEmulator::disconnect() { do_request(Request::kDisconnect); }
void MtiEmulator::reconnect() { do_request(Request::kReconnect); }

void MtiEmulator::queue_raw(std::vector<std::uint8_t> bytes) {
  std::lock_guard lock(mutex_);
  raw_queue_.push_back(std::move(bytes));
}

void MtiEmulator::write_now(std::vector<std::uint8_t> bytes) {
  std::lock_guard lock(mutex_);
  write_bytes(bytes);
}

void MtiEmulator::set_streaming(bool streaming) {
  std::lock_guard lock(mutex_);
  paused_ = !streaming;
}

void MtiEmulator::skip_counter(std::uint16_t n) {
  std::lock_guard lock(mutex_);
  stats_.next_counter = static_cast<std::uint16_t>(stats_.next_counter + n);
}

std::size_t MtiEmulator::queued() const {
  std::lock_guard lock(mutex_);
  return raw_queue_.size();
}

EmulatorStats MtiEmulator::stats() const {
  std::lock_guard lock(mutex_);
  return stats_;
}

std::vector<OutputSetting> MtiEmulator::outputs() const {
  std::lock_guard lock(mutex_);
  return outputs_;
}

std::string MtiEmulator::slave_path() const {
  std::lock_guard lock(mutex_);
  return slave_path_;
}

void MtiEmulator::write_bytes(const std::vector<std::uint8_t>& bytes) noexcept {
  if (master_fd_ < 0) return;
  std::size_t done = 0;
  int stalls = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(master_fd_, bytes.data() + done, bytes.size() - done);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && errno == EAGAIN && ++stalls < 20) {   // the driver is slow to read: wait up to ~20 ms
      pollfd pfd{master_fd_, POLLOUT, 0};
      ::poll(&pfd, 1, 1);
      continue;
    }
    stats_.bytes_dropped += bytes.size() - done;   // nobody reads: lost, like on a UART
    return;
  }
}

void MtiEmulator::handle(std::uint8_t message_id, const std::vector<std::uint8_t>& payload) {
  switch (message_id) {
    case mid::kGoToConfig:
      ++stats_.go_to_config;
      stats_.measuring = false;
      if (options_.wakeup_before_config_ack) write_bytes(encode_frame(mid::kWakeUp));
      write_bytes(encode_frame(mid::kGoToConfigAck));
      break;
    case mid::kReqDid: {
      ++stats_.req_did;
      std::vector<std::uint8_t> id;
      append_u32(id, options_.device_id);
      write_bytes(encode_frame(mid::kDeviceId, id));
      break;
    }
    case mid::kSetOutputConfiguration: {
      ++stats_.set_output_configuration;
      const auto settings = parse_output_configuration(payload);
      std::uint16_t rate = 0;
      bool ok = settings.has_value() && !settings->empty();
      if (ok) {
        for (const OutputSetting& s : *settings) {
          if (s.rate_hz == kEveryPacket) continue;
          if (s.rate_hz == 0 || s.rate_hz > options_.base_rate_hz || options_.base_rate_hz % s.rate_hz != 0) ok = false;
          rate = std::max(rate, s.rate_hz);
        }
        if (rate == 0) ok = false;
        if (ok)
          for (const OutputSetting& s : *settings)
            if (s.rate_hz != kEveryPacket && rate % s.rate_hz != 0) ok = false;
      }
      if (!ok) {
        ++stats_.refused_configurations;
        write_bytes(encode_frame(mid::kError, std::vector<std::uint8_t>{0x21}));
        break;
      }
      outputs_ = *settings;
      stats_.rate_hz = rate;
      write_bytes(encode_frame(mid::kSetOutputConfigurationAck, payload));   // echoes what it applied
      break;
    }
    case mid::kGoToMeasurement:
      ++stats_.go_to_measurement;
      stats_.measuring = true;
      write_bytes(encode_frame(mid::kGoToMeasurementAck));
      break;
    case mid::kWakeUpAck: ++stats_.wakeup_acks; break;
    default:
      write_bytes(encode_frame(mid::kError, std::vector<std::uint8_t>{0x04}));   // message invalid
      break;
  }
}

std::vector<std::uint8_t> MtiEmulator::still_payload(const std::vector<OutputSetting>& outputs, std::uint16_t counter,
                                                     std::uint32_t sample_time_fine, std::uint16_t rate_hz,
                                                     double gravity_mps2, const double accel_noise[3],
                                                     const double gyro_noise[3], std::uint64_t packet_index) {
  std::uint16_t max_rate = 0;
  for (const OutputSetting& o : outputs)
    if (o.rate_hz != kEveryPacket) max_rate = std::max(max_rate, o.rate_hz);
  if (max_rate == 0) max_rate = rate_hz;
  MtData2Writer w;
  const Quat q_enu{1, 0, 0, 0};   // sensor axes aligned with ENU
  const double acc[3] = {accel_noise[0], accel_noise[1], gravity_mps2 + accel_noise[2]};
  for (const OutputSetting& o : outputs) {
    if (o.rate_hz != kEveryPacket && packet_index % (max_rate / o.rate_hz) != 0) continue;
    const std::uint16_t type = o.data_id & xdi::kTypeMask;
    const auto frame = static_cast<LocalFrame>(((o.data_id & xdi::kFrameMask) >> 2) % 3);
    const Quat q_l = mul(conj(q_enu_from(frame)), q_enu);
    switch (o.data_id == xdi::kPacketCounter || o.data_id == xdi::kSampleTimeFine || o.data_id == xdi::kStatusWord
                ? o.data_id
                : type) {
      case xdi::kPacketCounter: w.u16(o.data_id, counter); break;
      case xdi::kSampleTimeFine: w.u32(o.data_id, sample_time_fine); break;
      case xdi::kStatusWord: w.u32(o.data_id, 0x00000003u); break;   // self test ok, filter valid
      case xdi::kQuaternion: w.reals(o.data_id, q_l); break;
      case xdi::kEulerAngles: {
        const double w0 = q_l[0], x = q_l[1], y = q_l[2], z = q_l[3];
        const double rpy[3] = {std::atan2(2 * (w0 * x + y * z), 1 - 2 * (x * x + y * y)) * 180 / M_PI,
                               std::asin(std::fmax(-1.0, std::fmin(1.0, 2 * (w0 * y - z * x)))) * 180 / M_PI,
                               std::atan2(2 * (w0 * z + x * y), 1 - 2 * (y * y + z * z)) * 180 / M_PI};
        w.reals(o.data_id, rpy);
        break;
      }
      case xdi::kAcceleration: w.reals(o.data_id, acc); break;
      case xdi::kFreeAcceleration: {
        const double zero[3] = {0, 0, 0};
        w.reals(o.data_id, zero);
        break;
      }
      case xdi::kDeltaV: {
        const double dv[3] = {acc[0] / max_rate, acc[1] / max_rate, acc[2] / max_rate};
        w.reals(o.data_id, dv);
        break;
      }
      case xdi::kRateOfTurn: w.reals(o.data_id, std::span<const double>(gyro_noise, 3)); break;
      case xdi::kDeltaQ: {
        const double dq[4] = {1, 0, 0, 0};
        w.reals(o.data_id, dq);
        break;
      }
      case xdi::kMagneticField: {
        const double mag[3] = {0.0, 0.4, -0.9};
        w.reals(o.data_id, mag);
        break;
      }
      case xdi::kTemperature: {
        const double t[1] = {25.0};
        w.reals(o.data_id, t);
        break;
      }
      default: break;   // an id the emulator does not produce: left out
    }
  }
  return w.payload();
}

void MtiEmulator::tick() {
  if (!raw_queue_.empty()) {
    write_bytes(raw_queue_.front());
    raw_queue_.pop_front();
    ++stats_.raw_chunks_written;
    return;
  }
  std::normal_distribution<double> accel(0.0, options_.accel_noise_mps2 > 0 ? options_.accel_noise_mps2 : 1.0);
  std::normal_distribution<double> gyro(0.0, options_.gyro_noise_radps > 0 ? options_.gyro_noise_radps : 1.0);
  double an[3] = {0, 0, 0}, gn[3] = {0, 0, 0};
  for (int i = 0; i < 3; ++i) {
    if (options_.accel_noise_mps2 > 0) an[i] = accel(rng_);
    if (options_.gyro_noise_radps > 0) gn[i] = gyro(rng_);
  }
  // SampleTimeFine (10 kHz ticks) from the emulator's clock at sending, as a device's crystal would
  // count it: a send that comes late (a loaded host) is late in device time too, not squeezed into
  // the nominal period (the driver maps device time onto host time).
  const auto elapsed = std::chrono::steady_clock::now() - clock_origin_;
  sample_time_fine_ = static_cast<std::uint32_t>(
      std::chrono::duration_cast<std::chrono::microseconds>(elapsed).count() / 100);
  const auto payload = still_payload(outputs_, stats_.next_counter, sample_time_fine_, stats_.rate_hz,
                                     options_.gravity_mps2, an, gn, packet_index_);
  write_bytes(encode_frame(mid::kMtData2, payload));
  ++stats_.packets_streamed;
  ++packet_index_;
  stats_.next_counter = static_cast<std::uint16_t>(stats_.next_counter + 1);
}

void MtiEmulator::run() noexcept {
  using clock = std::chrono::steady_clock;
  FrameParser parser(1024);
  auto next_tick = clock::now();
  std::uint8_t buf[512];
  std::unique_lock lock(mutex_);
  while (running_) {
    if (request_ != Request::kNone) {
      try {
        if (request_ == Request::kDisconnect) {
          close_pty();
        } else {
          close_pty();
          open_pty();
          stats_.measuring = true;
        }
      } catch (...) {
        // Leaves the device unplugged; the test sees no reconnection.
      }
      parser.reset();
      request_ = Request::kNone;
      ++requests_done_;
      cv_.notify_all();
      next_tick = clock::now();
    }
    if (master_fd_ < 0) {
      cv_.wait_for(lock, std::chrono::milliseconds(20));
      continue;
    }
    const auto period = std::chrono::nanoseconds(1'000'000'000LL / std::max<std::uint16_t>(stats_.rate_hz, 1));
    const auto now = clock::now();
    const bool streaming = stats_.measuring && !paused_;
    if (streaming && now >= next_tick) {
      tick();
      next_tick += period;
      // Fell behind (a stalled write: nobody reads): no burst to catch up, and a turn through the
      // ppoll below, which releases mutex_.
      if (const auto after = clock::now(); next_tick < after) next_tick = after + period;
      continue;
    }
    if (!streaming) next_tick = now;   // resume without a burst
    const auto wait = streaming ? std::min<clock::duration>(next_tick - now, std::chrono::milliseconds(5))
                                       : clock::duration(std::chrono::milliseconds(5));
    const int fd = master_fd_;
    lock.unlock();
    pollfd pfd{fd, POLLIN, 0};
    const auto wait_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(wait).count();
    const timespec ts{static_cast<time_t>(wait_ns / 1'000'000'000), static_cast<long>(wait_ns % 1'000'000'000)};
    const int r = ::ppoll(&pfd, 1, &ts, nullptr);
    lock.lock();
    if (r <= 0 || fd != master_fd_ || !(pfd.revents & POLLIN)) continue;
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n <= 0) continue;
    parser.feed_all(std::span<const std::uint8_t>(buf, static_cast<std::size_t>(n)), [&](const Frame& f) {
      const std::vector<std::uint8_t> payload(f.payload.begin(), f.payload.end());
      handle(f.message_id, payload);
    });
  }
}

}  // namespace cdcr::xbus
