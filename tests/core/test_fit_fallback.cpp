// The replay scenario's keys and their checks at load (fit, fit_fallback, fit_candidates,
// trend_degree; criteria a source cannot measure; the command-line overrides of [source]), and
// the calibrate phase's fallback where no shared record is needed: a stated order that
// converges, and a record every order is refused on (a stuck sensor). The fallback on a real
// record that does not converge is tests/core/test_replay_static.cpp.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <string>

#include "rig/core/judge.hpp"
#include "rig/core/phases.hpp"
#include "rig/core/scenario.hpp"
#include "rig/support/errors.hpp"

namespace fs = std::filesystem;
using namespace rig::core;

namespace {

// Any committed CSV: the loader checks that the record exists, parse_scenario does not read it.
const char* kRecord = RIG_SOURCE_DIR "/tests/fuzz/corpus/fuzz_csv_record/time_rate.csv";
const char* kReplay = R"toml(name = "r"
[source]
kind = "replay"
file = ")toml" RIG_SOURCE_DIR R"toml(/tests/fuzz/corpus/fuzz_csv_record/time_rate.csv"
rate_hz = 100
[calibration]
trend_degree = 0
[filter]
form = "paper"
model = "fit"
fit = "ARMA(2,1)"
r_over_q = 100
[acceptance]
variance_reduction_min = 2.0
dc_gain_expected_min = 0.5
)toml";
// kReplay's criterion with its rate-fidelity companion (docs/scenarios.md "Rate fidelity").
const char* kCriterion = "variance_reduction_min = 2.0\ndc_gain_expected_min = 0.5";

std::string with(std::string text, const std::string& before, const std::string& after) {
  auto at = text.find(before);
  EXPECT_NE(at, std::string::npos) << before;
  return text.replace(at, before.size(), after);
}

void expect_error(const std::string& text, std::initializer_list<const char*> fragments) {
  try {
    parse_scenario(text, "bad.toml");
    FAIL() << "accepted:\n" << text;
  } catch (const rig::InputError& e) {
    const std::string what = e.what();
    for (const char* f : fragments) EXPECT_NE(what.find(f), std::string::npos) << "missing '" << f << "' in: " << what;
  }
}

}  // namespace

TEST(FitFallback, KeysLoadWithTheirDefaults) {
  const Scenario d = parse_scenario(kReplay, "r.toml");
  EXPECT_EQ(d.filter.fit_fallback, "error");  // as before: a fit that does not converge errors
  EXPECT_TRUE(d.filter.fit_candidates.empty());
  EXPECT_EQ(d.filter.fit_order.p, 2);
  EXPECT_EQ(d.filter.fit_order.q, 1);
  ASSERT_TRUE(d.calibration.trend_degree);
  EXPECT_EQ(*d.calibration.trend_degree, 0);

  const Scenario b = parse_scenario(with(kReplay, "fit = \"ARMA(2,1)\"", "fit = \"ARMA(2,1)\"\nfit_fallback = \"bic\""), "r.toml");
  EXPECT_EQ(b.filter.fit_fallback, "bic");
  // Default candidates: the paper's five orders (rig::analysis::paper_model_orders).
  const std::vector<std::string> paper = {"AR(1)", "AR(2)", "AR(3)", "ARMA(1,1)", "ARMA(2,1)"};
  EXPECT_EQ(b.filter.fit_candidates, paper);
  ASSERT_EQ(b.filter.fit_candidate_orders.size(), 5u);
  EXPECT_EQ(b.filter.fit_candidate_orders[3].p, 1);
  EXPECT_EQ(b.filter.fit_candidate_orders[3].q, 1);

  const Scenario c = parse_scenario(
      with(kReplay, "fit = \"ARMA(2,1)\"", "fit = \"ARMA(4,2)\"\nfit_fallback = \"paper_rule\"\nfit_candidates = [\"MA(2)\", \"AR(4)\"]"),
      "r.toml");
  EXPECT_EQ(c.filter.fit_order.p, 4);
  EXPECT_EQ(c.filter.fit_order.q, 2);
  EXPECT_EQ(c.filter.fit_candidates, (std::vector<std::string>{"MA(2)", "AR(4)"}));
  EXPECT_EQ(c.filter.fit_candidate_orders[0].p, 0);
  EXPECT_EQ(c.filter.fit_candidate_orders[0].q, 2);
  // No trend_degree: the paper's F-test.
  EXPECT_FALSE(parse_scenario(with(kReplay, "trend_degree = 0\n", ""), "r.toml").calibration.trend_degree);
}

