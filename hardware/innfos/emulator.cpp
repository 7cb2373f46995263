#include "hardware/innfos/emulator.hpp"

#include <arpa/inet.h>
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <numbers>
#include <stdexcept>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

namespace cdcr::innfos {

Emulator::Emulator(EmulatorConfig config) : config_(std::move(config)) {
  for (const int a : config_.addresses) {
    if (a < 1 || a > 254) throw std::invalid_argument(fmt::format("emulator: address {} is outside [1, 254]", a));
    EmulatedDrive d;
    d.address = a;
    drives_.push_back(d);
  }
  omega_radps_.assign(drives_.size(), 0.0);
}

Emulator::~Emulator() { stop(); }

EmulatedDrive* Emulator::find(int address) {
  for (auto& d : drives_)
    if (d.address == address) return &d;
  return nullptr;
}

EmulatedDrive Emulator::drive(int address) const {
  std::lock_guard lock(mutex_);
  for (const auto& d : drives_)
    if (d.address == address) return d;
  throw std::out_of_range(fmt::format("emulator: no drive {}", address));
}

void Emulator::set_position(int address, double position_rev) {
  std::lock_guard lock(mutex_);
  if (EmulatedDrive* d = find(address)) d->position_rev = position_rev;
}

void Emulator::inject_alarm(int address, std::uint16_t bits) {
  std::lock_guard lock(mutex_);
  if (EmulatedDrive* d = find(address)) d->alarm = bits;
}

std::uint64_t Emulator::bad_frames() const {
  std::lock_guard lock(mutex_);
  const auto& c = parser_.counters();
  return c.bad_header + c.bad_terminator + c.bad_crc + c.bad_length;
}

std::size_t Emulator::handle(const Message& q, std::array<Message, 16>& out) {
  std::lock_guard lock(mutex_);
  std::size_t n = 0;
  if (q.address == 0) {  // the gateway's own commands
    if (q.command == cmd::ecb_handshake) out[n++] = make_ack(0, cmd::ecb_handshake, true);
    if (q.command == cmd::ecb_query)
      for (const auto& d : drives_)
        if (n < out.size())
          out[n++] = make_iq24_reply(static_cast<std::uint8_t>(d.address), cmd::ecb_query, 0x00640000 + d.address);
    return n;
  }
  EmulatedDrive* d = find(q.address);
  if (d == nullptr) return 0;
  ++d->requests;
  const auto a = q.address;
  auto iq24 = [](double v) {
    std::int32_t raw = 0;
    (void)to_iq24(std::clamp(v, -128.0, 127.99999994), raw);
    return raw;
  };
  const bool drive_current = d->enabled && d->mode == static_cast<std::uint8_t>(Mode::current) && d->alarm == 0;
  switch (q.command) {
    case cmd::heartbeat: out[n++] = make_ack(a, q.command, true); break;
    case cmd::enable:
      if (q.length != 1 || q.params[0] > 1) {
        out[n++] = make_ack(a, q.command, false);
        break;
      }
      d->enabled = q.params[0] == 1;
      if (!d->enabled) d->current_fraction = 0.0;
      out[n++] = make_ack(a, q.command, true);
      break;
    case cmd::set_mode: {
      const std::uint8_t m = q.length == 1 ? q.params[0] : 0;
      const bool known = m == 1 || m == 2 || m == 3 || m == 6 || m == 7 || m == 8;
      if (known) d->mode = m;
      out[n++] = make_ack(a, q.command, known);
      break;
    }
    case cmd::set_current:  // no reply (both pages)
      if (q.length != 4) break;
      ++d->current_setpoints;
      if (!drive_current) {
        ++d->ignored_setpoints;
        break;
      }
      d->current_fraction = std::clamp(from_iq24(params_i32(q)), -1.0, 1.0);
      break;
    case cmd::read_current:
      out[n++] = make_iq24_reply(a, q.command, iq24(drive_current ? d->current_fraction : 0.0));
      break;
    case cmd::read_speed: out[n++] = make_iq24_reply(a, q.command, iq24(d->speed_rpm / kSpeedFullScale_rpm)); break;
    case cmd::read_position: out[n++] = make_iq24_reply(a, q.command, iq24(d->position_rev)); break;
    case cmd::read_enabled: out[n++] = make_ack(a, q.command, d->enabled); break;
    case cmd::read_mode:
      out[n] = make_ack(a, q.command, false);
      out[n++].params[0] = d->mode;
      break;
    case cmd::read_current_scale: {
      std::int16_t raw = 0;
      (void)to_iq8(config_.current_full_scale_A, raw);
      out[n++] = make_u16_reply(a, q.command, static_cast<std::uint16_t>(raw));
      break;
    }
    case cmd::read_alarm: out[n++] = make_u16_reply(a, q.command, d->alarm); break;
    case cmd::clear_alarm:
      d->alarm = 0;
      out[n++] = make_ack(a, q.command, true);
      break;
    default: break;  // not emulated: no reply, as a device that does not know the command
  }
  return n;
}

void Emulator::advance(double dt_s) {
  std::lock_guard lock(mutex_);
  constexpr double kStep_s = 5e-4;  // explicit Euler stays stable for J/b far above this step
  for (std::size_t i = 0; i < drives_.size(); ++i) {
    EmulatedDrive& d = drives_[i];
    const bool drive_current = d.enabled && d.mode == static_cast<std::uint8_t>(Mode::current) && d.alarm == 0;
    const double current_A = drive_current ? d.current_fraction * config_.current_full_scale_A : 0.0;
    double& w = omega_radps_[i];
    double left = dt_s;
    while (left > 0) {
      const double h = std::min(left, kStep_s);
      w += h * (config_.torque_constant_Nm_per_A * current_A - config_.damping_Nms * w) / config_.inertia_kgm2;
      d.position_rev += h * w / (2.0 * std::numbers::pi) * config_.gear_ratio;
      left -= h;
    }
    d.speed_rpm = w * 60.0 / (2.0 * std::numbers::pi) * config_.gear_ratio;
  }
}

void Emulator::start() {
  if (running_) return;
  fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd_ < 0) throw std::runtime_error(fmt::format("emulator: socket failed: {}", std::strerror(errno)));
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<std::uint16_t>(config_.port));
  if (::inet_pton(AF_INET, config_.host.c_str(), &addr.sin_addr) != 1) {
    ::close(fd_);
    throw std::runtime_error(fmt::format("emulator: '{}' is not an IPv4 address", config_.host));
  }
  if (::bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) < 0) {
    const int e = errno;
    ::close(fd_);
    throw std::runtime_error(fmt::format("emulator: bind {}:{} failed: {}", config_.host, config_.port,
                                         std::strerror(e)));
  }
  socklen_t len = sizeof addr;
  ::getsockname(fd_, reinterpret_cast<sockaddr*>(&addr), &len);
  port_ = ntohs(addr.sin_port);
  running_ = true;
  thread_ = std::thread([this] { serve(); });
}

