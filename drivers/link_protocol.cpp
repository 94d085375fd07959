#include "drivers/link_protocol.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

namespace drivers {
namespace {

double ms_between(LinkTime a, LinkTime b) { return std::chrono::duration<double, std::milli>(b - a).count(); }

LinkTime plus_ms(LinkTime t, double ms) {
  return t + std::chrono::duration_cast<LinkClock::duration>(std::chrono::duration<double, std::milli>(ms));
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const double rank = p * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(rank));
  const auto hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (v[hi] - v[lo]) * (rank - static_cast<double>(lo));
}

}  // namespace

nlohmann::json LinkStats::to_json() const {
  nlohmann::json j{
      {"bytes_sent", bytes_sent},
      {"bytes_received", bytes_received},
      {"frames_sent", frames_sent},
      {"frames_received", frames_received},
      {"crc_errors", crc_errors},
      {"framing_errors", framing_errors},
      {"resyncs", resyncs},
      {"bytes_dropped", bytes_dropped},
      {"retransmits", retransmits},
      {"timeouts", timeouts},
      {"duplicates", duplicates},
      {"naks_gap", naks_gap},
      {"naks_stale", naks_stale},
      {"unexpected_frames", unexpected_frames},
      {"board_resets", board_resets},
      {"restarts", restarts},
      {"samples", samples},
      {"samples_done", samples_done},
      {"rtt_count", rtt_count},
      {"rtt_median_ms", rtt_median_ms},
      {"rtt_p99_ms", rtt_p99_ms},
      {"rtt_max_ms", rtt_max_ms},
      {"duration_s", duration_s},
      {"samples_per_s", samples_per_s},
      {"board_cycles_per_batch_mean", board_cycles_per_batch_mean},
      {"board_cycles_per_batch_max", board_cycles_per_batch_max},
      {"board_numeric_flags", board_numeric_flags},
      {"batch_samples", batch_samples},
      {"window_frames", window_frames},
      {"pacing_samples_per_s", pacing_samples_per_s},
      {"overrun_deadline_ms", overrun_deadline_ms},
      {"overruns", overruns},
      {"worst_lateness_ms", worst_lateness_ms},
      {"link_overruns", link_overruns},
      {"link_worst_lateness_ms", link_worst_lateness_ms},
  };
  if (!events.empty()) j["events"] = events;
  return j;
}

std::optional<wire_hello> boot_hello(const wire_frame& frame) noexcept {
  wire_hello h{};
  if (frame.seq != 0 || frame.type != WIRE_HELLO || wire_unpack_hello(&frame, &h) != WIRE_OK) return std::nullopt;
  return h;
}

std::string describe_frame(int decode_result, const wire_frame& f) {
  if (decode_result != WIRE_OK && decode_result != WIRE_E_VERSION && decode_result != WIRE_E_LENGTH)
    return fmt::format("broken frame ({})", wire_result_name(decode_result));
  std::string s = fmt::format("{} seq {}", wire_type_name(f.type), f.seq);
  if (decode_result != WIRE_OK) return s + fmt::format(" ({}, version {}, len {})", wire_result_name(decode_result), f.version, f.len);
  wire_samples samples{};
  wire_filtered filtered{};
  wire_nak nak{};
  wire_error error{};
  if (f.type == WIRE_SAMPLES && wire_unpack_samples(&f, &samples) == WIRE_OK)
    s += fmt::format(" first_index {} count {}", samples.first_index, samples.count);
  else if (f.type == WIRE_FILTERED && wire_unpack_filtered(&f, &filtered) == WIRE_OK)
    s += fmt::format(" first_index {} count {} cycles {}", filtered.first_index, filtered.count, filtered.cycles);
  else if (f.type == WIRE_NAK && wire_unpack_nak(&f, &nak) == WIRE_OK)
    s += fmt::format(" {} expected_index {}", wire_nak_name(nak.reason), nak.expected_index);
  else if (f.type == WIRE_ERROR && wire_unpack_error(&f, &error) == WIRE_OK)
    s += fmt::format(" {} detail {}", wire_error_name(error.code), error.detail);
  return s;
}

