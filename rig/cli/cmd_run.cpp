// `rig run SCENARIO|DIR...`: the harness's main job. Runs each scenario against a board (or, with
// no --port, a spawned emulator), stores every run, prints a verdict table, and optionally writes
// JUnit XML and JSON. Exit: 0 all passed, 1 an acceptance criterion failed, 2 an error.
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include "drivers/open_transport.hpp"
#include "rig/cli/command.hpp"
#include "rig/core/run_sinks.hpp"
#include "rig/core/runner.hpp"
#include "rig/core/scenario.hpp"
#include "rig/support/errors.hpp"
#include "rig/support/input_limits.hpp"
#include "rig/support/output_file.hpp"
#include "rig/support/text.hpp"

#ifndef RIG_VERSION_STRING
#define RIG_VERSION_STRING "unknown"
#endif

namespace {

using rig::core::RunOutcome;

struct RunOpts {
  std::vector<std::string> scenarios;
  std::string port;
  std::string db = rig::db::kDefaultDbPath;
  unsigned jobs = 1;
  std::string junit;
  bool json = false;
  std::string operator_name;
  std::string emulator;
  std::string shared_dir;
  // --record/--column/--rate/--samples (issue #11): a replay scenario's [source] from the command line.
  std::string record, column;
  double rate_hz = 0;
  std::size_t samples = 0;
  rig::core::ReplayOverride replay_override() const {
    rig::core::ReplayOverride r;
    if (!record.empty()) r.record = record;
    if (!column.empty()) r.column = column;
    if (rate_hz != 0) r.rate_hz = rate_hz;
    if (samples != 0) r.samples = samples;
    return r;
  }
};

// One progress line on a terminal: samples done, rate, ETA. Nothing when stderr is not a tty.
class Progress {
 public:
  explicit Progress(std::string name) : name_(std::move(name)), start_(Clock::now()) {}
  void update(std::size_t done, std::size_t total) {
    auto now = Clock::now();
    if (done < total && now - last_ < std::chrono::milliseconds(200)) return;
    last_ = now;
    const double s = std::chrono::duration<double>(now - start_).count();
    const double rate = s > 0 ? static_cast<double>(done) / s : 0;
    const double eta = rate > 0 ? static_cast<double>(total - done) / rate : 0;
    fmt::print(stderr, "\r  {}: {}/{} samples  {:.0f} samples/s  ETA {:.0f} s   ", name_, done, total, rate, eta);
    if (done >= total) fmt::print(stderr, "\r{:80}\r", "");
    std::fflush(stderr);
  }

