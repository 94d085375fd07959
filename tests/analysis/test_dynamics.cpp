// Dynamic-fidelity kernels (rig/analysis/dynamics.hpp):
//  - the test-signal generator (layout, values, whole periods, errors naming the field);
//  - the kernels on systems whose figures are known in closed form here (a pure delay, a
//    half-sample averager, a first-order low-pass), with and without noise;
//  - end to end: the paper form at R/Q = 1, 10, 100, Harvey ARMA(2,1) and STEADY, run through the
//    double reference and the C3x model (kf_core) on paper-model drift plus gyro-sized rate
//    signals, measured by the kernels and compared with the configured filter's closed form
//    (dsp-bridge/filter/kf_response.hpp): DC gain within 1e-3, rise, settling and group delay
//    within one sample period, gain and phase within the bound derived in expect_sine_close,
//    bandwidth within the stated interpolation accuracy.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <cstdio>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "c3x_float.h"
#include "kf_host.hpp"
#include "kf_response.hpp"
#include "rig/analysis/dynamics.hpp"
#include "rig/analysis/synth.hpp"

using namespace rig::analysis;

namespace {

constexpr double kRate = 100.0;
constexpr double kTs = 1.0 / kRate;

// ---------------------------------------------------------------------------------------------
// Generator

TEST(DynamicsSignal, LayoutAndValues) {
  DynamicsPlan p;
  p.rate_hz = 100;
  p.lead_in_s = 3;
  p.constant_rate = 30;
  p.constant_s = 4;
  p.step_rate = 80;
  p.step_s = 5;
  p.constant_settle_s = 1.5;
  p.sine_amplitude = 10;
  p.sine_hz = {0.3, 7.0};
  p.sine_settle_s = 0.5;
  p.sine_periods = 3;
  p.sine_measure_s = 2;
  const TestSignal s = make_test_signal(p);
  ASSERT_EQ(s.segments.size(), 5u);
  const auto& li = s.segments[0];
  EXPECT_EQ(li.kind, Segment::Kind::lead_in);
  EXPECT_EQ(li.begin, 0u);
  EXPECT_EQ(li.measure_begin, 150u);
  EXPECT_EQ(li.end, 300u);
  const auto& c = s.segments[1];
  EXPECT_EQ(c.kind, Segment::Kind::constant);
  EXPECT_EQ(c.begin, 300u);
  EXPECT_EQ(c.measure_begin, 450u);
  EXPECT_EQ(c.end, 700u);
  const auto& st = s.segments[2];
  EXPECT_EQ(st.kind, Segment::Kind::step);
  EXPECT_EQ(st.begin, 700u);
  EXPECT_EQ(st.measure_begin, 850u);
  EXPECT_EQ(st.end, 1200u);
  // 0.3 Hz: max(3, 2 * 0.3) = 3 periods = 1000 samples; 7 Hz: max(3, 14) = 14 periods = 200 samples.
  const auto& s1 = s.segments[3];
  EXPECT_EQ(s1.kind, Segment::Kind::sine);
  EXPECT_EQ(s1.begin, 1200u);
  EXPECT_EQ(s1.measure_begin, 1250u);
  EXPECT_EQ(s1.end, 2250u);
  const auto& s2 = s.segments[4];
  EXPECT_EQ(s2.begin, 2250u);
  EXPECT_EQ(s2.measure_begin, 2300u);
  EXPECT_EQ(s2.end, 2500u);
  ASSERT_EQ(s.rate.size(), 2500u);
  EXPECT_EQ(s.rate[299], 0.0);
  EXPECT_EQ(s.rate[300], 30.0);
  EXPECT_EQ(s.rate[699], 30.0);
  EXPECT_EQ(s.rate[700], 80.0);
  EXPECT_EQ(s.rate[1199], 80.0);
  EXPECT_EQ(s.rate[1200], 0.0);  // sin(0)
  EXPECT_NEAR(s.rate[1200 + 83], 10.0 * std::sin(2 * std::numbers::pi * 0.3 * 0.83), 1e-12);
  EXPECT_NEAR(s.rate[2250 + 3], 10.0 * std::sin(2 * std::numbers::pi * 7.0 * 0.03), 1e-12);
  // No step: the constant segment is followed directly by the sines.
  p.step_s = 0;
  p.sine_hz = {};
  const TestSignal n = make_test_signal(p);
  ASSERT_EQ(n.segments.size(), 2u);
  EXPECT_EQ(n.rate.size(), 700u);
}

TEST(DynamicsSignal, BadPlansNameTheField) {
  auto expect_error = [](DynamicsPlan p, const std::string& field) {
    try {
      (void)make_test_signal(p);
      ADD_FAILURE() << "no error for " << field;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("DynamicsPlan." + field), std::string::npos) << e.what();
    }
  };
  DynamicsPlan p;
  p.sine_hz = {1.0};
  { auto q = p; q.rate_hz = 0; expect_error(q, "rate_hz"); }
  { auto q = p; q.lead_in_s = -1; expect_error(q, "lead_in_s"); }
  { auto q = p; q.constant_rate = 0; expect_error(q, "constant_rate"); }
  { auto q = p; q.step_rate = q.constant_rate; expect_error(q, "step_rate"); }
  { auto q = p; q.constant_settle_s = q.constant_s; expect_error(q, "constant_settle_s"); }
  { auto q = p; q.sine_hz = {1.0, 50.0}; expect_error(q, "sine_hz[1]"); }
  { auto q = p; q.sine_hz = {-1.0}; expect_error(q, "sine_hz[0]"); }
  { auto q = p; q.sine_amplitude = 0; expect_error(q, "sine_amplitude"); }
  { auto q = p; q.sine_settle_s = NAN; expect_error(q, "sine_settle_s"); }
}