Error version_mismatch(unsigned board_version) {
  return make_error(ErrorKind::version_mismatch,
                    fmt::format("protocol version mismatch: the board speaks wire protocol version {}, "
                                "this host speaks version {}",
                                board_version, WIRE_PROTOCOL_VERSION));
}

// ---- RetransmitTimer --------------------------------------------------------------------------

RetransmitTimer::RetransmitTimer(double initial_ms, double min_ms, double max_ms, bool adaptive) noexcept
    : min_ms_(min_ms), max_ms_(std::max(min_ms, max_ms)), adaptive_(adaptive), rto_ms_(initial_ms) {}

void RetransmitTimer::on_rtt_sample(double r) noexcept {
  if (!adaptive_) return;
  if (!have_sample_) {  // 2.2
    srtt_ms_ = r;
    rttvar_ms_ = r / 2;
    have_sample_ = true;
  } else {  // 2.3, RTTVAR first (it uses the old SRTT)
    rttvar_ms_ = 0.75 * rttvar_ms_ + 0.25 * std::abs(srtt_ms_ - r);
    srtt_ms_ = 0.875 * srtt_ms_ + 0.125 * r;
  }
  rto_ms_ = std::clamp(srtt_ms_ + std::max(kGranularityMs, 4 * rttvar_ms_), min_ms_, max_ms_);
}

// ---- control requests -------------------------------------------------------------------------

ControlRequest::ControlRequest(const wire_frame& request, const char* what) : frame_(request), what_(what) {}

std::vector<std::uint8_t> ControlRequest::next_try(SeqCounter& seqs) {
  frame_.version = WIRE_PROTOCOL_VERSION;
  frame_.seq = seqs.next();
  seqs_.push_back(static_cast<std::uint16_t>(frame_.seq));
  return encode_frame(frame_);
}

bool ControlRequest::on_frame(int rc, const wire_frame& f) {
  if (done()) return true;
  const bool ours = std::find(seqs_.begin(), seqs_.end(), f.seq) != seqs_.end();
  if (rc == WIRE_E_VERSION && (ours || f.seq == 0)) {
    error_ = version_mismatch(f.version);
  } else if (rc != WIRE_OK) {
    return false;  // counted by the decoder; the next try repairs it
  } else if (ours) {
    wire_error e{};
    if (f.type == WIRE_ERROR && wire_unpack_error(&f, &e) == WIRE_OK && e.code == WIRE_ERR_VERSION)
      error_ = make_error(ErrorKind::version_mismatch,
                          fmt::format("protocol version mismatch: the board rejected this host's wire protocol "
                                      "version {} (answering {})",
                                      WIRE_PROTOCOL_VERSION, what_));
    else
      reply_ = f;
  } else if (auto hello = boot_hello(f)) {
    if (hello->proto_version != WIRE_PROTOCOL_VERSION) error_ = version_mismatch(hello->proto_version);
    boot_count_ = hello->boot_count;
    ++boot_hellos_;
  } else {
    ++unexpected_;
  }
  return done();
}

Expected<wire_frame, Error> ControlRequest::result() const {
  if (error_) return unexpected(*error_);
  if (reply_) return *reply_;
  throw std::logic_error("ControlRequest::result() before the exchange is over");
}

Expected<wire_hello, Error> hello_reply(const wire_frame& reply, const std::string& link) {
  wire_hello h{};
  if (reply.type != WIRE_HELLO || wire_unpack_hello(&reply, &h) != WIRE_OK)
    return unexpected(make_error(ErrorKind::protocol, fmt::format("handshake on {}: expected a HELLO reply, got {} (len {})",
                                                                  link, wire_type_name(reply.type), reply.len)));
  if (h.proto_version != WIRE_PROTOCOL_VERSION) return unexpected(version_mismatch(h.proto_version));
  return h;
}

