// `rig run SCENARIO|DIR|SUITE...`: the harness's main job. Runs each scenario against a board
// (or, with no --port, a spawned emulator), stores every run, prints a verdict table, and
// optionally writes JUnit XML, JSON or LAVA signals. Selection like ctest (-R, --list, --repeat,
// --stop-on-failure); the lab configuration (rig.toml, RIG_DB, RIG_PORT) supplies defaults;
// SIGINT/SIGTERM/SIGHUP record the runs in progress as aborted (rig/core/interrupt.hpp).
#include <sys/ioctl.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <limits>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <memory>
#include <mutex>
#include <optional>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include "drivers/open_transport.hpp"
#include "rig/cli/command.hpp"
#include "rig/core/interrupt.hpp"
#include "rig/core/lab_config.hpp"
#include "rig/core/run_sinks.hpp"
#include "rig/core/runner.hpp"
#include "rig/core/scenario.hpp"
#include "rig/core/scenario_set.hpp"
#include "rig/support/errors.hpp"
#include "rig/support/input_limits.hpp"
#include "rig/support/output_file.hpp"
#include "rig/support/text.hpp"

#ifndef RIG_VERSION_STRING
#define RIG_VERSION_STRING "unknown"
#endif

// Named per command so the commands compile as one unity source (rig/cli/CMakeLists.txt).
namespace rig_cmd_run {
namespace {

namespace fs = std::filesystem;
using rig::core::Phase;
using rig::core::RunOutcome;

struct RunOpts {
  std::vector<std::string> scenarios;
  std::string port, db, junit, format = "text", emulator, shared_dir;
  std::string operator_name, station, dut;
  std::string regex, repeat;
  unsigned jobs = 1;
  std::optional<std::uint64_t> seed;  // --seed: every run's seed (a run's stored seed reproduces it)
  bool json = false, list = false, stop_on_failure = false;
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

// One scenario file of the set: loaded, or why not.
struct Entry {
  fs::path file;
  std::optional<rig::core::Scenario> scenario;
  std::string error;  // the loader's message when invalid
  std::string name() const { return scenario ? scenario->name : file.stem().string(); }
};

// ---- the progress line (a terminal on stderr only) ----

// One line at the bottom of the terminal: per running job its scenario, phase and progress
// (samples, rate and ETA while streaming; the time spent in a computing phase such as the model
// fit). Redrawn by a ticker; verdict blocks print above it.
class ProgressLine final : public rig::core::StatusLine {
 public:
  explicit ProgressLine(unsigned slots) : slots_(slots) {
    ticker_ = std::thread([this] {
      std::unique_lock lock(mutex_);
      while (!stop_) {
        draw_locked();
        wake_.wait_for(lock, std::chrono::milliseconds(250));
      }
      clear_locked();
    });
  }
  ~ProgressLine() override {
    {
      std::lock_guard lock(mutex_);
      stop_ = true;
    }
    wake_.notify_all();
    ticker_.join();
  }
  void start(unsigned slot, std::string name) {
    std::lock_guard lock(mutex_);
    slots_[slot] = Slot{std::move(name), "source", Clock::now(), 0, 0, Clock::now(), true};
  }
  void phase(unsigned slot, Phase p) {
    std::lock_guard lock(mutex_);
    slots_[slot].phase = std::string(rig::core::to_string(p));
    slots_[slot].phase_start = Clock::now();
    if (!quiet_) draw_locked();  // at once: a short phase shows too
  }
  void samples(unsigned slot, std::size_t done, std::size_t total) {
    std::lock_guard lock(mutex_);
    auto& s = slots_[slot];
    if (s.done == 0) s.stream_start = Clock::now();
    s.done = done;
    s.total = total;
  }
  void end(unsigned slot) {
    std::lock_guard lock(mutex_);
    slots_[slot].active = false;
  }
  // Clears the line and draws it no more (the object stays usable: threads may still report).
  void quiet() {
    {
      std::lock_guard lock(mutex_);
      stop_ = quiet_ = true;
    }
    wake_.notify_all();
  }
  void print_above(std::FILE* out, const std::string& text) override {
    std::lock_guard lock(mutex_);
    if (!quiet_) clear_locked();
    std::fputs(text.c_str(), out);
    std::fflush(out);
    if (!quiet_) draw_locked();
  }

