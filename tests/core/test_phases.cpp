// The phases that need no board: source (the truth of a synthesized record), calibrate (the
// held-out split, signal windows, estimates from the calibration segment only) and plan (the
// settling margin against the closed form of a scalar filter).
#include <gtest/gtest.h>

#include <cmath>

#include "c3x_float.h"
#include "rig/core/phases.hpp"
#include "rig/core/scenario.hpp"
#include "rig/core/scoring.hpp"

using namespace rig::core;

namespace {

Scenario scenario(const std::string& extra_source, const std::string& tables, const std::string& filter_model = "paper") {
  return parse_scenario("name = \"p\"\n[source]\nkind = \"synth\"\nmodel = \"paper\"\nsamples = 10000\nseed = 5\n"
                        "bias = 2.5\n" + extra_source + tables + "[filter]\nform = \"paper\"\nmodel = \"" + filter_model +
                            "\"\nr_over_q = 100.0\n[acceptance]\nvariance_reduction_min = 1\n",
                        "p.toml");
}

}  // namespace

TEST(Phases, SynthesizedSourceKnowsItsTruth) {
  const Scenario sc = scenario("trend = 1e-4\n", "[[signals]]\nkind = \"step\"\nstart_s = 50.0\namplitude = 0.5\n");
  const SourceRecord src = source_phase(sc);
  ASSERT_EQ(src.measured.size(), 10000u);
  ASSERT_TRUE(src.truth);
  EXPECT_EQ(src.unit, "deg/s");
  // measured = bias + trend t + drift + signal, exactly as decomposed.
  for (std::size_t k : {0u, 4999u, 5000u, 9999u}) {
    const double t = static_cast<double>(k) / 100.0;
    EXPECT_NEAR(src.measured[k], 2.5 + 1e-4 * t + src.truth->drift[k] + src.signal[k], 1e-12) << k;
  }
  EXPECT_EQ(src.signal[4999], 0.0);
  EXPECT_EQ(src.signal[5000], 0.5);
  // The drift is the paper's ARMA(2,1): zero mean, variance gamma(0) = 4.3452e-7 (within sampling error).
  EXPECT_NEAR(mean_of(src.truth->drift), 0.0, 5e-5);
  EXPECT_NEAR(variance_of(src.truth->drift), 4.3452e-7, 0.1 * 4.3452e-7);
}

TEST(Phases, CalibrationSplitAndWindows) {
  const Scenario sc = scenario("", "[calibration]\nseconds = 20\n[[signals]]\nkind = \"step\"\nstart_s = 50.0\n"
                                   "duration_s = 10.0\namplitude = 0.5\n[[signals]]\nkind = \"ramp\"\nstart_s = 90.0\n"
                                   "duration_s = 5.0\namplitude = 0.1\n");
  const SourceRecord src = source_phase(sc);
  const Calibration cal = calibrate_phase(sc, src);
  const Segments& s = cal.segments;
  EXPECT_EQ(s.calibration_end, 2000u);
  EXPECT_EQ(s.rule, "seconds 20");
  ASSERT_EQ(s.signals.size(), 2u);
  EXPECT_EQ(s.signals[0].begin, 5000u);
  EXPECT_EQ(s.signals[0].end, 6000u);
  EXPECT_EQ(s.signals[1].begin, 9000u);
  EXPECT_EQ(s.signals[1].end, 10000u);  // a ramp holds its final value to the end
  const auto quiet = s.quiet(100);
  ASSERT_EQ(quiet.size(), 2u);
  EXPECT_EQ(quiet[0].begin, 2000u);
  EXPECT_EQ(quiet[0].end, 5000u);
  EXPECT_EQ(quiet[1].begin, 6100u);  // the settling margin after the step ends
  EXPECT_EQ(quiet[1].end, 9000u);
  const auto j = s.to_json(100.0, 100);
  EXPECT_EQ(j["quiet_samples"], 3000u + 2900u);
  EXPECT_EQ(j["calibration"]["samples"], 2000u);

  // Bias and trend come from the calibration segment alone: its own mean, not the record's.
  std::vector<double> first(src.measured.begin(), src.measured.begin() + 2000);
  ASSERT_EQ(cal.trend.degree, 0);  // this seed's calibration segment keeps no trend (F-test)
  EXPECT_NEAR(cal.trend.coefficients[0], mean_of(first), 1e-12);
  EXPECT_GT(std::abs(cal.trend.coefficients[0] - mean_of(src.measured)), 1e-9);  // not the record's mean
  EXPECT_NEAR(cal.trend_at(0.0), cal.trend.coefficients[0], 0.0);
}