Expected<void, Error> configure_reply(const wire_frame& reply, const wire_configure& sent) {
  if (reply.type == WIRE_ACK) return {};
  wire_error e{};
  if (reply.type != WIRE_ERROR || wire_unpack_error(&reply, &e) != WIRE_OK)
    return unexpected(make_error(ErrorKind::protocol,
                                 fmt::format("CONFIGURE answered {} instead of ACK", wire_type_name(reply.type))));
  if (e.code == WIRE_ERR_BAD_CONFIG)
    return unexpected(make_error(ErrorKind::bad_config,
                                 fmt::format("the board refused CONFIGURE: ERROR BAD_CONFIG, detail {} (form {}, p {}, q {})",
                                             e.detail, sent.form, sent.p, sent.q)));
  return unexpected(make_error(ErrorKind::protocol, fmt::format("CONFIGURE answered ERROR {} (detail {})",
                                                                wire_error_name(e.code), e.detail)));
}

Expected<void, Error> reset_reply(const wire_frame& reply) {
  if (reply.type == WIRE_ACK) return {};
  return unexpected(make_error(ErrorKind::protocol,
                               fmt::format("RESET answered {} instead of ACK", wire_type_name(reply.type))));
}

Expected<wire_status, Error> status_reply(const wire_frame& reply) {
  wire_status s{};
  if (reply.type != WIRE_STATUS || wire_unpack_status(&reply, &s) != WIRE_OK)
    return unexpected(make_error(ErrorKind::protocol,
                                 fmt::format("STATUS answered {} (len {})", wire_type_name(reply.type), reply.len)));
  return s;
}

// ---- StreamProtocol ---------------------------------------------------------------------------

StreamProtocol::StreamProtocol(StreamPlan plan, std::span<const std::uint32_t> input, std::span<std::uint32_t> output,
                               SeqCounter& seqs, LinkTime now)
    : plan_(std::move(plan)),
      in_(input),
      out_(output),
      seqs_(seqs),
      rto_(plan_.frame_timeout_ms, plan_.min_frame_timeout_ms, plan_.frame_timeout_ms, plan_.adaptive_timeout),
      boot_count_(plan_.boot_count),
      start_(now),
      attempt_start_(now),
      last_progress_(now),
      progress_from_(now),
      silence_from_(now) {
  plan_.batch_samples = std::clamp(plan_.batch_samples, 1u, static_cast<unsigned>(WIRE_MAX_SAMPLES));
  plan_.window_frames = std::clamp(plan_.window_frames, 1u, static_cast<unsigned>(WIRE_REPLY_CACHE));
  if (out_.size() < in_.size()) throw std::logic_error("StreamProtocol: output shorter than input");
  // Default deadline: the window's span in real time. A reply later than that keeps the batch due
  // window_frames periods later from going out on time: the real-time stream stalls.
  if (plan_.pacing_samples_per_s > 0 && plan_.overrun_deadline_ms <= 0)
    plan_.overrun_deadline_ms = 1000.0 * plan_.window_frames * plan_.batch_samples / plan_.pacing_samples_per_s;
  if (plan_.pacing_samples_per_s <= 0) plan_.overrun_deadline_ms = 0;
  stats_.batch_samples = plan_.batch_samples;
  stats_.window_frames = plan_.window_frames;
  stats_.pacing_samples_per_s = std::max(0.0, plan_.pacing_samples_per_s);
  stats_.overrun_deadline_ms = plan_.overrun_deadline_ms;
  batches_.resize((in_.size() + plan_.batch_samples - 1) / plan_.batch_samples);
  if (batches_.empty()) state_ = StreamState::complete;
}

std::size_t StreamProtocol::samples_through(std::size_t b) const noexcept {
  return std::min(in_.size(), b * plan_.batch_samples);
}
std::size_t StreamProtocol::samples_done() const noexcept { return samples_through(base_); }
unsigned StreamProtocol::count_of(std::size_t b) const noexcept {
  return static_cast<unsigned>(std::min<std::size_t>(plan_.batch_samples, in_.size() - b * plan_.batch_samples));
}
std::size_t StreamProtocol::window_end() const noexcept { return std::min(batches_.size(), base_ + plan_.window_frames); }