// ---------------------------------------------------------------------------------------------
// Kernels on systems with known figures

DynamicsPlan small_plan() {
  DynamicsPlan p;
  p.rate_hz = kRate;
  p.lead_in_s = 2;
  p.constant_rate = 40;
  p.constant_s = 3;
  p.step_rate = 90;
  p.step_s = 3;
  p.constant_settle_s = 1;
  p.sine_amplitude = 10;
  p.sine_hz = {0.5, 3.0, 11.0, 23.0};
  p.sine_settle_s = 1;
  p.sine_periods = 4;
  p.sine_measure_s = 1;
  return p;
}

std::vector<double> delayed(const std::vector<double>& u, std::size_t d) {
  std::vector<double> y(u.size(), 0.0);
  for (std::size_t k = d; k < u.size(); ++k) y[k] = u[k - d];
  return y;
}

TEST(DynamicsKernels, PureDelay) {
  const TestSignal sig = make_test_signal(small_plan());
  for (std::size_t d : {0u, 1u, 3u}) {
    SCOPED_TRACE("delay " + std::to_string(d));
    const DynamicsMeasurement m = measure_dynamics(delayed(sig.rate, d), {}, sig);
    EXPECT_NEAR(m.dc_gain, 1.0, 1e-15);
    EXPECT_NEAR(m.step.rise_time_s, 0.8 * kTs, 1e-15);  // the sampled step itself: 0 at -T_s, 1 at 0
    EXPECT_NEAR(m.step.settling_time_s, d == 0 ? 0.0 : (d - 0.02) * kTs, 1e-14);
    EXPECT_EQ(m.step.overshoot, 0.0);
    EXPECT_NEAR(m.step.group_delay_s, d * kTs, 1e-14);
    for (const auto& s : m.sines) {
      const double w = 2 * std::numbers::pi * s.frequency_hz * kTs;
      EXPECT_NEAR(s.gain, 1.0, 1e-12);
      EXPECT_NEAR(s.phase_rad, std::remainder(-w * d, 2 * std::numbers::pi), 1e-12);
    }
    EXPECT_EQ(m.bandwidth.bracket, BandwidthEstimate::Bracket::above_grid);
    EXPECT_EQ(m.bandwidth.hz, 23.0);
  }
}

// y(k) = (u(k) + u(k-1)) / 2: half a sample of delay, H = cos(w/2) e^{-jw/2}.
TEST(DynamicsKernels, HalfSampleAverager) {
  const TestSignal sig = make_test_signal(small_plan());
  std::vector<double> y(sig.rate.size());
  for (std::size_t k = 0; k < y.size(); ++k) y[k] = 0.5 * (sig.rate[k] + (k ? sig.rate[k - 1] : 0.0));
  const DynamicsMeasurement m = measure_dynamics(y, {}, sig);
  // v: 0 at t = -1, 0.5 at 0, 1 at 1 -> t10 = -0.8, t90 = 0.8; into +-2 % at 0.96.
  EXPECT_NEAR(m.step.rise_time_s, 1.6 * kTs, 1e-14);
  EXPECT_NEAR(m.step.settling_time_s, 0.96 * kTs, 1e-14);
  EXPECT_NEAR(m.step.group_delay_s, 0.5 * kTs, 1e-14);
  for (const auto& s : m.sines) {
    const double w = 2 * std::numbers::pi * s.frequency_hz * kTs;
    EXPECT_NEAR(s.gain, std::cos(w / 2), 1e-12);
    EXPECT_NEAR(s.phase_rad, -w / 2, 1e-12);
  }
  // |H| = cos(pi f T_s) = 1/sqrt(2) at f = 25 Hz (Nyquist / 2): above this grid (up to 23 Hz).
  EXPECT_EQ(m.bandwidth.bracket, BandwidthEstimate::Bracket::above_grid);
}

