// Rfc2217Transport: rfc2217://HOST:PORT, a serial port exported by a telnet server with the Com
// Port Control Option (RFC 2217) - ser2net's `accepter: telnet(rfc2217),tcp,...`, Moxa/Digi
// device servers, labgrid's NetworkSerialPort with protocol rfc2217. A TcpTransport (TCP_NODELAY,
// MSG_NOSIGNAL, the per-port lock) carries the bytes; rfc2217::ClientCodec does the protocol.
//
// open() connects, negotiates (COM-PORT-OPTION, BINARY and SUPPRESS-GO-AHEAD both ways) and sets
// the line (SET-BAUDRATE/DATASIZE/PARITY/STOPSIZE), returning only once the server has answered
// every setting with the value asked for. Errors: busy (the port lock), not_found / timeout
// (connect), bad_config (option refused, another value set), timeout (no telnet answer: "is it a
// raw port? use tcp://"), closed (the server hung up: ser2net does when the port is in use).
// Board bytes that arrive during the negotiation are kept for read().
//
// Ownership: owns the socket and the codec from open() until close().
// Blocking: open() within connect_timeout_ms (connect + negotiation); read()/write() at most
//   their timeout. write() also waits (within its timeout) while the server has sent
//   FLOWCONTROL-SUSPEND and not yet FLOWCONTROL-RESUME.
// Threading: one reader + one writer thread (transport.hpp). The codec is shared under a mutex;
//   answers the reader must send (a late option request, a SIGNATURE request) go out through
//   the writer's lock: at once when the line is free, else before the writer's next data.
#pragma once

#include <condition_variable>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "drivers/rfc2217_codec.hpp"
#include "drivers/tcp_transport.hpp"
#include "drivers/transport.hpp"

namespace drivers {

class Rfc2217Transport final : public Transport {
 public:
  Rfc2217Transport(std::string host, std::string port, rfc2217::ComPortSettings settings = {},
                   int connect_timeout_ms = 3000);
  ~Rfc2217Transport() override;

  OpenResult open() override;
  void close() noexcept override;
  bool is_open() const noexcept override;
  IoResult write(std::span<const std::uint8_t> bytes, int timeout_ms) override;
  IoResult read(std::span<std::uint8_t> buffer, int timeout_ms) override;
  std::string describe() const override;  // "rfc2217://HOST:PORT 115200 8N1"

  // What the server has said so far (settings it confirmed, last line/modem state, counters).
  rfc2217::ServerState server_state() const;
  bool binary_both_ways() const;

 private:
  bool flush_protocol_locked(int timeout_ms);  // needs write_mutex_
  void absorb(std::span<const std::uint8_t> raw);  // decode into rx_ (reader side)

  std::string host_, port_;
  rfc2217::ComPortSettings settings_;
  int connect_timeout_ms_;
  TcpTransport tcp_;

  mutable std::mutex codec_mutex_;  // codec_, and the condition below
  std::condition_variable resumed_;  // FLOWCONTROL-RESUME (or close)
  rfc2217::ClientCodec codec_;

  std::mutex write_mutex_;           // one writer on the socket at a time; guards tail_
  std::vector<std::uint8_t> tail_;   // wire bytes that must go out before anything else

  std::vector<std::uint8_t> rx_;     // decoded board bytes not yet read (reader side only)
  std::size_t rx_pos_ = 0;
  std::vector<std::uint8_t> raw_;    // read buffer
};

}  // namespace drivers
