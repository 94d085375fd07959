// Phases "connect" and "stream": the link to the board. The transport comes from the factory the
// caller passes in (drivers::open_transport by default: a serial port, TCP, or a spawned
// emulator), optionally wrapped in the fault injector; LinkSession handshakes, configures and
// streams with a window of frames in flight, repairing losses by go-back-N (docs/link.md).
#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "drivers/fault_injector.hpp"
#include "drivers/open_transport.hpp"
#include "rig/core/phases.hpp"

namespace rig::core {

std::optional<unsigned> known_line_baud(const Scenario& sc, const std::string& port, std::optional<unsigned> stated) {
  if (!stated && sc.link.baud > 0) stated = static_cast<unsigned>(sc.link.baud);
  auto parsed = drivers::parse_port(port);
  if (!parsed) return stated;
  switch (parsed->kind) {
    case drivers::PortKind::rfc2217: return parsed->baud.value_or(stated.value_or(drivers::SerialSettings{}.baud));
    case drivers::PortKind::serial: return stated.value_or(drivers::SerialSettings{}.baud);
    case drivers::PortKind::emulator: {
      // The emulator's arguments in connect_phase's order: the port's, the scenario's, then the
      // scenario's baud; vc33-emu takes the last --baud.
      std::vector<std::string> args = parsed->emulator_args;
      args.insert(args.end(), sc.link.emulator_args.begin(), sc.link.emulator_args.end());
      std::optional<unsigned> baud;
      for (std::size_t i = 0; i + 1 < args.size(); ++i)
        if (args[i] == "--baud") {
          try {
            baud = static_cast<unsigned>(std::stoul(args[i + 1]));
          } catch (const std::exception&) {
            baud.reset();  // the emulator refuses it at start
          }
        }
      if (sc.link.baud > 0) baud = static_cast<unsigned>(sc.link.baud);
      return baud;
    }
    case drivers::PortKind::tcp:
    case drivers::PortKind::tty: return stated;
  }
  return stated;
}

StreamBounds stream_bounds(const Scenario& sc, std::optional<unsigned> baud, double rate_hz) {
  StreamBounds b;
  b.baud = baud.value_or(0);
  const double line_baud = baud && *baud > 0 ? static_cast<double>(*baud) : kAssumedBaud;
  const double batch = sc.link.batch, window = sc.link.window;
  // One SAMPLES or FILTERED frame on the line: 4 bytes a sample plus at most 32 of header, CRC,
  // COBS and delimiter; 10 bits a byte (8N1).
  b.frame_line_ms = 1000.0 * 10.0 * (4.0 * batch + 32.0) / line_baud;
  // A board within its CPU budget computes a batch in at most batch / rate of real time.
  b.batch_board_ms = rate_hz > 0 ? 1000.0 * batch / rate_hz : 0.0;
  const double base = std::max(3000, 3 * sc.link.timeout_ms);
  // Between two valid frames: one frame each way on the line and one batch on the board.
  b.link_timeout_ms = base + 2.0 * b.frame_line_ms + b.batch_board_ms;
  // Between two advances of the output: the window and one more each way (the resent oldest batch
  // behind a window already on the line), both directions counted as if they shared one line, and
  // as many batches on the board.
  b.progress_timeout_ms = b.link_timeout_ms + (window + 1.0) * (2.0 * b.frame_line_ms + b.batch_board_ms);
  return b;
}

namespace {

drivers::SessionOptions session_options(const Scenario& sc, const std::string& port, const StreamBounds& bounds,
                                        double rate_hz) {
  const auto to_ms = [](double ms) {  // a slow line and a big window: no int overflow
    return static_cast<int>(std::min<double>(std::ceil(ms), std::numeric_limits<int>::max()));
  };
  drivers::SessionOptions so;
  // The handshake drains boot noise until the line has been quiet boot_quiet_ms (60 ms by
  // default: a real board's banner can pause). An emulator we spawned has printed its pty path
  // only after powering on, so its boot output is already there: 15 ms of quiet suffice, and a
  // late boot HELLO would only be a stray frame to the HELLO request. Measured: the 60 ms wait
  // was most of the connect phase of a paper run (docs/performance.md).
  if (port.rfind("emulator", 0) == 0) so.boot_quiet_ms = 15;
  so.batch_samples = static_cast<unsigned>(sc.link.batch);
  so.window_frames = static_cast<unsigned>(sc.link.window);
  so.frame_timeout_ms = sc.link.timeout_ms;
  so.link_timeout_ms = to_ms(bounds.link_timeout_ms);
  // A dead board is caught by link_timeout_ms (no valid frame at all); the per-batch budget only
  // has to outlast bad luck: at 1 % corrupted bytes a round trip of two 50-byte frames fails
  // 65 % of the time, and 0.65^16 (the drivers' default) happens once a run.
  so.max_transmissions = 200;
  // The adaptive timer keeps its own 10 ms granularity floor (drivers); a 40 ms floor on top
  // made a noisy but fast line (the unpaced emulator: RTT ~0.1 ms) spend its time waiting.
  so.min_frame_timeout_ms = 10;
  // Control requests (HELLO, CONFIGURE, the STATUS after the stream) cross the same noisy line:
  // at 1 % corrupted bytes a STATUS round trip fails a third of the time, and 6 tries all fail
  // once in 15 runs.
  if (sc.link.faults) so.request_tries = 40;
  if (sc.link.faults && sc.link.faults->line.stall_ms > 0) {
    // A stall must outlast neither the link timeout nor the retransmission budget: with the
    // adaptive timeout near its floor, a batch is resent every min_frame_timeout_ms.
    so.link_timeout_ms = std::max(so.link_timeout_ms, 2 * sc.link.faults->line.stall_ms + sc.link.timeout_ms);
    so.max_transmissions = std::max(so.max_transmissions, 200 + 2 * sc.link.faults->line.stall_ms / so.min_frame_timeout_ms);
  }
  // Paced ([link] paced): the gyro's own rate; the stream then takes samples / rate at least, and a
  // board that overruns (a `slow` one under --realtime) longer still.
  if (sc.link.paced) {
    so.pacing_samples_per_s = rate_hz;
    so.overrun_deadline_ms = sc.link.overrun_deadline_ms;
  }
  // No fixed total: the stream ends in error only when its output stops growing for longer than
  // the line and a board within its budget need for a window (stream_bounds, docs/link.md "What
  // rig run sets"), however long the run. An absolute cap only where the scenario states one.
  so.progress_timeout_ms = std::max(to_ms(bounds.progress_timeout_ms), so.link_timeout_ms);
  so.run_timeout_ms = sc.link.run_timeout_s > 0 ? sc.link.run_timeout_s * 1000 : 0;
  // A board that reboots mid-run is a board defect to judge (board_resets), not a reason to
  // lose the run: reconfigure, RESET, restart from sample 0; a third reset aborts.
  so.restart_on_board_reset = true;
  so.max_restarts = 2;
  return so;
}

[[noreturn]] void fail(Phase phase, const std::string& what, const drivers::Error& e) {
  throw PhaseError(phase, what.empty() ? e.message : what + ": " + e.message, e.kind);
}

}  // namespace

BoardLink::BoardLink() = default;
BoardLink::BoardLink(BoardLink&&) noexcept = default;
BoardLink& BoardLink::operator=(BoardLink&&) noexcept = default;
BoardLink::~BoardLink() {
  session.reset();  // borrows the transport
}

BoardLink connect_phase(const Scenario& sc, const Plan& plan, const ConnectOptions& options) {
  drivers::PortOptions po;
  po.emulator_path = options.emulator_path;
  po.emulator_args = sc.link.emulator_args;
  // The verdict table is the output; the emulator's own log stays quiet unless asked for
  // (emulator_args = ["--log-level", "info"]) or something goes wrong.
  if (std::find(po.emulator_args.begin(), po.emulator_args.end(), "--log-level") == po.emulator_args.end()) {
    po.emulator_args.push_back("--log-level");
    po.emulator_args.push_back("error");  // warn would log every frame a noisy line breaks
  }
  if (sc.link.baud > 0) {
    po.serial.baud = static_cast<unsigned>(sc.link.baud);
    po.emulator_args.push_back("--baud");
    po.emulator_args.push_back(std::to_string(sc.link.baud));
  }
  if (options.baud) po.serial.baud = *options.baud;  // the bench's line; a spawned emulator keeps the scenario's pacing
  auto opened = options.open_transport ? options.open_transport(options.port, po) : drivers::open_transport(options.port, po);
  if (!opened) fail(Phase::connect, "open port " + options.port, opened.error());
  BoardLink link;
  link.transport = std::move(opened.value());
  if (sc.link.faults) {
    const FaultSpec& f = *sc.link.faults;
    auto fi = std::make_unique<drivers::FaultInjector>(std::move(link.transport), drivers::FaultPlan::both(f.line), f.seed);
    link.faults = fi.get();
    link.transport = std::move(fi);
  }
  const double rate_hz = 1.0 / plan.model.dt_s;
  link.bounds = stream_bounds(sc, known_line_baud(sc, options.port, options.baud), rate_hz);
  link.session = std::make_unique<drivers::LinkSession>(*link.transport, session_options(sc, options.port, link.bounds, rate_hz));
  auto hello = link.session->handshake();
  if (!hello) fail(Phase::connect, "handshake", hello.error());
  link.board = hello.value();
  auto configured = link.session->configure(drivers::filter_config(plan.design.config));
  if (!configured) fail(Phase::connect, "configure", configured.error());
  return link;
}

Capture stream_phase(BoardLink& link, const Plan& plan, const drivers::ProgressFn& progress) {
  Capture cap;
  cap.output_words.assign(plan.input_words.size(), 0);
  cap.boot_count_at_start = link.session->board().boot_count;
  // The one call of LinkSession::stream(). On failure the Error carries the statistics so far:
  // the valid output prefix (samples_done) and the events.
  auto streamed = link.session->stream(plan.input_words, cap.output_words, progress);
  if (streamed) {
    cap.stats = streamed.value();
    cap.valid_samples = plan.input_words.size();
  } else if (streamed.error().link_stats) {
    cap.stats = *streamed.error().link_stats;
    cap.valid_samples = std::min<std::size_t>(cap.stats.samples_done, plan.input_words.size());
  }
  cap.events = cap.stats.events;
  if (!streamed && streamed.error().kind == drivers::ErrorKind::board_reset) {
    // The board rebooted again after the restarts the link allows: judged, not an error.
    cap.stopped = streamed.error().message;
  } else if (!streamed) {
    fail(Phase::stream, "", streamed.error());
  } else {
    // The latched fault bits as the board holds them at the end (ERROR NUMERIC reports only the
    // first latch of a run).
    cap.boot_count_before_status = link.session->board().boot_count;
    const std::uint64_t hellos_before = link.session->boot_hellos_seen();
    auto status = link.session->status();
    cap.boot_hello_at_end = link.session->boot_hellos_seen() != hellos_before;
    if (!status) fail(Phase::stream, "STATUS after the stream", status.error());
    cap.end_fault_flags = status.value().fault_flags;
    cap.end_status = status.value();
  }
  cap.link_json = cap.stats.to_json();
  if (link.faults)
    cap.link_json["faults"] = {{"to_board", link.faults->to_board_counters().to_json()},
                               {"from_board", link.faults->from_board_counters().to_json()}};
  link.transport->close();
  const auto& ls = cap.stats;
  const std::size_t batches = ls.batch_samples ? (plan.input_words.size() + ls.batch_samples - 1) / ls.batch_samples : 0;
  if (streamed && ls.pacing_samples_per_s > 0 && static_cast<double>(ls.link_overruns) > kLinkOverrunLimit * static_cast<double>(batches))
    throw PhaseError(Phase::stream,
                     fmt::format("the link cannot carry the pace: {} of {} batches came later than the {:g} ms deadline "
                                 "because of retransmissions (more than {:g} %; {} retransmissions, {} CRC errors, link's "
                                 "worst lateness {:.1f} ms); the board's own overruns: {}; link {}",
                                 ls.link_overruns, batches, ls.overrun_deadline_ms, 100.0 * kLinkOverrunLimit,
                                 ls.retransmits, ls.crc_errors, ls.link_worst_lateness_ms, ls.overruns,
                                 link.transport->describe()),
                     drivers::ErrorKind::timeout);
  return cap;
}

}  // namespace rig::core