 private:
  using Clock = std::chrono::steady_clock;
  struct Slot {
    std::string name, phase;
    Clock::time_point phase_start;
    std::size_t done = 0, total = 0;
    Clock::time_point stream_start;
    bool active = false;
  };
  std::string text_of(const Slot& s) const {
    const auto now = Clock::now();
    if (s.phase == "stream" && s.total > 0) {
      const double t = std::chrono::duration<double>(now - s.stream_start).count();
      const double rate = t > 0 ? static_cast<double>(s.done) / t : 0;
      const double eta = rate > 0 ? static_cast<double>(s.total - std::min(s.done, s.total)) / rate : 0;
      return fmt::format("{}: stream {}/{} samples, {:.0f}/s, ETA {:.0f} s", s.name, s.done, s.total, rate, eta);
    }
    const double t = std::chrono::duration<double>(now - s.phase_start).count();
    const char* what = s.phase == "calibrate" ? " (model fit)" : "";
    return fmt::format("{}: {}{} {:.1f} s", s.name, s.phase, what, t);
  }
  void draw_locked() {
    std::string line;
    for (const auto& s : slots_)
      if (s.active) line += (line.empty() ? "  " : " | ") + text_of(s);
    winsize ws{};
    std::size_t width = ::ioctl(STDERR_FILENO, TIOCGWINSZ, &ws) == 0 && ws.ws_col > 0 ? ws.ws_col : 80;
    if (line.size() >= width) line.resize(width > 1 ? width - 1 : 0);
    std::fprintf(stderr, "\r\033[K%s", line.c_str());
    std::fflush(stderr);
  }
  void clear_locked() {
    std::fputs("\r\033[K", stderr);
    std::fflush(stderr);
  }
  std::vector<Slot> slots_;
  std::mutex mutex_;
  std::condition_variable wake_;
  bool stop_ = false, quiet_ = false;
  std::thread ticker_;
};

// The observer a job thread's run reports to: the progress line (RunControl wraps it).
class ProgressObserver final : public rig::core::RunObserver {
 public:
  ProgressObserver(ProgressLine* line, unsigned slot) : line_(line), slot_(slot) {}
  void phase_started(Phase p) override {
    if (line_) line_->phase(slot_, p);
  }

