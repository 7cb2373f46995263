#include "hardware/innfos/transport.hpp"

#include <cerrno>
#include <cstring>
#include <stdexcept>

#include <fcntl.h>
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <netdb.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

namespace cdcr::innfos {

namespace {
// Waits for `fd` to be readable: 1 readable, 0 timeout, -1 error.
int wait_readable(int fd, std::chrono::nanoseconds timeout) noexcept {
  pollfd p{fd, POLLIN, 0};
  const auto ns = timeout.count() < 0 ? 0 : timeout.count();
  const timespec ts{static_cast<time_t>(ns / 1'000'000'000), static_cast<long>(ns % 1'000'000'000)};
  for (;;) {
    const int r = ::ppoll(&p, 1, &ts, nullptr);
    if (r < 0 && errno == EINTR) continue;  // the remaining time is not tracked: a signal is rare here
    if (r < 0) return -1;
    return r > 0 ? 1 : 0;
  }
}

std::string errno_text(int e) { return fmt::format("{} (errno {})", std::strerror(e), e); }
}  // namespace

Status Transport::wait_for_input(int fd, std::chrono::steady_clock::time_point deadline) noexcept {
  const auto left = deadline - std::chrono::steady_clock::now();
  if (left <= std::chrono::nanoseconds::zero()) return Status::timeout;
  const int r = wait_readable(fd, left);
  if (r < 0) {
    ++counters_.receive_errors;
    return Status::error;
  }
  return r == 0 ? Status::timeout : Status::ok;
}

// ---------------------------------------------------------------- SocketCAN

SocketCanTransport::SocketCanTransport(const std::string& interface_name) : name_("socketcan " + interface_name) {
  if (interface_name.empty() || interface_name.size() >= IFNAMSIZ)
    throw std::runtime_error(fmt::format("CAN interface name '{}' is empty or longer than {}", interface_name,
                                         IFNAMSIZ - 1));
  fd_ = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd_ < 0)
    throw std::runtime_error(fmt::format("CAN interface {}: socket(PF_CAN) failed: {}", interface_name,
                                         errno_text(errno)));
  ifreq ifr{};
  std::strncpy(ifr.ifr_name, interface_name.c_str(), IFNAMSIZ - 1);
  if (::ioctl(fd_, SIOCGIFINDEX, &ifr) < 0) {
    const int e = errno;
    ::close(fd_);
    throw std::runtime_error(fmt::format("CAN interface {}: not found: {}", interface_name, errno_text(e)));
  }
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = ifr.ifr_ifindex;
  if (::bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) < 0) {
    const int e = errno;
    ::close(fd_);
    throw std::runtime_error(fmt::format("CAN interface {}: bind failed: {}", interface_name, errno_text(e)));
  }
}

SocketCanTransport::~SocketCanTransport() {
  if (fd_ >= 0) ::close(fd_);
}

Status SocketCanTransport::send(const Message& m) noexcept {
  CanFrame f;
  if (to_can(m, f) != Status::ok) {
    ++counters_.send_errors;
    return Status::bad_length;
  }
  can_frame raw{};
  raw.can_id = f.id;
  raw.can_dlc = f.dlc;
  std::memcpy(raw.data, f.data.data(), 8);
  const ssize_t n = ::write(fd_, &raw, sizeof raw);
  if (n != static_cast<ssize_t>(sizeof raw)) {
    ++counters_.send_errors;  // ENOBUFS: the bus is saturated or down
    return Status::error;
  }
  ++counters_.sent;
  return Status::ok;
}

Status SocketCanTransport::receive(Message& m, std::chrono::nanoseconds timeout) noexcept {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    can_frame raw{};
    const ssize_t n = ::read(fd_, &raw, sizeof raw);
    if (n == static_cast<ssize_t>(sizeof raw)) {
      // Error, remote and extended frames are not replies of the drives.
      if ((raw.can_id & (CAN_ERR_FLAG | CAN_RTR_FLAG | CAN_EFF_FLAG)) != 0) {
        ++counters_.bad_frames;
        continue;
      }
      CanFrame f;
      f.id = raw.can_id & CAN_SFF_MASK;
      f.dlc = raw.can_dlc;
      std::memcpy(f.data.data(), raw.data, 8);
      if (from_can(f, m) != Status::ok) {
        ++counters_.bad_frames;
        continue;
      }
      ++counters_.received;
      return Status::ok;
    }
    if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) {
      ++counters_.receive_errors;
      return Status::error;
    }
    if (const Status waited = wait_for_input(fd_, deadline); waited != Status::ok) return waited;
  }
}

