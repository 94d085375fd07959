// The host side of the board link protocol (docs/protocol.md) without I/O, after python-hyper's
// h11: decoded frames and time in, bytes to send and a state out. LinkSession
// (link_session.hpp) wraps these objects with a Transport and threads; the tests
// (tests/drivers/test_link_protocol.cpp) drive them transition by transition with made-up time.
//
// Time is injected: every call whose outcome depends on time takes `now`. Nothing here reads a
// clock, sleeps, logs or touches a transport. Not thread-safe: the session serialises access
// with one mutex.
#pragma once

#include <chrono>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <unordered_map>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "drivers/errors.hpp"
#include "drivers/expected.hpp"
#include "drivers/frame_io.hpp"
#include "drivers/transport.hpp"

namespace drivers {

using LinkClock = std::chrono::steady_clock;
using LinkTime = LinkClock::time_point;

// Statistics of one LinkSession::stream() call (all restarts included). On success stream()
// returns them; on failure the Error carries them (Error::link_stats), so the valid output
// prefix (samples_done) and the events are known either way.
struct LinkStats {
  std::uint64_t bytes_sent = 0, bytes_received = 0;
  std::uint64_t frames_sent = 0, frames_received = 0;  // received = frames that decoded OK
  std::uint64_t crc_errors = 0, framing_errors = 0, resyncs = 0, bytes_dropped = 0;
  std::uint64_t retransmits = 0;   // SAMPLES frames sent more than once
  std::uint64_t timeouts = 0;      // retransmit timer expiries
  std::uint64_t duplicates = 0;    // FILTERED for a batch already held: dropped
  std::uint64_t naks_gap = 0, naks_stale = 0;
  std::uint64_t unexpected_frames = 0;  // stray replies (unknown seq, wrong type, no batch of this run)
  std::uint64_t board_resets = 0, restarts = 0;
  std::uint64_t samples = 0;       // samples whose output is held
  std::uint64_t samples_done = 0;  // output words [0, samples_done) are valid
  std::uint64_t rtt_count = 0;
  double rtt_median_ms = 0, rtt_p99_ms = 0, rtt_max_ms = 0;  // SAMPLES write done -> its reply decoded
  double duration_s = 0, samples_per_s = 0;
  double board_cycles_per_batch_mean = 0;
  std::uint32_t board_cycles_per_batch_max = 0;
  std::uint32_t board_numeric_flags = 0;  // ERROR NUMERIC latched during the run (0 = none)
  // FILTERED `cycles` of every batch of the run's last attempt, by batch (first_index / batch):
  // what the board claims each batch cost, for the host's plausibility check against its model
  // (rig's cycles_below_floor). Not in to_json (one entry a batch).
  std::vector<std::uint32_t> batch_cycles;
  unsigned batch_samples = 0, window_frames = 0;
  // Pacing (SessionOptions::pacing_samples_per_s; all 0 when unpaced). A batch is due at
  // first_index / rate after the (re)start; its lateness is when its first FILTERED arrived minus
  // that due time; an overrun is a batch later than overrun_deadline_ms (the deadline used).
  // Blame (docs/link.md "Pacing"): a batch is delayed by the link when the reply that delivered it
  // answered a retransmission (its first transmission or its reply was lost), or when it went out
  // after its due time only because the window opened when a batch the link delayed came in, and
  // the board then answered it within the deadline. Late batches the link delayed are
  // link_overruns; the rest are the board's overruns.
  // worst_lateness_ms is over the batches the link did not delay, link_worst_lateness_ms over those
  // it did.
  double pacing_samples_per_s = 0, overrun_deadline_ms = 0;
  std::uint64_t overruns = 0;
  double worst_lateness_ms = 0;
  std::uint64_t link_overruns = 0;
  double link_worst_lateness_ms = 0;
  // What happened, in order: "board reset detected at sample index 7992 (...); reconfigured,
  // RESET, restarted from sample 0", "board latched numeric fault flags 0x... at ...".
  std::vector<std::string> events;

  // Every field; "events" only when there are any.
  nlohmann::json to_json() const;
};

// Host sequence numbers: previous + 1 modulo 65536, skipping 0, which only the board's
// unsolicited boot HELLO carries (docs/protocol.md 6.1). The one place that rule lives; control
// requests and SAMPLES share one counter.
class SeqCounter {
 public:
  explicit SeqCounter(std::uint16_t last = 0) noexcept : last_(last) {}
  std::uint16_t next() noexcept {
    if (++last_ == 0) last_ = 1;
    return last_;
  }
  std::uint16_t last() const noexcept { return last_; }