void Emulator::stop() {
  if (running_.exchange(false)) {
    if (thread_.joinable()) thread_.join();
    ::close(fd_);
    fd_ = -1;
  }
  if (can_running_.exchange(false)) {
    if (can_thread_.joinable()) can_thread_.join();
    ::close(can_fd_);
    can_fd_ = -1;
  }
}

void Emulator::advance_to_now() {
  const auto now = std::chrono::steady_clock::now();
  double dt = 0;
  {
    std::lock_guard lock(mutex_);
    dt = std::min(std::chrono::duration<double>(now - last_advance_).count(), 0.1);
    last_advance_ = now;
  }
  if (dt > 0) advance(dt);
}

void Emulator::start_can(const std::string& interface_name) {
  if (can_running_) return;
  if (interface_name.empty() || interface_name.size() >= IFNAMSIZ)
    throw std::runtime_error(fmt::format("emulator: CAN interface name '{}' is empty or too long", interface_name));
  const int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0)
    throw std::runtime_error(fmt::format("emulator: CAN interface {}: socket failed: {}", interface_name,
                                         std::strerror(errno)));
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = static_cast<int>(::if_nametoindex(interface_name.c_str()));
  if (addr.can_ifindex == 0 || ::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) < 0) {
    const int e = errno;
    ::close(fd);
    throw std::runtime_error(fmt::format("emulator: CAN interface {}: cannot bind: {}", interface_name,
                                         std::strerror(e)));
  }
  can_fd_ = fd;
  can_running_ = true;
  can_thread_ = std::thread([this, fd] { serve_can(fd); });
}

