#include "rig/core/run_sinks.hpp"

#include <fcntl.h>
#include <pwd.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>

#include <fmt/format.h>

#include "rig/core/metric_registry.hpp"
#include "rig/db/run_json.hpp"
#include "rig/support/errors.hpp"
#include "rig/support/output_file.hpp"
#include "rig/support/paper_figures.hpp"
#include "rig/support/text.hpp"

namespace rig::core {
namespace {

std::string fmt_value(double v) {
  if (std::isnan(v)) return "n/a";
  if (v != 0 && (std::abs(v) < 1e-3 || std::abs(v) >= 1e6)) return fmt::format("{:.4e}", v);
  return fmt::format("{:.6g}", v);
}

const char* status_word(RunOutcome::Status s) {
  switch (s) {
    case RunOutcome::Status::Passed: return "PASSED";
    case RunOutcome::Status::Failed: return "FAILED";
    default: return "ERROR";
  }
}

std::string board_float_format(const drivers::BoardInfo& b) { return drivers::to_string(b.float_format); }

// JUnit text and attributes (rig/support/text.hpp): in an attribute a newline is &#10;.
std::string xml_escape(const std::string& s, bool attribute = true) { return rig::xml_escape(s, attribute); }

// Two lines: the calibration segment, then the scored one.
std::string segments_text(const nlohmann::json& s) {
  if (!s.is_object()) return {};
  auto window = [](const nlohmann::json& w) {
    const auto first = w["first"].get<std::size_t>(), n = w["samples"].get<std::size_t>();
    return fmt::format("samples {}-{} ({:g} s", first, first + n - 1, w["duration_s"].get<double>());
  };
  return fmt::format("  held out: calibration {}, {}): bias, trend, model, Q and R estimated here only\n"
                     "            scored      {}): {} quiet samples (no rate signal, settling margin {})\n",
                     window(s["calibration"]), s["rule"].get<std::string>(), window(s["scored"]),
                     s["quiet_samples"].get<std::size_t>(), s["settle_samples"].get<std::size_t>());
}

std::string interval_of(const std::vector<rig::db::Metric>& metrics, const std::string& name) {
  for (const auto& m : metrics)
    if (m.name == name && m.detail.is_object() && m.detail.contains("ci"))
      return fmt::format("[{}, {}]", fmt_value(m.detail["ci"][0].get<double>()), fmt_value(m.detail["ci"][1].get<double>()));
  return {};
}

const rig::db::Metric* metric_named(const std::vector<rig::db::Metric>& metrics, const char* name) {
  for (const auto& m : metrics)
    if (m.name == name) return &m;
  return nullptr;
}

// The configured filter's dynamics beside Table 2: its closed form, what the board's output showed
// on the [dynamics] test signal, and what that means for a constant rate.
std::string dynamics_text(const RunOutcome& o) {
  const rig::db::Metric* dc = metric_named(o.metrics, "dc_gain_expected");
  if (!dc) return {};
  const rig::db::Metric* dc_measured = metric_named(o.metrics, "dc_gain");
  std::string t = fmt::format("  Dynamics of this filter: closed form of the configured design{}\n",
                              dc_measured ? ", and measured on the board's output ([dynamics])"
                                          : " (no [dynamics] test signal: nothing measured)");
  t += fmt::format("                      {:<15} {:<15} unit\n", "closed form", dc_measured ? "measured" : "");
  static const char* kRows[][3] = {{"DC gain", "dc_gain_expected", "dc_gain"},
                                   {"rise 10-90 %", "rise_time_expected_s", "rise_time_s"},
                                   {"settling 2 %", "settling_time_expected_s", "settling_time_s"},
                                   {"overshoot", "overshoot_expected", "overshoot"},
                                   {"group delay (DC)", "group_delay_expected_s", "group_delay_s"},
                                   {"bandwidth -3 dB", "bandwidth_3db_expected_hz", "bandwidth_3db_hz"}};
  for (const auto& row : kRows) {
    const rig::db::Metric* e = metric_named(o.metrics, row[1]);
    const rig::db::Metric* m = metric_named(o.metrics, row[2]);
    t += fmt::format("    {:<17} {:<15} {:<15} {}\n", row[0], e ? fmt_value(e->value) : "n/a", m ? fmt_value(m->value) : "",
                     e ? e->unit : m ? m->unit : "");
  }
  if (dc->detail.is_object() && dc->detail.contains("finding"))  // stated by the score phase, stored with the run
    t += fmt::format("  finding: {}{}\n", dc->detail["finding"].get<std::string>(),
                     dc_measured && std::isfinite(dc_measured->value)
                         ? fmt::format(" (closed form; the board's output: {:.4f})", dc_measured->value)
                         : std::string(" (closed form)"));
  return t;
}

}  // namespace


// ---- database ----

std::pair<std::string, std::string> default_operator() {
  if (const char* user = std::getenv("USER"); user && *user) return {user, "$USER"};
  if (const passwd* pw = ::getpwuid(::geteuid()); pw && pw->pw_name && *pw->pw_name)
    return {pw->pw_name, fmt::format("account (uid {})", ::geteuid())};
  return {"", ""};
}

namespace {
RunIdentity with_default_operator(RunIdentity id) {
  if (id.operator_name.empty()) {
    auto [name, source] = default_operator();
    id.operator_name = name;
    id.operator_source = source;
  } else if (id.operator_source.empty()) {
    id.operator_source = "caller";
  }
  return id;
}

rig::db::ResultsDb open_for_writing(const std::string& path) {
  try {
    return rig::db::ResultsDb::open(path);
  } catch (const rig::db::DbError& e) {
    if (e.is_infrastructure()) throw InfrastructureError(std::string("results database: ") + e.what());
    throw InputError(path, std::string("results database: ") + e.what());
  } catch (const std::exception& e) {
    throw InputError(path, std::string("results database: ") + e.what());
  }
}

rig::db::RunInfo run_info(rig::db::ResultsDb& db, const Scenario& sc, const std::string& port, const RunIdentity& id,
                          const std::string& version) {
  rig::db::RunInfo info;
  info.scenario_ref = db.upsert_scenario(sc.name, sc.file.string(), sc.content);
  info.operator_name = id.operator_name;
  info.operator_source = id.operator_source;
  info.dut = id.dut;
  info.station = id.station;
  info.rig_version = version;
  info.port = port;
  if (sc.source.kind == SourceSpec::Kind::Synth) info.seed = static_cast<std::int64_t>(sc.source.seed);
  return info;
}
}  // namespace

DatabaseSink::DatabaseSink(const std::string& path, RunIdentity identity, std::string rig_version)
    : db_(open_for_writing(path)), identity_(with_default_operator(std::move(identity))), version_(std::move(rig_version)) {}

rig::db::RunInfo DatabaseSink::info_for(const Scenario& sc, const std::string& port) {
  return run_info(db_, sc, port, identity_, version_);
}

void DatabaseSink::begin(const Scenario& sc, const RunStart& start) {
  rig::db::RunInfo info = info_for(sc, start.port);
  info.board_ref = db_.upsert_board({start.board.board_id, start.board.fw_version, board_float_format(start.board)});
  run_id_ = db_.begin_run(info);
}

void DatabaseSink::finish(const Scenario& sc, RunOutcome& out, const RunArtifacts& artifacts) {
  const std::int64_t id = run_id_ ? run_id_.load() : db_.begin_run(info_for(sc, out.port));
  run_id_ = 0;
  out.run_id = id;
  try {
    if (out.status == RunOutcome::Status::Error) {
      const std::string kind =
          out.error_kind == drivers::ErrorKind::none ? std::string() : std::string(drivers::to_string(out.error_kind));
      db_.abort_run(id, out.reason, out.failed_phase ? std::string(to_string(*out.failed_phase)) : std::string(), kind,
                    out.duration_s);
    } else {
      rig::db::RunResult r;
      r.status = out.status == RunOutcome::Status::Passed ? rig::db::RunStatus::kPassed : rig::db::RunStatus::kFailed;
      r.reason = out.reason;
      r.sample_count = static_cast<std::int64_t>(out.samples);
      r.metrics = out.metrics;
      r.criteria = out.criteria;
      r.link_stats = artifacts.link_stats;
      r.signal_unit = out.signal_unit;
      r.segments = out.segments;
      r.duration_s = out.duration_s;
      db_.finish_run(id, r, artifacts.streams);  // the streams are not copied: a long run's are large
    }
  } catch (const std::exception& e) {
    // Leave no run 'running' behind: record why it could not be stored, if the database lets us.
    try {
      db_.abort_run(id, fmt::format("record: {}", e.what()), "record");
    } catch (const std::exception&) {
    }
    throw;
  }
  if (auto rec = db_.get_run(id)) out.json = rig::db::run_to_json(*rec, db_.get_metrics(id), db_.get_criteria(id));
}

std::int64_t record_interrupted_run(const std::string& db_path, const RunIdentity& identity,
                                    const std::string& rig_version, const Scenario& sc, const std::string& port,
                                    std::int64_t run_id, Phase phase, const std::string& reason,
                                    const std::string& signal_name) {
  rig::db::OpenOptions oo;
  oo.recover = false;  // the runs of this very process are still 'running'
  auto db = rig::db::ResultsDb::open(db_path, oo);
  if (run_id == 0) run_id = db.begin_run(run_info(db, sc, port, with_default_operator(identity), rig_version));
  db.abort_run(run_id, reason, std::string(to_string(phase)), signal_name);
  return run_id;
}

// ---- console ----

std::string run_label(const RunOutcome& o) {
  return o.repetition > 1 ? fmt::format("{}#{}", o.scenario, o.repetition) : o.scenario;
}

std::string verdict_text(const RunOutcome& o) {
  // Only what the board processed counts as done: an error before or during the stream says so.
  const std::string samples = o.samples_streamed == o.samples
                                  ? fmt::format("{} samples", o.samples)
                                  : fmt::format("{} of {} samples streamed", o.samples_streamed, o.samples);
  std::string t = fmt::format("\n{}  {}  {}  ({}, {:.2f} s{}{})\n", status_word(o.status), run_label(o),
                              o.run_id ? fmt::format("run {}", o.run_id) : std::string("not recorded"), samples,
                              o.duration_s, o.board.empty() ? "" : ", ", o.board);
  for (const auto& n : o.notes) t += fmt::format("  note: {}\n", n);
  if (o.seed_source == "drawn" || o.seed_source == "--seed" || !o.exam.empty()) {
    std::string drawn;
    for (const auto& [key, value] : o.exam) drawn += fmt::format("{}{} = {}", drawn.empty() ? "; " : ", ", key, value);
    t += fmt::format("  exam:    seed {} ({}; rig run --seed {} reproduces this run){}\n", o.seed, o.seed_source, o.seed, drawn);
  }
  t += segments_text(o.segments);
  if (const std::string model = model_summary(o.metrics); !model.empty()) t += fmt::format("  model:   {}\n", model);
  if (!o.criteria.empty()) {
    t += fmt::format("  {:<27} {:>12}  {:<12} {:<24} {:<22} {}\n", "criterion", "value", "unit", "95% interval", "limit",
                     "verdict");
    for (const auto& c : o.criteria)
      t += fmt::format("  {:<27} {:>12}  {:<12} {:<24} {:<22} {}\n", c.metric, fmt_value(c.value), c.unit,
                       interval_of(o.metrics, c.metric), c.limit_text(), c.pass ? (c.marginal ? "marginal" : "pass") : "FAIL");
    std::size_t passed = 0;
    for (const auto& c : o.criteria) passed += c.pass ? 1 : 0;
    t += fmt::format("  {} of {} criteria passed\n", passed, o.criteria.size());
    const auto& tb = o.table2;
    // The paper's columns beside ours only where the scenario reproduces the paper: beside an
    // acceptance design or a real record they would read as this board's target.
    if (o.shows_table2) {
    t += fmt::format("  Table 2 on the quiet scored samples (mean in {}, covariance and variance in {})\n",
                     o.signal_unit, unit_for(UnitRule::signal_squared, o.signal_unit).text);
    t += "                 paper original  paper filtered  measured raw    measured filtered\n";
    using P = rig::paper::Table2;
    t += fmt::format("    mean         {:<15.5g} {:<15.5g} {:<15.6g} {:.6g}\n", P::kRawMean, P::kFilteredMean, tb.raw_mean,
                     tb.filtered_mean);
    t += fmt::format("    covariance   {:<15.4e} {:<15.4e} {:<15.4e} {:.4e}\n", P::kRawCovariance, P::kFilteredCovariance,
                     tb.raw_covariance, tb.filtered_covariance);
    t += fmt::format("    variance     {:<15.4e} {:<15.4e} {:<15.4e} {:.4e}\n", P::kRawVariance, P::kFilteredVariance,
                     tb.raw_variance, tb.filtered_variance);
    t += fmt::format("    var. ratio   {:<31.4g} {:.4g}\n", P::kRawVariance / P::kFilteredVariance,
                     tb.filtered_variance > 0 ? tb.raw_variance / tb.filtered_variance : NAN);
    }
    t += dynamics_text(o);
  }
  if (!o.reason.empty()) t += fmt::format("  reason: {}\n", o.reason);
  if (o.status == RunOutcome::Status::Error) {
    std::string what = std::string(to_string(o.error_class));
    if (o.error_kind != drivers::ErrorKind::none) what += fmt::format(" (error kind {})", drivers::to_string(o.error_kind));
    t += fmt::format("  error: {}\n", what);
  }
  return t;
}

void ConsoleSink::print(const std::string& text) {
  std::lock_guard lock(mutex_);
  if (status_) {
    status_->print_above(out_, text);
  } else {
    std::fputs(text.c_str(), out_);
    std::fflush(out_);
  }
}

void ConsoleSink::finish(const Scenario&, RunOutcome& outcome, const RunArtifacts&) { print(verdict_text(outcome)); }

// ---- output files ----

void write_file_atomically(const std::string& path, const std::string& content) {
  rig::write_output_file("--junit", path, content);  // temp file, fsync, rename (rig/support/output_file.hpp)
}

// ---- JUnit ----

namespace {

std::string iso8601_seconds(std::chrono::system_clock::time_point t) {
  const std::time_t tt = std::chrono::system_clock::to_time_t(t);
  std::tm tm{};
  gmtime_r(&tt, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

std::string criterion_line(const rig::db::CriterionRecord& c) {
  const bool dimensionless = c.unit.empty() || c.unit == "1";
  const std::string unit = dimensionless ? std::string() : " " + c.unit;
  const std::string value = std::isfinite(c.value) ? fmt::format("{:.6g}{}", c.value, unit) : std::string("not measured");
  return fmt::format("{} = {}, limit {}{}{}: {}", c.metric, value, c.limit_text(), unit,
                     dimensionless ? " (dimensionless)" : "", c.verdict());
}

const char* error_type(const RunOutcome& o) {
  switch (o.error_class) {
    case ErrorClass::input: return "input";
    case ErrorClass::interrupted: return "interrupted";
    default: return "infrastructure";
  }
}

}  // namespace

JUnitSink::JUnitSink(std::string path, SuiteInfo suite)
    : path_(std::move(path)),
      suite_(std::move(suite)),
      started_wall_(std::chrono::system_clock::now()),
      started_(std::chrono::steady_clock::now()) {}

void JUnitSink::start() {
  std::lock_guard lock(mutex_);
  write_file_atomically(path_, xml_locked());
}

void JUnitSink::finish(const Scenario&, RunOutcome& outcome, const RunArtifacts&) { add(outcome); }

void JUnitSink::add(const RunOutcome& outcome) {
  std::lock_guard lock(mutex_);
  if (frozen_) return;
  entries_.push_back({outcome, verdict_text(outcome), std::nullopt});
  write_locked();
}

void JUnitSink::add_not_run(const std::string& scenario, std::size_t sequence, const std::string& why) {
  std::lock_guard lock(mutex_);
  if (frozen_) return;
  RunOutcome o;
  o.scenario = scenario;
  o.sequence = sequence;
  entries_.push_back({o, {}, why});
  write_locked();
}

void JUnitSink::interrupt(const std::vector<RunOutcome>& interrupted) {
  std::lock_guard lock(mutex_);
  if (frozen_) return;
  for (const auto& o : interrupted) entries_.push_back({o, verdict_text(o), std::nullopt});
  write_locked();
  frozen_ = true;
}

std::string JUnitSink::write_error() const {
  std::lock_guard lock(mutex_);
  return write_error_;
}

void JUnitSink::write_locked() {
  try {
    write_file_atomically(path_, xml_locked());
  } catch (const std::exception& e) {
    write_error_ = e.what();
  }
}

std::string JUnitSink::xml() const {
  std::lock_guard lock(mutex_);
  return xml_locked();
}

std::string JUnitSink::xml_locked() const {
  std::vector<const Entry*> order;
  for (const auto& e : entries_) order.push_back(&e);
  std::stable_sort(order.begin(), order.end(), [](const Entry* a, const Entry* b) {
    return std::pair(a->outcome.sequence, a->outcome.repetition) < std::pair(b->outcome.sequence, b->outcome.repetition);
  });
  std::size_t tests = 0, failures = 0, errors = 0, skipped = 0;
  std::string cases;
  for (const Entry* e : order) {
    const RunOutcome& o = e->outcome;
    const std::string classname = xml_escape(run_label(o));
    if (e->not_run) {
      ++tests, ++skipped;
      cases += fmt::format("    <testcase classname=\"{}\" name=\"run\" time=\"0.000\">\n      <skipped message=\"{}\"/>\n"
                           "    </testcase>\n",
                           classname, xml_escape(*e->not_run));
      continue;
    }
    if (o.status == RunOutcome::Status::Error) {
      ++tests, ++errors;
      cases += fmt::format("    <testcase classname=\"{}\" name=\"run\" time=\"{:.3f}\">\n"
                           "      <error type=\"{}\" message=\"{}\">{}</error>\n"
                           "      <system-out>{}</system-out>\n    </testcase>\n",
                           classname, o.duration_s, error_type(o), xml_escape(o.reason), xml_escape(o.reason, false),
                           xml_escape(e->verdict, false));
      continue;
    }
    // The criteria of a run share its wall time, so a class (a scenario) adds up to it.
    const double each = o.criteria.empty() ? 0.0 : o.duration_s / static_cast<double>(o.criteria.size());
    for (const auto& c : o.criteria) {
      ++tests;
      const std::string line = criterion_line(c);
      cases += fmt::format("    <testcase classname=\"{}\" name=\"{}\" time=\"{:.3f}\">\n", classname, xml_escape(c.metric),
                           each);
      if (!c.pass) {
        ++failures;
        cases += fmt::format("      <failure type=\"acceptance\" message=\"{}\">{}</failure>\n", xml_escape(line),
                             xml_escape(line, false));
      }
      cases += fmt::format("      <system-out>run {} (seed {}): {}</system-out>\n    </testcase>\n", o.run_id, o.seed,
                           xml_escape(line, false));
    }
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count();
  std::string x = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
  x += fmt::format("<testsuites name=\"rig run\" tests=\"{}\" failures=\"{}\" errors=\"{}\" time=\"{:.3f}\">\n", tests,
                   failures, errors, wall);
  x += fmt::format("  <testsuite name=\"rig\" tests=\"{}\" failures=\"{}\" errors=\"{}\" skipped=\"{}\" time=\"{:.3f}\" "
                   "timestamp=\"{}\" hostname=\"{}\">\n",
                   tests, failures, errors, skipped, wall, iso8601_seconds(started_wall_), xml_escape(rig::db::this_host()));
  x += "    <properties>\n";
  auto property = [&](const char* name, const std::string& value) {
    if (!value.empty())
      x += fmt::format("      <property name=\"{}\" value=\"{}\"/>\n", name, xml_escape(value));
  };
  property("operator", suite_.identity.operator_name);
  property("operator_source", suite_.identity.operator_source);
  property("dut", suite_.identity.dut);
  property("station", suite_.identity.station);
  property("rig_version", suite_.rig_version);
  property("database", suite_.database);
  x += "    </properties>\n";
  x += cases;
  std::string tables;
  for (const Entry* e : order) tables += e->verdict;
  x += fmt::format("    <system-out>{}</system-out>\n", xml_escape(tables, false));
  x += "  </testsuite>\n</testsuites>\n";
  return x;
}

// ---- LAVA ----

std::string lava_token(const std::string& text) {
  std::string r;
  for (char c : text) r += std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '+' || c == '-' ? c : '_';
  return r.empty() ? "unknown" : r;
}

std::string lava_unit(const std::string& unit) {
  std::string r;
  for (char c : unit) {
    const auto u = static_cast<unsigned char>(c);
    r += u <= 0x20 || u >= 0x7F || c == '=' || c == '<' || c == '>' ? '_' : c;
  }
  return r.empty() ? "1" : r;
}

std::string lava_signals(const RunOutcome& o, const SuiteInfo& suite) {
  std::string t = fmt::format("rig: {} run {}: {}", run_label(o), o.run_id, status_word(o.status));
  const RunIdentity& id = suite.identity;
  if (!id.dut.empty()) t += fmt::format(", dut {}", id.dut);
  if (!id.operator_name.empty()) t += fmt::format(", operator {}", id.operator_name);
  if (!id.station.empty()) t += fmt::format(", station {}", id.station);
  if (!o.board.empty()) t += fmt::format(", {}", o.board);
  t += fmt::format(", seed {} ({})", o.seed, o.seed_source);
  std::string out;
  for (char c : t) out += c == '<' || c == '>' || c == '\n' ? ' ' : c;  // never read as a signal
  out += "\n";
  const std::string set = lava_token(o.repetition > 1 ? fmt::format("{}.{}", o.scenario, o.repetition) : o.scenario);
  out += fmt::format("<LAVA_SIGNAL_TESTSET START {}>\n", set);
  if (o.status == RunOutcome::Status::Error) {
    out += "<LAVA_SIGNAL_TESTCASE TEST_CASE_ID=run RESULT=fail>\n";
  } else {
    for (const auto& c : o.criteria) {
      out += fmt::format("<LAVA_SIGNAL_TESTCASE TEST_CASE_ID={} RESULT={}", lava_token(c.metric), c.pass ? "pass" : "fail");
      if (std::isfinite(c.value))
        out += fmt::format(" MEASUREMENT={:.10g} UNITS={}", c.value, lava_unit(c.unit));
      out += ">\n";
    }
  }
  out += "<LAVA_SIGNAL_TESTSET STOP>\n";
  return out;
}

void LavaSink::finish(const Scenario&, RunOutcome& outcome, const RunArtifacts&) { add(outcome); }

void LavaSink::add(const RunOutcome& outcome) {
  const std::string text = lava_signals(outcome, suite_);
  std::lock_guard lock(mutex_);
  std::fputs(text.c_str(), out_);
  std::fflush(out_);
}

}  // namespace rig::core