TEST(FitFallback, BadKeysAreLoadErrorsNamingLineAndKey) {
  const std::string fit_line = "fit = \"ARMA(2,1)\"";
  expect_error(with(kReplay, fit_line, fit_line + "\nfit_fallback = \"aic\""),
               {"bad.toml:12: filter.fit_fallback", "\"error\", \"bic\", \"paper_rule\"", "\"aic\""});
  // The fitter's orders end at p = 4, q = 2: refused at load, not in the calibrate phase.
  expect_error(with(kReplay, fit_line, "fit = \"ARMA(5,1)\""), {"bad.toml:11: filter.fit", "p <= 4, q <= 2", "ARMA(5,1)"});
  expect_error(with(kReplay, fit_line, "fit = \"arma(2,1)\""), {"filter.fit", "\"arma(2,1)\""});
  expect_error(with(kReplay, fit_line, "fit = \"AR(0)\""), {"filter.fit", "p + q >= 1"});
  // A fallback needs a fit; candidates need a fallback that uses them.
  expect_error(with(with(kReplay, "model = \"fit\"", "model = \"paper\""), fit_line, "fit_fallback = \"bic\""),
               {"bad.toml:11: filter.fit_fallback", "only used with model = \"fit\"", "\"paper\""});
  expect_error(with(kReplay, fit_line, fit_line + "\nfit_candidates = [\"AR(1)\"]"),
               {"filter.fit_candidates", "only used with fit_fallback = \"bic\" or \"paper_rule\""});
  const std::string bic = fit_line + "\nfit_fallback = \"bic\"\n";
  expect_error(with(kReplay, fit_line, bic + "fit_candidates = [\"AR(1)\", \"ARMA(1,3)\"]"),
               {"bad.toml:13: filter.fit_candidates", "p <= 4, q <= 2"});
  expect_error(with(kReplay, fit_line, bic + "fit_candidates = [\"AR(1)\", 2]"), {"filter.fit_candidates", "array of orders"});
  expect_error(with(kReplay, fit_line, bic + "fit_candidates = [\"AR(1)\", \"AR(1)\"]"), {"filter.fit_candidates", "twice"});
  expect_error(with(kReplay, fit_line, bic + "fit_candidates = []"), {"filter.fit_candidates", "at least one"});
  expect_error(with(kReplay, "trend_degree = 0", "trend_degree = 3"), {"bad.toml:7: calibration.trend_degree", "0 (the mean), 1 or 2"});
  expect_error(with(kReplay, "trend_degree = 0", "trend_degree = -1"), {"calibration.trend_degree", ">= 0"});
  expect_error(with(kReplay, "trend_degree = 0", "trend_degree = 1.0"), {"calibration.trend_degree", "integer"});
}

