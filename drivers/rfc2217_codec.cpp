#include "drivers/rfc2217_codec.hpp"

#include <fmt/format.h>

namespace drivers::rfc2217 {

using namespace telnet;

namespace {
constexpr std::size_t kMaxSubnegotiation = 512;  // a SIGNATURE is the longest thing we expect

char parity_letter(std::uint8_t p) {
  switch (p) {
    case 1: return 'N';
    case 2: return 'O';
    case 3: return 'E';
    case 4: return 'M';
    case 5: return 'S';
    default: return '?';
  }
}

std::string stop_text(std::uint8_t s) {
  switch (s) {
    case 1: return "1";
    case 2: return "2";
    case 3: return "1.5";
    default: return "?";
  }
}

std::string settings_text(std::uint32_t baud, std::uint8_t bits, std::uint8_t parity, std::uint8_t stop) {
  return fmt::format("{} {}{}{}", baud, bits, parity_letter(parity), stop_text(stop));
}
}  // namespace

std::string to_string(const ComPortSettings& s) {
  return settings_text(s.baud, s.data_bits, static_cast<std::uint8_t>(s.parity), static_cast<std::uint8_t>(s.stop_bits));
}

std::string_view to_string(EventKind kind) noexcept {
  switch (kind) {
    case EventKind::option_agreed: return "option_agreed";
    case EventKind::option_refused: return "option_refused";
    case EventKind::baud: return "baud";
    case EventKind::data_bits: return "data_bits";
    case EventKind::parity: return "parity";
    case EventKind::stop_bits: return "stop_bits";
    case EventKind::control: return "control";
    case EventKind::linestate: return "linestate";
    case EventKind::modemstate: return "modemstate";
    case EventKind::flow_suspend: return "flow_suspend";
    case EventKind::flow_resume: return "flow_resume";
    case EventKind::signature_received: return "signature_received";
    case EventKind::signature_requested: return "signature_requested";
    case EventKind::telnet_command: return "telnet_command";
    case EventKind::subnegotiation_ignored: return "subnegotiation_ignored";
    case EventKind::ready: return "ready";
    case EventKind::failed: return "failed";
  }
  return "unknown";
}

PartialWrite account_partial_write(std::span<const std::uint8_t> data, bool binary, std::size_t wire_sent) noexcept {
  PartialWrite p;
  std::size_t wire_end = 0;
  while (p.data_bytes < data.size() && wire_end < wire_sent)
    wire_end += ClientCodec::encoded_size(data[p.data_bytes++], binary);
  if (wire_end > wire_sent) {
    p.owed_begin = wire_sent;
    p.owed_end = wire_end;
  }
  return p;
}

ClientCodec::ClientCodec(ComPortSettings wanted, std::string signature)
    : wanted_(wanted), signature_(std::move(signature)) {}

bool ClientCodec::we_want_local(std::uint8_t option) noexcept {
  return option == BINARY || option == SGA || option == COM_PORT_OPTION;
}

bool ClientCodec::we_want_remote(std::uint8_t option) noexcept { return option == BINARY || option == SGA; }

void ClientCodec::send_command(std::uint8_t verb, std::uint8_t option) {
  output_.insert(output_.end(), {IAC, verb, option});
}

void ClientCodec::send_subnegotiation(Command cmd, std::span<const std::uint8_t> payload) {
  output_.insert(output_.end(), {IAC, SB, COM_PORT_OPTION, static_cast<std::uint8_t>(cmd)});
  for (const std::uint8_t b : payload) {
    output_.push_back(b);
    if (b == IAC) output_.push_back(IAC);  // 0xFF inside a subnegotiation is doubled too
  }
  output_.insert(output_.end(), {IAC, SE});
}

void ClientCodec::start() {
  us_[COM_PORT_OPTION] = Q::want_yes;
  send_command(WILL, COM_PORT_OPTION);
  us_[BINARY] = Q::want_yes;
  send_command(WILL, BINARY);
  him_[BINARY] = Q::want_yes;
  send_command(DO, BINARY);
  us_[SGA] = Q::want_yes;
  send_command(WILL, SGA);
  him_[SGA] = Q::want_yes;
  send_command(DO, SGA);
}

std::vector<std::uint8_t> ClientCodec::take_output() {
  std::vector<std::uint8_t> out;
  out.swap(output_);
  return out;
}

void ClientCodec::fail(std::string why, std::vector<Event>* events) {
  if (!failure_.empty()) return;
  failure_ = std::move(why);
  ready_ = false;
  emit(events, {EventKind::failed, 0, 0, failure_});
}

// RFC 1143 section 7, without the queue bits (we never change our mind mid-negotiation).
void ClientCodec::negotiate(std::uint8_t verb, std::uint8_t option, std::vector<Event>* events) {
  const bool remote = verb == WILL || verb == WONT;  // the server speaks about its own side
  Q& q = remote ? him_[option] : us_[option];
  const bool positive = verb == WILL || verb == DO;
  const std::uint8_t agree = remote ? DO : WILL;
  const std::uint8_t refuse = remote ? DONT : WONT;
  const std::uint32_t side = remote ? 0 : 1;
  bool agreed = false, refused = false;
  if (positive) {
    switch (q) {
      case Q::no:
        if (remote ? we_want_remote(option) : we_want_local(option)) {
          q = Q::yes;
          send_command(agree, option);
          agreed = true;
        } else {
          send_command(refuse, option);
        }
        break;
      case Q::yes: break;                          // already enabled: no answer (no loop)
      case Q::want_no: q = Q::no; break;           // it answered our refusal with a yes: stays off
      case Q::want_yes: q = Q::yes; agreed = true; break;
    }
  } else {
    switch (q) {
      case Q::no: break;
      case Q::yes:
        q = Q::no;
        send_command(refuse, option);
        refused = true;
        break;
      case Q::want_no: q = Q::no; break;
      case Q::want_yes: q = Q::no; refused = true; break;
    }
  }
  if (agreed) {
    emit(events, {EventKind::option_agreed, option, side, {}});
    if (!remote && option == COM_PORT_OPTION) on_com_port_enabled();
  }
  if (refused) {
    emit(events, {EventKind::option_refused, option, side, {}});
    if (!remote && option == COM_PORT_OPTION)
      fail("the server refused the Com Port Control Option (IAC DONT 44): a telnet port without RFC 2217 "
           "(ser2net needs \"accepter: telnet(rfc2217),tcp,...\")",
           events);
  }
  check_ready(events);
}

void ClientCodec::on_com_port_enabled() {
  if (settings_sent_) return;
  settings_sent_ = true;
  const std::uint32_t b = wanted_.baud;
  const std::uint8_t baud[4] = {static_cast<std::uint8_t>(b >> 24), static_cast<std::uint8_t>(b >> 16),
                                static_cast<std::uint8_t>(b >> 8), static_cast<std::uint8_t>(b)};
  send_subnegotiation(Command::set_baudrate, baud);
  const std::uint8_t bits = wanted_.data_bits;
  send_subnegotiation(Command::set_datasize, std::span(&bits, 1));
  const std::uint8_t parity = static_cast<std::uint8_t>(wanted_.parity);
  send_subnegotiation(Command::set_parity, std::span(&parity, 1));
  const std::uint8_t stop = static_cast<std::uint8_t>(wanted_.stop_bits);
  send_subnegotiation(Command::set_stopsize, std::span(&stop, 1));
  replies_pending_ = (1u << 1) | (1u << 2) | (1u << 3) | (1u << 4);
}

void ClientCodec::check_ready(std::vector<Event>* events) {
  if (ready_ || failed() || !settings_sent_ || replies_pending_ != 0) return;
  if (us_[BINARY] == Q::want_yes || him_[BINARY] == Q::want_yes) return;  // data encoding not settled yet
  const auto& s = server_;
  const bool same = s.baud == wanted_.baud && s.data_bits == wanted_.data_bits &&
                    s.parity == static_cast<std::uint8_t>(wanted_.parity) &&
                    s.stop_bits == static_cast<std::uint8_t>(wanted_.stop_bits);
  if (!same) {
    fail(fmt::format("the server set the port to {} when asked for {}",
                     settings_text(s.baud.value_or(0), s.data_bits.value_or(0), s.parity.value_or(0), s.stop_bits.value_or(0)),
                     to_string(wanted_)),
         events);
    return;
  }
  ready_ = true;
  emit(events, {EventKind::ready, 0, 0, {}});
}

void ClientCodec::com_port_command(std::uint8_t cmd, std::span<const std::uint8_t> payload, std::vector<Event>* events) {
  auto ignore = [&](std::string why) {
    ++server_.ignored_subnegotiations;
    emit(events, {EventKind::subnegotiation_ignored, COM_PORT_OPTION, cmd, std::move(why)});
  };
  if (cmd < kServerOffset) return ignore("a client command code from the server");
  auto one_byte = [&](std::optional<std::uint8_t>& slot, EventKind kind, unsigned pending_bit) {
    if (payload.size() != 1) return ignore(fmt::format("{} bytes where 1 was expected", payload.size()));
    slot = payload[0];
    if (pending_bit) replies_pending_ &= ~(1u << pending_bit);
    emit(events, {kind, cmd, payload[0], {}});
    check_ready(events);
  };
  switch (static_cast<Command>(cmd - kServerOffset)) {
    case Command::signature:
      if (payload.empty()) {
        send_subnegotiation(Command::signature,
                            std::span(reinterpret_cast<const std::uint8_t*>(signature_.data()), signature_.size()));
        emit(events, {EventKind::signature_requested, cmd, 0, {}});
      } else {
        server_.signature.assign(payload.begin(), payload.end());
        emit(events, {EventKind::signature_received, cmd, 0, server_.signature});
      }
      return;
    case Command::set_baudrate: {
      if (payload.size() != 4) return ignore(fmt::format("SET-BAUDRATE reply of {} bytes, not 4", payload.size()));
      const std::uint32_t v = (std::uint32_t{payload[0]} << 24) | (std::uint32_t{payload[1]} << 16) |
                              (std::uint32_t{payload[2]} << 8) | std::uint32_t{payload[3]};
      server_.baud = v;
      replies_pending_ &= ~(1u << 1);
      emit(events, {EventKind::baud, cmd, v, {}});
      check_ready(events);
      return;
    }
    case Command::set_datasize: return one_byte(server_.data_bits, EventKind::data_bits, 2);
    case Command::set_parity: return one_byte(server_.parity, EventKind::parity, 3);
    case Command::set_stopsize: return one_byte(server_.stop_bits, EventKind::stop_bits, 4);
    case Command::set_control: return one_byte(server_.control, EventKind::control, 0);
    case Command::notify_linestate:
      if (payload.size() != 1) return ignore("NOTIFY-LINESTATE without its 1 byte");
      ++server_.linestate_notifications;
      if (payload[0] & linestate::errors) ++server_.line_errors;
      return one_byte(server_.linestate, EventKind::linestate, 0);
    case Command::notify_modemstate:
      if (payload.size() != 1) return ignore("NOTIFY-MODEMSTATE without its 1 byte");
      ++server_.modemstate_notifications;
      return one_byte(server_.modemstate, EventKind::modemstate, 0);
    case Command::flowcontrol_suspend:
      server_.flow_suspended = true;
      emit(events, {EventKind::flow_suspend, cmd, 0, {}});
      return;
    case Command::flowcontrol_resume:
      server_.flow_suspended = false;
      emit(events, {EventKind::flow_resume, cmd, 0, {}});
      return;
    case Command::set_linestate_mask:
    case Command::set_modemstate_mask:
    case Command::purge_data: return ignore("reply to a command this client never sends");
  }
  ignore("unknown COM-PORT-OPTION command");
}

void ClientCodec::subnegotiation(std::vector<Event>* events) {
  if (sb_overflow_) {
    ++server_.ignored_subnegotiations;
    emit(events, {EventKind::subnegotiation_ignored, sb_.empty() ? std::uint8_t{0} : sb_[0], 0,
                  fmt::format("longer than {} bytes", kMaxSubnegotiation)});
  } else if (sb_.empty()) {
    ++server_.ignored_subnegotiations;
    emit(events, {EventKind::subnegotiation_ignored, 0, 0, "empty"});
  } else if (sb_[0] != COM_PORT_OPTION) {
    ++server_.ignored_subnegotiations;
    emit(events, {EventKind::subnegotiation_ignored, sb_[0], 0, "not the Com Port Control Option"});
  } else if (sb_.size() < 2) {
    ++server_.ignored_subnegotiations;
    emit(events, {EventKind::subnegotiation_ignored, COM_PORT_OPTION, 0, "no command byte"});
  } else {
    com_port_command(sb_[1], std::span(sb_).subspan(2), events);
  }
  sb_.clear();
  sb_overflow_ = false;
}

void ClientCodec::decode(std::span<const std::uint8_t> in, std::vector<std::uint8_t>& data, std::vector<Event>* events) {
  for (const std::uint8_t b : in) step(b, data, events);
}

void ClientCodec::step(std::uint8_t b, std::vector<std::uint8_t>& data, std::vector<Event>* events) {
  switch (state_) {
    case State::data_cr:
      state_ = State::data;
      if (b == NUL) break;  // NVT: CR NUL is a bare CR
      [[fallthrough]];
    case State::data:
      if (b == IAC) {
        state_ = State::iac;
      } else {
        data.push_back(b);
        if (b == CR && !binary_in()) state_ = State::data_cr;
      }
      break;
    case State::iac:
      if (b == IAC) {  // an escaped 0xFF data byte
        data.push_back(IAC);
        ++server_.iac_bytes_in;
        state_ = State::data;
        break;
      }
      heard_telnet_ = true;
      if (b == WILL || b == WONT || b == DO || b == DONT) {
        verb_ = b;
        state_ = State::option;
      } else if (b == SB) {
        sb_.clear();
        sb_overflow_ = false;
        state_ = State::sb;
      } else {  // NOP, DM, GA, BRK, AYT... and a stray SE: nothing for a byte pipe to do
        ++server_.telnet_commands;
        emit(events, {EventKind::telnet_command, b, 0, {}});
        state_ = State::data;
      }
      break;
    case State::option:
      state_ = State::data;
      negotiate(verb_, b, events);
      break;
    case State::sb:
      if (b == IAC) {
        state_ = State::sb_iac;
      } else if (sb_.size() < kMaxSubnegotiation) {
        sb_.push_back(b);
      } else {
        sb_overflow_ = true;
      }
      break;
    case State::sb_iac:
      if (b == IAC) {
        if (sb_.size() < kMaxSubnegotiation) sb_.push_back(IAC);
        else sb_overflow_ = true;
        state_ = State::sb;
      } else if (b == SE) {
        state_ = State::data;
        subnegotiation(events);
      } else {
        // IAC <command> inside a subnegotiation (RFC 855 forbids it): drop the unfinished
        // subnegotiation and take the command as a command.
        ++server_.ignored_subnegotiations;
        emit(events, {EventKind::subnegotiation_ignored, sb_.empty() ? std::uint8_t{0} : sb_[0], 0,
                      "interrupted by a telnet command"});
        sb_.clear();
        sb_overflow_ = false;
        state_ = State::iac;
        step(b, data, events);  // once: the IAC state never comes back here
      }
      break;
  }
}

void ClientCodec::encode(std::span<const std::uint8_t> data, std::vector<std::uint8_t>& out) {
  const bool binary = binary_out();
  out.reserve(out.size() + data.size() + data.size() / 64 + 4);
  for (const std::uint8_t b : data) {
    out.push_back(b);
    if (b == IAC) {
      out.push_back(IAC);
      ++server_.iac_bytes_out;
    } else if (b == CR && !binary) {
      out.push_back(NUL);
    }
  }
}

}  // namespace drivers::rfc2217