// y(k) = a y(k-1) + (1 - a) u(k): H = (1-a) / (1 - a e^{-jw}), s(k) = 1 - a^(k+1), group delay at
// DC a / (1 - a) samples, |H| = 1/sqrt(2) where cos w = 1 - (1-a)^2 / (2a).
struct FirstOrder {
  double a;
  std::vector<double> run(const std::vector<double>& u) const {
    std::vector<double> y(u.size());
    double s = 0;
    for (std::size_t k = 0; k < u.size(); ++k) y[k] = s = a * s + (1 - a) * u[k];
    return y;
  }
  std::complex<double> h(double f) const {
    return (1 - a) / (1.0 - a * std::polar(1.0, -2 * std::numbers::pi * f * kTs));
  }
  double bandwidth_hz() const { return std::acos(1 - (1 - a) * (1 - a) / (2 * a)) / (2 * std::numbers::pi * kTs); }
  // First-crossing times of s(k) = 1 - a^(k+1), linear between samples, s(-1) = 0.
  double crossing(double level) const {
    for (int k = 0;; ++k) {
      const double v = 1 - std::pow(a, k + 1), vp = 1 - std::pow(a, k);
      if (v >= level) return (k - 1) + (level - vp) / (v - vp);
    }
  }
  double settling() const {  // monotone: enters 0.98 for good
    return crossing(0.98);
  }
};

TEST(DynamicsKernels, FirstOrderLowPass) {
  const FirstOrder lp{0.9};
  DynamicsPlan p = small_plan();
  p.constant_s = p.step_s = 5;
  p.constant_settle_s = p.sine_settle_s = 3;  // 0.9^300 = 2e-14: no transient left
  p.sine_hz.clear();
  for (int i = 0; i <= 12; ++i) p.sine_hz.push_back(0.25 * std::pow(2.0, i / 3.0));  // 0.25 .. 4 Hz
  const TestSignal sig = make_test_signal(p);
  const DynamicsMeasurement m = measure_dynamics(lp.run(sig.rate), {}, sig);
  EXPECT_NEAR(m.dc_gain, 1.0, 1e-12);
  EXPECT_NEAR(m.step.rise_time_s, (lp.crossing(0.9) - lp.crossing(0.1)) * kTs, 1e-10);
  EXPECT_NEAR(m.step.settling_time_s, lp.settling() * kTs, 1e-10);
  EXPECT_NEAR(m.step.group_delay_s, 9.0 * kTs, 1e-9);
  EXPECT_NEAR(m.step.overshoot, 0.0, 1e-12);
  for (const auto& s : m.sines) {
    const std::complex<double> h = lp.h(s.frequency_hz);
    EXPECT_NEAR(s.gain, std::abs(h), 1e-10) << s.frequency_hz;
    EXPECT_NEAR(s.phase_rad, std::arg(h), 1e-10) << s.frequency_hz;
  }
  // Corner 1.68 Hz, inside the grid; third-octave grid: h = ln 2 / 3, relative accuracy
  // exp(h^2/8) - 1 = 0.67 % for kappa = 1 (first order near its corner; kappa < 1.1 here).
  ASSERT_EQ(m.bandwidth.bracket, BandwidthEstimate::Bracket::within);
  const double acc = bandwidth_interpolation_accuracy(std::pow(2.0, 1.0 / 3.0));
  EXPECT_NEAR(acc, 0.00669, 1e-5);
  const double truth = lp.bandwidth_hz();
  EXPECT_LE(std::abs(std::log(m.bandwidth.hz / truth)), std::log1p(1.1 * acc)) << m.bandwidth.hz << " vs " << truth;
  // The bound is not slack: on an octave grid the error grows as h^2.
  std::vector<double> f, g;
  for (double fr = 0.25; fr < 10; fr *= 2) {
    f.push_back(fr);
    g.push_back(std::abs(lp.h(fr)));
  }
  const BandwidthEstimate oct = bandwidth_from_gains(f, g, 1.0);
  const double err = std::abs(std::log(oct.hz / truth));
  EXPECT_LE(err, std::log1p(1.1 * bandwidth_interpolation_accuracy(2.0)));
  EXPECT_GT(err, 0.1 * std::log1p(bandwidth_interpolation_accuracy(2.0)));
}