std::size_t StreamProtocol::next_pending() const noexcept {
  for (std::size_t i = base_; i < window_end(); ++i)
    if (batches_[i].state == Batch::pending) return i;
  return batches_.size();
}

LinkTime StreamProtocol::due_time(std::size_t b) const {
  if (plan_.pacing_samples_per_s <= 0) return attempt_start_;
  return plus_ms(attempt_start_, 1000.0 * static_cast<double>(samples_through(b)) / plan_.pacing_samples_per_s);
}

// Batches go out in index order, so the host waits for a reply exactly when the oldest batch
// without output has been sent.
bool StreamProtocol::awaiting_reply() const noexcept { return base_ < batches_.size() && batches_[base_].sends > 0; }

std::optional<Transmission> StreamProtocol::next_transmission(LinkTime now) {
  if (state_ != StreamState::running) return std::nullopt;
  const std::size_t b = next_pending();
  if (b == batches_.size()) return std::nullopt;
  Batch& batch = batches_[b];
  if (batch.sends == 0 && now < due_time(b)) return std::nullopt;  // paced: not yet (resends are due at once)
  if (!awaiting_reply()) silence_from_ = progress_from_ = now;  // the link and progress timers run only while a reply is awaited
  batch.state = Batch::in_flight;
  if (++batch.sends > 1) ++stats_.retransmits;
  Transmission t;
  t.seq = seqs_.next();
  t.txn = tx_count_++;
  if (batch.sends == 1) {
    batch.first_txn = t.txn;
    batch.first_sent = now;
  }
  t.first_index = samples_through(b);
  t.count = count_of(b);
  batch.last_txn = t.txn;
  batch.sent = now;
  tx_[t.seq] = TxRecord{b, t.txn, now};

  wire_samples samples{};
  samples.first_index = static_cast<dsp_u32>(t.first_index);
  samples.count = t.count;
  std::copy_n(in_.begin() + static_cast<std::ptrdiff_t>(t.first_index), t.count, samples.words);
  wire_frame frame{};
  (void)wire_pack_samples(&frame, &samples);
  frame.version = WIRE_PROTOCOL_VERSION;
  frame.seq = t.seq;
  t.bytes = encode_frame(frame);
  return t;
}

LinkTime StreamProtocol::next_transmission_time() const {
  if (state_ != StreamState::running) return LinkTime::max();
  const std::size_t b = next_pending();
  if (b == batches_.size()) return LinkTime::max();
  return batches_[b].sends > 0 ? attempt_start_ : due_time(b);
}

LinkTime StreamProtocol::next_deadline() const {
  if (state_ != StreamState::running) return LinkTime::max();
  LinkTime t = LinkTime::max();
  if (plan_.run_timeout_ms > 0) t = plus_ms(start_, plan_.run_timeout_ms);
  if (awaiting_reply()) t = std::min(t, plus_ms(silence_from_, plan_.link_timeout_ms));
  if (awaiting_reply() && plan_.progress_timeout_ms > 0) t = std::min(t, plus_ms(progress_from_, plan_.progress_timeout_ms));
  const Batch& b = batches_[base_];
  if (b.state == Batch::in_flight) t = std::min(t, plus_ms(std::max(b.sent, last_progress_), rto_.rto_ms()));
  return t;
}

void StreamProtocol::on_sent(const Transmission& t, LinkTime now) {
  ++stats_.frames_sent;
  // RTTs run from the end of the write: a frame queued behind others on a slow line is not late.
  const auto it = tx_.find(t.seq);
  if (it == tx_.end() || it->second.txn != t.txn) return;
  it->second.sent = now;
  if (batches_[it->second.batch].last_txn == t.txn) batches_[it->second.batch].sent = now;
}