TEST(FitFallback, CriteriaTheSourceCannotMeasureAreLoadErrors) {
  // A replayed record has no truth: the truth-based criteria could only ever fail.
  expect_error(with(kReplay, "variance_reduction_min = 2.0", "variance_reduction_min = 2.0\ntruth_mean_error_max = 1e-4"),
               {"bad.toml:15: acceptance.truth_mean_error_max", "needs a synthesized source (the truth)",
                "mean_shift_max"});
  expect_error(with(kReplay, kCriterion, "calibration_bias_error_max = 1e-4"),
               {"bad.toml:14: acceptance.calibration_bias_error_max", "needs a synthesized source"});
  // A dynamics metric is measured on the [dynamics] test signal, replayed or synthesized: every
  // such key is refused without one, and loads with one. The closed-form figures (Segment::design)
  // need no signal: they are the configured filter's.
  const std::string step = "[dynamics]\nstart_s = 70\nconstant_rate = 30.0\n";
  int signal_keys = 0, design_keys = 0;
  for (const auto& m : metric_registry()) {
    if (m.group != MetricGroup::dynamics) continue;
    for (const auto& k : m.keys) {
      const std::string key(k.key);
      if (m.segment == Segment::design) {
        EXPECT_EQ(parse_scenario(with(kReplay, kCriterion, key + " = 1"), "r.toml").acceptance.size(), 1u) << key;
        ++design_keys;
        continue;
      }
      expect_error(with(kReplay, kCriterion, key + " = 1"),
                   {("bad.toml:14: acceptance." + key).c_str(), "measured on the [dynamics] test signal"});
      const Scenario ok = parse_scenario(with(kReplay, kCriterion, key + " = 1") + step, "r.toml");
      EXPECT_EQ(ok.acceptance.size(), 1u) << key;
      ++signal_keys;
    }
  }
  EXPECT_GT(signal_keys, 0);
  EXPECT_EQ(design_keys, 4);  // dc_gain_expected_min/_max, bandwidth_3db_expected_min_hz/_max_hz
  // A synthesized source has the truth.
  const std::string synth = with(with(kReplay, "kind = \"replay\"\nfile = \"" + std::string(kRecord) + "\"",
                                      "kind = \"synth\"\nseed = 1\nsamples = 1000"),
                                 kCriterion, "truth_mean_error_max = 1e-4\ncalibration_bias_error_max = 1e-4\n"
                                 "dc_gain_expected_min = 0.5");
  EXPECT_EQ(parse_scenario(synth, "s.toml").acceptance.size(), 3u);
  // The registry says which metrics need the truth.
  EXPECT_EQ(find_metric("truth_mean_error")->needs, Needs::truth);
  EXPECT_EQ(find_metric("raw_truth_rms_error")->needs, Needs::truth);
  EXPECT_EQ(find_metric("calibration_bias_error")->needs, Needs::truth);
  EXPECT_EQ(find_metric("mean_shift_abs")->needs, Needs::nothing);
  EXPECT_EQ(find_metric("modelled_mismatch")->needs, Needs::nothing);
}

TEST(FitFallback, CommandLineOverridesReplaceTheRecordAndAreStored) {
  Scenario s = parse_scenario(kReplay, "dir/r.toml");
  const std::string before = s.sha256;
  ReplayOverride o;
  o.record = "data/today.csv";
  o.column = "gyro_\"z\"";
  o.rate_hz = 200.0;
  o.samples = 5000;
  apply_replay_override(s, o);
  // Relative to the current directory, not to the scenario's folder.
  EXPECT_EQ(s.source.file, (fs::current_path() / "data/today.csv").lexically_normal());
  EXPECT_EQ(s.source.column, "gyro_\"z\"");
  EXPECT_DOUBLE_EQ(s.source.rate_hz, 200.0);
  EXPECT_EQ(s.source.samples, 5000u);
  // The stored content says which record ran; it stays the same scenario when parsed again
  // (comments only), and its hash follows the content.
  EXPECT_NE(s.content.find("# file = \"" + s.source.file.string() + "\"  # --record\n"), std::string::npos) << s.content;
  EXPECT_NE(s.content.find("# column = \"gyro_\\\"z\\\"\"  # --column\n"), std::string::npos) << s.content;
  EXPECT_NE(s.content.find("# rate_hz = 200  # --rate\n"), std::string::npos) << s.content;
  EXPECT_NE(s.content.find("# samples = 5000  # --samples\n"), std::string::npos) << s.content;
  EXPECT_EQ(s.content.rfind(kReplay, 0), 0u);  // the file's text first, unchanged
  EXPECT_NE(s.sha256, before);
  const Scenario again = parse_scenario(s.content, "dir/r.toml");
  EXPECT_EQ(again.source.file, fs::path(kRecord));
  // A path with a line end cannot break out of its comment.
  Scenario t = parse_scenario(kReplay, "r.toml");
  ReplayOverride nl;
  nl.record = "/tmp/a\nname = \"x\"";
  apply_replay_override(t, nl);
  EXPECT_NE(t.content.find("# file = \"/tmp/a\\u000Aname = \\\"x\\\"\"  # --record"), std::string::npos) << t.content;
  EXPECT_EQ(parse_scenario(t.content, "r.toml").name, "r");
  // Nothing to override: nothing changes.
  Scenario u = parse_scenario(kReplay, "r.toml");
  apply_replay_override(u, ReplayOverride{});
  EXPECT_EQ(u.content, kReplay);
}