TEST(Phases, FractionSplitAndItsLimits) {
  const Scenario def = scenario("", "");
  const Calibration cal = calibrate_phase(def, source_phase(def));
  EXPECT_EQ(cal.segments.calibration_end, 2000u);
  EXPECT_EQ(cal.segments.rule, "fraction 0.2 (default)");

  const Scenario small = scenario("", "[calibration]\nsamples = 150\n");
  try {
    calibrate_phase(small, source_phase(small));
    FAIL() << "accepted a 150-sample calibration";
  } catch (const PhaseError& e) {
    EXPECT_EQ(e.phase(), Phase::calibrate);
    EXPECT_NE(std::string(e.what()).find("has 150 samples, fewer than 200"), std::string::npos) << e.what();
  }
  const Scenario greedy = scenario("", "[calibration]\nfraction = 0.99\n");
  EXPECT_THROW(calibrate_phase(greedy, source_phase(greedy)), PhaseError);  // 100 left to score
}

TEST(Phases, ModelFitUsesTheCalibrationSegmentOnly) {
  const Scenario sc = scenario("", "[calibration]\nsamples = 3000\n", "fit");
  const SourceRecord src = source_phase(sc);
  const Calibration cal = calibrate_phase(sc, src);
  ASSERT_TRUE(cal.fit);
  EXPECT_EQ(cal.fit->n, 3000u);
}

TEST(Phases, SettlingMarginMatchesTheScalarClosedForm) {
  // AR(1) paper form: T = phi, Z = 1. Steady predicted variance P solves
  // P = phi^2 P R / (P + R) + Q, i.e. P^2 + P (R - phi^2 R - Q) - Q R = 0; K = P / (P + R);
  // the closed loop (1 - K) phi decays below 1e-3 after ceil(ln 1e-3 / ln((1 - K) phi)) samples.
  const double phi = 0.95, q = 1e-6, r = 1e-4;
  dsp::filter::ModelCoefficients m;
  m.form = dsp::filter::Form::paper;
  m.phi = {phi};
  m.sigma2 = q;
  m.r = r;
  m.dt_s = 0.01;
  const auto design = dsp::filter::design_filter(m);
  const double b = r - phi * phi * r - q;
  const double p = (-b + std::sqrt(b * b + 4 * q * r)) / 2;
  const double k = p / (p + r);
  // The design quantises phi, Q and R to C3x words: agree to single precision.
  ASSERT_NEAR(design.gain[0], k, 1e-6);
  double rho = 0;
  const std::size_t n = settling_samples(design, &rho);
  EXPECT_NEAR(rho, (1 - k) * phi, 1e-6);
  EXPECT_EQ(n, static_cast<std::size_t>(std::ceil(std::log(1e-3) / std::log((1 - k) * phi))));
}

// Held-out scoring: a board that outputs the configured bias (it does not follow its input) no
// longer preserves the mean by construction. Its mean shift is exactly the calibration's error
// against the scored segment's mean, computed here independently from the input words.
TEST(Phases, ConstantOutputShowsTheCalibrationError) {
  const Scenario sc = scenario("", "");
  const SourceRecord src = source_phase(sc);
  const Calibration cal = calibrate_phase(sc, src);
  const Plan plan = plan_phase(sc, src, cal);
  Capture cap;
  cap.output_words.assign(plan.input_words.size(), plan.design.config.bias_word);
  cap.stats.batch_samples = 128;
  drivers::BoardInfo board;
  board.float_format = drivers::FloatFormat::c3x;
  board.cpu_hz = 150000000;
  const Scores scores = score_phase(ScoreInput{sc, src, cal, plan, cap, board});
  long double sum = 0;
  for (std::size_t k = cal.segments.calibration_end; k < plan.input_words.size(); ++k) sum += c3x_to_double(plan.input_words[k]);
  const double scored_mean = static_cast<double>(sum / static_cast<long double>(plan.input_words.size() - 2000));
  const double expected_shift = c3x_to_double(plan.design.config.bias_word) - scored_mean;
  const rig::db::Metric* shift = nullptr;
  const rig::db::Metric* mismatch = nullptr;
  const rig::db::Metric* convergence = nullptr;
  for (const auto& m : scores.metrics) {
    if (m.name == "mean_shift") shift = &m;
    if (m.name == "modelled_mismatch") mismatch = &m;
    if (m.name == "convergence_samples") convergence = &m;
  }
  ASSERT_TRUE(shift && mismatch && convergence);
  EXPECT_NEAR(shift->value, expected_shift, 1e-15);
  EXPECT_GT(std::abs(shift->value), 1e-7);  // not zero by construction any more
  EXPECT_GT(mismatch->value, 9000.0);
  EXPECT_TRUE(std::isnan(convergence->value));  // not claimed for a board that differs from its model
  EXPECT_NE(convergence->detail["why"].get<std::string>().find("not claimed"), std::string::npos);
}