void StreamProtocol::on_write_failed(const Transmission& t, const IoResult& r, int write_timeout_ms) {
  const ErrorKind kind = r.status == IoStatus::closed    ? ErrorKind::closed
                         : r.status == IoStatus::timeout ? ErrorKind::timeout
                                                         : ErrorKind::io;
  fail(kind, fmt::format("writing SAMPLES at sample index {} failed: {}; link {}", t.first_index,
                         r.status == IoStatus::timeout ? fmt::format("line blocked for {} ms", write_timeout_ms) : r.message,
                         plan_.link));
}

void StreamProtocol::on_read_failed(const IoResult& r) {
  if (r.status == IoStatus::closed)
    fail(ErrorKind::closed, fmt::format("board link closed ({}) at sample index {}; link {}", r.message,
                                        samples_done(), plan_.link));
  else
    fail(ErrorKind::io, fmt::format("reading from the board failed ({}) at sample index {}; link {}", r.message,
                                    samples_done(), plan_.link));
}

void StreamProtocol::fail(ErrorKind kind, std::string message) {
  if (state_ != StreamState::running && state_ != StreamState::restart_needed) return;
  state_ = StreamState::failed;
  error_ = make_error(kind, std::move(message));
}

void StreamProtocol::board_reset(const std::string& why, std::uint32_t new_boot_count) {
  if (state_ != StreamState::running) return;
  reset_at_sample_ = samples_done();
  boot_count_ = new_boot_count;
  ++stats_.board_resets;
  stats_.events.push_back(fmt::format("board reset detected at sample index {} ({})", reset_at_sample_, why));
  if (plan_.restart_on_board_reset && restarts_ < plan_.max_restarts) {
    state_ = StreamState::restart_needed;
    return;
  }
  fail(ErrorKind::board_reset, fmt::format("{}; the run stopped there (output valid through sample index {}); link {}",
                                           stats_.events.back(), reset_at_sample_, plan_.link));
}

void StreamProtocol::restart(LinkTime now, std::uint32_t boot_count) {
  if (state_ != StreamState::restart_needed) throw std::logic_error("StreamProtocol::restart() without a board reset");
  // The filter state is gone, so only a run from sample 0 reproduces a clean run's output.
  ++restarts_;
  ++stats_.restarts;
  stats_.events.back() += "; reconfigured, RESET, restarted from sample 0";
  stats_.samples = 0;
  boot_count_ = boot_count;
  std::fill(batches_.begin(), batches_.end(), Batch{});
  base_ = 0;
  rewind_floor_ = tx_count_;
  tx_.clear();  // replies to the last attempt's transmissions are no output of this one
  attempt_start_ = last_progress_ = progress_from_ = silence_from_ = now;
  state_ = StreamState::running;
}

void StreamProtocol::restart_failed(const Error& why) {
  fail(why.kind, fmt::format("after a board reset at sample index {}: {}", reset_at_sample_, why.message));
}

// Everything in flight goes back to pending: go-back-N from the oldest unanswered batch.
void StreamProtocol::rewind() {
  for (std::size_t i = base_; i < window_end(); ++i)
    if (batches_[i].state == Batch::in_flight) batches_[i].state = Batch::pending;
  rewind_floor_ = tx_count_;
}