 private:
  std::uint16_t last_;
};

// The board's unsolicited boot HELLO (seq 0, a HELLO payload), or nullopt for any other frame.
std::optional<wire_hello> boot_hello(const wire_frame& frame) noexcept;

// One line naming a frame for traces: "SAMPLES seq 12 first_index 96 count 32".
std::string describe_frame(int decode_result, const wire_frame& frame);

Error version_mismatch(unsigned board_version);

// The retransmission timeout of RFC 6298 section 2 (alpha 1/8, beta 1/4, K 4, clock granularity
// G = 10 ms), clamped to [min_ms, max_ms] instead of its 1 s floor (a serial line's RTT is
// milliseconds), and without the back-off of 5.5: a point-to-point line has no congestion to back
// off from, and a spurious retransmission only costs a replay the host drops as a duplicate.
// The timer restart of 5.3 is the caller's (StreamProtocol times the oldest batch from the later
// of its send and the last in-order progress).
class RetransmitTimer {
 public:
  static constexpr double kGranularityMs = 10;
  RetransmitTimer(double initial_ms, double min_ms, double max_ms, bool adaptive) noexcept;
  void on_rtt_sample(double rtt_ms) noexcept;  // ignored when not adaptive
  double rto_ms() const noexcept { return rto_ms_; }
  double srtt_ms() const noexcept { return srtt_ms_; }
  double rttvar_ms() const noexcept { return rttvar_ms_; }

 private:
  double min_ms_, max_ms_;
  bool adaptive_;
  bool have_sample_ = false;
  double srtt_ms_ = 0, rttvar_ms_ = 0, rto_ms_;
};

// One stop-and-wait control request (HELLO, CONFIGURE, RESET, STATUS): every try carries a fresh
// seq, and the reply to any of them is accepted.
class ControlRequest {
 public:
  ControlRequest(const wire_frame& request, const char* what);

  // The encoded next try, with a fresh seq from `seqs`.
  std::vector<std::uint8_t> next_try(SeqCounter& seqs);
  // Feeds one decoded frame (`decode_result` from the decoder). True once the exchange is over:
  // then result() is the reply frame or a version_mismatch Error.
  bool on_frame(int decode_result, const wire_frame& frame);
  bool done() const noexcept { return reply_ || error_; }
  Expected<wire_frame, Error> result() const;

  std::uint64_t unexpected_frames() const noexcept { return unexpected_; }
  // boot_count of an unsolicited boot HELLO seen meanwhile (the board rebooted between runs).
  std::optional<std::uint32_t> boot_count_seen() const noexcept { return boot_count_; }
  // How many boot HELLOs arrived meanwhile: each is a reboot, whatever boot_count it carries.
  unsigned boot_hellos() const noexcept { return boot_hellos_; }

 private:
  wire_frame frame_;
  const char* what_;
  std::vector<std::uint16_t> seqs_;
  std::optional<wire_frame> reply_;
  std::optional<Error> error_;
  unsigned boot_hellos_ = 0;
  std::uint64_t unexpected_ = 0;
  std::optional<std::uint32_t> boot_count_;
};

// What the replies to the control requests mean (`link` names the transport in messages).
Expected<wire_hello, Error> hello_reply(const wire_frame& reply, const std::string& link);
Expected<void, Error> configure_reply(const wire_frame& reply, const wire_configure& sent);
Expected<void, Error> reset_reply(const wire_frame& reply);
Expected<wire_status, Error> status_reply(const wire_frame& reply);

// Everything one stream() call needs to know, fixed for its duration.
struct StreamPlan {
  unsigned batch_samples = 32;   // clamped to [1, WIRE_MAX_SAMPLES]; the session also to max_batch
  unsigned window_frames = 8;    // clamped to [1, WIRE_REPLY_CACHE]
  int max_transmissions = 16;
  double frame_timeout_ms = 1000, min_frame_timeout_ms = 40;
  bool adaptive_timeout = true;
  int link_timeout_ms = 3000;
  // No new output (samples_done not growing) for this long while a reply is awaited: fail. 0 = none.
  int progress_timeout_ms = 0;
  int run_timeout_ms = 0;  // an absolute cap on the whole stream; 0 = none
  double pacing_samples_per_s = 0;  // 0 = unpaced
  double overrun_deadline_ms = 0;   // 0 = the window's span: window_frames * batch_samples / rate
  bool restart_on_board_reset = false;
  unsigned max_restarts = 2;
  std::uint32_t boot_count = 0;  // the board's, from the handshake
  std::string link;              // the transport's describe(), for messages
};

enum class StreamState {
  running,
  complete,        // every output word held
  restart_needed,  // the board reset and the plan allows a restart: reconfigure, RESET, restart()
  failed,          // error() says why and names the sample index
};

// A SAMPLES frame to write now.
struct Transmission {
  std::uint16_t seq = 0;
  std::uint64_t txn = 0;  // the run's transmission number
  std::size_t first_index = 0;
  unsigned count = 0;
  std::vector<std::uint8_t> bytes;  // COBS-encoded with its delimiter
};

// Streaming SAMPLES through the board with go-back-N (docs/protocol.md 7, docs/link.md):
// up to window_frames batches in flight, every transmission with its own seq, duplicate
// FILTERED dropped, in-order replies proving earlier losses, NAK GAP rewinds, the retransmit
// timer, reset detection, the link, progress and run timeouts, and pacing.
class StreamProtocol {
 public:
  // `input` and `output` (same size) must outlive the object; output words are written as
  // FILTERED replies arrive.
  StreamProtocol(StreamPlan plan, std::span<const std::uint32_t> input, std::span<std::uint32_t> output,
                 SeqCounter& seqs, LinkTime now);

