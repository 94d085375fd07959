#include "drivers/open_transport.hpp"

#include <charconv>
#include <optional>
#include <sstream>
#include <string_view>

#include <fmt/format.h>

#include "drivers/rfc2217_transport.hpp"
#include "drivers/tcp_transport.hpp"
#include "drivers/tty_transport.hpp"
#include "hostio/tcp.hpp"

namespace drivers {

namespace {
constexpr unsigned kMinBaud = 50, kMaxBaud = 12'000'000;

// The one list of port forms: usage errors, the CLI's help texts and docs/link.md print it.
constexpr PortForm kPortForms[] = {
    {PortKind::serial, "/dev/ttyUSB0",
     "a serial port, through libserialport (SerialTransport); a tty it cannot see, e.g. /dev/pts/N, through TtyTransport"},
    {PortKind::tty, "pty:PATH", "a pseudo-terminal or any other tty (TtyTransport)"},
    {PortKind::tcp, "tcp://HOST:PORT", "a raw TCP byte stream: vc33-emu --tcp, ser2net raw mode (TcpTransport)"},
    {PortKind::rfc2217, "rfc2217://HOST:PORT[?baud=N]",
     "a telnet RFC 2217 port, ser2net telnet(rfc2217); the rig sets the line (Rfc2217Transport)"},
    {PortKind::emulator, "emulator[:ARGS]",
     "vc33-emu spawned on a pty; ARGS: its options, whitespace-separated (EmulatorTransport)"},
};

Error usage(const std::string& port, const std::string& why) {
  return make_error(ErrorKind::usage, fmt::format("port \"{}\": {}; expected {}", port, why, port_forms_list()));
}

// A decimal number in [lo, hi]; anything else (sign, spaces, overflow) is nullopt. Numbers are
// checked as 64-bit values, so 65536 or 4294967297 are out of range, never wrapped.
std::optional<std::uint64_t> number_in(std::string_view text, std::uint64_t lo, std::uint64_t hi) {
  if (text.empty() || text.size() > 19 || text.find_first_not_of("0123456789") != std::string_view::npos) return std::nullopt;
  std::uint64_t v = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || end != text.data() + text.size() || v < lo || v > hi) return std::nullopt;
  return v;
}

// SCHEME://HOST:PORT[?k=v&...] after the scheme: host (IPv6 in brackets), port, options.
Expected<ParsedPort, Error> parse_network(const std::string& port, std::string_view rest, PortKind kind) {
  std::string_view query;
  const auto q = rest.find('?');
  const bool has_query = q != std::string_view::npos;
  if (has_query) {
    query = rest.substr(q + 1);
    rest = rest.substr(0, q);
  }
  // HOST:PORT with an IPv6 host in brackets, as vc33-emu --tcp prints it (hostio, shared).
  const hostio::HostPort hp = hostio::split_host_port(rest);
  if (!hp.error.empty()) return unexpected(usage(port, hp.error));
  const auto number = number_in(hp.port, 1, 65535);
  if (!number) return unexpected(usage(port, fmt::format("\"{}\" is not a TCP port number (1 to 65535)", hp.port)));
  ParsedPort p{kind, hp.host, std::to_string(*number), {}, {}};
  if (!has_query) return p;
  if (query.empty()) return unexpected(usage(port, "an empty option list after '?'"));
  if (kind == PortKind::tcp)
    return unexpected(usage(port, "tcp:// is a raw byte stream and takes no options (it cannot set the line); "
                                  "rfc2217:// can: rfc2217://HOST:PORT?baud=115200"));
  while (!query.empty()) {
    const auto amp = query.find('&');
    const std::string_view item = query.substr(0, amp);
    query = amp == std::string_view::npos ? std::string_view() : query.substr(amp + 1);
    const auto eq = item.find('=');
    const std::string_view key = item.substr(0, eq);
    const std::string_view value = eq == std::string_view::npos ? std::string_view() : item.substr(eq + 1);
    if (key == "baud") {
      const auto baud = number_in(value, kMinBaud, kMaxBaud);
      if (!baud)
        return unexpected(usage(port, fmt::format("baud \"{}\" is not a number from {} to {}", value, kMinBaud, kMaxBaud)));
      p.baud = static_cast<unsigned>(*baud);
    } else {
      return unexpected(usage(port, fmt::format("unknown option \"{}\" (rfc2217:// knows baud=N)", key)));
    }
  }
  return p;
}

rfc2217::ComPortSettings com_port_settings(const ParsedPort& port, const SerialSettings& serial) {
  rfc2217::ComPortSettings s;
  s.baud = port.baud.value_or(serial.baud);
  s.data_bits = static_cast<std::uint8_t>(serial.data_bits);
  s.parity = serial.parity == Parity::odd    ? rfc2217::Parity::odd
             : serial.parity == Parity::even ? rfc2217::Parity::even
                                             : rfc2217::Parity::none;
  s.stop_bits = serial.stop_bits == 2 ? rfc2217::StopBits::two : rfc2217::StopBits::one;
  return s;
}
}  // namespace

