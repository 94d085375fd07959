// The client side of Telnet (RFC 854/855) with the Com Port Control Option (RFC 2217), as a
// pure codec: bytes in, board data + events + bytes to send out. No I/O, no clock, no threads;
// Rfc2217Transport wraps it around a TCP socket. This is how a port exported by ser2net with
// `accepter: telnet(rfc2217),tcp,...` is reached.
//
// What it does:
//   * Option negotiation by the Q method of RFC 1143 (no loops, no answer to a repeated state):
//     we offer WILL COM-PORT-OPTION (44), WILL/DO BINARY (0) and WILL/DO SUPPRESS-GO-AHEAD (3),
//     and refuse everything else (e.g. ser2net's WILL ECHO gets DONT ECHO).
//   * Once the server says DO COM-PORT-OPTION: SET-BAUDRATE, SET-DATASIZE, SET-PARITY,
//     SET-STOPSIZE in the RFC's recommended order; ready() when every one was answered with
//     the value asked for, failed() with a reason when the server refuses the option or answers
//     another value.
//   * Data: 0xFF (IAC) is doubled both ways; while BINARY is not agreed for a direction, that
//     direction is an NVT stream (RFC 854): CR goes out as CR NUL and CR NUL comes in as CR.
//   * Everything else the server sends is parsed, recorded in server() and reported as an
//     Event, and never reaches the data: NOTIFY-LINESTATE / NOTIFY-MODEMSTATE, the replies to
//     our SET-* commands (also later, unsolicited ones), SET-CONTROL replies,
//     FLOWCONTROL-SUSPEND/RESUME, SIGNATURE (a request is answered), other telnet commands
//     (NOP, GA, DM, BRK...) and subnegotiations of other options.
//
// Not thread-safe: the owner serialises calls (the transport holds one mutex around it).
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace drivers::rfc2217 {

namespace telnet {
inline constexpr std::uint8_t SE = 240, NOP = 241, DM = 242, BRK = 243, IP = 244, AO = 245, AYT = 246, EC = 247,
                              EL = 248, GA = 249, SB = 250, WILL = 251, WONT = 252, DO = 253, DONT = 254, IAC = 255;
inline constexpr std::uint8_t BINARY = 0, ECHO = 1, SGA = 3, COM_PORT_OPTION = 44;
inline constexpr std::uint8_t CR = 13, LF = 10, NUL = 0;
}  // namespace telnet

// COM-PORT-OPTION commands, client to server; the server's replies and notifications are
// these plus kServerOffset (SET-BAUDRATE 1 -> 101).
enum class Command : std::uint8_t {
  signature = 0,
  set_baudrate = 1,
  set_datasize = 2,
  set_parity = 3,
  set_stopsize = 4,
  set_control = 5,
  notify_linestate = 6,
  notify_modemstate = 7,
  flowcontrol_suspend = 8,
  flowcontrol_resume = 9,
  set_linestate_mask = 10,
  set_modemstate_mask = 11,
  purge_data = 12,
};
inline constexpr std::uint8_t kServerOffset = 100;

enum class Parity : std::uint8_t { none = 1, odd = 2, even = 3, mark = 4, space = 5 };       // RFC 2217 values
enum class StopBits : std::uint8_t { one = 1, two = 2, one_and_a_half = 3 };                  // RFC 2217 values

// NOTIFY-LINESTATE bits (RFC 2217 section 4).
namespace linestate {
inline constexpr std::uint8_t data_ready = 0x01, overrun_error = 0x02, parity_error = 0x04, framing_error = 0x08,
                              break_detect = 0x10, holding_register_empty = 0x20, shift_register_empty = 0x40,
                              timeout_error = 0x80;
inline constexpr std::uint8_t errors = overrun_error | parity_error | framing_error | break_detect | timeout_error;
}  // namespace linestate

struct ComPortSettings {
  std::uint32_t baud = 115200;
  std::uint8_t data_bits = 8;
  Parity parity = Parity::none;
  StopBits stop_bits = StopBits::one;
};

std::string to_string(const ComPortSettings& s);  // e.g. "115200 8N1"

// What the server told us, as last heard. Counters count since the codec was made.
struct ServerState {
  std::optional<std::uint32_t> baud;        // replies to SET-BAUDRATE
  std::optional<std::uint8_t> data_bits;    // SET-DATASIZE
  std::optional<std::uint8_t> parity;       // SET-PARITY (RFC value)
  std::optional<std::uint8_t> stop_bits;    // SET-STOPSIZE (RFC value)
  std::optional<std::uint8_t> control;      // last SET-CONTROL reply
  std::optional<std::uint8_t> linestate;    // last NOTIFY-LINESTATE
  std::optional<std::uint8_t> modemstate;   // last NOTIFY-MODEMSTATE
  std::string signature;                    // the server's SIGNATURE text, if it sent one
  bool flow_suspended = false;              // FLOWCONTROL-SUSPEND until FLOWCONTROL-RESUME
  std::uint64_t linestate_notifications = 0, modemstate_notifications = 0;
  std::uint64_t line_errors = 0;            // notifications with overrun/parity/framing/break/timeout bits
  std::uint64_t telnet_commands = 0;        // NOP, GA, DM, BRK, AYT... (ignored)
  std::uint64_t ignored_subnegotiations = 0;  // other options, unknown or malformed COM-PORT commands
  std::uint64_t iac_bytes_in = 0, iac_bytes_out = 0;  // escaped 0xFF data bytes each way
};

enum class EventKind {
  option_agreed,        // code = option; value = 1 for ours (WILL side), 0 for the server's (DO side)
  option_refused,       // likewise
  baud,                 // value = the server's baud rate (reply to SET-BAUDRATE)
  data_bits,            // value
  parity,               // value (RFC code)
  stop_bits,            // value (RFC code)
  control,              // value (SET-CONTROL reply)
  linestate,            // value = bits
  modemstate,           // value = bits
  flow_suspend,
  flow_resume,
  signature_received,   // text
  signature_requested,  // the server asked for ours (answered)
  telnet_command,       // code = the command byte (ignored)
  subnegotiation_ignored,  // code = option; text says why
  ready,                // every SET-* answered with the value asked for
  failed,               // text = why; nothing more will make it ready
};

struct Event {
  EventKind kind;
  std::uint8_t code = 0;
  std::uint32_t value = 0;
  std::string text;
  bool operator==(const Event&) const = default;
};

std::string_view to_string(EventKind kind) noexcept;

// A write that put only `wire_sent` bytes of encode(data) on the wire: how many data bytes count
// as written (those whose first wire byte went out), and which wire bytes of the last one are
// still owed (the second 0xFF of an escape, the NUL after a CR): they must be sent before
// anything else, or the stream would be corrupt.
struct PartialWrite {
  std::size_t data_bytes = 0;
  std::size_t owed_begin = 0, owed_end = 0;  // [begin, end) in the encoded buffer; empty if none
};
PartialWrite account_partial_write(std::span<const std::uint8_t> data, bool binary, std::size_t wire_sent) noexcept;

class ClientCodec {
 public:
  explicit ClientCodec(ComPortSettings wanted = {}, std::string signature = "rig");

  // Queues the opening requests (IAC WILL 44, WILL 0, DO 0, WILL 3, DO 3). Call once, first.
  void start();

  // Feeds bytes from the server. Board data is appended to `data`; events, if asked for, to
  // `events`. Answers to the server are queued for take_output().
  void decode(std::span<const std::uint8_t> in, std::vector<std::uint8_t>& data, std::vector<Event>* events = nullptr);

  // Appends `data` as it must go on the wire (IAC doubled; CR NUL while our side is not binary).
  void encode(std::span<const std::uint8_t> data, std::vector<std::uint8_t>& out);
  // How many wire bytes `byte` takes when encoded (1 or 2), `binary` = binary_out() at the time.
  static std::size_t encoded_size(std::uint8_t byte, bool binary) noexcept {
    return (byte == telnet::IAC || (!binary && byte == telnet::CR)) ? 2 : 1;
  }

  // Protocol bytes to send (negotiation answers, SET-* commands), in order; empties the queue.
  std::vector<std::uint8_t> take_output();
  bool has_output() const noexcept { return !output_.empty(); }

  bool ready() const noexcept { return ready_; }
  bool failed() const noexcept { return !failure_.empty(); }
  const std::string& failure() const noexcept { return failure_; }
  // True once anything telnet-shaped (IAC + a command) came from the server: a raw port never
  // sends one, which lets the transport say "is this a raw port?".
  bool heard_telnet() const noexcept { return heard_telnet_; }

  bool binary_out() const noexcept { return us_[telnet::BINARY] == Q::yes; }
  bool binary_in() const noexcept { return him_[telnet::BINARY] == Q::yes; }
  bool com_port_enabled() const noexcept { return us_[telnet::COM_PORT_OPTION] == Q::yes; }
  const ServerState& server() const noexcept { return server_; }
  const ComPortSettings& wanted() const noexcept { return wanted_; }

 private:
  enum class Q : std::uint8_t { no, yes, want_no, want_yes };  // RFC 1143 option states
  enum class State : std::uint8_t { data, data_cr, iac, option, sb, sb_iac };

  static bool we_want_local(std::uint8_t option) noexcept;   // options we WILL
  static bool we_want_remote(std::uint8_t option) noexcept;  // options we ask the server to DO
  void send_command(std::uint8_t verb, std::uint8_t option);
  void send_subnegotiation(Command cmd, std::span<const std::uint8_t> payload);
  void step(std::uint8_t b, std::vector<std::uint8_t>& data, std::vector<Event>* events);
  void negotiate(std::uint8_t verb, std::uint8_t option, std::vector<Event>* events);
  void subnegotiation(std::vector<Event>* events);
  void com_port_command(std::uint8_t cmd, std::span<const std::uint8_t> payload, std::vector<Event>* events);
  void on_com_port_enabled();
  void check_ready(std::vector<Event>* events);
  void fail(std::string why, std::vector<Event>* events);
  static void emit(std::vector<Event>* events, Event e) {
    if (events) events->push_back(std::move(e));
  }

  ComPortSettings wanted_;
  std::string signature_;
  ServerState server_;
  Q us_[256] = {};
  Q him_[256] = {};
  State state_ = State::data;
  std::uint8_t verb_ = 0;               // WILL/WONT/DO/DONT awaiting its option byte
  std::vector<std::uint8_t> sb_;        // subnegotiation being collected (option first)
  bool sb_overflow_ = false;
  std::vector<std::uint8_t> output_;
  unsigned replies_pending_ = 0;        // bit per SET-* command (1 << command) not yet answered
  bool settings_sent_ = false;
  bool ready_ = false;
  bool heard_telnet_ = false;
  std::string failure_;
};

}  // namespace drivers::rfc2217
