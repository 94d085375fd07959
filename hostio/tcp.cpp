#include "hostio/tcp.hpp"

#include <boost/asio/connect.hpp>
#include <boost/system/system_error.hpp>

namespace hostio {

namespace asio = boost::asio;
using asio::ip::tcp;

HostPort split_host_port(std::string_view text, bool allow_port_only) {
  HostPort out;
  if (text.empty()) {
    out.error = "empty address";
    return out;
  }
  if (text.front() == '[') {
    const auto close = text.find(']');
    if (close == std::string_view::npos || close < 2) {
      out.error = "an IPv6 host goes in brackets: [::1]:4001";
      return out;
    }
    if (close + 1 >= text.size() || text[close + 1] != ':' || close + 2 == text.size()) {
      out.error = "a network port needs HOST:PORT";
      return out;
    }
    out.host = std::string(text.substr(1, close - 1));
    out.port = std::string(text.substr(close + 2));
    return out;
  }
  const auto colon = text.rfind(':');
  if (colon == std::string_view::npos) {
    if (allow_port_only) {
      out.port = std::string(text);
      return out;
    }
    out.error = "a network port needs HOST:PORT";
    return out;
  }
  if ((colon == 0 && !allow_port_only) || colon + 1 == text.size()) {
    out.error = "a network port needs HOST:PORT";
    return out;
  }
  const std::string_view host = text.substr(0, colon);
  if (host.find(':') != std::string_view::npos) {
    out.error = "an IPv6 host goes in brackets: [::1]:4001";
    return out;
  }
  out.host = std::string(host);
  out.port = std::string(text.substr(colon + 1));
  return out;
}

std::string join_host_port(std::string_view host, std::string_view port) {
  std::string out;
  if (host.find(':') != std::string_view::npos) {
    out.append("[").append(host).append("]");
  } else {
    out.append(host);
  }
  return out.append(":").append(port);
}

std::string tcp_url(const tcp::endpoint& endpoint) {
  return "tcp://" + join_host_port(endpoint.address().to_string(), std::to_string(endpoint.port()));
}

tcp::acceptor tcp_listen(asio::io_context& io, const std::string& host, std::uint16_t port, int backlog) {
  const std::string where = join_host_port(host, std::to_string(port));
  boost::system::error_code ec;
  tcp::resolver resolver(io);
  const auto endpoints = resolver.resolve(host, std::to_string(port),
                                          tcp::resolver::passive | tcp::resolver::numeric_service, ec);
  if (ec) throw boost::system::system_error(ec, "resolving " + where);
  if (endpoints.empty()) throw boost::system::system_error(asio::error::host_not_found, "resolving " + where);
  for (const auto& entry : endpoints) {
    tcp::acceptor acceptor(io);
    const tcp::endpoint ep = entry.endpoint();
    acceptor.open(ep.protocol(), ec);
    if (!ec) acceptor.set_option(asio::socket_base::reuse_address(true), ec);
    if (!ec) acceptor.bind(ep, ec);
    if (!ec) acceptor.listen(backlog, ec);
    if (!ec) return acceptor;
  }
  throw boost::system::system_error(ec, "listening on " + where);
}

boost::system::error_code tcp_connect(asio::io_context& io, tcp::socket& socket, const std::string& host,
                                      const std::string& port, std::chrono::milliseconds timeout) {
  io.restart();
  boost::system::error_code result = asio::error::would_block;
  tcp::resolver resolver(io);
  resolver.async_resolve(host, port, [&](const boost::system::error_code& ec, tcp::resolver::results_type endpoints) {
    if (ec) {
      result = ec;
      return;
    }
    asio::async_connect(socket, endpoints, [&](const boost::system::error_code& ec2, const tcp::endpoint&) { result = ec2; });
  });
  io.run_for(timeout);
  if (result == asio::error::would_block) {
    boost::system::error_code ignored;
    socket.close(ignored);
    resolver.cancel();
    io.restart();
    io.poll();  // let the cancelled handlers run before the locals they capture go away
    return asio::error::timed_out;
  }
  if (result) {
    boost::system::error_code ignored;
    socket.close(ignored);
    return result;
  }
  set_low_latency(socket);
  return {};
}

void set_low_latency(tcp::socket& socket) noexcept {
  boost::system::error_code ignored;
  socket.set_option(tcp::no_delay(true), ignored);
}

bool ipv6_loopback_available() {
  asio::io_context io;
  tcp::acceptor a(io);
  boost::system::error_code ec;
  a.open(tcp::v6(), ec);
  if (!ec) a.bind({asio::ip::address_v6::loopback(), 0}, ec);
  return !ec;
}

}  // namespace hostio