 private:
  using Clock = std::chrono::steady_clock;
  std::string name_;
  Clock::time_point start_, last_{};
};

// Refused before any run (exit 2): text that is not UTF-8, and a --junit that is the results
// database, one of its side files, or a file a scenario reads.
void check_run_inputs(const RunOpts& o, const std::vector<rig::core::Scenario>& scenarios) {
  rig::require_utf8(o.operator_name, "--operator", "");
  rig::require_utf8(o.port, "--port", "");
  rig::db::check_database_path(o.db, true);
  rig::OutputCheck check;
  check.database(o.db).output("--junit", o.junit);
  for (const auto& sc : scenarios) {
    check.input("scenario", sc.file.string());
    if (sc.source.kind == rig::core::SourceSpec::Kind::Replay) check.input("scenario replay file", sc.source.file.string());
    else if (sc.source.model != "paper") check.input("scenario model file", sc.source.model);
    if (sc.filter.model != "fit" && sc.filter.model != "paper") check.input("scenario filter model", sc.filter.model);
  }
  check.verify();
}

int run_command(const RunOpts& o) {
  std::vector<std::filesystem::path> args(o.scenarios.begin(), o.scenarios.end());
  auto files = rig::core::expand_scenario_paths(args);
  std::vector<rig::core::Scenario> scenarios;
  for (const auto& f : files) {  // all valid before any runs
    const auto overrides = o.replay_override();
    scenarios.push_back(rig::core::load_scenario(
        f, o.shared_dir, overrides.record ? rig::core::RecordCheck::deferred : rig::core::RecordCheck::at_load));
    rig::core::apply_replay_override(scenarios.back(), overrides);
    if (overrides.record) {  // deferred by the loader: the record that replaces the scenario's
      try {
        rig::check_input_file(scenarios.back().source.file.string(), rig::kMaxRecordFileBytes, "record file");
      } catch (const rig::InputError& e) {
        throw rig::InputError("--record", std::nullopt, scenarios.back().source.file.string(), e.reason());
      }
    }
  }
  check_run_inputs(o, scenarios);

  rig::core::RunOptions ro;
  if (!o.port.empty()) ro.port = o.port;
  ro.db_path = o.db;
  ro.operator_name = o.operator_name;
  ro.rig_version = RIG_VERSION_STRING;
  ro.emulator_path = o.emulator;
  ro.shared_dir = o.shared_dir;
  const bool tty = ::isatty(STDERR_FILENO) && o.jobs <= 1;
  std::FILE* text = o.json ? stderr : stdout;  // --json keeps stdout for the one document

  std::vector<RunOutcome> outcomes(scenarios.size());
  rig::core::ConsoleSink console(text);
  rig::core::JUnitSink junit;
  const unsigned jobs = std::max(1u, std::min<unsigned>(o.jobs, static_cast<unsigned>(scenarios.size())));
  // One database connection per thread, opened here so a bad --db fails before any run.
  std::vector<std::unique_ptr<rig::core::DatabaseSink>> databases;
  for (unsigned j = 0; j < jobs; ++j)
    databases.push_back(std::make_unique<rig::core::DatabaseSink>(ro.db_path, ro.operator_name, ro.rig_version));
  std::atomic<std::size_t> next{0};
  auto worker = [&](rig::core::DatabaseSink* database) {
    rig::core::RunEnvironment env;
    env.sinks = {database, &console};  // the database first: the console shows the run id
    if (!o.junit.empty()) env.sinks.push_back(&junit);
    for (std::size_t i; (i = next++) < scenarios.size();) {
      rig::core::RunOptions mine = ro;
      std::shared_ptr<Progress> progress;
      if (tty) {
        progress = std::make_shared<Progress>(scenarios[i].name);
        mine.progress = [progress](std::size_t d, std::size_t t) { progress->update(d, t); };
      }
      outcomes[i] = rig::core::run_scenario(scenarios[i], mine, env);
    }
  };
  if (jobs == 1) {
    worker(databases[0].get());
  } else {
    std::vector<std::thread> threads;
    for (unsigned j = 0; j < jobs; ++j) threads.emplace_back(worker, databases[j].get());
    for (auto& t : threads) t.join();
  }

  std::size_t passed = 0, failed = 0, errors = 0;
  for (const auto& oc : outcomes) {
    passed += oc.status == RunOutcome::Status::Passed;
    failed += oc.status == RunOutcome::Status::Failed;
    errors += oc.status == RunOutcome::Status::Error;
  }
  fmt::print(text, "\n{} scenario(s): {} passed, {} failed, {} error(s); results in {}\n", outcomes.size(), passed, failed,
             errors, o.db);
  if (!o.junit.empty()) junit.write(o.junit);
  if (o.json) {
    nlohmann::json doc = {{"runs", nlohmann::json::array()}};
    for (const auto& oc : outcomes) {
      nlohmann::json j = oc.json.is_null() ? nlohmann::json{{"id", nullptr}, {"scenario", oc.scenario}} : oc.json;
      j["status"] = oc.json.is_null() ? "error" : j["status"];
      if (oc.status == RunOutcome::Status::Error) j["error"] = oc.reason;
      j["duration_s"] = oc.duration_s;
      nlohmann::json phases = nlohmann::json::object(), cpu = nlohmann::json::object();
      for (const auto& p : oc.phase_times) {
        phases[std::string(rig::core::to_string(p.phase))] = p.seconds;
        cpu[std::string(rig::core::to_string(p.phase))] = p.cpu_seconds;
      }
      j["phase_seconds"] = std::move(phases);
      j["phase_cpu_seconds"] = std::move(cpu);
      if (oc.status == RunOutcome::Status::Error && oc.failed_phase) j["failed_phase"] = rig::core::to_string(*oc.failed_phase);
      doc["runs"].push_back(j);
    }
    fmt::print("{}\n", doc.dump(2, ' ', false, nlohmann::json::error_handler_t::replace));
  }
  return rig::core::exit_code_for(outcomes);
}

const bool registered = rig::cli::register_command(
    {30, "run", "Run scenarios against a board or the emulator, score and store them",
     [](CLI::App& sub) -> rig::cli::Runner {
       auto o = std::make_shared<RunOpts>();
       sub.add_option("scenarios", o->scenarios, "Scenario files, or directories of *.toml")->required();
       sub.add_option("--port", o->port,
                      "Board port: " + drivers::port_forms_list() + " (default: the scenario's, normally a spawned emulator)");
       sub.add_option("--db", o->db, "Results database (created if missing)")->capture_default_str();
       sub.add_option("--jobs,-j", o->jobs, "Scenarios run in parallel, each on its own emulator")->check(CLI::Range(1u, 64u));
       sub.add_option("--junit", o->junit, "Write JUnit XML: one testcase per scenario, one property per metric");
       sub.add_flag("--json", o->json, "Print one JSON document {\"runs\": [...]} on stdout (text goes to stderr)");
       sub.add_option("--operator", o->operator_name, "Who ran it (default: $USER)");
       sub.add_option("--emulator", o->emulator, "vc33-emu executable (default: $RIG_EMULATOR, else next to rig)");
       sub.add_option("--shared", o->shared_dir, "Folder that $SHARED/ in replay paths means (default ../shared)");
       // A replay scenario's record from the command line (refused for a synthesized scenario).
       sub.add_option("--record", o->record, "Replay this record instead of the scenario's [source] file (relative to "
                                             "the current directory)");
       sub.add_option("--column", o->column, "CSV value column of the record: header name or 0-based index");
       sub.add_option("--rate", o->rate_hz, "Sample rate of the record, Hz (needed without a time column)")
           ->check(CLI::PositiveNumber);
       sub.add_option("--samples", o->samples, "Replay at most this many samples of the record")->check(CLI::PositiveNumber);
       return [o] { return run_command(*o); };
     }});

}  // namespace