TEST(FitFallback, OverridesAreRefusedForASynthesizedScenario) {
  Scenario s = load_scenario(fs::path(RIG_SOURCE_DIR) / "scenarios/paper.toml");
  for (int flag = 0; flag < 4; ++flag) {
    ReplayOverride o;
    const char* name = nullptr;
    switch (flag) {
      case 0: o.record = "x.csv"; name = "--record"; break;
      case 1: o.column = "1"; name = "--column"; break;
      case 2: o.rate_hz = 100.0; name = "--rate"; break;
      default: o.samples = 10; name = "--samples"; break;
    }
    try {
      apply_replay_override(s, o);
      FAIL() << name << " accepted for a synthesized scenario";
    } catch (const rig::InputError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("paper.toml: " + std::string(name)), std::string::npos) << what;
      EXPECT_NE(what.find("synthesizes its source"), std::string::npos) << what;
    }
  }
  Scenario r = parse_scenario(kReplay, "r.toml");
  ReplayOverride bad;
  bad.rate_hz = -1.0;
  EXPECT_THROW(apply_replay_override(r, bad), rig::InputError);
}

namespace {

SourceRecord constant_record(std::size_t n, double value) {
  SourceRecord src;
  src.measured.assign(n, value);
  src.signal.assign(n, 0.0);
  src.rate_hz = 100.0;
  src.unit = "deg/s";
  return src;
}

std::string calibrate_error(const Scenario& sc, const SourceRecord& src) {
  try {
    calibrate_phase(sc, src);
  } catch (const PhaseError& e) {
    EXPECT_EQ(e.phase(), Phase::calibrate);
    return e.what();
  }
  ADD_FAILURE() << "calibrate_phase did not fail";
  return {};
}

}  // namespace

// A disconnected sensor reading 0: the fitter refuses every order ("identically zero"). With
// "error" the run stops there; with a fallback it tries every candidate and, none usable, still
// stops, naming each.
TEST(FitFallback, EveryOrderRefusedEndsTheCalibratePhaseNamingEach) {
  const SourceRecord stuck = constant_record(5000, 0.0);
  const Scenario err = parse_scenario(kReplay, "r.toml");
  std::string what = calibrate_error(err, stuck);
  EXPECT_NE(what.find("the fitter refused ARMA(2,1) on the 1000 calibration samples"), std::string::npos) << what;
  EXPECT_NE(what.find("identically zero"), std::string::npos) << what;
  EXPECT_NE(what.find("fit_fallback = \"error\""), std::string::npos) << what;

  const Scenario bic = parse_scenario(
      with(kReplay, "fit = \"ARMA(2,1)\"", "fit = \"ARMA(2,1)\"\nfit_fallback = \"bic\"\nfit_candidates = [\"AR(1)\", \"MA(1)\"]"),
      "r.toml");
  what = calibrate_error(bic, stuck);
  EXPECT_NE(what.find("no candidate order of filter.fit_fallback = \"bic\" converged either"), std::string::npos) << what;
  EXPECT_NE(what.find("AR(1) refused: fit_arma: series is identically zero"), std::string::npos) << what;
  EXPECT_NE(what.find("MA(1) refused: fit_arma: series is identically zero"), std::string::npos) << what;

  // Stuck at 0.35: with the mean removed only rounding residue (1e-17) is left; whatever the
  // fitter makes of it, no candidate is usable and the run stops in the calibrate phase, naming each.
  what = calibrate_error(bic, constant_record(5000, 0.35));
  EXPECT_NE(what.find("no candidate order of filter.fit_fallback = \"bic\" converged either: AR(1) "), std::string::npos) << what;
  EXPECT_NE(what.find("; MA(1) "), std::string::npos) << what;
}

