// The result sinks of a run (rig/core/runner.hpp RunSink): the results database, the console
// verdict table, JUnit XML and LAVA test-case signals.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdio>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "rig/core/runner.hpp"
#include "rig/db/results_db.hpp"

namespace rig::core {

// Stores the run: 'running' at begin() (the board has answered; no sample has moved yet), then
// finished (status, metrics, criteria, streams) in one transaction, or 'aborted' with the failing
// phase and error kind. Sets outcome.run_id and outcome.json. One run at a time; one sink per
// thread (it owns a database connection).
class DatabaseSink final : public RunSink {
 public:
  // Opens (creates) the database; throws rig::InputError when it cannot. An empty operator name
  // becomes $USER (source "$USER"), else the account's name (source "account").
  DatabaseSink(const std::string& path, RunIdentity identity, std::string rig_version);
  DatabaseSink(const std::string& path, std::string operator_name, std::string rig_version)
      : DatabaseSink(path, RunIdentity{std::move(operator_name), {}, {}, {}}, std::move(rig_version)) {}
  void begin(const Scenario& scenario, const RunStart& start) override;
  void finish(const Scenario& scenario, RunOutcome& outcome, const RunArtifacts& artifacts) override;
  // The run begun and not yet finished (0: none). Read by an interrupt handler between the
  // steps RunObserver::recording() guards.
  std::int64_t running_run_id() const noexcept { return run_id_.load(); }
  const RunIdentity& identity() const noexcept { return identity_; }

 private:
  rig::db::RunInfo info_for(const Scenario& scenario, const std::string& port);
  rig::db::ResultsDb db_;
  RunIdentity identity_;
  std::string version_;
  std::atomic<std::int64_t> run_id_{0};
};

// The operator when none was given: $USER, else the account's name from the password database.
// Returns {name, source}; {"", ""} when neither is known.
std::pair<std::string, std::string> default_operator();

// Records, on a connection of its own, a run a signal cut short (its own thread is stopped where
// it was): 'aborted', reason `reason`, failed phase `phase`, error_kind the signal's name.
// run_id 0: the run had not been begun (a phase before connect): it is begun and aborted at once.
// Returns the run id. Throws DbError / InputError.
std::int64_t record_interrupted_run(const std::string& db_path, const RunIdentity& identity,
                                    const std::string& rig_version, const Scenario& scenario,
                                    const std::string& port, std::int64_t run_id, Phase phase,
                                    const std::string& reason, const std::string& signal_name);

// A status line at the bottom of a terminal (the progress display of `rig run`): output blocks
// go above it, never through it.
class StatusLine {
 public:
  virtual ~StatusLine() = default;
  virtual void print_above(std::FILE* out, const std::string& text) = 0;
};

// Prints each run's verdict table (criteria with value, unit, limit, verdict), the held-out
// split and Table 2. Thread-safe: runs on several threads print whole blocks.
class ConsoleSink final : public RunSink {
 public:
  explicit ConsoleSink(std::FILE* out, StatusLine* status = nullptr) : out_(out), status_(status) {}
  void finish(const Scenario& scenario, RunOutcome& outcome, const RunArtifacts& artifacts) override;
  void print(const std::string& text);  // a block of text, the same way

 private:
  std::FILE* out_;
  StatusLine* status_;
  std::mutex mutex_;
};
// The text ConsoleSink prints for one outcome.
std::string verdict_text(const RunOutcome& outcome);

// "paper" for a scenario's first run, "paper#2" for its second under --repeat.
std::string run_label(const RunOutcome& outcome);

// What a whole `rig run` shares: who tested, with which rig, into which database.
struct SuiteInfo {
  RunIdentity identity;
  std::string rig_version;
  std::string database;
};

// JUnit XML in the form Jenkins' JUnit reporter reads (docs/lab.md "JUnit"): one
// <testsuite> with timestamp and hostname; one <testcase> per criterion (classname = scenario,
// name = criterion, value, unit and limit in its <system-out> and, when it fails, in the
// <failure> message); an erroring scenario is one testcase "run" with <error type="input"|
// "infrastructure"|"interrupted">; a scenario not run (--stop-on-failure) is "run" <skipped>;
// the suite's <system-out> is the verdict tables. The suite's time is the wall time since the
// sink was made. The file is rewritten (temp file + rename, never truncated in place) after every
// outcome, so it is valid whenever a scenario has finished, and once more on an interrupt.
// Thread-safe.
class JUnitSink final : public RunSink {
 public:
  JUnitSink(std::string path, SuiteInfo suite);
  // Writes the file with no testcase yet: a path that cannot be written fails before any run.
  // Throws rig::InputError.
  void start();
  void finish(const Scenario& scenario, RunOutcome& outcome, const RunArtifacts& artifacts) override;
  void add(const RunOutcome& outcome);  // an outcome no run produced (an invalid scenario file)
  void add_not_run(const std::string& scenario, std::size_t sequence, const std::string& why);
  // Adds the interrupted runs, writes the file a last time, and writes no more after it.
  void interrupt(const std::vector<RunOutcome>& interrupted);
  std::string xml() const;
  // A write after start() that failed (disk full...): the message; empty when none did.
  std::string write_error() const;

 private:
  struct Entry {
    RunOutcome outcome;
    std::string verdict;  // the console's block
    std::optional<std::string> not_run;
  };
  std::string xml_locked() const;
  void write_locked();
  std::string path_;
  SuiteInfo suite_;
  std::chrono::system_clock::time_point started_wall_;
  std::chrono::steady_clock::time_point started_;
  mutable std::mutex mutex_;
  std::vector<Entry> entries_;
  bool frozen_ = false;
  std::string write_error_;
};

// LAVA test-case signals (lava-dispatcher's lava-test-shell, docs/lab.md "LAVA"): per run
// a test set named after the scenario, one test case per criterion
//   <LAVA_SIGNAL_TESTCASE TEST_CASE_ID=criterion RESULT=pass|fail MEASUREMENT=V UNITS=U>
// (no MEASUREMENT/UNITS when the value was not measured), and a case "run" RESULT=fail for a
// run that erred; a comment line before each set says who tested what. Thread-safe.
class LavaSink final : public RunSink {
 public:
  LavaSink(std::FILE* out, SuiteInfo suite) : out_(out), suite_(std::move(suite)) {}
  void finish(const Scenario& scenario, RunOutcome& outcome, const RunArtifacts& artifacts) override;
  void add(const RunOutcome& outcome);

 private:
  std::FILE* out_;
  SuiteInfo suite_;
  std::mutex mutex_;
};
std::string lava_signals(const RunOutcome& outcome, const SuiteInfo& suite);
// A LAVA test set or case name: characters other than [A-Za-z0-9._+-] become '_' (a signal's
// fields are split on whitespace and '=', and end at '>'); "unknown" when empty.
std::string lava_token(const std::string& text);
// A unit as a LAVA UNITS field: whitespace, '=', '<', '>' and non-ASCII become '_' ("(deg/s)^2"
// stays); "1" when empty.
std::string lava_unit(const std::string& unit);

// Writes `content` to `path` through a temporary file in the same folder and rename(2): readers
// see the old file or the new one, never a part. Throws rig::InputError naming the path.
void write_file_atomically(const std::string& path, const std::string& content);

}  // namespace rig::core