// ---------------------------------------------------------------- ECB over UDP

EcbUdpTransport::EcbUdpTransport(const std::string& host, int port, double handshake_timeout_s, bool require_crc)
    : name_(fmt::format("ECB gateway {}:{}", host, port)), parser_(require_crc) {
  if (port < 1 || port > 65535) throw std::runtime_error(fmt::format("{}: port outside [1, 65535]", name_));
  addrinfo hints{};
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_DGRAM;
  addrinfo* res = nullptr;
  const std::string port_text = std::to_string(port);
  if (const int r = ::getaddrinfo(host.c_str(), port_text.c_str(), &hints, &res); r != 0 || res == nullptr)
    throw std::runtime_error(fmt::format("{}: cannot resolve the host: {}", name_, ::gai_strerror(r)));
  fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd_ < 0) {
    ::freeaddrinfo(res);
    throw std::runtime_error(fmt::format("{}: socket failed: {}", name_, errno_text(errno)));
  }
  // connect(): send() goes to the gateway and only its datagrams are received.
  const int c = ::connect(fd_, res->ai_addr, res->ai_addrlen);
  const int ce = errno;
  ::freeaddrinfo(res);
  if (c < 0) {
    ::close(fd_);
    throw std::runtime_error(fmt::format("{}: connect failed: {}", name_, errno_text(ce)));
  }
  Message reply;
  const Status s = transact(*this, make_ecb_handshake(), reply, handshake_timeout_s);
  if (s != Status::ok || reply.length != 1 || reply.params[0] != 0x01) {
    ::close(fd_);
    throw std::runtime_error(fmt::format(
        "{}: the gateway did not answer the handshake (EE 00 44 00 00 ED) within {} s ({}); check the "
        "cabling, the gateway's power and that this host is on its subnet", name_, handshake_timeout_s,
        s == Status::ok ? "reply was not 0x01" : to_string(s)));
  }
}

EcbUdpTransport::~EcbUdpTransport() {
  if (fd_ >= 0) ::close(fd_);
}

Status EcbUdpTransport::send(const Message& m) noexcept {
  std::uint8_t buf[kEcbMaxFrame];
  const std::size_t n = encode_ecb(m, buf);
  if (n == 0) {
    ++counters_.send_errors;
    return Status::bad_length;
  }
  if (::send(fd_, buf, n, MSG_NOSIGNAL) != static_cast<ssize_t>(n)) {
    ++counters_.send_errors;
    return Status::error;
  }
  ++counters_.sent;
  return Status::ok;
}

Status EcbUdpTransport::receive(Message& m, std::chrono::nanoseconds timeout) noexcept {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    while (datagram_offset_ < datagram_size_) {
      std::size_t used = 0;
      const Status s = parser_.parse(std::span<const std::uint8_t>(datagram_ + datagram_offset_,
                                                                   datagram_size_ - datagram_offset_), m, used);
      datagram_offset_ += used;
      if (s == Status::ok) {
        ++counters_.received;
        return Status::ok;
      }
      ++counters_.bad_frames;
    }
    const ssize_t n = ::recv(fd_, datagram_, sizeof datagram_, 0);
    if (n > 0) {
      datagram_size_ = static_cast<std::size_t>(n);
      datagram_offset_ = 0;
      continue;
    }
    // ECONNREFUSED: an ICMP "port unreachable" from an earlier send (nothing listens): like no answer.
    if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR && errno != ECONNREFUSED) {
      ++counters_.receive_errors;
      return Status::error;
    }
    if (const Status waited = wait_for_input(fd_, deadline); waited != Status::ok) return waited;
  }
}

Status transact(Transport& t, const Message& request, Message& reply, double timeout_s,
                std::uint64_t* skipped) noexcept {
  if (const Status s = t.send(request); s != Status::ok) return s;
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::nanoseconds(static_cast<std::int64_t>(timeout_s * 1e9));
  for (;;) {
    const auto left = deadline - std::chrono::steady_clock::now();
    if (left <= std::chrono::nanoseconds::zero()) return Status::timeout;
    const Status s = t.receive(reply, left);
    if (s != Status::ok) return s;
    if (reply.address == request.address && reply.command == request.command) return Status::ok;
    if (skipped != nullptr) ++*skipped;
  }
}

}  // namespace cdcr::innfos
