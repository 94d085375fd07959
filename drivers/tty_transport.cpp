#include "drivers/tty_transport.hpp"

#include <fcntl.h>
#include <sys/ioctl.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>

#include <boost/asio/io_context.hpp>
#include <boost/asio/posix/stream_descriptor.hpp>
#include <fmt/format.h>

#include "drivers/detail/fd_io.hpp"
#include "drivers/port_lock.hpp"

namespace drivers {

struct TtyTransport::Impl {
  boost::asio::io_context io;
  boost::asio::posix::stream_descriptor descriptor{io};
  PortLock lock;           // one rig process per tty (port_lock.hpp); not for adopted descriptors
  bool exclusive = false;  // we set TIOCEXCL and clear it again on close
  int fd() const { return descriptor.is_open() ? const_cast<Impl*>(this)->descriptor.native_handle() : -1; }
};

namespace {
speed_t to_speed(unsigned baud, bool& ok) {
  ok = true;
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
    default: ok = false; return B115200;
  }
}
}  // namespace

std::string make_tty_raw(int fd, unsigned baud) {
  termios tio{};
  if (::tcgetattr(fd, &tio) != 0) return "tcgetattr: " + detail::errno_text(errno);
  ::cfmakeraw(&tio);
  tio.c_cflag |= CLOCAL | CREAD;
  tio.c_cflag &= ~static_cast<tcflag_t>(CSTOPB | PARENB | CRTSCTS);
  tio.c_cc[VMIN] = 1;
  tio.c_cc[VTIME] = 0;
  bool ok = false;
  const speed_t speed = to_speed(baud, ok);
  if (!ok) return fmt::format("unsupported baud rate {}", baud);
  ::cfsetispeed(&tio, speed);
  ::cfsetospeed(&tio, speed);
  if (::tcsetattr(fd, TCSANOW, &tio) != 0) return "tcsetattr: " + detail::errno_text(errno);
  return {};
}

TtyTransport::TtyTransport(std::string path, TtySettings settings)
    : path_(std::move(path)), settings_(settings), impl_(std::make_unique<Impl>()) {}

TtyTransport::~TtyTransport() { close(); }

std::unique_ptr<TtyTransport> TtyTransport::from_fd(int fd, std::string label, bool make_raw) {
  auto t = std::make_unique<TtyTransport>(std::move(label));
  if (make_raw) (void)make_tty_raw(fd, t->settings_.baud);
  const int flags = ::fcntl(fd, F_GETFL);
  if (flags >= 0) (void)::fcntl(fd, F_SETFL, flags | O_NONBLOCK);
  t->impl_->descriptor.assign(fd);
  return t;
}

OpenResult TtyTransport::open() {
  if (is_open()) return {};
  // The lock comes before open(2): opening a tty can already disturb a board in use (DTR).
  auto lock = PortLock::acquire(device_lock_key(path_), path_);
  if (!lock) return unexpected(lock.error());
  const int fd = ::open(path_.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    const int err = errno;
    if (err == EBUSY)
      return unexpected(make_busy_error(
          fmt::format("cannot open tty {}: {}: another program has it open exclusively (TIOCEXCL)", path_,
                      detail::errno_text(err)),
          0));
    const ErrorKind kind = err == ENOENT ? ErrorKind::not_found
                           : (err == EACCES || err == EPERM) ? ErrorKind::permission
                                                             : ErrorKind::io;
    return unexpected(make_error(kind, fmt::format("cannot open tty {}: {}", path_, detail::errno_text(err))));
  }
  if (!::isatty(fd)) {
    ::close(fd);
    return unexpected(make_error(ErrorKind::bad_config, fmt::format("{} is not a tty", path_)));
  }
  // Exclusive: any further open(2) of this tty fails with EBUSY (except for root), whatever
  // program or user tries - the lock file only stops other rig processes of this user.
  if (::ioctl(fd, TIOCEXCL) != 0) {
    const int err = errno;
    ::close(fd);
    return unexpected(make_error(ErrorKind::io, fmt::format("tty {}: TIOCEXCL: {}", path_, detail::errno_text(err))));
  }
  auto fail = [&](ErrorKind kind, std::string message) -> OpenResult {
    ::ioctl(fd, TIOCNXCL);
    ::close(fd);
    return unexpected(make_error(kind, std::move(message)));
  };
  if (const std::string why = make_tty_raw(fd, settings_.baud); !why.empty())
    return fail(ErrorKind::bad_config, fmt::format("cannot configure tty {}: {}", path_, why));
  ::tcflush(fd, TCIOFLUSH);  // stale bytes from before we opened are not ours
  boost::system::error_code ec;
  impl_->descriptor.assign(fd, ec);
  if (ec) return fail(ErrorKind::io, fmt::format("cannot adopt tty {}: {}", path_, ec.message()));
  impl_->exclusive = true;
  impl_->lock = std::move(*lock);
  return {};
}

void TtyTransport::close() noexcept {
  if (!impl_ || !impl_->descriptor.is_open()) return;
  // The flag belongs to the tty, not to our descriptor: it outlives our close while anyone else
  // keeps the tty open (the emulator holds its own pty slave), so clear it first.
  if (impl_->exclusive) ::ioctl(impl_->descriptor.native_handle(), TIOCNXCL);
  impl_->exclusive = false;
  boost::system::error_code ec;
  impl_->descriptor.close(ec);
  impl_->lock.release();
}

bool TtyTransport::is_open() const noexcept { return impl_ && impl_->descriptor.is_open(); }

IoResult TtyTransport::write(std::span<const std::uint8_t> bytes, int timeout_ms) {
  return detail::fd_write(impl_->fd(), bytes, timeout_ms);
}

IoResult TtyTransport::read(std::span<std::uint8_t> buffer, int timeout_ms) {
  return detail::fd_read(impl_->fd(), buffer, timeout_ms);
}

std::string TtyTransport::describe() const { return fmt::format("tty {} @{}", path_, settings_.baud); }

}  // namespace drivers