std::span<const PortForm> port_forms() noexcept { return kPortForms; }

std::string port_forms_list() {
  std::string out;
  for (std::size_t i = 0; i < std::size(kPortForms); ++i) {
    if (i > 0) out += i + 1 == std::size(kPortForms) ? " or " : ", ";
    out += kPortForms[i].syntax;
  }
  return out;
}

Expected<ParsedPort, Error> parse_port(const std::string& port) {
  if (port.empty()) return unexpected(usage(port, "empty"));
  if (port.rfind("tcp://", 0) == 0) return parse_network(port, std::string_view(port).substr(6), PortKind::tcp);
  if (port.rfind("rfc2217://", 0) == 0) return parse_network(port, std::string_view(port).substr(10), PortKind::rfc2217);
  if (port == "emulator" || port.rfind("emulator:", 0) == 0) {
    ParsedPort p{PortKind::emulator, {}, {}, {}, {}};
    if (port.size() > 9) {
      std::istringstream words(port.substr(9));
      for (std::string w; words >> w;) p.emulator_args.push_back(w);
    }
    return p;
  }
  if (port.rfind("pty:", 0) == 0) {
    if (port.size() == 4) return unexpected(usage(port, "pty: needs a path"));
    return ParsedPort{PortKind::tty, port.substr(4), {}, {}, {}};
  }
  if (port.front() == '/' || port.rfind("COM", 0) == 0) {
    // libserialport cannot open ptys and other ttys without a sysfs entry: use the tty path.
    return ParsedPort{serial_port_known(port) ? PortKind::serial : PortKind::tty, port, {}, {}, {}};
  }
  return unexpected(usage(port, "unknown port form"));
}

std::unique_ptr<Transport> make_transport(const ParsedPort& port, const PortOptions& options) {
  switch (port.kind) {
    case PortKind::serial: return std::make_unique<SerialTransport>(port.path, options.serial);
    case PortKind::tty: return std::make_unique<TtyTransport>(port.path, TtySettings{options.serial.baud});
    case PortKind::tcp: return std::make_unique<TcpTransport>(port.path, port.tcp_port, options.connect_timeout_ms);
    case PortKind::rfc2217:
      return std::make_unique<Rfc2217Transport>(port.path, port.tcp_port, com_port_settings(port, options.serial),
                                                options.connect_timeout_ms);
    case PortKind::emulator: {
      EmulatorOptions eo;
      eo.executable = options.emulator_path;
      eo.args = port.emulator_args;
      eo.args.insert(eo.args.end(), options.emulator_args.begin(), options.emulator_args.end());
      eo.start_timeout_ms = std::max(options.connect_timeout_ms, 1000);
      return std::make_unique<EmulatorTransport>(eo);
    }
  }
  return nullptr;
}

Expected<std::unique_ptr<Transport>, Error> open_transport(const std::string& port, const PortOptions& options) {
  auto parsed = parse_port(port);
  if (!parsed) return unexpected(parsed.error());
  std::unique_ptr<Transport> t = make_transport(*parsed, options);
  if (auto rc = t->open(); !rc) return unexpected(rc.error());
  return t;
}

}  // namespace drivers
