#include "drivers/tcp_transport.hpp"

#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <fmt/format.h>

#include "drivers/detail/fd_io.hpp"
#include "drivers/port_lock.hpp"
#include "hostio/tcp.hpp"

namespace drivers {

namespace asio = boost::asio;
using asio::ip::tcp;

struct TcpTransport::Impl {
  asio::io_context io;
  tcp::socket socket{io};
  PortLock lock;  // one rig process per exported port (port_lock.hpp)
  int fd() { return socket.is_open() ? socket.native_handle() : -1; }
};

TcpTransport::TcpTransport(std::string host, std::string port, int connect_timeout_ms)
    : host_(std::move(host)), port_(std::move(port)), connect_timeout_ms_(connect_timeout_ms),
      impl_(std::make_unique<Impl>()) {}

TcpTransport::~TcpTransport() { close(); }

OpenResult TcpTransport::open() {
  if (is_open()) return {};
  const std::string url = describe();
  // Locked before connecting: a second connection can disturb the first (ser2net's kickolduser).
  auto lock = PortLock::acquire(network_lock_key(host_, port_), hostio::join_host_port(host_, port_));
  if (!lock) return unexpected(lock.error());
  const boost::system::error_code result =
      hostio::tcp_connect(impl_->io, impl_->socket, host_, port_, std::chrono::milliseconds(connect_timeout_ms_));
  if (result == asio::error::timed_out)
    return unexpected(make_error(ErrorKind::timeout,
                                 fmt::format("cannot connect to {}: no answer within {} ms", url, connect_timeout_ms_)));
  if (result) {
    const ErrorKind kind = (result == asio::error::host_not_found || result == asio::error::connection_refused)
                               ? ErrorKind::not_found
                               : ErrorKind::io;
    return unexpected(make_error(kind, fmt::format("cannot connect to {}: {}", url, result.message())));
  }
  boost::system::error_code ec;
  impl_->socket.non_blocking(true, ec);
  if (ec) {
    impl_->socket.close(ec);
    return unexpected(make_error(ErrorKind::io, fmt::format("{}: cannot set non-blocking", url)));
  }
  impl_->lock = std::move(*lock);
  return {};
}

void TcpTransport::close() noexcept {
  if (!impl_ || !impl_->socket.is_open()) return;
  boost::system::error_code ec;
  impl_->socket.shutdown(tcp::socket::shutdown_both, ec);
  impl_->socket.close(ec);
  impl_->lock.release();
}

bool TcpTransport::is_open() const noexcept { return impl_ && impl_->socket.is_open(); }

IoResult TcpTransport::write(std::span<const std::uint8_t> bytes, int timeout_ms) {
  return detail::fd_write(impl_->fd(), bytes, timeout_ms, /*is_socket=*/true);
}

IoResult TcpTransport::read(std::span<std::uint8_t> buffer, int timeout_ms) {
  return detail::fd_read(impl_->fd(), buffer, timeout_ms);
}

std::string TcpTransport::describe() const { return "tcp://" + hostio::join_host_port(host_, port_); }

}  // namespace drivers
