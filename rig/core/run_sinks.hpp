// The result sinks of a run (rig/core/runner.hpp RunSink): the results database, the console
// verdict table, and JUnit XML.
#pragma once

#include <cstdio>
#include <mutex>
#include <optional>
#include <string>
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
  // Opens (creates) the database; throws rig::InputError when it cannot.
  DatabaseSink(const std::string& path, std::string operator_name, std::string rig_version);
  void begin(const Scenario& scenario, const RunStart& start) override;
  void finish(const Scenario& scenario, RunOutcome& outcome, const RunArtifacts& artifacts) override;

 private:
  rig::db::RunInfo info_for(const Scenario& scenario, const std::string& port);
  rig::db::ResultsDb db_;
  std::string operator_;
  std::string version_;
  std::int64_t run_id_ = 0;
};

// Prints each run's verdict table (criteria with value, unit, limit, verdict), the held-out
// split and Table 2. Thread-safe: runs on several threads print whole blocks.
class ConsoleSink final : public RunSink {
 public:
  explicit ConsoleSink(std::FILE* out) : out_(out) {}
  void finish(const Scenario& scenario, RunOutcome& outcome, const RunArtifacts& artifacts) override;

 private:
  std::FILE* out_;
  std::mutex mutex_;
};
// The text ConsoleSink prints for one outcome.
std::string verdict_text(const RunOutcome& outcome);

// Collects outcomes; write() puts them in one JUnit XML file (a testcase per scenario, a property
// per metric and per criterion). Thread-safe.
class JUnitSink final : public RunSink {
 public:
  void finish(const Scenario& scenario, RunOutcome& outcome, const RunArtifacts& artifacts) override;
  void write(const std::string& path) const;  // throws rig::InputError when the file cannot be written

 private:
  mutable std::mutex mutex_;
  std::vector<RunOutcome> outcomes_;
};

}  // namespace rig::core