  StreamState state() const noexcept { return state_; }
  const std::optional<Error>& error() const noexcept { return error_; }
  std::size_t samples_done() const noexcept;
  std::size_t total_samples() const noexcept { return in_.size(); }
  std::uint32_t boot_count() const noexcept { return boot_count_; }
  double rto_ms() const noexcept { return rto_.rto_ms(); }

  // The frame to write now, if the window has room and pacing allows; it counts as in flight
  // from `now`. Call on_sent or on_write_failed when its write returns.
  std::optional<Transmission> next_transmission(LinkTime now);
  // When next_transmission can next yield something without any other input: now-or-earlier
  // if it can now, a pacing due time, or LinkTime::max() (waits for a reply or a timer).
  LinkTime next_transmission_time() const;
  // When on_tick next has something to do (retransmit, link, progress or run timeout); LinkTime::max() if
  // no timer runs.
  LinkTime next_deadline() const;

  void on_sent(const Transmission& t, LinkTime now);
  void on_write_failed(const Transmission& t, const IoResult& result, int write_timeout_ms);
  void on_frame(const wire_frame& frame, LinkTime now);  // a frame that decoded OK
  void on_read_failed(const IoResult& result);          // closed or error
  void on_tick(LinkTime now);                           // timers

  // After restart_needed: the board was reconfigured and RESET; stream again from sample 0.
  void restart(LinkTime now, std::uint32_t boot_count);
  // After restart_needed: reconfiguring failed.
  void restart_failed(const Error& why);

  // Counters so far, with the derived figures (RTT percentiles, duration, rate) as of `now`.
  // Byte counts and decoder errors are the I/O layer's to fill in.
  LinkStats stats(LinkTime now) const;
  // The raw counters and events so far, cheaply (derived figures not filled in).
  const LinkStats& counters() const noexcept { return stats_; }

 private:
  struct Batch {
    enum State : std::uint8_t { pending, in_flight, done };
    State state = pending;
    int sends = 0;
    std::uint64_t first_txn = 0, last_txn = 0;
    LinkTime sent{}, first_sent{};
    bool resent_delivery = false;   // done by the reply to a transmission other than its first
    bool released_by_link = false;  // the window let it out when a batch the link delayed came in
    bool link_delayed = false;      // judge_lateness's verdict
    double late_ms = 0;             // paced: when its first FILTERED arrived minus its due time
    std::uint32_t cycles = 0;       // FILTERED cycles of the reply that delivered it
  };
  struct TxRecord {
    std::size_t batch;
    std::uint64_t txn;
    LinkTime sent;
  };

  std::size_t samples_through(std::size_t batch) const noexcept;
  unsigned count_of(std::size_t batch) const noexcept;
  std::size_t window_end() const noexcept;
  std::size_t next_pending() const noexcept;
  LinkTime due_time(std::size_t batch) const;
  bool awaiting_reply() const noexcept;
  void rewind();
  void fail(ErrorKind kind, std::string message);
  void board_reset(const std::string& why, std::uint32_t new_boot_count);
  void on_filtered(const wire_frame& f, const TxRecord* rec, LinkTime now);
  // Paced: counts batch b's lateness as the board's or the link's, in index order (as the output
  // becomes contiguous).
  void judge_lateness(std::size_t b);
  // A FILTERED reply to one of this attempt's transmissions that does not fit it: counted, and
  // kMalformedRepliesInARow of them with no good reply between fail the stream at once (a CRC-
  // valid frame that does not fit is a board bug, not line noise, and retrying will not help).
  void malformed_reply(std::string why);
  std::string malformed_note() const;  // " (N malformed replies in all, last: ...)" for a timeout's message
  static constexpr unsigned kMalformedRepliesInARow = 4;
  void on_nak(const wire_frame& f, const TxRecord* rec);
  void on_error(const wire_frame& f, const TxRecord* rec);

  StreamPlan plan_;
  std::span<const std::uint32_t> in_;
  std::span<std::uint32_t> out_;
  SeqCounter& seqs_;
  RetransmitTimer rto_;
  StreamState state_ = StreamState::running;
  std::optional<Error> error_;
  std::uint32_t boot_count_;
  unsigned restarts_ = 0;
  std::size_t reset_at_sample_ = 0;

  std::vector<Batch> batches_;
  std::size_t base_ = 0;  // oldest batch without output
  std::uint64_t tx_count_ = 0, rewind_floor_ = 0;
  std::unordered_map<std::uint16_t, TxRecord> tx_;
  LinkTime start_, attempt_start_;
  LinkTime last_progress_;  // base_ last advanced (RFC 6298 5.3)
  LinkTime progress_from_;  // the later of last_progress_ and the send that started a wait for replies
  LinkTime silence_from_;   // last valid frame, or the send that started a wait for replies

  LinkStats stats_;
  unsigned malformed_in_a_row_ = 0;
  std::uint64_t malformed_replies_ = 0;
  std::string last_malformed_;
  std::vector<double> rtts_;
  std::uint64_t cycles_sum_ = 0, cycles_n_ = 0;
};

}  // namespace drivers