TEST(DynamicsKernels, NoiseOfDriftSizeBarelyMovesTheFigures) {
  const FirstOrder lp{0.9};
  const TestSignal sig = make_test_signal(small_plan());
  std::vector<double> y = lp.run(sig.rate);
  std::mt19937_64 gen(42);
  std::normal_distribution<double> noise(0.0, 1e-3);  // deg/s against 10-90 deg/s signals
  for (double& v : y) v += noise(gen);
  const DynamicsMeasurement m = measure_dynamics(y, {}, sig);
  EXPECT_NEAR(m.dc_gain, 1.0, 1e-4);
  EXPECT_NEAR(m.step.rise_time_s, (lp.crossing(0.9) - lp.crossing(0.1)) * kTs, 0.01 * kTs);
  EXPECT_NEAR(m.step.settling_time_s, lp.settling() * kTs, 0.05 * kTs);
  EXPECT_NEAR(m.step.group_delay_s, 9.0 * kTs, 0.05 * kTs);
  for (const auto& s : m.sines) EXPECT_NEAR(s.gain, std::abs(lp.h(s.frequency_hz)), 1e-3);
}

TEST(DynamicsKernels, BaselineIsRemoved) {
  const TestSignal sig = make_test_signal(small_plan());
  std::vector<double> base(sig.rate.size()), out(sig.rate.size());
  for (std::size_t k = 0; k < base.size(); ++k) {
    base[k] = 2.4899 - 2e-6 * static_cast<double>(k) * kTs;
    out[k] = base[k] + 0.5 * sig.rate[k];
  }
  const DynamicsMeasurement m = measure_dynamics(out, base, sig);
  EXPECT_NEAR(m.dc_gain, 0.5, 1e-12);
  EXPECT_THROW(signal_response(out, std::vector<double>(3, 0.0)), std::invalid_argument);
  EXPECT_THROW(measure_dynamics(std::vector<double>(5, 0.0), {}, sig), std::invalid_argument);
}

TEST(DynamicsKernels, DegenerateOutputs) {
  const TestSignal sig = make_test_signal(small_plan());
  // A board that outputs the configured bias: no step, zero DC gain, zero gains.
  const DynamicsMeasurement m = measure_dynamics(std::vector<double>(sig.rate.size(), 0.0), {}, sig);
  EXPECT_EQ(m.dc_gain, 0.0);
  EXPECT_TRUE(std::isnan(m.step.rise_time_s));
  EXPECT_TRUE(std::isnan(m.step.group_delay_s));
  for (const auto& s : m.sines) EXPECT_EQ(s.gain, 0.0);
  EXPECT_EQ(m.bandwidth.bracket, BandwidthEstimate::Bracket::below_grid);
  // A response that never settles inside its segment: an unbounded ramp after the step.
  std::vector<double> ramp = sig.rate;
  const Segment& st = sig.segments[2];
  for (std::size_t k = st.begin; k < st.end; ++k) ramp[k] = 40 + 0.5 * static_cast<double>(k - st.begin);
  EXPECT_TRUE(std::isnan(measure_step(ramp, sig.segments[1], st, kRate).settling_time_s));
  // Windows that do not fit are refused.
  Segment bad = st;
  bad.end = sig.rate.size() + 1;
  EXPECT_THROW(measure_dc_gain(sig.rate, bad), std::invalid_argument);
  Segment short_sine = sig.segments[3];
  short_sine.measure_begin = short_sine.end - 10;  // 10 samples of a 0.5 Hz sine
  EXPECT_THROW(measure_sine(sig.rate, sig.rate, short_sine, kRate), std::invalid_argument);
}