 private:
  ProgressLine* line_;
  unsigned slot_;
};

// ---- selection ----

unsigned parse_repeat(const std::string& text) {
  static const std::regex kUntilFail("until-fail:([0-9]{1,5})");
  std::smatch m;
  if (!std::regex_match(text, m, kUntilFail) || std::stoul(m[1]) < 1)
    throw rig::InputError("--repeat", std::nullopt, text, "expected until-fail:N with N in 1..99999");
  return static_cast<unsigned>(std::stoul(m[1]));
}

std::vector<Entry> select_entries(const RunOpts& o) {
  std::vector<fs::path> args(o.scenarios.begin(), o.scenarios.end());
  std::vector<Entry> entries;
  for (const auto& f : rig::core::collect_scenario_files(args)) {
    Entry e;
    e.file = f;
    const auto overrides = o.replay_override();
    try {
      e.scenario = rig::core::load_scenario(
          f, o.shared_dir, overrides.record ? rig::core::RecordCheck::deferred : rig::core::RecordCheck::at_load);
    } catch (const rig::InputError& err) {
      e.error = err.what();
    }
    // Command-line overrides are the user's input, not the file's: one that does not apply (a
    // synthesized scenario) or names no readable record ends the command (exit 2).
    if (e.scenario) {
      rig::core::apply_replay_override(*e.scenario, overrides);
      if (overrides.record) {
        try {
          rig::check_input_file(e.scenario->source.file.string(), rig::kMaxRecordFileBytes, "record file");
        } catch (const rig::InputError& err) {
          throw rig::InputError("--record", std::nullopt, e.scenario->source.file.string(), err.reason());
        }
      }
    }
    entries.push_back(std::move(e));
  }
  if (!o.regex.empty()) {
    std::regex re;
    try {
      re = std::regex(o.regex, std::regex::ECMAScript);
    } catch (const std::regex_error& err) {
      throw rig::InputError("-R", std::nullopt, o.regex, std::string("not a regular expression: ") + err.what());
    }
    std::erase_if(entries, [&](const Entry& e) { return !std::regex_search(e.name(), re); });
  }
  return entries;
}

std::string outcome_summary(std::size_t scenarios, std::size_t runs, std::size_t passed, std::size_t failed,
                            std::size_t errors, std::size_t not_run) {
  std::string head = runs == scenarios ? fmt::format("{} scenario(s)", scenarios)
                                       : fmt::format("{} run(s) of {} scenario(s)", runs, scenarios);
  std::string s = fmt::format("{}: {} passed, {} failed, {} error(s)", head, passed, failed, errors);
  if (not_run) s += fmt::format(", {} not run", not_run);
  return s;
}

nlohmann::json outcome_json(const RunOutcome& oc) {
  nlohmann::json j = oc.json.is_null() ? nlohmann::json{{"id", nullptr}, {"scenario", oc.scenario}} : oc.json;
  j["status"] = oc.json.is_null() ? "error" : j["status"];
  if (oc.status == RunOutcome::Status::Error) {
    j["error"] = oc.reason;
    j["error_class"] = std::string(rig::core::to_string(oc.error_class));
  }
  j["file"] = oc.file.string();
  j["repetition"] = oc.repetition;
  j["seed"] = oc.seed;
  j["seed_source"] = oc.seed_source;
  j["exam"] = nlohmann::json::object();
  for (const auto& [key, value] : oc.exam) j["exam"][key] = value;
  j["duration_s"] = oc.duration_s;
  nlohmann::json phases = nlohmann::json::object(), cpu = nlohmann::json::object();
  for (const auto& p : oc.phase_times) {
    phases[std::string(rig::core::to_string(p.phase))] = p.seconds;
    cpu[std::string(rig::core::to_string(p.phase))] = p.cpu_seconds;
  }
  j["phase_seconds"] = std::move(phases);
  j["phase_cpu_seconds"] = std::move(cpu);
  if (oc.status == RunOutcome::Status::Error && oc.failed_phase) j["failed_phase"] = rig::core::to_string(*oc.failed_phase);
  return j;
}

// Refused before any run (exit 2): text that is not UTF-8, and a --junit that is the results
// database, one of its side files, or a file a scenario reads.
void check_run_inputs(const RunOpts& o, const std::string& db_path, const std::vector<Entry>& entries) {
  rig::require_utf8(o.operator_name, "--operator", "");
  rig::require_utf8(o.port, "--port", "");
  rig::require_utf8(o.dut, "--dut", "");
  rig::require_utf8(o.station, "--station", "");
  rig::db::check_database_path(db_path, true);
  rig::OutputCheck check;
  check.database(db_path).output("--junit", o.junit);
  for (const auto& e : entries) {
    if (!e.scenario) continue;
    const auto& sc = *e.scenario;
    check.input("scenario", sc.file.string());
    if (sc.source.kind == rig::core::SourceSpec::Kind::Replay) check.input("scenario replay file", sc.source.file.string());
    else if (sc.source.model != "paper") check.input("scenario model file", sc.source.model);
    if (sc.filter.model != "fit" && sc.filter.model != "paper") check.input("scenario filter model", sc.filter.model);
  }
  check.verify();
}

int run_command(RunOpts o) {
  if (o.json) o.format = "json";
  const unsigned repeats = o.repeat.empty() ? 1 : parse_repeat(o.repeat);
  const rig::core::LabConfig config = rig::core::load_lab_config();
  const rig::core::LabSettings settings =
      rig::core::resolve_lab_settings(config, {o.db, o.port, o.operator_name, o.station, o.dut});
  if (o.jobs > 1 && settings.port) {
    auto parsed = drivers::parse_port(settings.port->value);
    if (!parsed || parsed->kind != drivers::PortKind::emulator)
      throw rig::InputError(settings.port->source, std::nullopt, settings.port->value,
                            fmt::format("--jobs {} with one fixed port would drive one board from {} runs at once: "
                                        "use --jobs 1, or no port (each job spawns its own emulator)",
                                        o.jobs, o.jobs));
  }

  std::vector<Entry> entries = select_entries(o);
  if (entries.empty()) throw rig::InputError("-R", std::nullopt, o.regex, "selects no scenario");
  if (o.list) {
    std::size_t invalid = 0;
    for (const auto& e : entries) {
      if (e.scenario) fmt::print("{:<24} {}  ({} criteria)\n", e.name(), e.file.string(), e.scenario->acceptance.size());
      else fmt::print("{:<24} invalid: {}\n", e.name(), e.error), ++invalid;
    }
    fmt::print("{} scenario(s){}; nothing was run\n", entries.size(),
               repeats > 1 ? fmt::format(", each up to {} times (until it fails)", repeats) : std::string());
    return invalid ? rig::kExitError : rig::kExitOk;
  }
  check_run_inputs(o, settings.database.value, entries);

  rig::core::RunOptions ro;
  if (settings.port) ro.port = settings.port->value;
  ro.baud = settings.baud;
  ro.seed = o.seed;
  ro.board_clock_hz = settings.board_clock_hz;
  ro.board_clock_source = settings.board_clock_source;
  ro.db_path = settings.database.value;
  ro.identity = {settings.operator_name.value, settings.operator_name.source, settings.dut.value, settings.station.value};
  ro.rig_version = RIG_VERSION_STRING;
  ro.emulator_path = o.emulator;
  ro.shared_dir = o.shared_dir;
  const rig::core::SuiteInfo suite{ro.identity, ro.rig_version, ro.db_path};

  std::FILE* text = o.format == "text" ? stdout : stderr;  // json and lava keep stdout for themselves
  const bool any_valid = std::any_of(entries.begin(), entries.end(), [](const Entry& e) { return e.scenario.has_value(); });
  const unsigned jobs = std::max(1u, std::min<unsigned>(o.jobs, static_cast<unsigned>(entries.size())));
  // One database connection per thread, opened here so a bad --db fails before any run.
  std::vector<std::unique_ptr<rig::core::DatabaseSink>> databases;
  if (any_valid)
    for (unsigned j = 0; j < jobs; ++j)
      databases.push_back(std::make_unique<rig::core::DatabaseSink>(ro.db_path, ro.identity, ro.rig_version));
  std::unique_ptr<rig::core::JUnitSink> junit;
  if (!o.junit.empty()) {
    junit = std::make_unique<rig::core::JUnitSink>(o.junit, suite);
    junit->start();
  }
  std::unique_ptr<rig::core::LavaSink> lava;
  if (o.format == "lava") lava = std::make_unique<rig::core::LavaSink>(stdout, suite);

  std::unique_ptr<ProgressLine> progress;
  if (::isatty(STDERR_FILENO)) progress = std::make_unique<ProgressLine>(jobs);
  rig::core::ConsoleSink console(text, progress.get());
  console.print(fmt::format("operator {} ({}), dut {}, station {}, database {} ({})\n", ro.identity.operator_name,
                            settings.operator_name.source, ro.identity.dut.empty() ? "-" : ro.identity.dut,
                            ro.identity.station.empty() ? "-" : ro.identity.station, ro.db_path,
                            settings.database.source));

  rig::core::RunControl control(jobs);
  // On SIGINT/SIGTERM/SIGHUP: stop everything, record the runs in progress as aborted with the
  // signal, write the JUnit file a last time, exit 128 + signal.
  auto on_signal = [&](int signo) {
    const std::string name = rig::core::signal_name(signo);
    const auto running = control.stop_all();
    std::vector<RunOutcome> interrupted;
    for (const auto& job : running) {
      RunOutcome oc;
      oc.scenario = job.scenario->name;
      oc.file = job.scenario->file;
      oc.sequence = job.sequence;
      oc.repetition = job.repetition;
      oc.port = job.port;
      oc.status = RunOutcome::Status::Error;
      oc.error_class = rig::core::ErrorClass::interrupted;
      oc.failed_phase = job.phase;
      oc.reason = fmt::format("interrupted by {} during {}", name, rig::core::to_string(job.phase));
      oc.duration_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - job.started).count();
      try {
        oc.run_id = rig::core::record_interrupted_run(ro.db_path, ro.identity, ro.rig_version, *job.scenario, job.port,
                                                      job.database ? job.database->running_run_id() : 0, job.phase,
                                                      oc.reason, name);
      } catch (const std::exception& e) {
        oc.reason += fmt::format(" (not recorded: {})", e.what());
      }
      interrupted.push_back(oc);
    }
    if (progress) progress->quiet();
    for (const auto& oc : interrupted) {
      console.print(rig::core::verdict_text(oc));
      if (lava) lava->add(oc);
    }
    if (junit) junit->interrupt(interrupted);
    if (progress) progress->quiet();
    fmt::print(stderr, "\nrig: interrupted by {}: {} run(s) recorded as aborted in {}{}\n", name, interrupted.size(),
               ro.db_path, junit ? fmt::format(", JUnit {}", o.junit) : std::string());
    std::fflush(stdout);
    std::fflush(stderr);
    ::_exit(128 + signo);
  };
  rig::core::InterruptWatch watch(on_signal);