void StreamProtocol::on_tick(LinkTime now) {
  if (state_ != StreamState::running) return;
  if (plan_.run_timeout_ms > 0 && ms_between(start_, now) > plan_.run_timeout_ms) {
    fail(ErrorKind::timeout, fmt::format("run timeout: {} ms elapsed with output complete through sample index {}; link {}",
                                         plan_.run_timeout_ms, samples_done(), plan_.link));
    return;
  }
  Batch& b = batches_[base_];
  // The timer runs from the later of the batch's send and the last in-order progress (RFC 6298
  // 5.3: restart the timer when new data is acknowledged). With a full window on a paced line a
  // batch waits behind window-1 others; timing it from its send would fire falsely.
  if (b.state == Batch::in_flight && ms_between(std::max(b.sent, last_progress_), now) > rto_.rto_ms()) {
    if (b.sends >= plan_.max_transmissions) {
      fail(ErrorKind::timeout, fmt::format("board not answering: SAMPLES at sample index {} sent {} times without a "
                                           "reply{}; link {}",
                                           samples_done(), b.sends, malformed_note(), plan_.link));
      return;
    }
    ++stats_.timeouts;
    rewind();
  }
  if (awaiting_reply() && ms_between(silence_from_, now) > plan_.link_timeout_ms) {
    fail(ErrorKind::timeout, fmt::format("board stopped answering: no valid frame for {} ms; output complete through "
                                         "sample index {} of {}{}; link {}",
                                         plan_.link_timeout_ms, samples_done(), in_.size(), malformed_note(), plan_.link));
  }
  // The board answers (or the link timer would have fired) but the output does not grow: NAKs,
  // duplicates or replies the link keeps breaking. Bounded by progress, not by the run's length,
  // so a slow line or a slow board within its budget always finishes.
  if (plan_.progress_timeout_ms > 0 && awaiting_reply() && ms_between(progress_from_, now) > plan_.progress_timeout_ms) {
    fail(ErrorKind::timeout, fmt::format("no progress: no new output for {} ms; output complete through sample index {} "
                                         "of {} ({} retransmissions so far){}; link {}",
                                         plan_.progress_timeout_ms, samples_done(), in_.size(), stats_.retransmits,
                                         malformed_note(), plan_.link));
  }
}

void StreamProtocol::on_frame(const wire_frame& f, LinkTime now) {
  if (state_ != StreamState::running) return;
  silence_from_ = now;
  ++stats_.frames_received;
  const auto rec_it = f.seq != 0 ? tx_.find(static_cast<std::uint16_t>(f.seq)) : tx_.end();
  const TxRecord* rec = rec_it != tx_.end() ? &rec_it->second : nullptr;
  switch (f.type) {
    case WIRE_FILTERED: on_filtered(f, rec, now); return;
    case WIRE_NAK: on_nak(f, rec); return;
    case WIRE_ERROR: on_error(f, rec); return;
    case WIRE_HELLO:
      // Only a board that has just booted sends a seq-0 HELLO (the handshake drained the one of
      // its power-on): a reboot, also when its boot_count did not move (a counter that is not kept
      // across a reset must not hide one).
      if (auto hello = boot_hello(f)) {
        board_reset(hello->boot_count != boot_count_
                        ? fmt::format("unsolicited boot HELLO, boot_count {} -> {}", boot_count_, hello->boot_count)
                        : fmt::format("unsolicited boot HELLO, boot_count {} unchanged", boot_count_),
                    hello->boot_count);
        return;
      }
      break;
    default: break;
  }
  ++stats_.unexpected_frames;
}

std::string StreamProtocol::malformed_note() const {
  if (malformed_replies_ == 0) return {};
  return fmt::format(" ({} malformed replies in all, last: {})", malformed_replies_, last_malformed_);
}

void StreamProtocol::malformed_reply(std::string why) {
  ++stats_.unexpected_frames;
  ++malformed_replies_;
  last_malformed_ = std::move(why);
  if (++malformed_in_a_row_ < kMalformedRepliesInARow) return;
  fail(ErrorKind::protocol,
       fmt::format("the board's replies are malformed: {} FILTERED replies in a row do not fit the SAMPLES they answer "
                   "(last: {}); output complete through sample index {} of {}; link {}",
                   malformed_in_a_row_, last_malformed_, samples_done(), in_.size(), plan_.link));
}

