// TcpTransport: a Boost.Asio TCP client for tcp://HOST:PORT - the emulator's --tcp listener or
// a raw-TCP serial server (ser2net-style). Bytes pass unchanged (no telnet/RFC 2217 options).
//
// Ownership: owns the socket and the port lock (port_lock.hpp, key HOST:PORT) from open() until
//   close(); a second rig process on the same HOST:PORT gets ErrorKind::busy before it connects.
// Blocking: open() resolves and connects within connect_timeout_ms; read()/write() wait in
//   poll(2) for at most their timeout. Threading: one reader + one writer thread.
#pragma once

#include <memory>
#include <string>

#include "drivers/transport.hpp"

namespace drivers {

class TcpTransport final : public Transport {
 public:
  TcpTransport(std::string host, std::string port, int connect_timeout_ms = 3000);
  ~TcpTransport() override;

  OpenResult open() override;
  void close() noexcept override;
  bool is_open() const noexcept override;
  IoResult write(std::span<const std::uint8_t> bytes, int timeout_ms) override;
  IoResult read(std::span<std::uint8_t> buffer, int timeout_ms) override;
  std::string describe() const override;

 private:
  struct Impl;
  std::string host_, port_;
  int connect_timeout_ms_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace drivers
