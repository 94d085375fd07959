// The phases that need no board: source (the truth of a synthesized record), calibrate (the
// held-out split, signal windows, estimates from the calibration segment only) and plan (the
// settling margin against the closed form of a scalar filter).
#include <gtest/gtest.h>

#include <cmath>
#include <optional>

#include "c3x_float.h"
#include "rig/core/phases.hpp"
#include "rig/core/scenario.hpp"
#include "rig/core/scoring.hpp"
#include "../common/rate_waiver.hpp"

using namespace rig::core;

namespace {

Scenario scenario(const std::string& extra_source, const std::string& tables, const std::string& filter_model = "paper") {
  return parse_scenario("name = \"p\"\n[source]\nkind = \"synth\"\nmodel = \"paper\"\nsamples = 10000\nseed = 5\n"
                        "bias = 2.5\n" + extra_source + tables + "[filter]\nform = \"paper\"\nmodel = \"" + filter_model +
                            "\"\nr_over_q = 100.0\n[acceptance]\n" + test_common::with_rate_waiver("variance_reduction_min = 1\n"),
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

// [dynamics]: the test signal sits after the calibration segment, is added to the drift, and its
// window is left out of the quiet samples like any rate signal.
TEST(Phases, DynamicsTestSignalIsPlacedAfterTheCalibrationSegment) {
  const Scenario sc = scenario("", "[dynamics]\nstart_s = 30.0\nconstant_rate = 30.0\nstep_rate = 80.0\nstep_s = 5.0\n"
                                   "sine_amplitude = 10.0\nsine_hz = [1.0, 4.0]\n");
  const SourceRecord src = source_phase(sc);
  ASSERT_TRUE(src.dynamics);
  const DynamicsTest& t = *src.dynamics;
  EXPECT_EQ(t.start, 3000u);
  // lead-in 1 s, constant 5 s, step 5 s, sines: 1 s settle + max(4 periods, 1 s) each
  EXPECT_EQ(t.signal.rate.size(), 100u + 500u + 500u + (100u + 400u) + (100u + 100u));
  for (std::size_t i = 0; i < t.signal.rate.size(); i += 37) {
    EXPECT_EQ(src.signal[t.start + i], t.signal.rate[i]) << i;
    EXPECT_NEAR(src.measured[t.start + i], 2.5 + src.truth->drift[t.start + i] + t.signal.rate[i], 1e-12) << i;
  }
  EXPECT_EQ(src.signal[t.start - 1], 0.0);
  EXPECT_EQ(src.signal[t.end()], 0.0);
  EXPECT_EQ(src.signal[t.start + 150], 30.0);   // the constant
  EXPECT_EQ(src.signal[t.start + 650], 80.0);   // the step
  const Calibration cal = calibrate_phase(sc, src);
  ASSERT_EQ(cal.segments.signals.size(), 1u);
  EXPECT_EQ(cal.segments.signals[0].begin, t.start);
  EXPECT_EQ(cal.segments.signals[0].end, t.end());
  // The default margin after it lasts until rho^k x 80 deg/s < 1e-3 sqrt(Q) (the paper model's Q).
  const Plan plan = plan_phase(sc, src, cal);
  const double rho = plan.closed_loop_radius;
  const auto expected = static_cast<std::size_t>(std::ceil(std::log(1e-3 * std::sqrt(plan.model.sigma2) / 80.0) / std::log(rho)));
  EXPECT_EQ(plan.settle_samples, expected);
  EXPECT_GT(plan.settle_samples, settling_samples(plan.design));  // the 1e-3 impulse figure alone is shorter
}

TEST(Phases, DynamicsTestSignalThatDoesNotFitStopsTheRunNamingWhy) {
  auto phase_error = [](const Scenario& sc, Phase phase, const std::string& fragment) {
    try {
      const SourceRecord src = source_phase(sc);
      (void)calibrate_phase(sc, src);
      ADD_FAILURE() << "accepted; expected: " << fragment;
    } catch (const PhaseError& e) {
      EXPECT_EQ(e.phase(), phase) << e.what();
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  };
  const std::string tail = "constant_rate = 30.0\n";
  phase_error(scenario("", "[dynamics]\nstart_s = 10.0\n" + tail), Phase::calibrate,
              "p.toml:9: dynamics: the test signal starts at 10 s, inside the calibration segment [0, 20 s)");
  phase_error(scenario("", "[dynamics]\nstart_s = 97.0\n" + tail), Phase::source,
              "the test signal runs 6 s from start_s = 97 s, to 103 s, past the record's end at 100 s");
  phase_error(scenario("", "[dynamics]\nstart_s = 30.0\nconstant_s = 1e12\n" + tail), Phase::source,
              "the test signal runs about 1e+12 s from start_s = 30 s, past the record's end at 100 s");
  phase_error(scenario("", "[dynamics]\nstart_s = 30.0\nconstant_settle_s = 6\n" + tail), Phase::source,
              "p.toml:9: dynamics.constant_settle_s = 6: must be shorter than constant_s = 5 (at 100 Hz)");
  phase_error(scenario("", "[dynamics]\nstart_s = 30.0\nconstant_rate = 30\nsine_amplitude = 1\nsine_hz = [60]\n"),
              Phase::source, "dynamics.sine_hz[0] = 60: must be in (0, 50) Hz");
  phase_error(scenario("", "[[signals]]\nkind = \"step\"\nstart_s = 32.0\nduration_s = 1.0\namplitude = 0.5\n"
                           "[dynamics]\nstart_s = 30.0\n" + tail),
              Phase::calibrate, "the test signal [30 s, 36 s) overlaps the [[signals]] window [32 s, 33 s)");
}

// Every run states its filter's closed form; the measured figures are absent without a test signal,
// so a criterion on them fails saying why.
TEST(Phases, ClosedFormWithoutATestSignal) {
  const Scenario sc = scenario("", "");
  const SourceRecord src = source_phase(sc);
  const Calibration cal = calibrate_phase(sc, src);
  const Plan plan = plan_phase(sc, src, cal);
  dsp::filter::ModelledFilter board_model(plan.design.config, dsp::filter::Arithmetic::c3x);
  Capture cap;
  for (auto w : plan.input_words) cap.output_words.push_back(board_model.step(w));
  cap.stats.batch_samples = 128;
  drivers::BoardInfo board;
  board.float_format = drivers::FloatFormat::c3x;
  board.cpu_hz = 150000000;
  Scenario judged = sc;
  Criterion c;
  c.metric = "dc_gain";
  c.comparator = Comparator::at_least;
  c.lower = 0.5;
  c.keys = {"dc_gain_min"};
  judged.acceptance = {c};
  const Scores scores = score_phase(ScoreInput{judged, src, cal, plan, cap, board});
  const rig::db::Metric* expected = nullptr;
  for (const auto& m : scores.metrics) {
    if (m.name == "dc_gain_expected") expected = &m;
    EXPECT_NE(m.name, "dc_gain");
  }
  ASSERT_TRUE(expected);
  EXPECT_NEAR(expected->value, 0.82127, 1e-5);  // the paper's coefficients at R/Q = 100 (docs/filter.md, scipy)
  EXPECT_EQ(expected->detail["finding"], "this filter passes a constant rate at 0.8213 of its value: it under-reads it by 17.9 %");
  ASSERT_EQ(scores.failures.size(), 1u);
  EXPECT_NE(scores.failures[0].find("no [dynamics] test signal"), std::string::npos) << scores.failures[0];
}

// The stream's bounds follow the line and a board within its budget, never the run's length
// (docs/link.md "What rig run sets"). Worked out by hand: batch 128, window 8, timeout_ms 1000.
TEST(Phases, StreamBoundsFollowTheLineAndTheBoardNotTheRunsLength) {
  const Scenario sc = scenario("", "");
  const StreamBounds unknown = stream_bounds(sc, std::nullopt, 100);
  EXPECT_EQ(unknown.baud, 0u);
  EXPECT_DOUBLE_EQ(unknown.frame_line_ms, 1000.0 * 10 * (4 * 128 + 32) / 9600);  // 566.7: 9600 assumed
  EXPECT_DOUBLE_EQ(unknown.batch_board_ms, 1280);                                // 128 samples at 100 Hz
  EXPECT_DOUBLE_EQ(unknown.link_timeout_ms, 3000 + 2 * unknown.frame_line_ms + 1280);             // 5413.3
  EXPECT_DOUBLE_EQ(unknown.progress_timeout_ms, unknown.link_timeout_ms + 9 * (2 * unknown.frame_line_ms + 1280));
  EXPECT_NEAR(unknown.progress_timeout_ms, 27133.3, 0.1);
  const StreamBounds fast = stream_bounds(sc, 115200u, 100);
  EXPECT_EQ(fast.baud, 115200u);
  EXPECT_NEAR(fast.frame_line_ms, 47.22, 0.01);
  EXPECT_NEAR(fast.link_timeout_ms, 4374.4, 0.1);
  EXPECT_NEAR(fast.progress_timeout_ms, 16744.4, 0.1);
  // A scenario ten times as long has the same bounds.
  Scenario longer = sc;
  longer.source.samples *= 10;
  EXPECT_DOUBLE_EQ(stream_bounds(longer, 115200u, 100).progress_timeout_ms, fast.progress_timeout_ms);
}

TEST(Phases, KnownLineBaudIsThePortsWhereTheRigCanKnowIt) {
  const Scenario plain = scenario("", "");
  const Scenario stated = scenario("", "[link]\nbaud = 19200\n");
  EXPECT_EQ(known_line_baud(plain, "rfc2217://lab:3001?baud=57600", 38400u), 57600u);  // the URL wins
  EXPECT_EQ(known_line_baud(plain, "rfc2217://lab:3001", 38400u), 38400u);             // rig.toml
  EXPECT_EQ(known_line_baud(stated, "rfc2217://lab:3001", std::nullopt), 19200u);      // the scenario
  EXPECT_EQ(known_line_baud(plain, "rfc2217://lab:3001", std::nullopt), 115200u);      // what the rig asks for
  EXPECT_EQ(known_line_baud(plain, "emulator:--realtime --baud 57600", std::nullopt), 57600u);
  EXPECT_EQ(known_line_baud(stated, "emulator", std::nullopt), 19200u);
  EXPECT_EQ(known_line_baud(plain, "emulator", std::nullopt), std::nullopt);  // unpaced
  // Behind a socket or a pty the rig sees no line: only what it is told.
  EXPECT_EQ(known_line_baud(plain, "tcp://127.0.0.1:4001", std::nullopt), std::nullopt);
  EXPECT_EQ(known_line_baud(plain, "tcp://127.0.0.1:4001", 115200u), 115200u);
  EXPECT_EQ(known_line_baud(stated, "pty:/dev/pts/3", std::nullopt), 19200u);
  EXPECT_EQ(known_line_baud(plain, "pty:/dev/pts/3", std::nullopt), std::nullopt);
}
