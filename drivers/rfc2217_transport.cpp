#include "drivers/rfc2217_transport.hpp"

#include <algorithm>
#include <chrono>

#include <fmt/format.h>

#include "hostio/tcp.hpp"

namespace drivers {

namespace {
using Clock = std::chrono::steady_clock;

int remaining_ms(Clock::time_point deadline) {
  const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
  return left > 0 ? static_cast<int>(left) : 0;
}

// Printable excerpt of what a server said before hanging up (ser2net explains itself in text).
std::string printable(std::span<const std::uint8_t> bytes) {
  std::string s;
  for (const std::uint8_t b : bytes.first(std::min<std::size_t>(bytes.size(), 120))) {
    if (b >= 0x20 && b < 0x7f) s += static_cast<char>(b);
    else if (!s.empty() && s.back() != ' ') s += ' ';
  }
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s;
}
}  // namespace

Rfc2217Transport::Rfc2217Transport(std::string host, std::string port, rfc2217::ComPortSettings settings,
                                   int connect_timeout_ms)
    : host_(std::move(host)), port_(std::move(port)), settings_(settings), connect_timeout_ms_(connect_timeout_ms),
      tcp_(host_, port_, connect_timeout_ms), codec_(settings) {
  raw_.resize(4096);
}

Rfc2217Transport::~Rfc2217Transport() { close(); }

std::string Rfc2217Transport::describe() const {
  return fmt::format("rfc2217://{} {}", hostio::join_host_port(host_, port_), rfc2217::to_string(settings_));
}

bool Rfc2217Transport::is_open() const noexcept { return tcp_.is_open(); }

rfc2217::ServerState Rfc2217Transport::server_state() const {
  std::lock_guard lk(codec_mutex_);
  return codec_.server();
}

bool Rfc2217Transport::binary_both_ways() const {
  std::lock_guard lk(codec_mutex_);
  return codec_.binary_in() && codec_.binary_out();
}

bool Rfc2217Transport::flush_protocol_locked(int timeout_ms) {
  {
    std::lock_guard lk(codec_mutex_);
    if (codec_.has_output()) {
      const auto out = codec_.take_output();
      tail_.insert(tail_.end(), out.begin(), out.end());
    }
  }
  if (tail_.empty()) return true;
  const IoResult r = tcp_.write(tail_, timeout_ms);
  tail_.erase(tail_.begin(), tail_.begin() + static_cast<std::ptrdiff_t>(std::min(r.bytes, tail_.size())));
  return tail_.empty();
}

void Rfc2217Transport::absorb(std::span<const std::uint8_t> raw) {
  bool resumed = false, answer = false;
  {
    std::lock_guard lk(codec_mutex_);
    const bool was_suspended = codec_.server().flow_suspended;
    codec_.decode(raw, rx_);
    resumed = was_suspended && !codec_.server().flow_suspended;
    answer = codec_.has_output();
  }
  if (resumed) resumed_.notify_all();
  if (answer) {
    // Answer now if the line is free; a writer holding it sends the answer before its data.
    std::unique_lock w(write_mutex_, std::try_to_lock);
    if (w.owns_lock()) (void)flush_protocol_locked(0);
  }
}

OpenResult Rfc2217Transport::open() {
  if (is_open()) return {};
  if (auto rc = tcp_.open(); !rc) {
    Error e = rc.error();
    if (e.kind != ErrorKind::busy) e.message = fmt::format("rfc2217://{}:{}: {}", host_, port_, e.message);
    return unexpected(e);
  }
  {
    std::lock_guard lk(codec_mutex_);
    codec_ = rfc2217::ClientCodec(settings_);
    codec_.start();
  }
  rx_.clear();
  rx_pos_ = 0;
  tail_.clear();
  std::size_t raw_seen = 0;

  auto fail = [&](ErrorKind kind, std::string why) -> OpenResult {
    const std::string said = printable(rx_);
    tcp_.close();
    rx_.clear();
    return unexpected(make_error(kind, fmt::format("rfc2217://{}:{}: {}{}", host_, port_, why,
                                                   said.empty() ? "" : fmt::format(" (the server said: \"{}\")", said))));
  };
  const auto deadline = Clock::now() + std::chrono::milliseconds(connect_timeout_ms_);
  for (;;) {
    {
      std::lock_guard w(write_mutex_);
      if (!flush_protocol_locked(remaining_ms(deadline)) && remaining_ms(deadline) == 0)
        return fail(ErrorKind::timeout, fmt::format("the server does not take our negotiation within {} ms", connect_timeout_ms_));
    }
    bool ready = false, heard = false;
    std::string failure;
    {
      std::lock_guard lk(codec_mutex_);
      ready = codec_.ready();
      heard = codec_.heard_telnet();
      failure = codec_.failure();
    }
    if (!failure.empty()) return fail(ErrorKind::bad_config, failure);
    if (ready) break;
    const IoResult r = tcp_.read(raw_, remaining_ms(deadline));
    if (r.status == IoStatus::data) {
      raw_seen += r.bytes;
      std::lock_guard lk(codec_mutex_);
      codec_.decode(std::span(raw_).first(r.bytes), rx_);
      continue;
    }
    if (r.status == IoStatus::closed) {
      // ser2net explains a refusal in plain text before hanging up: "Port already in use".
      const bool in_use = printable(rx_).find("in use") != std::string::npos;
      return fail(in_use ? ErrorKind::busy : ErrorKind::closed,
                  fmt::format("the server closed the connection during the RFC 2217 negotiation ({}){}", r.message,
                              in_use ? ": port busy, held by another client of the server"
                                     : "; ser2net does so when the port is in use or its device cannot be opened"));
    }
    if (r.status == IoStatus::error) return fail(ErrorKind::io, r.message);
    if (!heard)
      return fail(ErrorKind::timeout,
                  fmt::format("no telnet negotiation within {} ms ({} bytes received, none of them telnet): is it a raw "
                              "TCP port? Use tcp://{} for those",
                              connect_timeout_ms_, raw_seen, hostio::join_host_port(host_, port_)));
    return fail(ErrorKind::timeout, fmt::format("the RFC 2217 negotiation did not finish within {} ms (settings {} not all "
                                                "confirmed)",
                                                connect_timeout_ms_, rfc2217::to_string(settings_)));
  }
  return {};
}

void Rfc2217Transport::close() noexcept {
  tcp_.close();
  resumed_.notify_all();
  rx_.clear();
  rx_pos_ = 0;
}

IoResult Rfc2217Transport::read(std::span<std::uint8_t> buffer, int timeout_ms) {
  if (!is_open()) return IoResult::error("not open");
  if (buffer.empty()) return IoResult::data(0);
  const auto deadline = Clock::now() + std::chrono::milliseconds(timeout_ms);
  for (;;) {
    if (rx_pos_ < rx_.size()) {
      const std::size_t n = std::min(buffer.size(), rx_.size() - rx_pos_);
      std::copy_n(rx_.begin() + static_cast<std::ptrdiff_t>(rx_pos_), n, buffer.begin());
      rx_pos_ += n;
      if (rx_pos_ == rx_.size()) {
        rx_.clear();
        rx_pos_ = 0;
      }
      return IoResult::data(n);
    }
    const IoResult r = tcp_.read(raw_, remaining_ms(deadline));
    if (r.status != IoStatus::data) return r;  // timeout, closed, error: nothing decoded is pending
    absorb(std::span(raw_).first(r.bytes));
  }
}

IoResult Rfc2217Transport::write(std::span<const std::uint8_t> bytes, int timeout_ms) {
  if (!is_open()) return IoResult::error("not open");
  const auto deadline = Clock::now() + std::chrono::milliseconds(timeout_ms);
  std::unique_lock w(write_mutex_);
  bool binary = true;
  std::vector<std::uint8_t> wire;
  {
    std::unique_lock lk(codec_mutex_);
    if (codec_.server().flow_suspended &&
        !resumed_.wait_until(lk, deadline, [&] { return !codec_.server().flow_suspended || !tcp_.is_open(); }))
      return IoResult::timed_out(0);  // the server asked us to hold (FLOWCONTROL-SUSPEND)
  }
  if (!flush_protocol_locked(remaining_ms(deadline))) {
    if (!tcp_.is_open()) return IoResult::closed("closed");
    return IoResult::timed_out(0);
  }
  {
    std::lock_guard lk(codec_mutex_);
    binary = codec_.binary_out();
    codec_.encode(bytes, wire);
  }
  const IoResult r = tcp_.write(wire, remaining_ms(deadline));
  if (r.status == IoStatus::data) return IoResult::data(bytes.size());
  // Partly sent: count the board bytes whose first wire byte went out; the rest of a split
  // escape (the second 0xFF, the NUL after CR) goes first next time, so the stream stays valid.
  const rfc2217::PartialWrite p = rfc2217::account_partial_write(bytes, binary, r.bytes);
  tail_.assign(wire.begin() + static_cast<std::ptrdiff_t>(p.owed_begin), wire.begin() + static_cast<std::ptrdiff_t>(p.owed_end));
  if (r.status == IoStatus::timeout) return IoResult::timed_out(p.data_bytes);
  return r;
}

}  // namespace drivers
