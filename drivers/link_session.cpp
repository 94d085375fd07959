#include "drivers/link_session.hpp"

#include <algorithm>
#include <condition_variable>
#include <stop_token>
#include <mutex>
#include <thread>

#include <fmt/format.h>
#include <spdlog/logger.h>

#include "drivers/log.hpp"

namespace drivers {
namespace {

LinkTime after_ms(int ms) { return LinkClock::now() + std::chrono::milliseconds(ms); }

// Milliseconds from now until t, clamped to [lo, hi] (a read timeout).
int ms_until(LinkTime t, int lo, int hi) {
  if (t == LinkTime::max()) return hi;
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(t - LinkClock::now()).count() + 1;
  return static_cast<int>(std::clamp<long long>(ms, lo, hi));
}

// A read or write that did not transfer data: "sending HELLO to tty ...: link closed (EOF)".
Error io_failure(const IoResult& r, const std::string& where, int write_timeout_ms) {
  if (r.status == IoStatus::closed) return make_error(ErrorKind::closed, fmt::format("{}: link closed ({})", where, r.message));
  if (r.status == IoStatus::timeout)
    return make_error(ErrorKind::timeout, fmt::format("{}: line blocked for {} ms", where, write_timeout_ms));
  return make_error(ErrorKind::io, fmt::format("{}: {}", where, r.message));
}

void trace_rx(spdlog::logger& log, int rc, const wire_frame& f) {
  if (log.should_log(spdlog::level::trace)) log.trace("rx {}", describe_frame(rc, f));
}

}  // namespace

LinkSession::LinkSession(Transport& transport, SessionOptions options)
    : t_(transport), opt_(options), log_(logging::get("link")) {}
LinkSession::~LinkSession() = default;

Expected<void, Error> LinkSession::send(std::span<const std::uint8_t> bytes, const char* what) {
  const IoResult w = t_.write(bytes, opt_.write_timeout_ms);
  traffic_.bytes_sent += w.bytes;
  if (w.status != IoStatus::data)
    return unexpected(io_failure(w, fmt::format("sending {} to {}", what, t_.describe()), opt_.write_timeout_ms));
  ++traffic_.frames_sent;
  return {};
}

// Reads and decodes until on_frame(rc, frame) returns true or the deadline passes.
template <class OnFrame>
Expected<void, Error> LinkSession::receive_until(LinkTime deadline, const char* doing, OnFrame&& on_frame) {
  std::vector<std::uint8_t> buf(1024);
  bool stop = false;
  while (!stop && LinkClock::now() < deadline) {
    const IoResult r = t_.read(buf, ms_until(deadline, 1, 1000));
    if (r.status == IoStatus::timeout) continue;
    if (r.status != IoStatus::data) return unexpected(io_failure(r, fmt::format("{} on {}", doing, t_.describe()), 0));
    traffic_.bytes_received += r.bytes;
    decoder_.push(std::span<const std::uint8_t>(buf.data(), r.bytes), [&](int rc, wire_frame& f) {
      trace_rx(log_, rc, f);
      if (stop) return;
      if (rc == WIRE_OK) ++traffic_.frames_received;
      stop = on_frame(rc, f);
    });
  }
  return {};
}

Expected<wire_frame, Error> LinkSession::request(const wire_frame& frame, const char* what) {
  ControlRequest req(frame, what);
  const int tries = std::max(1, opt_.request_tries);
  const std::string doing = fmt::format("waiting for the {} reply", what);
  std::optional<Error> failure;
  for (int attempt = 0; attempt < tries && !req.done() && !failure; ++attempt) {
    const std::vector<std::uint8_t> bytes = req.next_try(seq_);
    log_.trace("tx {} seq {}", what, seq_.last());
    auto rc = send(bytes, what);
    if (rc) rc = receive_until(after_ms(opt_.request_timeout_ms), doing.c_str(),
                               [&](int result, const wire_frame& f) { return req.on_frame(result, f); });
    if (!rc) failure = rc.error();
  }
  traffic_.unexpected_frames += req.unexpected_frames();
  boot_hellos_ += req.boot_hellos();
  if (req.boot_count_seen() && have_board_) board_.boot_count = *req.boot_count_seen();  // a reboot between runs
  if (failure) return unexpected(*failure);
  if (req.done()) return req.result();
  return unexpected(make_error(ErrorKind::timeout, fmt::format("no reply to {} from {} after {} tries of {} ms", what,
                                                               t_.describe(), tries, opt_.request_timeout_ms)));
}

// Boot noise (banner text, the boot HELLO) until the line is quiet; a HELLO in a foreign
// protocol version is the one thing worth telling.
Expected<void, Error> LinkSession::drain_boot_noise() {
  std::vector<std::uint8_t> buf(1024);
  const auto start = LinkClock::now();
  auto last_byte = start;
  std::optional<Error> fatal;
  while (!fatal && LinkClock::now() - start <= std::chrono::milliseconds(opt_.boot_drain_max_ms) &&
         LinkClock::now() - last_byte <= std::chrono::milliseconds(opt_.boot_quiet_ms)) {
    const IoResult r = t_.read(buf, 10);
    if (r.status == IoStatus::timeout) continue;
    if (r.status != IoStatus::data) return unexpected(io_failure(r, "handshake on " + t_.describe(), 0));
    last_byte = LinkClock::now();
    traffic_.bytes_received += r.bytes;
    decoder_.push(std::span<const std::uint8_t>(buf.data(), r.bytes), [&](int rc, wire_frame& f) {
      trace_rx(log_, rc, f);
      if (rc == WIRE_E_VERSION && f.type == WIRE_HELLO) fatal = version_mismatch(f.version);
    });
  }
  if (fatal) return unexpected(*fatal);
  decoder_.reset();  // a partial frame of banner text is not the start of the next reply
  return {};
}

Expected<BoardInfo, Error> LinkSession::handshake() {
  // A lone delimiter ends whatever partial frame the board's decoder holds (idle fill otherwise).
  const std::uint8_t delimiter = 0;
  (void)t_.write(std::span<const std::uint8_t>(&delimiter, 1), opt_.write_timeout_ms);
  if (auto drained = drain_boot_noise(); !drained) return unexpected(drained.error());
  wire_frame f{};
  wire_pack_empty(&f, WIRE_HELLO);
  auto reply = request(f, "HELLO");
  if (!reply) return unexpected(reply.error());
  auto h = hello_reply(*reply, t_.describe());
  if (!h) return unexpected(h.error());
  board_ = copy_hello_fields<BoardInfo>(*h);
  have_board_ = true;
  return board_;
}

Expected<void, Error> LinkSession::configure(const FilterConfig& config) {
  const wire_configure w = copy_configure_fields<wire_configure>(config);
  wire_frame f{};
  if (wire_pack_configure(&f, &w) != WIRE_OK)
    return unexpected(make_error(ErrorKind::bad_config, "CONFIGURE: a field does not fit its wire width"));
  auto reply = request(f, "CONFIGURE");
  if (!reply) return unexpected(reply.error());
  auto accepted = configure_reply(*reply, w);
  if (accepted) config_ = config;
  return accepted;
}

Expected<void, Error> LinkSession::reset() {
  wire_frame f{};
  wire_pack_empty(&f, WIRE_RESET);
  auto reply = request(f, "RESET");
  if (!reply) return unexpected(reply.error());
  return reset_reply(*reply);
}

Expected<BoardStatus, Error> LinkSession::status() {
  wire_frame f{};
  wire_pack_empty(&f, WIRE_STATUS);
  auto reply = request(f, "STATUS");
  if (!reply) return unexpected(reply.error());
  auto s = status_reply(*reply);
  if (!s) return unexpected(s.error());
  return copy_status_fields<BoardStatus>(*s);
}

StreamPlan LinkSession::stream_plan() const {
  StreamPlan p;
  p.batch_samples = std::clamp(opt_.batch_samples, 1u, static_cast<unsigned>(WIRE_MAX_SAMPLES));
  if (have_board_ && board_.max_batch > 0) p.batch_samples = std::min(p.batch_samples, board_.max_batch);
  p.window_frames = opt_.window_frames;
  p.max_transmissions = opt_.max_transmissions;
  p.frame_timeout_ms = opt_.frame_timeout_ms;
  p.min_frame_timeout_ms = opt_.min_frame_timeout_ms;
  p.adaptive_timeout = opt_.adaptive_timeout;
  p.link_timeout_ms = opt_.link_timeout_ms;
  p.progress_timeout_ms = opt_.progress_timeout_ms;
  p.run_timeout_ms = opt_.run_timeout_ms;
  p.pacing_samples_per_s = opt_.pacing_samples_per_s;
  p.overrun_deadline_ms = opt_.overrun_deadline_ms;
  p.restart_on_board_reset = opt_.restart_on_board_reset && config_.has_value();
  p.max_restarts = opt_.max_restarts;
  p.boot_count = board_.boot_count;
  p.link = t_.describe();
  return p;
}

// Runs the protocol until it leaves `running`: a writer thread sends what it asks for (waiting for
// window space or a pacing due time), this thread reads, decodes, feeds frames and timer ticks.
void LinkSession::pump(StreamProtocol& proto, const ProgressFn& progress) {
  std::mutex m;
  std::condition_variable_any cv;
  // However this function ends (a throwing progress callback too), the jthread's destructor asks
  // the writer to stop, which ends its wait, and joins it.
  std::jthread writer([&](std::stop_token stop) {
    std::unique_lock lk(m);
    while (!stop.stop_requested()) {
      auto tx = proto.next_transmission(LinkClock::now());
      if (!tx) {
        cv.wait_until(lk, stop, std::min(proto.next_transmission_time(), LinkClock::now() + std::chrono::seconds(1)),
                      [&] { return proto.next_transmission_time() <= LinkClock::now(); });
        continue;
      }
      lk.unlock();
      log_.trace("tx SAMPLES seq {} first_index {} count {}", tx->seq, tx->first_index, tx->count);
      const IoResult w = t_.write(tx->bytes, opt_.write_timeout_ms);
      lk.lock();
      traffic_.bytes_sent += w.bytes;
      if (w.status == IoStatus::data)
        proto.on_sent(*tx, LinkClock::now());
      else
        proto.on_write_failed(*tx, w, opt_.write_timeout_ms);
    }
  });
  std::vector<std::uint8_t> buf(4096);
  std::size_t reported = proto.samples_done();
  // What the log has been told: retransmit timeouts and NAKs at debug, run events at info.
  std::uint64_t timeouts = proto.counters().timeouts, naks = proto.counters().naks_gap;
  std::size_t events = proto.counters().events.size();
  const auto log_news = [&] {
    const LinkStats& c = proto.counters();
    if (c.timeouts != timeouts)
      log_.debug("retransmit timeout at sample index {} (rto {:.1f} ms): go back", proto.samples_done(), proto.rto_ms());
    if (c.naks_gap != naks) log_.debug("NAK GAP with output complete through sample index {}", proto.samples_done());
    for (; events < c.events.size(); ++events) log_.info("{}", c.events[events]);
    timeouts = c.timeouts;
    naks = c.naks_gap;
  };
  for (;;) {
    int wait_ms = 10;
    {
      std::lock_guard lk(m);
      proto.on_tick(LinkClock::now());
      log_news();
      if (proto.state() != StreamState::running) break;
      wait_ms = ms_until(proto.next_deadline(), 1, 10);
    }
    cv.notify_all();  // a timeout may have rewound the window
    const IoResult r = t_.read(buf, wait_ms);
    std::size_t done = 0;
    {
      std::lock_guard lk(m);
      if (r.status == IoStatus::data) {
        traffic_.bytes_received += r.bytes;
        decoder_.push(std::span<const std::uint8_t>(buf.data(), r.bytes), [&](int rc, wire_frame& f) {
          trace_rx(log_, rc, f);
          if (rc == WIRE_OK) proto.on_frame(f, LinkClock::now());
        });
      } else if (r.status != IoStatus::timeout) {
        proto.on_read_failed(r);
      }
      log_news();
      done = proto.samples_done();
    }
    cv.notify_all();
    if (progress && done != reported) progress(reported = done, proto.total_samples());
  }
}

Expected<LinkStats, Error> LinkSession::stream(std::span<const std::uint32_t> input_words,
                                               std::span<std::uint32_t> output_words, const ProgressFn& progress) {
  if (output_words.size() < input_words.size())
    return unexpected(make_error(ErrorKind::usage, fmt::format("stream: output span ({}) shorter than input ({})",
                                                               output_words.size(), input_words.size())));
  const std::uint64_t crc0 = decoder_.crc_errors(), framing0 = decoder_.framing_errors(),
                      dropped0 = decoder_.bytes_dropped();
  StreamProtocol proto(stream_plan(), input_words, output_words.first(input_words.size()), seq_, LinkClock::now());
  for (;;) {
    pump(proto, progress);
    if (proto.state() != StreamState::restart_needed) break;
    board_.boot_count = proto.boot_count();
    auto rc = configure(*config_);
    if (rc) rc = reset();
    if (rc) {
      proto.restart(LinkClock::now(), board_.boot_count);
      log_.info("reconfigured, RESET, restarting from sample 0");
    } else {
      proto.restart_failed(rc.error());
    }
  }
  board_.boot_count = proto.boot_count();

  LinkStats st = proto.stats(LinkClock::now());
  st.bytes_sent += traffic_.bytes_sent;
  st.bytes_received += traffic_.bytes_received;
  st.frames_sent += traffic_.frames_sent;
  st.frames_received += traffic_.frames_received;
  st.unexpected_frames += traffic_.unexpected_frames;
  traffic_ = Traffic{};
  st.crc_errors = decoder_.crc_errors() - crc0;
  st.framing_errors = decoder_.framing_errors() - framing0;
  st.resyncs = st.crc_errors + st.framing_errors;
  st.bytes_dropped = decoder_.bytes_dropped() - dropped0;
  if (proto.state() == StreamState::complete) return st;
  Error e = *proto.error();
  e.link_stats = std::make_shared<const LinkStats>(std::move(st));
  return unexpected(std::move(e));
}

}  // namespace drivers
