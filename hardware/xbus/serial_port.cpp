#include "hardware/xbus/serial_port.hpp"

#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <system_error>
#include <utility>

namespace cdcr::xbus {
namespace {

speed_t speed_of(std::uint32_t baud) noexcept {
  switch (baud) {
    case 50: return B50;
    case 75: return B75;
    case 110: return B110;
    case 134: return B134;
    case 150: return B150;
    case 200: return B200;
    case 300: return B300;
    case 600: return B600;
    case 1200: return B1200;
    case 1800: return B1800;
    case 2400: return B2400;
    case 4800: return B4800;
    case 9600: return B9600;
    case 19200: return B19200;
    case 38400: return B38400;
    case 57600: return B57600;
    case 115200: return B115200;
    case 230400: return B230400;
    case 460800: return B460800;
    case 500000: return B500000;
    case 576000: return B576000;
    case 921600: return B921600;
    case 1000000: return B1000000;
    case 1152000: return B1152000;
    case 1500000: return B1500000;
    case 2000000: return B2000000;
    case 2500000: return B2500000;
    case 3000000: return B3000000;
    case 3500000: return B3500000;
    case 4000000: return B4000000;
    default: return B0;
  }
}

bool gone_errno(int e) noexcept { return e == EIO || e == ENXIO || e == ENODEV; }

int remaining_ms(std::chrono::steady_clock::time_point end) noexcept {
  const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(end - std::chrono::steady_clock::now());
  // Round up so that a sub-millisecond remainder still polls once.
  return left.count() <= 0 ? 0 : static_cast<int>(left.count()) + 1;
}

}  // namespace

const char* to_string(IoStatus status) noexcept {
  switch (status) {
    case IoStatus::kOk: return "ok";
    case IoStatus::kTimeout: return "timeout";
    case IoStatus::kDeviceGone: return "device gone";
    case IoStatus::kError: return "error";
  }
  return "?";
}

bool is_supported_baud_rate(std::uint32_t baud) noexcept { return speed_of(baud) != B0; }

SerialPort::SerialPort(std::string path, std::uint32_t baud) : path_(std::move(path)), baud_(baud) {
  const speed_t speed = speed_of(baud);
  if (speed == B0)
    throw std::invalid_argument("serial port " + path_ + ": baud rate " + std::to_string(baud) +
                                " is not a termios rate (50 ... 4000000, e.g. 115200, 921600, 2000000)");
  fd_ = ::open(path_.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd_ < 0) throw std::system_error(errno, std::generic_category(), "serial port " + path_ + ": open");
  termios tio{};
  if (::tcgetattr(fd_, &tio) != 0) {
    const int e = errno;
    close();
    throw std::system_error(e, std::generic_category(), "serial port " + path_ + ": tcgetattr");
  }
  ::cfmakeraw(&tio);                       // 8 bits, no parity, no echo, no line editing
  tio.c_cflag &= ~static_cast<tcflag_t>(CSTOPB | CRTSCTS | PARENB);   // 1 stop bit, no RTS/CTS
  tio.c_cflag |= CLOCAL | CREAD | CS8;
  tio.c_iflag &= ~static_cast<tcflag_t>(IXON | IXOFF | IXANY);         // no XON/XOFF
  tio.c_cc[VMIN] = 0;
  tio.c_cc[VTIME] = 0;
  if (::cfsetispeed(&tio, speed) != 0 || ::cfsetospeed(&tio, speed) != 0 || ::tcsetattr(fd_, TCSANOW, &tio) != 0) {
    const int e = errno;
    close();
    throw std::system_error(e, std::generic_category(), "serial port " + path_ + ": setting raw 8N1 at " +
                                                            std::to_string(baud));
  }
}

SerialPort::~SerialPort() { close(); }

SerialPort::SerialPort(SerialPort&& other) noexcept
    : path_(std::move(other.path_)), baud_(other.baud_), fd_(std::exchange(other.fd_, -1)),
      last_errno_(other.last_errno_) {}

SerialPort& SerialPort::operator=(SerialPort&& other) noexcept {
  if (this != &other) {
    close();
    path_ = std::move(other.path_);
    baud_ = other.baud_;
    fd_ = std::exchange(other.fd_, -1);
    last_errno_ = other.last_errno_;
  }
  return *this;
}

void SerialPort::close() noexcept {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

std::string SerialPort::last_error() const { return path_ + ": " + std::strerror(last_errno_); }

void SerialPort::discard_input() noexcept {
  if (fd_ >= 0) ::tcflush(fd_, TCIFLUSH);
}

IoStatus SerialPort::read(std::uint8_t* buffer, std::size_t capacity, std::chrono::nanoseconds timeout,
                          std::size_t& received) noexcept {
  received = 0;
  if (fd_ < 0) {
    last_errno_ = EBADF;
    return IoStatus::kError;
  }
  const auto end = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    pollfd pfd{fd_, POLLIN, 0};
    const int r = ::poll(&pfd, 1, remaining_ms(end));
    if (r < 0) {
      if (errno == EINTR) continue;
      last_errno_ = errno;
      return IoStatus::kError;
    }
    if (r == 0) return IoStatus::kTimeout;
    if (pfd.revents & POLLIN) {
      const ssize_t n = ::read(fd_, buffer, capacity);
      if (n > 0) {
        received = static_cast<std::size_t>(n);
        return IoStatus::kOk;
      }
      if (n == 0) {   // end of file on a tty: the other side is gone
        last_errno_ = EIO;
        return IoStatus::kDeviceGone;
      }
      if (errno == EINTR || errno == EAGAIN) continue;
      last_errno_ = errno;
      return gone_errno(errno) ? IoStatus::kDeviceGone : IoStatus::kError;
    }
    if (pfd.revents & (POLLHUP | POLLERR | POLLNVAL)) {
      last_errno_ = (pfd.revents & POLLNVAL) ? EBADF : EIO;
      return (pfd.revents & POLLNVAL) ? IoStatus::kError : IoStatus::kDeviceGone;
    }
  }
}

IoStatus SerialPort::write_all(const std::uint8_t* data, std::size_t size, std::chrono::nanoseconds timeout) noexcept {
  if (fd_ < 0) {
    last_errno_ = EBADF;
    return IoStatus::kError;
  }
  const auto end = std::chrono::steady_clock::now() + timeout;
  std::size_t done = 0;
  while (done < size) {
    const ssize_t n = ::write(fd_, data + done, size - done);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && errno != EAGAIN) {
      last_errno_ = errno;
      return gone_errno(errno) ? IoStatus::kDeviceGone : IoStatus::kError;
    }
    pollfd pfd{fd_, POLLOUT, 0};
    const int r = ::poll(&pfd, 1, remaining_ms(end));
    if (r == 0) return IoStatus::kTimeout;
    if (r < 0 && errno != EINTR) {
      last_errno_ = errno;
      return IoStatus::kError;
    }
    if (r > 0 && (pfd.revents & (POLLHUP | POLLERR))) {
      last_errno_ = EIO;
      return IoStatus::kDeviceGone;
    }
  }
  return IoStatus::kOk;
}

}  // namespace cdcr::xbus
