// LinkSession: the host side of the board protocol (docs/protocol.md, docs/link.md) over any
// Transport: handshake, CONFIGURE, RESET, STATUS, then pipelined streaming of SAMPLES with
// go-back-N retransmission, duplicate suppression, board-reset detection and optional pacing.
// The protocol decisions live in drivers/link_protocol.hpp (no I/O, tested without threads);
// this class does the reading, writing, waiting and threads around them.
//
// Samples are C3x single-precision words in and out: the session converts nothing.
//
// Ownership: the session borrows the Transport (it must outlive the session) and owns nothing
//   else outside itself. Blocking: every call returns within its configured timeouts
//   (SessionOptions); stream() starts one writer thread for its duration and joins it before
//   returning, also on error. Threading: a session is used from one thread at a time.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <spdlog/fwd.h>

#include "drivers/board_types.hpp"
#include "drivers/errors.hpp"
#include "drivers/expected.hpp"
#include "drivers/frame_io.hpp"
#include "drivers/link_protocol.hpp"
#include "drivers/transport.hpp"

namespace drivers {

struct SessionOptions {
  unsigned batch_samples = 32;       // samples per SAMPLES frame (clamped to the board's max_batch)
  unsigned window_frames = 8;        // SAMPLES frames in flight (<= kReplyCacheDepth)
  int request_timeout_ms = 300;      // per try of a control request (HELLO, CONFIGURE, RESET, STATUS)
  int request_tries = 6;             // tries of a control request before giving up
  int boot_quiet_ms = 60;            // handshake: drain boot noise until the line is quiet this long
  int boot_drain_max_ms = 500;       // ... but no longer than this
  int frame_timeout_ms = 1000;       // retransmit timeout of a SAMPLES frame: initial value and cap
  int min_frame_timeout_ms = 40;     // floor of the adaptive timeout
  bool adaptive_timeout = true;      // timeout = smoothed RTT + 4 * RTT deviation (RFC 6298 style)
  int max_transmissions = 16;        // of one batch before the board is declared unresponsive
  int link_timeout_ms = 3000;        // no valid frame from the board this long while waiting: fail
  int progress_timeout_ms = 0;       // no new output this long while a reply is awaited: fail; 0 = none
  int run_timeout_ms = 0;            // overall deadline of one stream() call; 0 = none
  int write_timeout_ms = 2000;       // one frame write may block this long
  bool restart_on_board_reset = false;  // reconfigure + RESET + restart from sample 0 (reported)
  unsigned max_restarts = 2;
  // Pacing: a batch is sent no earlier than first_index / rate after the stream (re)started, as
  // if the samples arrived in real time. 0 = as fast as the window allows.
  double pacing_samples_per_s = 0;
  // A paced batch whose FILTERED arrives later than this after its due time is an overrun
  // (LinkStats::overruns, or link_overruns when the link delayed it: link_protocol.hpp). 0 = the window's span, window_frames * batch_samples / rate: a reply
  // later than that holds back the batch due window_frames periods later, so the real-time
  // stream stalls.
  double overrun_deadline_ms = 0;
};

// Called from stream()'s thread whenever the contiguous output grows: (samples_done, total).
using ProgressFn = std::function<void(std::size_t, std::size_t)>;

class LinkSession {
 public:
  explicit LinkSession(Transport& transport, SessionOptions options = {});
  ~LinkSession();
  LinkSession(const LinkSession&) = delete;
  LinkSession& operator=(const LinkSession&) = delete;

  // Drains boot noise, sends HELLO, checks the protocol version (a mismatch names both).
  Expected<BoardInfo, Error> handshake();
  // CONFIGURE: ACK, or an error naming the board's BAD_CONFIG detail. Remembered for restarts.
  Expected<void, Error> configure(const FilterConfig& config);
  // RESET: filter state and the board's sample index back to 0.
  Expected<void, Error> reset();
  Expected<BoardStatus, Error> status();

  // Streams input_words through the configured board into output_words (same size). The board's
  // sample index must be 0 (after configure() or reset()). Success: the run's LinkStats (with
  // samples_done == input size and the events). Failure: an Error naming the sample index, whose
  // link_stats holds the statistics so far: output words [0, link_stats->samples_done) are valid,
  // link_stats->events says what happened (a usage error has no link_stats).
  Expected<LinkStats, Error> stream(std::span<const std::uint32_t> input_words, std::span<std::uint32_t> output_words,
                                    const ProgressFn& progress = {});

  const BoardInfo& board() const noexcept { return board_; }
  // Boot HELLOs (seq 0) control requests have met since the session began: a reboot each.
  std::uint64_t boot_hellos_seen() const noexcept { return boot_hellos_; }
  const SessionOptions& options() const noexcept { return opt_; }

 private:
  // Bytes and frames of the traffic since the last stream() (folded into its statistics).
  struct Traffic {
    std::uint64_t bytes_sent = 0, bytes_received = 0, frames_sent = 0, frames_received = 0, unexpected_frames = 0;
  };
  Expected<wire_frame, Error> request(const wire_frame& frame, const char* what);
  Expected<void, Error> send(std::span<const std::uint8_t> bytes, const char* what);
  template <class OnFrame>
  Expected<void, Error> receive_until(LinkTime deadline, const char* doing, OnFrame&& on_frame);
  Expected<void, Error> drain_boot_noise();
  void pump(StreamProtocol& protocol, const ProgressFn& progress);
  StreamPlan stream_plan() const;

  Transport& t_;
  SessionOptions opt_;
  BoardInfo board_{};
  bool have_board_ = false;
  std::optional<FilterConfig> config_;
  FrameDecoder decoder_;
  SeqCounter seq_;
  Traffic traffic_{};
  std::uint64_t boot_hellos_ = 0;
  spdlog::logger& log_;
};

}  // namespace drivers
