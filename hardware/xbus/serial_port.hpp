#pragma once
/// @file
/// A POSIX serial port (termios): raw 8N1, no flow control, one of the baud rates termios knows.

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <string>

namespace cdcr::xbus {

/// Outcome of a read or write.
enum class IoStatus : std::uint8_t {
  kOk = 0,
  kTimeout,      ///< nothing arrived (or could be written) within the timeout
  kDeviceGone,   ///< EIO / ENXIO / ENODEV / POLLHUP: unplugged, or the other end of a pty closed
  kError,        ///< any other errno (see SerialPort::last_errno)
};
const char* to_string(IoStatus status) noexcept;

/// True when `baud` is one of the termios rates (50 ... 4000000).
bool is_supported_baud_rate(std::uint32_t baud) noexcept;

/// An open serial device. Not copyable; movable.
class SerialPort {
 public:
  /// Opens `path` (a symlink is followed), raw 8N1, no flow control, at `baud`. Throws
  /// std::invalid_argument naming the rate when termios has no such rate, std::system_error naming
  /// the path and the errno text when open or tcsetattr fails.
  SerialPort(std::string path, std::uint32_t baud);
  ~SerialPort();
  SerialPort(SerialPort&& other) noexcept;
  SerialPort& operator=(SerialPort&& other) noexcept;
  SerialPort(const SerialPort&) = delete;
  SerialPort& operator=(const SerialPort&) = delete;

  /// Waits up to `timeout` for bytes, then reads what is there (at most `capacity`). kOk with
  /// `received` > 0, kTimeout, kDeviceGone or kError. noexcept, no allocation.
  IoStatus read(std::uint8_t* buffer, std::size_t capacity, std::chrono::nanoseconds timeout,
                std::size_t& received) noexcept;
  /// Writes all `size` bytes, waiting at most `timeout` in total. noexcept, no allocation.
  IoStatus write_all(const std::uint8_t* data, std::size_t size, std::chrono::nanoseconds timeout) noexcept;
  /// Drops unread input (tcflush).
  void discard_input() noexcept;

  const std::string& path() const noexcept { return path_; }
  std::uint32_t baud() const noexcept { return baud_; }
  /// errno of the last kError / kDeviceGone.
  int last_errno() const noexcept { return last_errno_; }
  /// "path: <errno text>" of the last failure.
  std::string last_error() const;
  bool is_open() const noexcept { return fd_ >= 0; }
  void close() noexcept;

 private:
  std::string path_;
  std::uint32_t baud_ = 0;
  int fd_ = -1;
  int last_errno_ = 0;
};

}  // namespace cdcr::xbus