void Emulator::serve_can(int fd) {
  std::array<Message, 16> replies;
  while (can_running_) {
    pollfd p{fd, POLLIN, 0};
    (void)::poll(&p, 1, 1);
    advance_to_now();
    can_frame raw{};
    // CAN_RAW does not deliver this socket's own frames back to it: only requests arrive here.
    while (::read(fd, &raw, sizeof raw) == static_cast<ssize_t>(sizeof raw)) {
      if ((raw.can_id & (CAN_ERR_FLAG | CAN_RTR_FLAG | CAN_EFF_FLAG)) != 0) continue;
      CanFrame f;
      f.id = raw.can_id & CAN_SFF_MASK;
      f.dlc = raw.can_dlc;
      std::memcpy(f.data.data(), raw.data, 8);
      Message q;
      if (from_can(f, q) != Status::ok || dropped_) continue;
      const std::size_t n = handle(q, replies);
      for (std::size_t i = 0; i < n; ++i) {
        CanFrame out;
        if (to_can(replies[i], out) != Status::ok) continue;
        can_frame w{};
        w.can_id = out.id;
        w.can_dlc = out.dlc;
        std::memcpy(w.data, out.data.data(), 8);
        (void)::write(fd, &w, sizeof w);
      }
    }
  }
}

void Emulator::serve() {
  std::uint8_t buf[1500];
  std::array<Message, 16> replies;
  while (running_) {
    pollfd p{fd_, POLLIN, 0};
    (void)::poll(&p, 1, 1);
    advance_to_now();
    if ((p.revents & POLLIN) == 0) continue;
    sockaddr_in from{};
    socklen_t from_len = sizeof from;
    const ssize_t n = ::recvfrom(fd_, buf, sizeof buf, MSG_DONTWAIT, reinterpret_cast<sockaddr*>(&from), &from_len);
    if (n <= 0) continue;
    std::size_t offset = 0;
    while (offset < static_cast<std::size_t>(n)) {
      Message q;
      std::size_t used = 0;
      Status s;
      {
        std::lock_guard lock(mutex_);
        s = parser_.parse(std::span<const std::uint8_t>(buf + offset, static_cast<std::size_t>(n) - offset), q, used);
      }
      offset += used;
      if (s != Status::ok || dropped_) continue;
      const std::size_t count = handle(q, replies);
      for (std::size_t i = 0; i < count; ++i) {
        std::uint8_t out[kEcbMaxFrame];
        std::size_t size = 0;
        const Message& r = replies[i];
        if (config_.ack_without_crc && r.length == 1) {
          const std::uint8_t frame[] = {kEcbHeader, r.address, r.command, 0x00, 0x01, r.params[0], kEcbTerminator};
          std::memcpy(out, frame, sizeof frame);
          size = sizeof frame;
        } else {
          size = encode_ecb(r, out);
          if (corrupt_crc_ && r.length > 0) out[size - 2] ^= 0xFF;
        }
        (void)::sendto(fd_, out, size, 0, reinterpret_cast<sockaddr*>(&from), from_len);
      }
    }
  }
}

}  // namespace cdcr::innfos
