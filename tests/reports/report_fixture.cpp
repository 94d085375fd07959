// Builds the stored runs the report tests render (fixture.hpp says what and why). Real runs come
// from the real `rig` against the real emulator; the dynamic-response run is measured here with
// the dynamics kernels (rig/analysis/dynamics.hpp) on the C3x model of the paper filter, stored in
// the shape the reports read (docs/reports.md, "Dynamic figures"), until the score phase stores it.
#include <sqlite3.h>
#include <sys/wait.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include "c3x_float.h"
#include "fixture.hpp"
#include "kf_host.hpp"
#include "kf_response.hpp"
#include "rig/analysis/dynamics.hpp"
#include "rig/analysis/synth.hpp"
#include "rig/db/results_db.hpp"

namespace fs = std::filesystem;
using namespace rig::db;
namespace fx = rig::reports::fixture;

namespace {

using fx::shell;
using fx::slurp;

void sql(const fs::path& db, const std::string& statement) {
  sqlite3* h = nullptr;
  if (sqlite3_open(db.c_str(), &h) != SQLITE_OK) throw std::runtime_error("open " + db.string());
  char* err = nullptr;
  const int rc = sqlite3_exec(h, statement.c_str(), nullptr, nullptr, &err);
  const std::string msg = err ? err : "";
  sqlite3_free(err);
  sqlite3_close(h);
  if (rc != SQLITE_OK) throw std::runtime_error(statement + ": " + msg);
}

// `rig run` of one scenario file into the fixture database; returns the run id it printed.
std::int64_t rig_run(const std::string& name, const fs::path& scenario, const std::string& extra, int expect_exit) {
  const fs::path out = fx::dir() / "console" / (name + ".txt");
  const int rc = shell(fmt::format("'{}' run '{}' --db '{}' --operator 'A. Tester' {} > '{}' 2>&1", RIG_EXE,
                                   scenario.string(), fx::results_db().string(), extra, out.string()));
  const std::string text = slurp(out);
  if (rc != expect_exit) throw std::runtime_error(fmt::format("rig run {}: exit {} (wanted {}):\n{}", name, rc, expect_exit, text));
  const auto p = text.find("  run ");
  if (p == std::string::npos) throw std::runtime_error("rig run " + name + ": no run id in:\n" + text);
  return std::stoll(text.substr(p + 6));
}

Metric metric(std::string name, double value, std::string unit, std::string group, nlohmann::json detail = nullptr) {
  return Metric{std::move(name), value, std::move(unit), std::move(group), std::move(detail)};
}

CriterionRecord criterion(const std::string& metric, const std::string& group, const std::string& cmp,
                          std::optional<double> lo, std::optional<double> hi, double value, const std::string& unit,
                          double band = 0.1) {
  CriterionRecord c;
  c.metric = metric;
  c.group = group;
  c.comparison = cmp;
  c.lower = lo;
  c.upper = hi;
  c.value = value;
  c.unit = unit;
  c.pass = std::isfinite(value) && (!lo || value >= *lo) && (!hi || value <= *hi);
  c.marginal_band = band;
  if (c.pass && band > 0) {
    if (cmp == ">=") c.marginal = value < *lo + band * std::abs(*lo);
    if (cmp == "<=") c.marginal = value > *hi - band * std::abs(*hi);
    if (cmp == "within") c.marginal = std::min(value - *lo, *hi - value) < band * (*hi - *lo);
  }
  c.keys = metric;
  return c;
}

// A dynamic-response run: the paper filter (R/Q = 100) as the C3x board model, the dynamics
// kernels' test signal (constant, step, stepped sine) over paper drift, measured by the kernels,
// expected from the closed form (kf_response).
std::int64_t dynamics_run(ResultsDb& db) {
  namespace an = rig::analysis;
  namespace df = dsp::filter;
  const double rate = 100.0, ts = 1.0 / rate;
  df::ModelCoefficients model;
  model.form = df::Form::paper;
  model.phi = {1.023, -0.042};
  model.theta = {-0.997};
  model.sigma2 = an::kPaperSigma2;
  model.r = 100.0 * model.sigma2;
  model.bias = an::kPaperBias;
  model.dt_s = ts;
  const df::FilterDesign design = df::design_filter(model);
  const df::ClosedLoop cl = df::closed_loop(design, ts);
  const double settle_s = static_cast<double>(df::transient_samples(cl, 1e-9)) * ts;
  an::DynamicsPlan plan;
  plan.rate_hz = rate;
  plan.lead_in_s = std::max(5.0, design.riccati_iterations * ts + settle_s);
  plan.constant_rate = 30.0;
  plan.constant_s = settle_s + 5.0;
  plan.step_rate = 80.0;
  plan.step_s = settle_s + 5.0;
  plan.constant_settle_s = settle_s;
  plan.sine_amplitude = 10.0;
  // Third-octave stepped sine, 0.25 to 16 Hz: the -3 dB interpolation is good to 0.7 % there.
  for (int i = 0; i <= 18; ++i) plan.sine_hz.push_back(0.25 * std::pow(2.0, i / 3.0));
  plan.sine_settle_s = settle_s + 0.2;
  plan.sine_measure_s = 1.0;
  const an::TestSignal sig = an::make_test_signal(plan);
  const std::vector<double> drift = an::synthesize(an::paper_synth_spec(rate), sig.rate.size(), 5);
  std::vector<std::uint32_t> words(drift.size());
  std::vector<double> raw(drift.size()), baseline(drift.size(), an::kPaperBias);
  for (std::size_t k = 0; k < words.size(); ++k) {
    words[k] = c3x_from_double(drift[k] + sig.rate[k]);
    raw[k] = c3x_to_double(words[k]);
  }
  df::ModelledFilter board(design.config);
  const std::vector<std::uint32_t> out_words = board.run(words);
  std::vector<double> out(out_words.size());
  for (std::size_t k = 0; k < out.size(); ++k) out[k] = c3x_to_double(out_words[k]);
  const std::vector<double> ref = df::ReferenceFilter(design.config).run(words);
  const an::DynamicsMeasurement m = an::measure_dynamics(out, baseline, sig);


  const df::StepFigures fig = df::step_figures(cl);
  const double dc = df::dc_gain(cl), delay = df::group_delay_low_s(cl);
  const df::Bandwidth bw = df::bandwidth_3db(cl);
  const std::vector<double> response = an::signal_response(out, baseline);
  // The shapes phase_score.cpp stores (step_detail, score_closed_form, score_dynamics):
  // the normalised step response from the sample before the step beside the closed form's,
  const an::Segment& step = sig.segments[2];
  const std::size_t n_step = std::min<std::size_t>({step.end - step.begin,
                                                    static_cast<std::size_t>(2.0 * fig.settling_time_s * rate) + 20, 1000});
  const std::vector<double> closed = df::step_response(cl, n_step);
  nlohmann::json t_s = nlohmann::json::array(), measured = nlohmann::json::array(), expected = nlohmann::json::array();
  for (std::size_t j = 0; j <= n_step; ++j) {
    t_s.push_back((static_cast<double>(j) - 1.0) / rate);
    measured.push_back((response[step.begin + j - 1] - m.step.initial) / (m.step.final - m.step.initial));
    expected.push_back(j == 0 ? 0.0 : closed[j - 1] / dc);
  }
  // gain and phase per burst against |H| and arg H,
  nlohmann::json per = nlohmann::json::array(), grid = nlohmann::json::array();
  double gain_error = 0.0, phase_error = 0.0;
  for (const auto& sm : m.sines) {
    const double g = df::gain(cl, sm.frequency_hz), ph = df::phase_rad(cl, sm.frequency_hz) * 180 / M_PI;
    const double pe = std::remainder(sm.phase_rad * 180 / M_PI - ph, 360.0);
    gain_error = std::max(gain_error, std::abs(sm.gain - g));
    phase_error = std::max(phase_error, std::abs(pe));
    per.push_back({{"f_hz", sm.frequency_hz}, {"gain", sm.gain}, {"gain_expected", g}, {"gain_error", sm.gain - g},
                   {"phase_deg", sm.phase_rad * 180 / M_PI}, {"phase_expected_deg", ph}, {"phase_error_deg", pe},
                   {"periods", sm.periods}, {"samples", sm.samples}});
    grid.push_back(sm.frequency_hz);
  }
  // the closed form's curve over the three decades below Nyquist,
  nlohmann::json cf = nlohmann::json::array(), cg = nlohmann::json::array(), cp = nlohmann::json::array();
  for (int i = 0; i <= 60; ++i) {
    const double hz = 0.5 * rate * std::pow(10.0, -3.0 + 3.0 * i / 60.0);
    cf.push_back(hz);
    cg.push_back(df::gain(cl, hz));
    cp.push_back(df::phase_rad(cl, hz) * 180 / M_PI);
  }
  // and (proposed for the score phase: docs/reports.md) the test window's signal, response and
  // error as min/max per bucket in `dc_gain` detail `trace`.
  std::size_t first = 0;
  while (first < sig.rate.size() && sig.rate[first] == 0.0) ++first;
  const std::size_t n_trace = sig.rate.size() - first, buckets = std::min<std::size_t>(n_trace, 600);
  nlohmann::json at = nlohmann::json::array(), s0 = at, s1 = at, r0 = at, r1 = at, e0 = at, e1 = at;
  for (std::size_t bucket = 0; bucket < buckets; ++bucket) {
    const std::size_t lo = first + bucket * n_trace / buckets, hi = first + (bucket + 1) * n_trace / buckets;
    double a0 = INFINITY, a1 = -INFINITY, b0 = INFINITY, b1 = -INFINITY, c0 = INFINITY, c1 = -INFINITY;
    for (std::size_t k = lo; k < hi; ++k) {
      a0 = std::min(a0, sig.rate[k]), a1 = std::max(a1, sig.rate[k]);
      b0 = std::min(b0, response[k]), b1 = std::max(b1, response[k]);
      c0 = std::min(c0, response[k] - sig.rate[k]), c1 = std::max(c1, response[k] - sig.rate[k]);
    }
    at.push_back(lo), s0.push_back(a0), s1.push_back(a1), r0.push_back(b0), r1.push_back(b1), e0.push_back(c0),
        e1.push_back(c1);
  }
  const nlohmann::json trace = {{"first_sample", first}, {"samples", n_trace}, {"bucket_first_sample", at},
                                {"signal_min", s0}, {"signal_max", s1}, {"response_min", r0}, {"response_max", r1},
                                {"error_min", e0}, {"error_max", e1}};

  const auto sc = db.upsert_scenario("dynamics-fixture", "tests/reports/report_fixture.cpp",
                                     "# The dynamics kernels' test signal through the C3x model of the paper filter\n"
                                     "name = \"dynamics-fixture\"\n[source]\nkind = \"synth\"\nmodel = \"paper\"\n");
  RunInfo info;
  info.scenario_ref = sc;
  info.board_ref = db.upsert_board({0x1, 1u << 16, "c3x"});
  info.operator_name = "A. Tester";
  info.rig_version = "fixture";
  info.port = "model";
  const auto id = db.begin_run(info);
  RunResult r;
  r.sample_count = static_cast<std::int64_t>(words.size());
  r.signal_unit = "deg/s";
  r.duration_s = 0.25;
  auto error = [](double measured, double exp) {
    return nlohmann::json{{"signed", measured - exp}, {"measured", measured}, {"expected", exp}};
  };
  r.metrics = {
      metric("dc_gain", m.dc_gain, "1", "dynamics", {{"constant_rate", plan.constant_rate}, {"expected", dc}, {"trace", trace}}),
      metric("dc_gain_expected", dc, "1", "dynamics",
             {{"finding", fmt::format("this filter passes a constant rate at {:.4f} of its value: it under-reads it by "
                                      "{:.1f} %", dc, 100.0 * (1.0 - dc))}}),
      metric("dc_gain_error", std::abs(m.dc_gain - dc), "1", "dynamics", error(m.dc_gain, dc)),
      metric("rise_time_s", m.step.rise_time_s, "s", "dynamics",
             {{"step", {plan.constant_rate, plan.step_rate}},
              {"step_response", {{"t_s", t_s}, {"measured", measured}, {"expected", expected},
                                 {"initial", m.step.initial}, {"final", m.step.final}}}}),
      metric("rise_time_expected_s", fig.rise_time_s, "s", "dynamics"),
      metric("rise_time_error_s", std::abs(m.step.rise_time_s - fig.rise_time_s), "s", "dynamics",
             error(m.step.rise_time_s, fig.rise_time_s)),
      metric("settling_time_s", m.step.settling_time_s, "s", "dynamics"),
      metric("settling_time_expected_s", fig.settling_time_s, "s", "dynamics"),
      metric("overshoot", m.step.overshoot, "1", "dynamics"),
      metric("overshoot_expected", fig.overshoot, "1", "dynamics"),
      metric("group_delay_s", m.step.group_delay_s, "s", "dynamics"),
      metric("group_delay_expected_s", delay, "s", "dynamics"),
      metric("sine_gain_error", gain_error, "1", "dynamics", {{"frequencies", per}, {"amplitude", plan.sine_amplitude}}),
      metric("sine_phase_error_deg", phase_error, "deg", "dynamics", {{"frequencies", per.size()}}),
      metric("bandwidth_3db_hz", m.bandwidth.hz, "Hz", "dynamics", {{"grid_hz", grid}}),
      metric("bandwidth_3db_expected_hz", bw.hz, "Hz", "dynamics", {{"curve", {{"f_hz", cf}, {"gain", cg}, {"phase_deg", cp}}}}),
  };
  r.criteria = {criterion("dc_gain_error", "dynamics", "<=", std::nullopt, 1e-3, std::abs(m.dc_gain - dc), "1"),
                criterion("rise_time_error_s", "dynamics", "<=", std::nullopt, 0.005,
                          std::abs(m.step.rise_time_s - fig.rise_time_s), "s"),
                criterion("sine_gain_error", "dynamics", "<=", std::nullopt, 1e-3, gain_error, "1"),
                criterion("sine_phase_error_deg", "dynamics", "<=", std::nullopt, 0.5, phase_error, "deg"),
                criterion("bandwidth_3db_hz", "dynamics", ">=", 1.5, std::nullopt, m.bandwidth.hz, "Hz")};
  // Conformance as the score phase stores it (phase_score.cpp): worst and RMS deviation, the
  // signed mean also in single-precision ULPs of the reference.
  double dev = 0, sq = 0, sum = 0, ulps = 0;
  std::size_t worst = 0;
  for (std::size_t k = 0; k < out.size(); ++k) {
    const double d = out[k] - ref[k];
    if (std::abs(d) > dev) dev = std::abs(d), worst = k;
    sq += d * d;
    sum += d;
    ulps += d / std::ldexp(1.0, std::ilogb(ref[k]) - 23);
  }
  const double n = static_cast<double>(out.size());
  r.metrics.push_back(metric("max_reference_deviation", dev, "deg/s", "conformance",
                             {{"worst_index", worst}, {"board", out[worst]}, {"reference", ref[worst]}}));
  r.metrics.push_back(metric("rms_reference_deviation", std::sqrt(sq / n), "deg/s", "conformance",
                             {{"mean", sum / n}, {"mean_ulp", ulps / n}}));
  // Limit for signals of tens of deg/s: single precision's ULP at 80 deg/s is 7.6e-6.
  r.criteria.push_back(criterion("max_reference_deviation", "conformance", "<=", std::nullopt, 1e-3, dev, "deg/s"));
  bool all = true;
  for (const auto& c : r.criteria) all = all && c.pass;
  r.status = all ? RunStatus::kPassed : RunStatus::kFailed;
  r.reason = all ? "" : "a dynamic criterion failed";
  r.streams = {Stream::from_doubles(StreamKind::kRaw, rate, raw), Stream::from_c3x_words(StreamKind::kBoard, rate, out_words),
               Stream::from_doubles(StreamKind::kReference, rate, ref)};
  db.finish_run(id, r);
  return id;
}

// A run whose every string is markup, to check the escaping.
std::int64_t evil_run(ResultsDb& db) {
  const char* name = "<script>alert(1)</script>";
  const auto sc = db.upsert_scenario(name, "scenarios/<b>evil</b>.toml",
                                     "name = \"<script>alert(1)</script>\"\npurpose = \"</p><script>alert(4)</script>\"\n"
                                     "# </pre><script>alert(2)</script>\n");
  RunInfo info;
  info.scenario_ref = sc;
  info.board_ref = db.upsert_board({0x33, (1u << 16) | 2u, "<b>c3x</b>"});
  info.operator_name = "<i>op</i>\" onload=\"x";
  info.rig_version = "0.1.0+test";
  info.port = "emu";
  const auto id = db.begin_run(info);
  RunResult r;
  r.status = RunStatus::kFailed;
  r.reason = "variance_reduction = 6, limit >= 10 <img src=x onerror=alert(3)>";
  r.signal_unit = "deg/s";
  r.metrics = {metric("variance_reduction", 6.0, "1", "noise")};
  r.criteria = {criterion("variance_reduction", "noise", ">=", 10.0, std::nullopt, 6.0, "1")};
  std::vector<double> x(3000);
  for (std::size_t i = 0; i < x.size(); ++i) x[i] = 2.4899 + 1e-3 * std::sin(0.01 * static_cast<double>(i));
  r.streams = {Stream::from_doubles(StreamKind::kRaw, 100.0, x), Stream::from_doubles(StreamKind::kBoard, 100.0, x),
               Stream::from_doubles(StreamKind::kReference, 100.0, x)};
  r.link_stats = {{"frames_sent", 157}, {"note", "<i>from board</i>"}};
  db.finish_run(id, r);
  return id;
}

// 30 nightly runs of two scenarios, one per night at 02:00 UTC: variance reduction drifting down
// through its limit (first below 10 on 2026-11-23), the tracking gain inside its band, and the
// reference deviation both scenarios measure.
void trend_db() {
  const fs::path path = fx::trend_db();
  fs::remove(path);
  {
    auto db = ResultsDb::open(path.string());
    const auto paper = db.upsert_scenario("nightly-paper", "scenarios/nightly/paper.toml", "name = \"nightly-paper\"\n");
    const auto rate = db.upsert_scenario("nightly-rate", "scenarios/nightly/rate-fidelity.toml", "name = \"nightly-rate\"\n");
    const auto board = db.upsert_board({0x1, 1u << 16, "c3x"});
    for (int night = 0; night < 30; ++night) {
      for (int which = 0; which < 2; ++which) {
        RunInfo info;
        info.scenario_ref = which == 0 ? paper : rate;
        info.board_ref = board;
        info.operator_name = "nightly";
        const auto id = db.begin_run(info);
        RunResult r;
        r.signal_unit = "deg/s";
        const double dev = 2.4e-7 + 1e-9 * ((night * 7 + which * 3) % 11);
        if (which == 0) {
          const double vr = 30.0 - 0.95 * night + 0.6 * std::sin(night * 1.3);  // first below 10 on the 23rd night
          r.criteria = {criterion("variance_reduction", "noise", ">=", 10.0, std::nullopt, vr, "1"),
                        criterion("mean_shift_abs", "noise", "<=", std::nullopt, 5e-5, 1e-6 * (1 + night % 5), "deg/s"),
                        criterion("max_reference_deviation", "conformance", "<=", std::nullopt, 1e-5, dev, "deg/s")};
        } else {
          const double g = 1.0 + 0.004 * std::sin(night * 0.7);
          r.criteria = {criterion("tracking_gain", "dynamics", "within", 0.9, 1.1, g, "1"),
                        criterion("max_reference_deviation", "conformance", "<=", std::nullopt, 1e-5, dev, "deg/s")};
        }
        for (const auto& c : r.criteria) r.metrics.push_back(metric(c.metric, c.value, c.unit, c.group));
        bool all = true;
        for (const auto& c : r.criteria) all = all && c.pass;
        r.status = all ? RunStatus::kPassed : RunStatus::kFailed;
        r.reason = all ? "" : "variance_reduction below 10";
        r.duration_s = 0.4;
        db.finish_run(id, r);
        const std::string day = fmt::format("2026-11-{:02d}", night + 1 <= 30 ? night + 1 : 30);
        sql(path, fmt::format("UPDATE runs SET started_at = '{0}T02:{1:02d}:00.000Z', ended_at = '{0}T02:{1:02d}:01.000Z' "
                              "WHERE id = {2}",
                              day, which * 5, id));
      }
    }
  }
}

}  // namespace