void StreamProtocol::on_filtered(const wire_frame& f, const TxRecord* rec, LinkTime now) {
  wire_filtered m{};
  if (!rec) {  // answers no transmission of this attempt: late, or from before a restart
    ++stats_.unexpected_frames;
    return;
  }
  const int unpacked = wire_unpack_filtered(&f, &m);
  const std::size_t asked = samples_through(rec->batch);
  const auto wrong = [&](const std::string& what) {
    malformed_reply(fmt::format("FILTERED seq {} answering SAMPLES at sample index {} (count {}): {}", f.seq, asked,
                                count_of(rec->batch), what));
  };
  if (unpacked != WIRE_OK) return wrong(fmt::format("does not unpack ({}, payload length {})", wire_result_name(unpacked), f.len));
  if (m.first_index % plan_.batch_samples != 0)
    return wrong(fmt::format("first_index {} is no batch boundary (batch {} samples)", m.first_index, plan_.batch_samples));
  const std::size_t batch = m.first_index / plan_.batch_samples;
  if (batch >= batches_.size())
    return wrong(fmt::format("first_index {} is beyond the run's {} samples", m.first_index, in_.size()));
  if (m.count != count_of(batch))
    return wrong(fmt::format("count {} where the batch at sample index {} has {}", m.count, m.first_index, count_of(batch)));
  malformed_in_a_row_ = 0;
  // Every transmission has its own seq and the reply echoes it, so a retransmission's RTT is
  // unambiguous (Karn's problem does not arise): every matched reply is a sample.
  if (rec->batch == batch) {
    rtts_.push_back(ms_between(rec->sent, now));
    rto_.on_rtt_sample(rtts_.back());
  }
  if (batches_[batch].state == Batch::done) {
    ++stats_.duplicates;
  } else {
    Batch& done = batches_[batch];
    done.state = Batch::done;
    done.cycles = m.cycles;
    // Delivered by the reply to a later transmission: the first one, or its reply, was lost.
    done.resent_delivery = rec->batch != batch || rec->txn != done.first_txn;
    if (plan_.pacing_samples_per_s > 0) done.late_ms = ms_between(due_time(batch), now);
    std::copy_n(m.words, m.count, out_.begin() + static_cast<std::ptrdiff_t>(m.first_index));
    stats_.samples += m.count;
    cycles_sum_ += m.cycles;
    ++cycles_n_;
    stats_.board_cycles_per_batch_max = std::max<std::uint32_t>(stats_.board_cycles_per_batch_max, m.cycles);
    const std::size_t old_base = base_;
    while (base_ < batches_.size() && batches_[base_].state == Batch::done) judge_lateness(base_++);
    if (base_ != old_base) {
      last_progress_ = progress_from_ = now;
      // The batches this advance lets into the window were held by the batch that came in last
      // at the window's base (the old base: the advance waited for it).
      for (std::size_t j = old_base + plan_.window_frames; j < window_end(); ++j)
        batches_[j].released_by_link = batches_[old_base].link_delayed;
    }
    if (base_ == batches_.size()) state_ = StreamState::complete;
  }
  // The board answers in order: a reply to transmission t means every earlier transmission
  // still unanswered lost its request or its reply. Resend those now (the board replays them
  // from its cache) instead of waiting for their timers.
  for (std::size_t i = base_; i < window_end(); ++i)
    if (batches_[i].state == Batch::in_flight && batches_[i].last_txn < rec->txn) batches_[i].state = Batch::pending;
}

// In index order, as the output becomes contiguous. A batch delivered by the reply to a
// retransmission waited for the link's repair. A batch that went out after its due time (hold)
// waited for the window; if the window opened when a batch the link delayed came in, and the board
// then answered within the deadline, the hold made it late: the link's. If the board's own answer
// (first send to reply) took longer than the deadline, it is the board's whatever held it; so is a
// batch held by the board's slowness or a host that did not send it in time, and a batch whose
// first transmission was answered although the timer had resent it (a slow board's spurious resend).
void StreamProtocol::judge_lateness(std::size_t b) {
  if (plan_.pacing_samples_per_s <= 0) return;
  Batch& x = batches_[b];
  const double hold_ms = std::max(0.0, ms_between(due_time(b), x.first_sent));
  const double answer_ms = x.late_ms - hold_ms;
  x.link_delayed = x.resent_delivery || (x.released_by_link && hold_ms > 0 && answer_ms <= plan_.overrun_deadline_ms);
  if (x.link_delayed) {
    stats_.link_worst_lateness_ms = std::max(stats_.link_worst_lateness_ms, x.late_ms);
    if (x.late_ms > plan_.overrun_deadline_ms) ++stats_.link_overruns;
  } else {
    stats_.worst_lateness_ms = std::max(stats_.worst_lateness_ms, x.late_ms);
    if (x.late_ms > plan_.overrun_deadline_ms) ++stats_.overruns;
  }
}