// The stated order converges: it is used, and the stored metrics say so.
TEST(FitFallback, AConvergedStatedOrderIsUsedAndRecorded) {
  const Scenario sc = parse_scenario(R"toml(name = "s"
[source]
kind = "synth"
model = "paper"
samples = 10000
seed = 5
[filter]
form = "paper"
model = "fit"
fit = "AR(2)"
fit_fallback = "bic"
r_over_q = 100
[acceptance]
variance_reduction_min = 1
rate_fidelity_waiver = "a fitter test: the run is never streamed"
)toml",
                                     "s.toml");
  const SourceRecord src = source_phase(sc);
  const Calibration cal = calibrate_phase(sc, src);
  ASSERT_TRUE(cal.fit);
  ASSERT_TRUE(cal.choice);
  EXPECT_TRUE(cal.fit->converged);
  EXPECT_FALSE(cal.choice->fallback);
  EXPECT_EQ(cal.choice->stated, "AR(2)");
  EXPECT_EQ(cal.choice->used, "AR(2)");
  EXPECT_EQ(cal.choice->reason, "");
  EXPECT_TRUE(cal.choice->candidates.empty());  // nothing else was fitted
  EXPECT_EQ(cal.model_source, "fit AR(2)");
  EXPECT_EQ(cal.phi, cal.fit->ar);

  MetricSheet sheet("deg/s");
  add_fit_metrics(cal, sheet);
  const rig::db::Metric* fb = sheet.find("fit_fallback");
  ASSERT_TRUE(fb);
  EXPECT_EQ(fb->value, 0.0);
  EXPECT_EQ(fb->group, "model");
  EXPECT_EQ(fb->detail["used"], "AR(2)");
  EXPECT_EQ(fb->detail["rule"], "bic");
  EXPECT_EQ(fb->detail["stated_fit"]["converged"], true);
  EXPECT_DOUBLE_EQ(fb->detail["stated_fit"]["loglik"].get<double>(), cal.fit->loglik);
  const rig::db::Metric* ll = sheet.find("model_loglik");
  ASSERT_TRUE(ll);
  EXPECT_EQ(ll->detail["name"], "AR(2)");
  EXPECT_EQ(ll->detail["converged"], true);
  EXPECT_EQ(ll->detail["ar_se"].size(), 2u);
  const std::string text = model_summary(sheet.metrics());
  EXPECT_EQ(text.rfind("AR(2) fitted, phi = (", 0), 0u) << text;
  EXPECT_NE(text.find("(the stated order)"), std::string::npos) << text;

  // A model that is not fitted: no fit_fallback, and the summary names the model.
  const Scenario paper = parse_scenario(
      with(sc.content, "model = \"fit\"\nfit = \"AR(2)\"\nfit_fallback = \"bic\"", "model = \"paper\""), "p.toml");
  const Calibration pc = calibrate_phase(paper, src);
  EXPECT_FALSE(pc.choice);
  MetricSheet ps("deg/s");
  add_fit_metrics(pc, ps);
  EXPECT_FALSE(ps.find("fit_fallback"));
  EXPECT_NE(ps.why_not_measured("fit_fallback").find("not fitted"), std::string::npos);
  rig::db::Metric q;
  q.name = "filter_q";
  q.detail = {{"model", "paper"}};
  EXPECT_EQ(model_summary(std::vector<rig::db::Metric>{q}), "paper");
}