TEST(DynamicsKernels, BandwidthBrackets) {
  const std::vector<double> f = {1, 2, 4};
  EXPECT_EQ(bandwidth_from_gains(f, std::vector<double>{0.9, 0.8, 0.75}, 1.0).bracket,
            BandwidthEstimate::Bracket::above_grid);
  EXPECT_EQ(bandwidth_from_gains(f, std::vector<double>{0.5, 0.4, 0.3}, 1.0).bracket,
            BandwidthEstimate::Bracket::below_grid);
  // Exactly -3 dB at 2 Hz (relative to a DC gain of 0.5).
  const BandwidthEstimate b = bandwidth_from_gains(f, std::vector<double>{0.45, 0.5 / std::sqrt(2.0), 0.2}, 0.5);
  EXPECT_EQ(b.bracket, BandwidthEstimate::Bracket::within);
  EXPECT_NEAR(b.hz, 2.0, 1e-12);
  // -3.01 dB is halfway in dB between 0 dB and -6.02 dB (gain 1/2): halfway in ln f.
  const BandwidthEstimate mid = bandwidth_from_gains(std::vector<double>{1, 4}, std::vector<double>{1.0, 0.5}, 1.0);
  EXPECT_NEAR(mid.hz, 2.0, 1e-12);
  EXPECT_THROW(bandwidth_from_gains(std::vector<double>{2, 1}, std::vector<double>{1, 1}, 1.0), std::invalid_argument);
  EXPECT_THROW(bandwidth_interpolation_accuracy(1.0), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------
// End to end against the closed form of the configured filter

using dsp::filter::Form;

struct Design {
  const char* name;
  Form form;
  double r_over_q;
  double trend1_per_s = 0.0;
};

dsp::filter::ModelCoefficients model_of(const Design& d) {
  dsp::filter::ModelCoefficients m;
  m.form = d.form;
  m.phi = {1.023, -0.042};
  m.theta = {-0.997};
  m.sigma2 = kPaperSigma2;
  m.r = d.r_over_q * m.sigma2;
  m.bias = kPaperBias;
  m.trend1_per_s = d.trend1_per_s;
  m.dt_s = kTs;
  return m;
}

enum class Variant { reference, c3x };

// Runs a variant over z (as C3x input words); `gain` receives the gain it converged to.
std::vector<double> run_filter(const dsp::filter::FilterDesign& d, Variant v, const std::vector<double>& z,
                               dsp::filter::StateVector* gain = nullptr) {
  std::vector<std::uint32_t> words(z.size());
  for (std::size_t k = 0; k < z.size(); ++k) words[k] = c3x_from_double(z[k]);
  std::vector<double> y;
  kf_snapshot snap{};
  if (v == Variant::reference) {
    dsp::filter::ReferenceFilter f(d.config);
    y = f.run(words);
    snap = f.snapshot();
  } else {
    dsp::filter::ModelledFilter f(d.config, dsp::filter::Arithmetic::c3x);
    const std::vector<std::uint32_t> out = f.run(words);
    y.resize(out.size());
    for (std::size_t k = 0; k < y.size(); ++k) y[k] = c3x_to_double(out[k]);
    snap = f.snapshot();
  }
  if (gain) {
    gain->resize(d.n);
    for (unsigned i = 0; i < d.n; ++i) (*gain)(i) = snap.k[i];
  }
  return y;
}

double rms(const std::vector<double>& x, std::size_t from, std::size_t to) {
  long double s = 0;
  for (std::size_t k = from; k < to; ++k) s += static_cast<long double>(x[k]) * x[k];
  return std::sqrt(static_cast<double>(s / static_cast<long double>(to - from)));
}

double max_abs(const std::vector<double>& x, std::size_t from, std::size_t to) {
  double m = 0;
  for (std::size_t k = from; k < to; ++k) m = std::max(m, std::abs(x[k]));
  return m;
}

// G = sum_m ||F^m||_inf: how far a per-sample error can add up in the output (docs/filter.md).
double error_gain(const dsp::filter::ClosedLoop& cl) {
  Eigen::Matrix4d p = Eigen::Matrix4d::Identity();
  double g = 0;
  const std::size_t n = dsp::filter::transient_samples(cl, 1e-16);
  for (std::size_t i = 0; i <= n; ++i, p = cl.f * p) g += p.cwiseAbs().rowwise().sum().maxCoeff();
  return g;
}

class DynamicsEndToEnd : public ::testing::TestWithParam<std::tuple<Design, Variant>> {};

TEST_P(DynamicsEndToEnd, MatchesClosedForm) {
  const auto& [design, variant] = GetParam();
  const dsp::filter::FilterDesign d = dsp::filter::design_filter(model_of(design));
  const dsp::filter::ClosedLoop cl = dsp::filter::closed_loop(d, kTs);
  const double settle_s = static_cast<double>(dsp::filter::transient_samples(cl, 1e-9)) * kTs;

  DynamicsPlan plan;
  plan.rate_hz = kRate;
  // The board's covariance recursion is the design's Riccati iteration: converged after it.
  plan.lead_in_s = std::max(5.0, static_cast<double>(d.riccati_iterations) * kTs + settle_s);
  plan.constant_rate = 30.0;  // deg/s
  plan.constant_s = settle_s + 5.0;
  plan.step_rate = 80.0;      // a 50 deg/s step
  plan.step_s = settle_s + 5.0;
  plan.constant_settle_s = settle_s;
  plan.sine_amplitude = 10.0;
  const double grid_ratio = std::pow(2.0, 1.0 / 3.0);  // third-octave stepped sine, 0.25 .. 40 Hz
  for (int i = 0; i <= 22; ++i) plan.sine_hz.push_back(0.25 * std::pow(grid_ratio, i));
  plan.sine_settle_s = settle_s + 0.2;
  plan.sine_periods = 4;
  plan.sine_measure_s = 1.0;
  const TestSignal sig = make_test_signal(plan);

  SynthSpec spec = paper_synth_spec(kRate);  // ARMA(2,1) drift, sd 6.6e-4 deg/s, bias 2.4899
  spec.trend_per_s = design.trend1_per_s;
  const std::vector<double> drift = synthesize(spec, sig.rate.size(), 11);
  std::vector<double> z(drift.size()), baseline(drift.size());
  for (std::size_t k = 0; k < z.size(); ++k) {
    z[k] = drift[k] + sig.rate[k];
    baseline[k] = kPaperBias + design.trend1_per_s * static_cast<double>(k) * kTs;
  }
  dsp::filter::StateVector board_k;
  const std::vector<double> out = run_filter(d, variant, z, &board_k);
  // A full form's board converges to the Riccati fixed point of its own arithmetic: the C3x gain
  // differs from the double design's (ARMA(2,1): K_0 by 6.5e-6 relative, which moves its
  // near-cancelling DC gain of 0.048 by 3.4e-5). That difference is part of the expectation's
  // error, computed from the board's own converged gain (the closed form of what it runs).
  const dsp::filter::ClosedLoop board_cl = dsp::filter::closed_loop(d.transition, board_k, kTs);
  // The same filter on the drift alone: the output's noise (filtered drift and its rounding).
  const std::vector<double> noise = signal_response(run_filter(d, variant, drift), baseline);
  const DynamicsMeasurement m = measure_dynamics(out, baseline, sig);

  // Error budget of a measurement window: e = filtered drift + rounding at the signal's size
  // (each step's rounding, <= 2^-22 relative for the C3x and the input words, adds up through the
  // closed loop to at most (G + 1) 2^-22 max|z|) + the transient left (1e-9 of the jump that
  // started it, times G).
  const double g = error_gain(cl);
  auto budget = [&](std::size_t from, std::size_t to, double jump) {
    const double rounding = (g + 1.0) * std::ldexp(1.0, -22) * (max_abs(z, from, to) + 1.0);
    return std::pair{rms(noise, from, to) + rounding + 1e-9 * jump * g,
                     max_abs(noise, from, to) + rounding + 1e-9 * jump * g};
  };

  const dsp::filter::StepFigures fig = dsp::filter::step_figures(cl);
  const double dc = dsp::filter::dc_gain(cl);
  const Segment& cs = sig.segments[1];
  const Segment& ss = sig.segments[2];
  std::printf("%-14s %-9s dc %.7f (cf %.7f, diff %+.1e, board gain's cf %+.1e)  rise %.5f s (%+.4f T)  settle %.5f s (%+.4f T)  "
              "delay %.5f s (%+.4f T)  overshoot %.4f (%+.1e)\n",
              design.name, variant == Variant::reference ? "reference" : "c3x", m.dc_gain, dc, m.dc_gain - dc,
              dsp::filter::dc_gain(board_cl) - dc,
              m.step.rise_time_s, (m.step.rise_time_s - fig.rise_time_s) / kTs, m.step.settling_time_s,
              (m.step.settling_time_s - fig.settling_time_s) / kTs, m.step.group_delay_s,
              (m.step.group_delay_s - dsp::filter::group_delay_low_s(cl)) / kTs, m.step.overshoot,
              m.step.overshoot - fig.overshoot);

  // DC gain within 1e-3 (issue #9), and within the window's mean error over the level plus the
  // board's own gain offset.
  EXPECT_NEAR(m.dc_gain, dc, 1e-3);
  EXPECT_NEAR(m.dc_gain, dc,
              budget(cs.measure_begin, cs.end, 30.0).second / 30.0 + std::abs(dsp::filter::dc_gain(board_cl) - dc));
  // Step figures within one sample period (issue #9).
  EXPECT_NEAR(m.step.rise_time_s, fig.rise_time_s, kTs);
  EXPECT_NEAR(m.step.settling_time_s, fig.settling_time_s, kTs);
  EXPECT_NEAR(m.step.group_delay_s, dsp::filter::group_delay_low_s(cl), kTs);
  // Overshoot: v is off by at most 2 max|e| / |step response| (both levels and the sample).
  const double step_size = std::abs(dc * 50.0);
  EXPECT_NEAR(m.step.overshoot, fig.overshoot, 3.0 * budget(cs.begin, ss.end, 80.0).second / step_size);

  // Gain and phase: over whole periods |H_meas - H| <= 2 rms(e) / A (Cauchy-Schwarz on the
  // least-squares projection; 10 % margin as the periods are rounded to whole samples).
  ASSERT_EQ(m.sines.size(), plan.sine_hz.size());
  std::vector<double> f_grid, g_closed;
  double worst_h = 0;
  for (std::size_t i = 0; i < m.sines.size(); ++i) {
    const SineMeasurement& s = m.sines[i];
    const Segment& seg = sig.segments[3 + i];
    const std::complex<double> h = dsp::filter::frequency_response(cl, s.frequency_hz);
    const double tol = 2.2 * budget(seg.end - s.samples, seg.end, 90.0).first / plan.sine_amplitude +
                       std::abs(dsp::filter::frequency_response(board_cl, s.frequency_hz) - h);
    const double dh = std::abs(std::polar(s.gain, s.phase_rad) - h);
    worst_h = std::max(worst_h, dh);
    EXPECT_LE(dh, tol) << s.frequency_hz << " Hz";
    EXPECT_NEAR(s.gain, std::abs(h), tol) << s.frequency_hz << " Hz";
    EXPECT_LE(std::abs(std::remainder(s.phase_rad - std::arg(h), 2 * std::numbers::pi)),
              std::asin(std::min(1.0, tol / std::abs(h))) + 1e-12)
        << s.frequency_hz << " Hz";
    f_grid.push_back(s.frequency_hz);
    g_closed.push_back(std::abs(h));
  }
  std::printf("%-14s %-9s worst |H_meas - H| %.1e over %zu frequencies\n", design.name,
              variant == Variant::reference ? "reference" : "c3x", worst_h, m.sines.size());

  // Bandwidth: (1) the measurement equals the closed form interpolated on the same grid to the
  // measurement noise; (2) that interpolation is within the stated accuracy of the exact -3 dB
  // frequency, kappa from the closed form over the bracket.
  const dsp::filter::Bandwidth exact = dsp::filter::bandwidth_3db(cl);
  const BandwidthEstimate on_grid = bandwidth_from_gains(f_grid, g_closed, dc);
  EXPECT_EQ(m.bandwidth.bracket, on_grid.bracket);
  if (on_grid.bracket == BandwidthEstimate::Bracket::within) {
    ASSERT_TRUE(exact.reached);
    // dB error of a gain <= 8.7 |dH| / |H| at both ends; the crossing moves by that over the slope.
    std::size_t i = 0;
    while (g_closed[i] > std::abs(dc) / std::sqrt(2.0)) ++i;
    const double seg_slope = std::abs(20.0 * std::log10(g_closed[i] / g_closed[i - 1])) / std::log(grid_ratio);
    const double noise_shift = 2.0 * 8.69 * worst_h / (std::abs(dc) / std::sqrt(2.0)) / seg_slope;
    EXPECT_LE(std::abs(std::log(m.bandwidth.hz / on_grid.hz)), noise_shift + 1e-12);
    // kappa = max |g''| / min |g'| over the bracket, g in dB against ln f, by finite differences.
    const double x0 = std::log(f_grid[i - 1]), x1 = std::log(f_grid[i]);
    double max_g2 = 0, min_g1 = INFINITY;
    auto gdb = [&](double x) { return 20.0 * std::log10(dsp::filter::gain(cl, std::exp(x))); };
    for (int j = 0; j <= 100; ++j) {
      const double x = x0 + (x1 - x0) * j / 100.0, e = 1e-4;
      max_g2 = std::max(max_g2, std::abs(gdb(x + e) - 2 * gdb(x) + gdb(x - e)) / (e * e));
      min_g1 = std::min(min_g1, std::abs(gdb(x + e) - gdb(x - e)) / (2 * e));
    }
    const double kappa = max_g2 / min_g1;
    const double acc = bandwidth_interpolation_accuracy(grid_ratio, kappa);
    std::printf("%-14s %-9s bandwidth %.5f Hz (grid interpolation of closed form %.5f, exact %.5f, "
                "kappa %.2f, stated accuracy %.2f %%)\n",
                design.name, variant == Variant::reference ? "reference" : "c3x", m.bandwidth.hz, on_grid.hz,
                exact.hz, kappa, 100 * acc);
    EXPECT_LE(std::abs(std::log(on_grid.hz / exact.hz)), std::log1p(acc) + 1e-12);
    EXPECT_LE(std::abs(std::log(m.bandwidth.hz / exact.hz)), std::log1p(acc) + noise_shift + 1e-12);
  } else {
    std::printf("%-14s %-9s bandwidth outside the grid (exact %.5f Hz, reached %d)\n", design.name,
                variant == Variant::reference ? "reference" : "c3x", exact.hz, exact.reached);
  }
}

const Design kDesigns[] = {
    {"paper_rq1", Form::paper, 1.0},
    {"paper_rq10", Form::paper, 10.0},
    {"paper_rq100", Form::paper, 100.0},
    {"paper_rq100_tr", Form::paper, 100.0, -2e-6},
    {"arma21_rq10", Form::arma, 10.0},
    {"steady21_rq10", Form::steady, 10.0},
};

INSTANTIATE_TEST_SUITE_P(Designs, DynamicsEndToEnd,
                         ::testing::Combine(::testing::ValuesIn(kDesigns),
                                            ::testing::Values(Variant::reference, Variant::c3x)),
                         [](const auto& info) {
                           return std::string(std::get<0>(info.param).name) +
                                  (std::get<1>(info.param) == Variant::reference ? "_reference" : "_c3x");
                         });

}  // namespace

namespace {

// A board that sends each output one sample late (issue #9's `stale` defect) must read one sample
// more delay and settling, the same rise and DC gain: the kernels resolve it to far better than the
// one-sample tolerance, so a scorer can set its delay limit at a fraction of a sample.
TEST(DynamicsEndToEndDefects, StaleOutputReadsOneSampleLater) {
  const dsp::filter::FilterDesign d = dsp::filter::design_filter(model_of({"paper_rq100", Form::paper, 100.0}));
  const dsp::filter::ClosedLoop cl = dsp::filter::closed_loop(d, kTs);
  DynamicsPlan plan;
  plan.lead_in_s = 5;
  plan.constant_rate = 30;
  plan.step_rate = 80;
  plan.constant_s = plan.step_s = 8;
  plan.constant_settle_s = 3;
  plan.sine_hz = {0.5, 2.0};
  plan.sine_settle_s = 3;
  const TestSignal sig = make_test_signal(plan);
  SynthSpec spec = paper_synth_spec(kRate);
  const std::vector<double> drift = synthesize(spec, sig.rate.size(), 5);
  std::vector<double> z(drift.size());
  for (std::size_t k = 0; k < z.size(); ++k) z[k] = drift[k] + sig.rate[k];
  const std::vector<double> good = run_filter(d, Variant::c3x, z);
  std::vector<double> stale(good.size(), kPaperBias);
  for (std::size_t k = 1; k < good.size(); ++k) stale[k] = good[k - 1];
  const std::vector<double> base(good.size(), kPaperBias);
  const DynamicsMeasurement g = measure_dynamics(good, base, sig), s = measure_dynamics(stale, base, sig);
  EXPECT_NEAR(g.step.group_delay_s, dsp::filter::group_delay_low_s(cl), 0.01 * kTs);
  EXPECT_NEAR(s.step.group_delay_s - g.step.group_delay_s, kTs, 0.01 * kTs);
  EXPECT_NEAR(s.step.settling_time_s - g.step.settling_time_s, kTs, 0.01 * kTs);
  EXPECT_NEAR(s.step.rise_time_s, g.step.rise_time_s, 0.01 * kTs);
  EXPECT_NEAR(s.dc_gain, g.dc_gain, 1e-6);
  for (std::size_t i = 0; i < s.sines.size(); ++i)
    EXPECT_NEAR(s.sines[i].phase_rad - g.sines[i].phase_rad, -2 * std::numbers::pi * s.sines[i].frequency_hz * kTs, 1e-5);
}

}  // namespace
