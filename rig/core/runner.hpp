// The harness's main job: one scenario, end to end, as the phases of rig/core/phases.hpp
// (source -> calibrate -> plan -> connect -> stream -> score -> record). run_scenario() is their
// orchestration; the transport and the result sinks (database, console, JUnit) are passed in, so
// a run can be tested in-process (tests/core/test_run_inprocess.cpp: the emulator's board code
// over a loopback transport).
//
// Blocking: run_scenario() blocks for the whole run; every wait inside is bounded by the
// scenario's link timeouts. Threading: independent runs may execute on different threads, each
// with its own sinks (a database sink owns one connection) and its own board transport.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "rig/core/phases.hpp"
#include "rig/core/scenario.hpp"
#include "rig/db/results_db.hpp"

namespace rig::core {

// Who tested what (stored with every run; shown by `rig runs`, `rig show`, JUnit, LAVA).
struct RunIdentity {
  std::string operator_name;
  std::string operator_source;        // where the name came from: "--operator", "FILE:LINE", "$USER", "account"
  std::string dut;                    // the unit under test's serial number; empty: not given
  std::string station;                // the test station; empty: not given
};

// Why a run ended in Status::Error, for the exit code (rig/support/errors.hpp) and JUnit's
// <error type>: input (the scenario, its files or an option: fix them), infrastructure (the
// board, link, emulator or database did not work: retry), interrupted (a signal).
enum class ErrorClass { none, input, infrastructure, interrupted };
std::string_view to_string(ErrorClass c) noexcept;
// From the phase that failed and the drivers' ErrorKind (never from a message): source,
// calibrate and plan, and a port string or setting the port refused (usage, bad_config), are
// input; every other connect or stream failure (not_found, busy, permission, io, timeout,
// closed, protocol, version_mismatch, board_reset, spawn), score and record are infrastructure.
ErrorClass classify_error(Phase phase, drivers::ErrorKind kind) noexcept;

struct RunOptions {
  std::optional<std::string> port;    // overrides the scenario's [link] port
  std::optional<unsigned> baud;       // the line's baud for a serial or RFC 2217 port (lab configuration);
                                      // a URL's ?baud= wins; the emulator's pacing stays the scenario's
  std::string db_path = rig::db::kDefaultDbPath;  // the convenience run_scenario() only
  RunIdentity identity;               // empty operator: $USER (DatabaseSink)
  std::string rig_version;
  std::string emulator_path;          // default: vc33-emu next to the rig executable
  std::filesystem::path shared_dir;   // for $SHARED/ replay paths
  // Progress of the stream: (samples done, total). Called from the link's thread.
  std::function<void(std::size_t, std::size_t)> progress;
  std::optional<std::uint64_t> seed;  // rig run --seed: this run's seed (else the scenario's, else drawn)
  // The board's clock as the bench knows it (rig.toml board_clock_hz): pins [board] clock_hz.
  std::optional<double> board_clock_hz;
  std::string board_clock_source;
  std::size_t sequence = 0;           // the scenario's place in the set (reports list runs in this order)
  unsigned repetition = 1;            // --repeat: 1 for the first run of the scenario, 2 for the second...
};

struct PhaseTime {
  Phase phase;
  double seconds = 0.0;      // wall
  double cpu_seconds = 0.0;  // this process's CPU (all threads; a spawned emulator's is not in it)
};

struct RunOutcome {
  std::string scenario;
  std::filesystem::path file;
  std::size_t sequence = 0;           // RunOptions::sequence
  unsigned repetition = 1;            // RunOptions::repetition
  std::uint64_t seed = 0;             // the run's seed (draw_exam): `rig run --seed` reproduces the run
  std::string seed_source;            // "scenario", "--seed" or "drawn"
  std::vector<std::pair<std::string, std::string>> exam;  // what [exam] drew: key -> TOML value
  std::int64_t run_id = 0;            // set by the database sink; 0 when not recorded
  enum class Status { Passed, Failed, Error } status = Status::Error;
  std::string reason;                 // failed criteria, or "PHASE: error"
  std::optional<Phase> failed_phase;  // Error: where
  drivers::ErrorKind error_kind = drivers::ErrorKind::none;  // Error in connect/stream: the drivers' kind
  ErrorClass error_class = ErrorClass::none;                  // Error: input, infrastructure or interrupted
  std::vector<rig::db::Metric> metrics;
  std::vector<rig::db::CriterionRecord> criteria;
  Table2 table2;
  bool shows_table2 = false;          // the scenario reproduces the paper's Table 2 (`reproduces`)
  double duration_s = 0;
  std::size_t samples = 0;            // the source record's samples (what the run was to stream)
  std::size_t samples_streamed = 0;   // of those, the board's output received (the console says so)
  std::string port;                   // the port the run used (--port or the scenario's)
  std::string board;                  // one line: id, firmware, float format
  std::string signal_unit;
  nlohmann::json segments;            // the held-out split (Segments::to_json), null before calibrate
  std::vector<PhaseTime> phase_times; // each phase that ran, in order
  std::vector<std::string> notes;     // the scenario's notes (retired keys)
  nlohmann::json json;                // the stored run, shape of rig/db/run_json.hpp (database sink)
};

// The bulk of a finished run that only a store needs.
struct RunArtifacts {
  std::vector<rig::db::Stream> streams;  // raw (input words), board (output words), reference
  nlohmann::json link_stats;             // null for none
};

// Known when the board has answered and been configured, before the first sample moves.
struct RunStart {
  std::string port;
  drivers::BoardInfo board;
};

// Where a run's result goes. begin() is called once the board is configured (not at all when an
// earlier phase failed), finish() once per run, after scoring or any failure. Sinks are called in
// the order given; one may complete the outcome for the next (the database sink sets run_id and
// json), and a sink that throws turns the outcome into an Error of phase "record".
class RunSink {
 public:
  virtual ~RunSink() = default;
  virtual void begin(const Scenario& scenario, const RunStart& start) {
    (void)scenario;
    (void)start;
  }
  virtual void finish(const Scenario& scenario, RunOutcome& outcome, const RunArtifacts& artifacts) = 0;
};

// Watches one run from outside (progress display, interrupt handling: rig/core/interrupt.hpp).
// Called on the run's thread.
class RunObserver {
 public:
  virtual ~RunObserver() = default;
  virtual void phase_started(Phase phase) { (void)phase; }
  // The connect phase spawned an emulator: its process id (it is stopped when the transport closes).
  virtual void board_process(long pid) { (void)pid; }
  // Runs `record` (every sink's begin(), or every sink's finish()) as one step that an interrupt
  // handler cannot cut in two: it either sees the run before the step or after it. The runner
  // calls phase_started(Phase::record) just before the finish() step, never before begin().
  virtual void recording(const std::function<void()>& record) { record(); }
};

struct RunEnvironment {
  TransportFactory open_transport;  // empty: drivers::open_transport
  std::vector<RunSink*> sinks;      // not owned; put the database sink first
  RunObserver* observer = nullptr;  // not owned; optional
};

// Never throws for a failing source, board or link: those end as Status::Error with the phase and
// reason. Exceptions of a sink end the same way (phase record).
RunOutcome run_scenario(const Scenario& scenario, const RunOptions& options, const RunEnvironment& env);

// The same with a database sink at options.db_path and the default transport. Throws
// rig::InputError when the database cannot be opened.
RunOutcome run_scenario(const Scenario& scenario, const RunOptions& options);

// Exit code for a set of outcomes (rig/support/errors.hpp): 2 if any erred on input, else 3 if
// any erred on infrastructure, else 1 if any failed, else 0. Input first: a retry cannot mend
// it; infrastructure before acceptance: the set is incomplete, and a retry repeats any failure.
int exit_code_for(const std::vector<RunOutcome>& outcomes);

}  // namespace rig::core
