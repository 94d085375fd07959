// Phases "connect" and "stream": the link to the board. The transport comes from the factory the
// caller passes in (drivers::open_transport by default: a serial port, TCP, or a spawned
// emulator), optionally wrapped in the fault injector; LinkSession handshakes, configures and
// streams with a window of frames in flight, repairing losses by go-back-N (docs/link.md).
#include <algorithm>
#include <limits>

#include <fmt/format.h>

#include "drivers/fault_injector.hpp"
#include "rig/core/phases.hpp"

namespace rig::core {
namespace {

drivers::SessionOptions session_options(const Scenario& sc, const std::string& port, std::size_t samples,
                                        double rate_hz) {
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
  so.link_timeout_ms = std::max(3000, 3 * sc.link.timeout_ms);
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
  const double paced_ms = sc.link.paced ? 4.0 * 1000.0 * static_cast<double>(samples) / rate_hz : 0.0;
  so.run_timeout_ms = sc.link.run_timeout_s > 0
                          ? sc.link.run_timeout_s * 1000
                          : static_cast<int>(std::min<double>(  // a slow line and a long run: no int overflow
                                60000 + paced_ms + (sc.link.baud > 0 ? 20.0 * 1000.0 * 10.0 * 4.0 / sc.link.baud : 0.05) *
                                                       static_cast<double>(samples),
                                std::numeric_limits<int>::max()));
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
  link.session = std::make_unique<drivers::LinkSession>(*link.transport, session_options(sc, options.port, plan.input_words.size(), 1.0 / plan.model.dt_s));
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
  return cap;
}

}  // namespace rig::core