int main() {
  try {
    fs::remove_all(fx::dir());
    fs::create_directories(fx::dir() / "console");
    nlohmann::json index;
    const fs::path scenarios = fs::path(RIG_SOURCE_DIR) / "scenarios";
    // link-faults as shipped but 5000 samples: the same faults, a few seconds of timeouts.
    std::string lf = slurp(scenarios / "link-faults.toml");
    const auto at = lf.find("samples = 100000");
    if (at == std::string::npos) throw std::runtime_error("link-faults.toml: no `samples = 100000` line to shorten");
    lf.replace(at, 16, "samples = 5000");
    // Its [dynamics] test signal starts at 210 s, past a 50 s record: this fixture is about the link.
    const auto dyn = lf.find("\n[dynamics]");
    const auto dyn_end = dyn == std::string::npos ? dyn : lf.find("\n[", dyn + 1);
    if (dyn == std::string::npos || dyn_end == std::string::npos)
      throw std::runtime_error("link-faults.toml: no [dynamics] table to drop");
    lf.erase(dyn, dyn_end - dyn);
    std::ofstream(fx::dir() / "link-faults.toml") << lf;
    struct Job {
      const char* name;
      fs::path scenario;
      const char* extra;
      int exit;
    };
    const std::vector<Job> jobs = {{"link-faults", fx::dir() / "link-faults.toml", "", 0},
                                   {"soak", scenarios / "soak.toml", "", 0},
                                   {"paper", scenarios / "paper.toml", "", 0},
                                   {"paper-exact", scenarios / "paper-exact.toml", "", 0},
                                   {"rate-fidelity", scenarios / "rate-fidelity.toml", "", 0},
                                   {"failing", scenarios / "paper.toml", "--port 'emulator:--defect stale'", 1},
                                   {"corrupt", scenarios / "paper.toml", "", 0},
                                   {"missing", scenarios / "rate-fidelity.toml", "", 0}};
    // Two at a time (each its own emulator; SQLite serialises the writes).
    std::vector<std::int64_t> ids(jobs.size());
    std::atomic<std::size_t> next{0};
    std::string failure;
    std::mutex failure_mutex;
    auto worker = [&] {
      for (std::size_t i = next++; i < jobs.size(); i = next++) {
        try {
          ids[i] = rig_run(jobs[i].name, jobs[i].scenario, jobs[i].extra, jobs[i].exit);
        } catch (const std::exception& e) {
          std::lock_guard lock(failure_mutex);
          failure += std::string(e.what()) + "\n";
        }
      }
    };
    std::thread a(worker), b(worker);
    a.join();
    b.join();
    if (!failure.empty()) throw std::runtime_error(failure);
    for (std::size_t i = 0; i < jobs.size(); ++i) index[jobs[i].name] = ids[i];
    // Damage them: the board stream's stored checksum no longer matches its payload (what a
    // flipped bit anywhere in the payload gives), and the reference stream deleted.
    sql(fx::results_db(), fmt::format("UPDATE streams SET crc32 = (crc32 + 1) % 4294967296 WHERE run_id = {} AND kind = 'board'",
                                      index["corrupt"].get<std::int64_t>()));
    sql(fx::results_db(), fmt::format("DELETE FROM streams WHERE run_id = {} AND kind = 'reference'",
                                      index["missing"].get<std::int64_t>()));
    {
      auto db = ResultsDb::open(fx::results_db().string());
      index["dynamics"] = dynamics_run(db);
      index["evil"] = evil_run(db);
    }
    trend_db();
    std::ofstream(fx::index_file()) << index.dump(2) << "\n";
    std::printf("%s\n", index.dump().c_str());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "reports_fixture: %s\n", e.what());
    return 1;
  }
}
