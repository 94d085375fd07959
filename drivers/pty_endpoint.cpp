#include "drivers/pty_endpoint.hpp"

#include <unistd.h>

#include <fmt/format.h>

#include "drivers/detail/fd_io.hpp"
#include "hostio/error.hpp"
#include "hostio/pty.hpp"

namespace drivers {

PtyEndpoint::~PtyEndpoint() { close(); }

OpenResult PtyEndpoint::open() {
  if (is_open()) return {};
  hostio::Pty pty;
  try {
    // Raw on the slave side too: the line discipline lives there. A client re-applies its own settings.
    pty = hostio::open_pty(115200);
  } catch (const hostio::Error& e) {
    return unexpected(make_error(ErrorKind::io, fmt::format("creating a pty: {}: {}", e.operation(), detail::errno_text(e.errno_value()))));
  }
  slave_keepalive_fd_ = pty.slave.release();
  slave_path_ = pty.slave_path;
  master_ = TtyTransport::from_fd(pty.master.release(), fmt::format("pty master of {}", slave_path_), /*make_raw=*/false);
  return {};
}

void PtyEndpoint::close() noexcept {
  if (master_) master_->close();
  master_.reset();
  if (slave_keepalive_fd_ >= 0) ::close(slave_keepalive_fd_);
  slave_keepalive_fd_ = -1;
}

bool PtyEndpoint::is_open() const noexcept { return master_ && master_->is_open(); }

IoResult PtyEndpoint::write(std::span<const std::uint8_t> bytes, int timeout_ms) {
  if (!master_) return IoResult::error("pty not open");
  return master_->write(bytes, timeout_ms);
}

IoResult PtyEndpoint::read(std::span<std::uint8_t> buffer, int timeout_ms) {
  if (!master_) return IoResult::error("pty not open");
  return master_->read(buffer, timeout_ms);
}

std::string PtyEndpoint::describe() const { return fmt::format("pty {} (created here)", slave_path_); }

}  // namespace drivers
