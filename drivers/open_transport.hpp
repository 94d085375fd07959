// open_transport(port): one string names any board connection (the `--port` of rig commands).
// The forms are port_forms() (serial device, pty:PATH, tcp://HOST:PORT, rfc2217://HOST:PORT[?baud=N],
// emulator[:ARGS]): the one list that usage errors and help texts print. rfc2217:// sets the line to
// baud N (else PortOptions::serial.baud) and serial's data bits, parity and stop bits; a device
// libserialport cannot see (e.g. /dev/pts/N) goes through TtyTransport; emulator ARGS are
// whitespace-separated emulator options, e.g. "emulator:--arith ieee32 --baud 115200".
// HOST may be a name, an IPv4 address or [IPv6] (as vc33-emu --tcp prints it); PORT is 1..65535
// (anything else, e.g. 65536, is a usage error, never wrapped); baud is 50..12000000.
// The returned transport is open. Anything else is a usage error that lists the forms.
#pragma once

#include <memory>
#include <optional>
#include <span>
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

struct PortForm {
  PortKind kind;
  const char* syntax;   // "tcp://HOST:PORT"
  const char* meaning;  // one line
};
std::span<const PortForm> port_forms() noexcept;
// "/dev/ttyUSB0, pty:PATH, tcp://HOST:PORT, rfc2217://HOST:PORT[?baud=N] or emulator[:ARGS]"
std::string port_forms_list();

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
