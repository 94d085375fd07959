// open_transport(port): one string names any board connection (the `--port` of rig commands).
//   /dev/ttyUSB0, COM3 ...   a serial port through libserialport (SerialTransport); a device
//                            libserialport cannot see (e.g. /dev/pts/N) goes through TtyTransport
//   pty:PATH                 a pseudo-terminal or other tty through Boost.Asio (TtyTransport)
//   tcp://HOST:PORT          a TCP byte stream: vc33-emu --tcp, ser2net raw mode (TcpTransport)
//   rfc2217://HOST:PORT[?baud=N]
//                            a telnet RFC 2217 port (ser2net telnet(rfc2217)); the line is set to
//                            baud N (else PortOptions::serial.baud) and serial's data bits,
//                            parity and stop bits (Rfc2217Transport)
// HOST may be a name, an IPv4 address or [IPv6]; PORT is 1..65535 (anything else, e.g. 65536, is
// a usage error, never wrapped); baud is 50..12000000.
//   emulator[:ARGS]          spawn vc33-emu on a pty; ARGS are whitespace-separated emulator
//                            options, e.g. "emulator:--arith ieee32 --baud 115200"
// The returned transport is open. Anything else is a usage error that lists these forms.
#pragma once

#include <memory>
#include <optional>
#include <string>

#include "drivers/emulator_transport.hpp"
#include "drivers/serial_transport.hpp"
#include "drivers/transport.hpp"

namespace drivers {

struct PortOptions {
  SerialSettings serial;           // serial ports; baud also applies to ttys
  std::string emulator_path;       // see find_emulator()
  std::vector<std::string> emulator_args;  // appended after those in the port string
  int connect_timeout_ms = 3000;   // TCP connect; emulator start
};

enum class PortKind { serial, tty, tcp, rfc2217, emulator };

struct ParsedPort {
  PortKind kind;
  std::string path;                // serial/tty path, or network host (no brackets)
  std::string tcp_port;            // 1..65535, normalised ("04001" -> "4001")
  std::vector<std::string> emulator_args;
  std::optional<unsigned> baud;    // rfc2217 ?baud=N
};

Expected<ParsedPort, Error> parse_port(const std::string& port);
std::unique_ptr<Transport> make_transport(const ParsedPort& port, const PortOptions& options = {});
Expected<std::unique_ptr<Transport>, Error> open_transport(const std::string& port, const PortOptions& options = {});

}  // namespace drivers
