#include "drivers/tcp_transport.hpp"

#include <boost/asio/connect.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <fmt/format.h>

#include "drivers/detail/fd_io.hpp"
#include "drivers/port_lock.hpp"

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
  // Locked before connecting: a second connection can disturb the first (ser2net's kickolduser).
  auto lock = PortLock::acquire(network_lock_key(host_, port_), fmt::format("{}:{}", host_, port_));
  if (!lock) return unexpected(lock.error());
  auto& io = impl_->io;
  io.restart();
  boost::system::error_code result = asio::error::would_block;
  tcp::resolver resolver(io);
  tcp::resolver::results_type endpoints;
  resolver.async_resolve(host_, port_, [&](const boost::system::error_code& ec, tcp::resolver::results_type r) {
    if (ec) {
      result = ec;
      return;
    }
    endpoints = std::move(r);
    asio::async_connect(impl_->socket, endpoints,
                        [&](const boost::system::error_code& ec2, const tcp::endpoint&) { result = ec2; });
  });
  io.run_for(std::chrono::milliseconds(connect_timeout_ms_));
  if (result == asio::error::would_block) {
    boost::system::error_code ignored;
    impl_->socket.close(ignored);
    resolver.cancel();
    io.restart();
    io.poll();  // let the cancelled handlers run before locals go away
    return unexpected(make_error(ErrorKind::timeout, fmt::format("cannot connect to tcp://{}:{}: no answer within {} ms",
                                                                 host_, port_, connect_timeout_ms_)));
  }
  if (result) {
    boost::system::error_code ignored;
    impl_->socket.close(ignored);
    const ErrorKind kind = (result == asio::error::host_not_found || result == asio::error::connection_refused)
                               ? ErrorKind::not_found
                               : ErrorKind::io;
    return unexpected(make_error(kind, fmt::format("cannot connect to tcp://{}:{}: {}", host_, port_, result.message())));
  }
  boost::system::error_code ec;
  impl_->socket.set_option(tcp::no_delay(true), ec);  // frames are small and latency matters
  impl_->socket.non_blocking(true, ec);
  if (ec) {
    impl_->socket.close(ec);
    return unexpected(make_error(ErrorKind::io, fmt::format("tcp://{}:{}: cannot set non-blocking", host_, port_)));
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

std::string TcpTransport::describe() const { return fmt::format("tcp://{}:{}", host_, port_); }

}  // namespace drivers