  std::vector<std::vector<RunOutcome>> outcomes(entries.size());
  std::vector<bool> not_run(entries.size(), false);
  std::atomic<bool> stop{false};
  std::string stopped_by;
  std::mutex stop_mutex;
  std::atomic<std::size_t> next{0};
  auto worker = [&](unsigned slot) {
    ProgressObserver shows(progress.get(), slot);
    rig::core::RunEnvironment env;
    if (!databases.empty()) env.sinks.push_back(databases[slot].get());  // first: the others show the run id
    env.sinks.push_back(&console);
    if (junit) env.sinks.push_back(junit.get());
    if (lava) env.sinks.push_back(lava.get());
    env.observer = &control.observer(slot, &shows);
    for (std::size_t i; (i = next++) < entries.size();) {
      const Entry& e = entries[i];
      if (stop) {
        not_run[i] = true;
        std::lock_guard lock(stop_mutex);
        if (junit) junit->add_not_run(e.name(), i, "not run: --stop-on-failure after " + stopped_by);
        continue;
      }
      if (!e.scenario) {
        RunOutcome oc;
        oc.scenario = e.name();
        oc.file = e.file;
        oc.sequence = i;
        oc.status = RunOutcome::Status::Error;
        oc.error_class = rig::core::ErrorClass::input;
        oc.reason = e.error;
        console.print(rig::core::verdict_text(oc));
        if (junit) junit->add(oc);
        if (lava) lava->add(oc);
        outcomes[i].push_back(oc);
      }
      for (unsigned rep = 1; e.scenario && rep <= repeats; ++rep) {
        rig::core::RunOptions mine = ro;
        mine.sequence = i;
        mine.repetition = rep;
        if (progress) {
          progress->start(slot, repeats > 1 ? fmt::format("{}#{}", e.name(), rep) : e.name());
          mine.progress = [&progress, slot](std::size_t d, std::size_t t) { progress->samples(slot, d, t); };
        }
        control.start(slot, {&*e.scenario, ro.port.value_or(e.scenario->link.port), i, rep, Phase::source, {},
                             databases.empty() ? nullptr : databases[slot].get(), {}});
        RunOutcome oc = rig::core::run_scenario(*e.scenario, mine, env);
        control.done(slot);
        if (progress) progress->end(slot);
        const bool passed = oc.status == RunOutcome::Status::Passed;
        outcomes[i].push_back(std::move(oc));
        if (!passed) break;  // --repeat until-fail: the first failure ends the scenario's runs
      }
      if (o.stop_on_failure && !outcomes[i].empty() && outcomes[i].back().status != RunOutcome::Status::Passed) {
        std::lock_guard lock(stop_mutex);
        if (!stop) stopped_by = run_label(outcomes[i].back());
        stop = true;
      }
    }
  };
  if (jobs == 1) {
    worker(0);
  } else {
    std::vector<std::thread> threads;
    for (unsigned j = 0; j < jobs; ++j) threads.emplace_back(worker, j);
    for (auto& t : threads) t.join();
  }
  progress.reset();