void StreamProtocol::on_nak(const wire_frame& f, const TxRecord* rec) {
  wire_nak m{};
  if (wire_unpack_nak(&f, &m) != WIRE_OK) {
    ++stats_.unexpected_frames;
    return;
  }
  if (m.reason == WIRE_NAK_STALE) {
    ++stats_.naks_stale;
    if (rec && batches_[rec->batch].state != Batch::done)
      fail(ErrorKind::protocol, fmt::format("board cannot replay SAMPLES at sample index {} (older than its reply cache); link {}",
                                            samples_through(rec->batch), plan_.link));
    return;
  }
  ++stats_.naks_gap;
  if (!rec || rec->txn < rewind_floor_) return;  // answers a transmission from before the last rewind
  const std::size_t expected = m.expected_index;
  if (expected % plan_.batch_samples != 0 || expected > in_.size()) {
    fail(ErrorKind::protocol, fmt::format("board NAK GAP expects sample index {}, which is no batch boundary of this run "
                                          "(batch {} samples); link {}",
                                          expected, plan_.batch_samples, plan_.link));
    return;
  }
  if (expected / plan_.batch_samples < base_) {
    board_reset(fmt::format("the board expects sample index {} although it already returned output through {}", expected,
                            samples_done()),
                boot_count_);
    return;
  }
  rewind();
}

void StreamProtocol::on_error(const wire_frame& f, const TxRecord* rec) {
  wire_error m{};
  if (wire_unpack_error(&f, &m) != WIRE_OK) {
    ++stats_.unexpected_frames;
    return;
  }
  const std::size_t at = rec ? samples_through(rec->batch) : samples_done();
  if (m.code == WIRE_ERR_NOT_CONFIGURED) {
    board_reset("the board answered ERROR NOT_CONFIGURED: it lost its configuration", boot_count_);
  } else if (m.code == WIRE_ERR_NUMERIC) {
    if (stats_.board_numeric_flags == 0)
      stats_.events.push_back(fmt::format("board latched numeric fault flags 0x{:08x} at batch from sample index {}", m.detail, at));
    stats_.board_numeric_flags |= m.detail;
  } else {
    fail(ErrorKind::protocol, fmt::format("board answered ERROR {} (detail {}) at sample index {}; link {}",
                                          wire_error_name(m.code), m.detail, at, plan_.link));
  }
}

LinkStats StreamProtocol::stats(LinkTime now) const {
  LinkStats s = stats_;
  s.samples_done = samples_done();
  s.board_cycles_per_batch_mean = cycles_n_ ? static_cast<double>(cycles_sum_) / static_cast<double>(cycles_n_) : 0;
  s.batch_cycles.resize(batches_.size());
  for (std::size_t i = 0; i < batches_.size(); ++i) s.batch_cycles[i] = batches_[i].cycles;
  s.rtt_count = rtts_.size();
  s.rtt_median_ms = percentile(rtts_, 0.5);
  s.rtt_p99_ms = percentile(rtts_, 0.99);
  s.rtt_max_ms = rtts_.empty() ? 0 : *std::max_element(rtts_.begin(), rtts_.end());
  s.duration_s = std::chrono::duration<double>(now - start_).count();
  s.samples_per_s = s.duration_s > 0 ? static_cast<double>(s.samples_done) / s.duration_s : 0;
  return s;
}

}  // namespace drivers
