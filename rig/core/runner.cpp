// One scenario end to end: the phases of rig/core/phases.hpp in order, each timed; any failure
// ends the run as an Error naming its phase (and the drivers' ErrorKind for a link failure), then
// every sink gets the outcome (OpenHTF's phase-executor pattern). The database's guarantees come
// from the sink order: the run is 'running' in the database before any sample moves, and becomes
// passed/failed in the one transaction that also stores its metrics, criteria and streams.
#include "rig/core/runner.hpp"

#include <time.h>

#include <chrono>
#include <cstdlib>

#include <fmt/format.h>

#include "drivers/emulator_transport.hpp"
#include "drivers/log.hpp"
#include "rig/core/run_sinks.hpp"
#include "rig/db/run_json.hpp"
#include "rig/support/errors.hpp"

namespace rig::core {
namespace {

using Clock = std::chrono::steady_clock;

double process_cpu_seconds() {
  timespec ts{};
  ::clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

}  // namespace

std::string_view to_string(Phase p) noexcept {
  switch (p) {
    case Phase::source: return "source";
    case Phase::calibrate: return "calibrate";
    case Phase::plan: return "plan";
    case Phase::connect: return "connect";
    case Phase::stream: return "stream";
    case Phase::score: return "score";
    case Phase::record: return "record";
  }
  return "?";
}

std::string_view to_string(ErrorClass c) noexcept {
  switch (c) {
    case ErrorClass::none: return "none";
    case ErrorClass::input: return "input";
    case ErrorClass::infrastructure: return "infrastructure";
    case ErrorClass::interrupted: return "interrupted";
  }
  return "?";
}

ErrorClass classify_error(Phase phase, drivers::ErrorKind kind) noexcept {
  switch (phase) {
    case Phase::source:
    case Phase::calibrate:
    case Phase::plan:
      return ErrorClass::input;
    case Phase::connect:
    case Phase::stream:
      return kind == drivers::ErrorKind::usage || kind == drivers::ErrorKind::bad_config ? ErrorClass::input
                                                                                         : ErrorClass::infrastructure;
    case Phase::score:
    case Phase::record:
      return ErrorClass::infrastructure;
  }
  return ErrorClass::infrastructure;
}

int exit_code_for(const std::vector<RunOutcome>& outcomes) {
  bool input = false, infrastructure = false, failed = false;
  for (const auto& o : outcomes) {
    failed |= o.status == RunOutcome::Status::Failed;
    if (o.status != RunOutcome::Status::Error) continue;
    input |= o.error_class == ErrorClass::input;
    infrastructure |= o.error_class != ErrorClass::input;
  }
  return input ? kExitError : infrastructure ? kExitInfrastructure : failed ? kExitAcceptance : kExitOk;
}

RunOutcome run_scenario(const Scenario& given, const RunOptions& options, const RunEnvironment& env) {
  const auto t0 = Clock::now();
  // This run's exam: its seed and the configuration drawn from it, and the bench's board clock.
  // A caller that drew them already (to print them first) passes the drawn scenario.
  std::optional<Scenario> own;
  if (!given.drawn || options.board_clock_hz) {
    own = given;
    if (options.board_clock_hz) pin_board_clock(*own, *options.board_clock_hz, options.board_clock_source);
    if (!own->drawn) draw_exam(*own, options.seed);
  }
  const Scenario& sc = own ? *own : given;
  RunOutcome out;
  out.seed = sc.drawn->seed;
  out.seed_source = sc.drawn->seed_source;
  out.exam = sc.drawn->values;
  out.scenario = sc.name;
  out.file = sc.file;
  out.sequence = options.sequence;
  out.repetition = options.repetition;
  out.signal_unit = sc.source.unit;
  out.notes = sc.notes;
  out.port = options.port.value_or(sc.link.port);
  RunArtifacts artifacts;
  Phase phase = Phase::source;
  auto timed = [&](Phase p, auto&& work) {
    phase = p;
    if (env.observer) env.observer->phase_started(p);
    drivers::logging::get("run").info("{}: phase {}", sc.name, to_string(p));  // after: an interrupt then names it
    const auto start = Clock::now();
    const double cpu = process_cpu_seconds();
    auto result = work();
    out.phase_times.push_back(
        {p, std::chrono::duration<double>(Clock::now() - start).count(), process_cpu_seconds() - cpu});
    return result;
  };
  auto fail = [&](Phase p, const std::string& what, drivers::ErrorKind kind) {
    out.status = RunOutcome::Status::Error;
    out.failed_phase = p;
    out.error_kind = kind;
    out.error_class = classify_error(p, kind);
    out.reason = fmt::format("{}: {}", to_string(p), what);
  };

  try {
    SourceRecord src = timed(Phase::source, [&] { return source_phase(sc); });
    release_after_source(sc, src);  // memory: a long run holds its samples once (phases.hpp)
    out.samples = src.measured.size();
    const Calibration cal = timed(Phase::calibrate, [&] { return calibrate_phase(sc, src); });
    const Plan plan = timed(Phase::plan, [&] { return plan_phase(sc, src, cal); });
    release_after_plan(src);
    out.segments = cal.segments.to_json(src.rate_hz, plan.settle_samples);
    ConnectOptions co;
    co.port = out.port;
    co.baud = options.baud;
    co.emulator_path = options.emulator_path;
    co.open_transport = env.open_transport;
    if (env.observer) {
      // The observer learns the pid of an emulator this run spawns, to stop it on an interrupt.
      co.open_transport = [&env](const std::string& port, const drivers::PortOptions& po) {
        auto opened = env.open_transport ? env.open_transport(port, po) : drivers::open_transport(port, po);
        if (opened)
          if (auto* emulator = dynamic_cast<drivers::EmulatorTransport*>(opened.value().get()))
            env.observer->board_process(static_cast<long>(emulator->pid()));
        return opened;
      };
    }
    BoardLink link = timed(Phase::connect, [&] { return connect_phase(sc, plan, co); });
    out.board = fmt::format("board {} fw {} {}", rig::db::board_id_string(link.board.board_id),
                            rig::db::fw_version_string(link.board.fw_version),
                            drivers::to_string(link.board.float_format));
    phase = Phase::record;
    auto begin_sinks = [&] {
      for (RunSink* sink : env.sinks) sink->begin(sc, RunStart{co.port, link.board});
    };
    if (env.observer) env.observer->recording(begin_sinks);
    else begin_sinks();
    const Capture cap = timed(Phase::stream, [&] { return stream_phase(link, plan, options.progress); });
    out.samples_streamed = cap.stopped.empty() ? cap.output_words.size() : cap.valid_samples;
    Scores scores = timed(Phase::score, [&] {
      return score_phase(ScoreInput{sc, src, cal, plan, cap, link.board});
    });
    out.status = scores.failures.empty() ? RunOutcome::Status::Passed : RunOutcome::Status::Failed;
    for (const auto& f : scores.failures) out.reason += (out.reason.empty() ? "" : "; ") + f;
    out.metrics = std::move(scores.metrics);
    out.criteria = std::move(scores.criteria);
    out.table2 = scores.table2;
    out.shows_table2 = sc.reproduces == "paper-table2";
    artifacts.link_stats = cap.link_json;
    artifacts.streams = {rig::db::Stream::from_c3x_words(rig::db::StreamKind::kRaw, src.rate_hz, plan.input_words),
                         rig::db::Stream::from_c3x_words(rig::db::StreamKind::kBoard, src.rate_hz,
                                                         std::span(cap.output_words)
                                                             .first(cap.stopped.empty() ? cap.output_words.size()
                                                                                        : cap.valid_samples))};
    if (!scores.reference.empty())
      artifacts.streams.push_back(
          rig::db::Stream::from_doubles(rig::db::StreamKind::kReference, src.rate_hz, scores.reference));
  } catch (const PhaseError& e) {
    fail(e.phase(), e.what(), e.kind());
  } catch (const drivers::LinkError& e) {
    fail(phase, e.what(), e.kind());
  } catch (const std::exception& e) {
    fail(phase, e.what(), drivers::ErrorKind::none);
  }

  const auto record_start = Clock::now();
  const double record_cpu = process_cpu_seconds();
  out.duration_s = std::chrono::duration<double>(record_start - t0).count();
  if (env.observer) env.observer->phase_started(Phase::record);
  auto finish_sinks = [&] {
    for (RunSink* sink : env.sinks) {
      try {
        sink->finish(sc, out, artifacts);
      } catch (const std::exception& e) {
        // The verdict cannot stand if it could not be recorded: later sinks show the error.
        const std::string before = out.status == RunOutcome::Status::Error ? out.reason + "; " : std::string();
        out.status = RunOutcome::Status::Error;
        out.failed_phase = Phase::record;
        out.error_kind = drivers::ErrorKind::none;
        // A database that cannot be opened is the user's --db; one that stops working is not.
        const auto* input = dynamic_cast<const InputError*>(&e);
        out.error_class = input ? ErrorClass::input : ErrorClass::infrastructure;
        out.reason = fmt::format("{}record: {}", before, e.what());
      }
    }
  };
  if (env.observer) env.observer->recording(finish_sinks);
  else finish_sinks();
  out.phase_times.push_back({Phase::record, std::chrono::duration<double>(Clock::now() - record_start).count(),
                             process_cpu_seconds() - record_cpu});
  return out;
}

RunOutcome run_scenario(const Scenario& sc, const RunOptions& options) {
  DatabaseSink db(options.db_path, options.identity, options.rig_version);
  RunEnvironment env;
  env.sinks = {&db};
  return run_scenario(sc, options, env);
}

}  // namespace rig::core
