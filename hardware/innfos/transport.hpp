#pragma once
/// @file
/// Transports of INNFOS messages: SocketCAN (a raw PF_CAN socket) and the ECB Ethernet gateway (UDP).
/// send/receive are noexcept and allocation-free; constructors (not RT) throw std::runtime_error naming
/// the interface or the gateway and the errno text.

#include <chrono>
#include <cstdint>
#include <string>

#include "hardware/innfos/ecb_frame.hpp"
#include "hardware/innfos/innfos_protocol.hpp"

namespace cdcr::innfos {

/// A message link to the drives.
class Transport {
 public:
  struct Counters {
    std::uint64_t sent = 0;
    std::uint64_t received = 0;
    std::uint64_t send_errors = 0;
    std::uint64_t receive_errors = 0;
    std::uint64_t bad_frames = 0;   ///< rejected by the framing (CRC, terminator, length, CAN id)
  };
  virtual ~Transport() = default;
  /// ok, or error (the socket refused it; counted).
  virtual Status send(const Message& m) noexcept = 0;
  /// Waits up to `timeout` (0: does not block) for one message: ok, timeout, or error (bad frames are
  /// counted and skipped, so they do not end the wait early).
  virtual Status receive(Message& m, std::chrono::nanoseconds timeout) noexcept = 0;
  /// The descriptor to wait on (readable when a message may be there).
  virtual int poll_fd() const noexcept = 0;
  virtual const std::string& describe() const noexcept = 0;
  const Counters& counters() const noexcept { return counters_; }

 protected:
  /// ok when `fd` is readable before `deadline`, else timeout, or error (counted).
  Status wait_for_input(int fd, std::chrono::steady_clock::time_point deadline) noexcept;
  Counters counters_;
};

/// A raw CAN socket bound to an interface (can0, vcan0, ...). 1 Mbit/s is set on the interface, not here.
class SocketCanTransport final : public Transport {
 public:
  explicit SocketCanTransport(const std::string& interface_name);
  ~SocketCanTransport() override;
  SocketCanTransport(const SocketCanTransport&) = delete;
  SocketCanTransport& operator=(const SocketCanTransport&) = delete;
  Status send(const Message& m) noexcept override;
  Status receive(Message& m, std::chrono::nanoseconds timeout) noexcept override;
  int poll_fd() const noexcept override { return fd_; }
  const std::string& describe() const noexcept override { return name_; }

 private:
  int fd_ = -1;
  std::string name_;
};

/// UDP to the ECB gateway (factory default 192.168.1.30:2000). The constructor does the handshake
/// (EE 00 44 00 00 ED, reply data 0x01) and throws if the gateway does not answer within the timeout.
class EcbUdpTransport final : public Transport {
 public:
  EcbUdpTransport(const std::string& host, int port, double handshake_timeout_s, bool require_crc = false);
  ~EcbUdpTransport() override;
  EcbUdpTransport(const EcbUdpTransport&) = delete;
  EcbUdpTransport& operator=(const EcbUdpTransport&) = delete;
  Status send(const Message& m) noexcept override;
  Status receive(Message& m, std::chrono::nanoseconds timeout) noexcept override;
  int poll_fd() const noexcept override { return fd_; }
  const std::string& describe() const noexcept override { return name_; }
  const EcbParser::Counters& framing() const noexcept { return parser_.counters(); }

 private:
  int fd_ = -1;
  std::string name_;
  EcbParser parser_;
  std::uint8_t datagram_[1500]{};
  std::size_t datagram_size_ = 0;
  std::size_t datagram_offset_ = 0;
};

/// Not RT: sends `request` and waits up to timeout_s for the reply of the same address and command (replies
/// to anything else are skipped and counted in `skipped`). Returns ok, timeout or error.
Status transact(Transport& t, const Message& request, Message& reply, double timeout_s,
                std::uint64_t* skipped = nullptr) noexcept;

}  // namespace cdcr::innfos
