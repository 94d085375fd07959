#include "drivers/tty_transport.hpp"

#include <fcntl.h>
#include <sys/ioctl.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <stdexcept>

#include <boost/asio/io_context.hpp>
#include <boost/asio/posix/stream_descriptor.hpp>
#include <fmt/format.h>

#include "drivers/detail/fd_io.hpp"
#include "drivers/port_lock.hpp"
#include "hostio/error.hpp"
#include "hostio/pty.hpp"

namespace drivers {

struct TtyTransport::Impl {
  boost::asio::io_context io;
  boost::asio::posix::stream_descriptor descriptor{io};
  PortLock lock;           // one rig process per tty (port_lock.hpp); not for adopted descriptors
  bool exclusive = false;  // we set TIOCEXCL and clear it again on close
  int fd() const { return descriptor.is_open() ? const_cast<Impl*>(this)->descriptor.native_handle() : -1; }
};

std::string make_tty_raw(int fd, unsigned baud) {
  try {
    hostio::make_raw(fd, baud, "");
  } catch (const hostio::Error& e) {
    return e.operation() + ": " + detail::errno_text(e.errno_value());  // the caller names the tty
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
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
