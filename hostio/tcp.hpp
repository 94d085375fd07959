// TCP for the host (Boost.Asio): the emulator's listener and the drivers' client connect through
// these, and both write and read network addresses the same way: HOST:PORT with an IPv6 host in
// brackets ([::1]:4001), so what one prints the other parses.
//
// Errors: listen throws boost::system::system_error naming the address; connect returns its
// error. Nothing blocks longer than the timeout it is given.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>
#include <string_view>

#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>

namespace hostio {

// "HOST:PORT" split, or why not. HOST: a name, an IPv4 address or [IPv6] (returned without the
// brackets; an IPv6 address without them is refused: its colons are ambiguous). The port is
// returned as text, unchecked. With allow_port_only, "PORT" and ":PORT" are accepted too (host
// empty).
struct HostPort {
  std::string host;
  std::string port;
  std::string error;  // empty when the split succeeded
};
HostPort split_host_port(std::string_view text, bool allow_port_only = false);

// "host:port", with brackets around an IPv6 host: "[::1]:4001".
std::string join_host_port(std::string_view host, std::string_view port);
// tcp://ADDRESS:PORT of an endpoint, with brackets around an IPv6 address.
std::string tcp_url(const boost::asio::ip::tcp::endpoint& endpoint);

// A listening socket on HOST:PORT (port 0: the kernel picks one). HOST is resolved (a name such
// as localhost, an IPv4 or IPv6 address); the first address that binds is used. SO_REUSEADDR,
// so a restarted listener can take its port back at once.
boost::asio::ip::tcp::acceptor tcp_listen(boost::asio::io_context& io, const std::string& host, std::uint16_t port,
                                          int backlog);

// Resolves HOST and connects `socket` to the first address that answers, within `timeout`
// (runs `io` for that long). A timeout is boost::asio::error::timed_out; the socket is closed on
// any error. On success TCP_NODELAY is set (frames are small and latency matters).
boost::system::error_code tcp_connect(boost::asio::io_context& io, boost::asio::ip::tcp::socket& socket,
                                      const std::string& host, const std::string& port,
                                      std::chrono::milliseconds timeout);

// TCP_NODELAY on a connected socket (after accept or connect); errors are ignored.
void set_low_latency(boost::asio::ip::tcp::socket& socket) noexcept;

// Can this machine bind the IPv6 loopback ::1? (Containers often have no IPv6.)
bool ipv6_loopback_available();

}  // namespace hostio