  std::vector<RunOutcome> all;
  for (auto& list : outcomes)
    for (auto& oc : list) all.push_back(oc);
  std::size_t passed = 0, failed = 0, errors = 0;
  for (const auto& oc : all) {
    passed += oc.status == RunOutcome::Status::Passed;
    failed += oc.status == RunOutcome::Status::Failed;
    errors += oc.status == RunOutcome::Status::Error;
  }
  const std::size_t skipped = static_cast<std::size_t>(std::count(not_run.begin(), not_run.end(), true));
  fmt::print(text, "\n{}; results in {}\n", outcome_summary(entries.size(), all.size(), passed, failed, errors, skipped),
             ro.db_path);
  if (o.format == "json") {
    nlohmann::json doc = {{"runs", nlohmann::json::array()}};
    for (const auto& oc : all) doc["runs"].push_back(outcome_json(oc));
    fmt::print("{}\n", doc.dump(2, ' ', false, nlohmann::json::error_handler_t::replace));
  }
  int code = rig::core::exit_code_for(all);
  if (junit && !junit->write_error().empty()) {
    fmt::print(stderr, "rig: error: JUnit: {}\n", junit->write_error());
    if (code != rig::kExitError) code = rig::kExitInfrastructure;
  }
  std::fflush(stdout);
  return code;
}

const bool registered = rig::cli::register_command(
    {30, "run", "Run scenarios against a board or the emulator, score and store them",
     [](CLI::App& sub) -> rig::cli::Runner {
       auto o = std::make_shared<RunOpts>();
       sub.add_option("scenarios", o->scenarios,
                      "Scenario files, suites (*.suite: a list of scenario paths) or folders (every *.toml and *.suite "
                      "under it, recursively, sorted)")
           ->required();
       sub.add_option("--port", o->port,
                      "Board port: " + drivers::port_forms_list() +
                          ", or a name from rig.toml's [ports] (default: $RIG_PORT, rig.toml's port, else the "
                          "scenario's, normally a spawned emulator)");
       CLI::Option* db_flag = sub.add_option("--db", o->db, "Results database, created if missing (default: $RIG_DB, "
                                                            "rig.toml's database, else rig-results.sqlite)");
       sub.add_option("--jobs,-j", o->jobs,
                      "Scenarios run in parallel, each on its own emulator (refused with one fixed port)")
           ->check(CLI::Range(1u, 64u));
       sub.add_option("--junit", o->junit,
                      "Write JUnit XML: a testcase per criterion (classname = scenario), rewritten after every "
                      "scenario and on an interrupt");
       sub.add_option("--format", o->format,
                      "text: verdict tables on stdout; json: one document {\"runs\": [...]} on stdout; lava: LAVA "
                      "test-case signals on stdout (tables on stderr in both)")
           ->check(CLI::IsMember({"text", "json", "lava"}));
       sub.add_flag("--json", o->json, "Same as --format json");
       sub.add_option("--operator", o->operator_name, "Who tests (default: rig.toml's operator, else $USER; the source "
                                                      "is stored with the run)");
       sub.add_option("--dut", o->dut, "Serial number of the unit under test (stored; `rig runs --dut` lists its history)");
       sub.add_option("--station", o->station, "Test station (default: rig.toml's station)");
       sub.add_option("-R,--tests-regex", o->regex, "Run only scenarios whose name matches this regular expression "
                                                   "(an invalid file's name is its file name)");
       sub.add_flag("--list,-N", o->list, "List the scenarios that would run; run nothing");
       sub.add_option("--repeat", o->repeat, "until-fail:N: run each scenario up to N times, until one run does not pass");
       sub.add_flag("--stop-on-failure", o->stop_on_failure,
                    "Start no scenario after one failed or erred (the rest are reported as not run)");
       sub.add_option("--emulator", o->emulator, "vc33-emu executable (default: $RIG_EMULATOR, else next to rig)");
       sub.add_option("--shared", o->shared_dir, "Folder that $SHARED/ in replay paths means (default ../shared)");
       // A replay scenario's record from the command line (refused for a synthesized scenario).
       sub.add_option("--seed", o->seed,
                      "Seed of every run (synthesis and [exam] draws; default: the scenario's seed, else a fresh one "
                      "per run, printed and stored): a run's stored seed reproduces its words exactly")
           // As a scenario's `seed` (a TOML integer >= 0): the database keeps it as a signed 64-bit integer.
           ->check(CLI::Range(std::uint64_t{0}, static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max())));
       sub.add_option("--record", o->record, "Replay this record instead of the scenario's [source] file (relative to "
                                             "the current directory)");
       sub.add_option("--column", o->column, "CSV value column of the record: header name or 0-based index");
       sub.add_option("--rate", o->rate_hz, "Sample rate of the record, Hz (needed without a time column)")
           ->check(CLI::PositiveNumber);
       sub.add_option("--samples", o->samples, "Replay at most this many samples of the record")->check(CLI::PositiveNumber);
       sub.footer(rig::kExitCodesHelp);
       return [o, db_flag] {
         // `--db ''` is a mistake, not a request for the default (rig::db::check_database_path says why).
         if (db_flag->count() && o->db.empty()) rig::db::check_database_path(o->db, true);
         return run_command(*o);
       };
     }});

}  // namespace
}  // namespace rig_cmd_run
