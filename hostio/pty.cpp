#include "hostio/pty.hpp"

#include <fcntl.h>
#include <stdlib.h>
#include <sys/ioctl.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <stdexcept>

#include "hostio/error.hpp"

namespace hostio {
namespace {

using Clock = std::chrono::steady_clock;

speed_t speed_constant(unsigned baud) {
  switch (baud) {
    case 1200: return B1200;
    case 2400: return B2400;
    case 4800: return B4800;
    case 9600: return B9600;
    case 19200: return B19200;
    case 38400: return B38400;
    case 57600: return B57600;
    case 115200: return B115200;
    case 230400: return B230400;
    case 460800: return B460800;
    case 921600: return B921600;
    case 1000000: return B1000000;
    case 2000000: return B2000000;
    default: throw std::invalid_argument("unsupported baud rate " + std::to_string(baud));
  }
}

}  // namespace

Fd& Fd::operator=(Fd&& o) noexcept {
  if (this != &o) {
    reset();
    fd_ = o.release();
  }
  return *this;
}

int Fd::release() noexcept {
  const int fd = fd_;
  fd_ = -1;
  return fd;
}

void Fd::reset() noexcept {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

void make_raw(int fd, std::optional<unsigned> baud, const std::string& what) {
  const speed_t speed = baud ? speed_constant(*baud) : B0;
  const std::string of = what.empty() ? std::string() : " " + what;
  termios tio{};
  if (::tcgetattr(fd, &tio) != 0) throw Error(errno, "tcgetattr" + of);
  ::cfmakeraw(&tio);
  tio.c_cflag |= CLOCAL | CREAD;
  tio.c_cflag &= ~static_cast<tcflag_t>(CSTOPB | PARENB | CRTSCTS);
  tio.c_cc[VMIN] = 1;
  tio.c_cc[VTIME] = 0;
  if (baud) {
    ::cfsetispeed(&tio, speed);
    ::cfsetospeed(&tio, speed);
  }
  if (::tcsetattr(fd, TCSANOW, &tio) != 0) throw Error(errno, "tcsetattr" + of);
}

Pty open_pty(std::optional<unsigned> slave_baud) {
  Pty pty;
  pty.master = Fd(::posix_openpt(O_RDWR | O_NOCTTY | O_CLOEXEC));
  if (!pty.master) throw Error(errno, "posix_openpt");
  if (::grantpt(pty.master.get()) != 0) throw Error(errno, "grantpt");
  if (::unlockpt(pty.master.get()) != 0) throw Error(errno, "unlockpt");
  char name[256] = {};
  if (const int rc = ::ptsname_r(pty.master.get(), name, sizeof name); rc != 0) throw Error(rc, "ptsname_r");
  pty.slave_path = name;
  pty.slave = Fd(::open(name, O_RDWR | O_NOCTTY | O_CLOEXEC));
  if (!pty.slave) throw Error(errno, std::string("open ") + name);
  // The slave's line discipline is what a client sees: raw, so a client that does not configure
  // the port still gets the bytes unchanged and no echo (a client may apply its own settings).
  make_raw(pty.slave.get(), slave_baud, name);
  make_raw(pty.master.get(), std::nullopt, std::string("pty master of ") + name);
  return pty;
}

void wait_drained(int slave_fd, std::chrono::milliseconds limit) {
  const auto deadline = Clock::now() + limit;
  auto empty_since = Clock::now();
  while (Clock::now() < deadline) {
    int unread = 0;
    if (::ioctl(slave_fd, FIONREAD, &unread) != 0) return;
    const auto now = Clock::now();
    if (unread > 0) {
      empty_since = now;
    } else if (now - empty_since >= std::chrono::milliseconds(50)) {
      return;
    }
    ::usleep(1000);
  }
}

}  // namespace hostio
