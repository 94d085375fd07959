#include "rig/core/run_sinks.hpp"

#include <cmath>
#include <cstdlib>
#include <fstream>

#include <fmt/format.h>

#include "rig/core/metric_registry.hpp"
#include "rig/db/run_json.hpp"
#include "rig/support/errors.hpp"
#include "rig/support/output_file.hpp"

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

std::string xml_escape(const std::string& s) {
  std::string r;
  for (char c : s) {
    switch (c) {
      case '&': r += "&amp;"; break;
      case '<': r += "&lt;"; break;
      case '>': r += "&gt;"; break;
      case '"': r += "&quot;"; break;
      case '\'': r += "&apos;"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20 && c != '\n' && c != '\t') r += ' ';
        else r += c;
    }
  }
  return r;
}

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

DatabaseSink::DatabaseSink(const std::string& path, std::string operator_name, std::string rig_version)
    : db_([&] {
        try {
          return rig::db::ResultsDb::open(path);
        } catch (const std::exception& e) {
          throw InputError(path, std::string("results database: ") + e.what());
        }
      }()),
      operator_(std::move(operator_name)),
      version_(std::move(rig_version)) {
  if (operator_.empty()) {
    const char* user = std::getenv("USER");
    operator_ = user ? user : "unknown";
  }
}

rig::db::RunInfo DatabaseSink::info_for(const Scenario& sc, const std::string& port) {
  rig::db::RunInfo info;
  info.scenario_ref = db_.upsert_scenario(sc.name, sc.file.string(), sc.content);
  info.operator_name = operator_;
  info.rig_version = version_;
  info.port = port;
  if (sc.source.kind == SourceSpec::Kind::Synth) info.seed = static_cast<std::int64_t>(sc.source.seed);
  return info;
}

void DatabaseSink::begin(const Scenario& sc, const RunStart& start) {
  rig::db::RunInfo info = info_for(sc, start.port);
  info.board_ref = db_.upsert_board({start.board.board_id, start.board.fw_version, board_float_format(start.board)});
  run_id_ = db_.begin_run(info);
}

void DatabaseSink::finish(const Scenario& sc, RunOutcome& out, const RunArtifacts& artifacts) {
  const std::int64_t id = run_id_ ? run_id_ : db_.begin_run(info_for(sc, out.port));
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

// ---- console ----

std::string verdict_text(const RunOutcome& o) {
  // Only what the board processed counts as done: an error before or during the stream says so.
  const std::string samples = o.samples_streamed == o.samples
                                  ? fmt::format("{} samples", o.samples)
                                  : fmt::format("{} of {} samples streamed", o.samples_streamed, o.samples);
  std::string t = fmt::format("\n{}  {}  run {}  ({}, {:.2f} s{}{})\n", status_word(o.status), o.scenario, o.run_id,
                              samples, o.duration_s, o.board.empty() ? "" : ", ", o.board);
  for (const auto& n : o.notes) t += fmt::format("  note: {}\n", n);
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
    t += fmt::format("  Table 2 on the quiet scored samples (mean in {}, covariance and variance in {})\n",
                     o.signal_unit, unit_for(UnitRule::signal_squared, o.signal_unit).text);
    t += "                 paper original  paper filtered  measured raw    measured filtered\n";
    t += fmt::format("    mean         {:<15} {:<15} {:<15.6g} {:.6g}\n", "2.4899", "2.4899", tb.raw_mean, tb.filtered_mean);
    t += fmt::format("    covariance   {:<15} {:<15} {:<15.4e} {:.4e}\n", "3.2716e-07", "1.6352e-09", tb.raw_covariance,
                     tb.filtered_covariance);
    t += fmt::format("    variance     {:<15} {:<15} {:<15.4e} {:.4e}\n", "6.6358e-04", "3.6743e-05", tb.raw_variance,
                     tb.filtered_variance);
    t += fmt::format("    var. ratio   {:<31} {:.4g}\n", "18.06",
                     tb.filtered_variance > 0 ? tb.raw_variance / tb.filtered_variance : NAN);
    t += dynamics_text(o);
  }
  if (!o.reason.empty()) t += fmt::format("  reason: {}\n", o.reason);
  if (o.status == RunOutcome::Status::Error && o.error_kind != drivers::ErrorKind::none)
    t += fmt::format("  error kind: {}\n", drivers::to_string(o.error_kind));
  return t;
}

void ConsoleSink::finish(const Scenario&, RunOutcome& outcome, const RunArtifacts&) {
  const std::string text = verdict_text(outcome);
  std::lock_guard lock(mutex_);
  std::fputs(text.c_str(), out_);
  std::fflush(out_);
}

// ---- JUnit ----

void JUnitSink::finish(const Scenario&, RunOutcome& outcome, const RunArtifacts&) {
  std::lock_guard lock(mutex_);
  outcomes_.push_back(outcome);
}

void JUnitSink::write(const std::string& path) const {
  std::lock_guard lock(mutex_);
  std::size_t failures = 0, errors = 0;
  double total = 0;
  for (const auto& o : outcomes_) {
    failures += o.status == RunOutcome::Status::Failed;
    errors += o.status == RunOutcome::Status::Error;
    total += o.duration_s;
  }
  std::string x = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
  x += fmt::format("<testsuites tests=\"{}\" failures=\"{}\" errors=\"{}\" time=\"{:.3f}\">\n", outcomes_.size(), failures,
                   errors, total);
  x += fmt::format("  <testsuite name=\"rig\" tests=\"{}\" failures=\"{}\" errors=\"{}\" time=\"{:.3f}\">\n",
                   outcomes_.size(), failures, errors, total);
  for (const auto& o : outcomes_) {
    x += fmt::format("    <testcase classname=\"rig.scenario\" name=\"{}\" time=\"{:.3f}\">\n", xml_escape(o.scenario),
                     o.duration_s);
    x += "      <properties>\n";
    x += fmt::format("        <property name=\"run_id\" value=\"{}\"/>\n", o.run_id);
    for (const auto& m : o.metrics)
      x += fmt::format("        <property name=\"{}\" value=\"{}\"/>\n", xml_escape(m.name),
                       std::isnan(m.value) ? std::string("nan") : fmt::format("{:.17g}", m.value));
    for (const auto& c : o.criteria)
      x += fmt::format("        <property name=\"criterion.{}\" value=\"{} ({} {})\"/>\n", xml_escape(c.metric),
                       c.verdict(), xml_escape(c.limit_text()), xml_escape(c.unit));
    x += "      </properties>\n";
    if (o.status == RunOutcome::Status::Failed)
      x += fmt::format("      <failure message=\"{}\">{}</failure>\n", xml_escape(o.reason), xml_escape(o.reason));
    else if (o.status == RunOutcome::Status::Error)
      x += fmt::format("      <error message=\"{}\">{}</error>\n", xml_escape(o.reason), xml_escape(o.reason));
    x += "    </testcase>\n";
  }
  x += "  </testsuite>\n</testsuites>\n";
  rig::write_output_file("--junit", path, x);  // temp file + rename: never a half-written file
}

}  // namespace rig::core
