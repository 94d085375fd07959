// Closed-form dynamic response of the configured filter (kf_response.hpp) against two independent
// references:
//  (1) scipy.signal on the same T and K (tests/filter/kf_response_scipy.py): run live with
//      Debian's /usr/bin/python3 where scipy is installed, and always against the figures that
//      script printed for these designs, stored below with the command that produced them;
//  (2) the double reference filter (ReferenceFilter, kf_core.c) run in the time domain once its
//      covariance recursion has converged: a step and sines, fitted here by least squares.
// Plus the findings of issue #9 for the paper form at R/Q = 100.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include <Eigen/Dense>

#include "kf_response.hpp"
#include "kf_test_support.hpp"

namespace {

using namespace dsp::filter;

constexpr double kDt = 0.01;  // 100 Hz, the paper's rate

struct Case {
  const char* name;
  ModelCoefficients model;
};

ModelCoefficients model_of(Form form, std::vector<double> phi, std::vector<double> theta, double r_over_q) {
  ModelCoefficients m;
  m.form = form;
  m.phi = std::move(phi);
  m.theta = std::move(theta);
  m.sigma2 = 4e-7;
  m.r = r_over_q * m.sigma2;
  m.dt_s = kDt;
  return m;
}

std::vector<Case> cases() {
  return {
      {"paper_rq1", kf_test::paper_model(Form::paper, 1.0)},
      {"paper_rq10", kf_test::paper_model(Form::paper, 10.0)},
      {"paper_rq100", kf_test::paper_model(Form::paper, 100.0)},
      {"paper_rq1e-6", kf_test::paper_model(Form::paper, 1e-6)},
      {"arma21_rq10", kf_test::paper_model(Form::arma, 10.0)},
      {"steady21_rq10", kf_test::paper_model(Form::steady, 10.0)},
      {"ar1_rq10", model_of(Form::paper, {0.9}, {}, 10.0)},
      {"arma33_rq10", model_of(Form::arma, {1.2, -0.5, 0.1}, {0.4, 0.2, 0.1}, 10.0)},
  };
}

const std::vector<double> kFreqs = {0.01, 0.1, 1.0, 5.0, 20.0, 49.0};

std::string g17(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

// The gain the board holds (as closed_loop picks it), for the script.
StateVector board_gain(const FilterDesign& d) {
  const ClosedLoop cl = closed_loop(d, kDt);
  return cl.k.head(d.n);
}

std::string scipy_args(const FilterDesign& d) {
  std::ostringstream s;
  s << "--dt " << g17(kDt) << " --n " << d.n << " --T";
  for (unsigned i = 0; i < d.n; ++i)
    for (unsigned j = 0; j < d.n; ++j) s << ' ' << g17(d.transition(i, j));
  s << " --K";
  const StateVector k = board_gain(d);
  for (unsigned i = 0; i < d.n; ++i) s << ' ' << g17(k(i));
  s << " --freqs";
  for (double f : kFreqs) s << ' ' << g17(f);
  return s.str();
}

// "key v1 v2 ..." lines; repeated keys (freq) are appended.
using Figures = std::map<std::string, std::vector<std::vector<double>>>;
Figures parse(const std::string& text) {
  Figures out;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    std::string key;
    if (!(ls >> key)) continue;
    std::vector<double> v;
    std::string tok;
    while (ls >> tok) v.push_back(std::stod(tok));
    out[key].push_back(v);
  }
  return out;
}

// Figures printed by: /usr/bin/python3 tests/filter/kf_response_scipy.py <the stored args>
// (Debian bookworm, scipy 1.10.1). The args line is the design the figures belong to.
struct Stored {
  const char* args;
  const char* figures;
};
#include "kf_response_scipy_figures.inc"

bool scipy_available() {
  static const bool ok = [] {
    FILE* p = popen("/usr/bin/python3 -c 'import scipy.signal, scipy.optimize' 2>/dev/null", "r");
    if (!p) return false;
    return pclose(p) == 0;
  }();
  return ok;
}

// Runs the script once over several designs (one argument line each); one output per design.
std::vector<std::string> run_scipy(const std::vector<std::string>& arg_lines) {
  const std::filesystem::path list =
      std::filesystem::temp_directory_path() / ("kf_response_scipy_" + std::to_string(getpid()) + ".txt");
  {
    std::ofstream f(list);
    for (const std::string& a : arg_lines) f << a << "\n";
    if (!f) throw std::runtime_error("cannot write " + list.string());
  }
  const std::string cmd =
      "/usr/bin/python3 " RIG_SOURCE_DIR "/tests/filter/kf_response_scipy.py --batch '" + list.string() + "'";
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) throw std::runtime_error("popen failed: " + cmd);
  std::string out;
  char buf[4096];
  std::size_t got;
  while ((got = std::fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, got);
  const int rc = pclose(p);
  std::filesystem::remove(list);
  if (rc != 0) throw std::runtime_error("scipy script failed (status " + std::to_string(rc) + "): " + cmd);
  std::vector<std::string> blocks(1);
  std::istringstream in(out);
  std::string line;
  while (std::getline(in, line)) {
    if (line == "end")
      blocks.emplace_back();
    else
      blocks.back() += line + "\n";
  }
  blocks.pop_back();  // after the last "end"
  return blocks;
}

// Compares the closed form with one set of scipy figures.
void expect_matches_scipy(const FilterDesign& d, const Figures& fig) {
  const ClosedLoop cl = closed_loop(d, kDt);
  const double dc = dc_gain(cl);
  ASSERT_EQ(fig.count("dc"), 1u);
  EXPECT_NEAR(dc, fig.at("dc")[0][0], 1e-11 * std::abs(dc) + 1e-15);

  // Transfer function: scipy's ss2tf numerator is in powers of z with degree n (H = num / den);
  // ours is in z^-1 with n coefficients: the same list, scipy's with a trailing zero.
  const TransferFunction tf = transfer_function(cl);
  const auto& b = fig.at("b")[0];
  const auto& a = fig.at("a")[0];
  ASSERT_EQ(a.size(), tf.a.size());
  ASSERT_EQ(b.size(), tf.b.size() + 1);
  for (std::size_t i = 0; i < tf.a.size(); ++i) EXPECT_NEAR(tf.a[i], a[i], 1e-12) << "a" << i;
  for (std::size_t i = 0; i < tf.b.size(); ++i) EXPECT_NEAR(tf.b[i], b[i], 1e-12) << "b" << i;
  EXPECT_NEAR(b.back(), 0.0, 1e-12);

  const auto& freq = fig.at("freq");
  ASSERT_EQ(freq.size(), kFreqs.size());
  for (const auto& row : freq) {
    const double f = row[0];
    SCOPED_TRACE("f = " + g17(f) + " Hz");
    EXPECT_NEAR(gain(cl, f), row[1], 1e-11);
    EXPECT_NEAR(phase_rad(cl, f), row[2], 1e-10);
    // scipy's group_delay is a polynomial-ratio formula: accurate to ~1e-9 relative here.
    EXPECT_NEAR(group_delay_s(cl, f), row[3], 1e-9 * (std::abs(row[3]) + kDt));
  }
  EXPECT_NEAR(group_delay_low_s(cl), fig.at("group_delay_low")[0][0], 1e-9 * kDt);

  const auto& bw = fig.at("bandwidth")[0];
  const Bandwidth ours = bandwidth_3db(cl);
  EXPECT_EQ(ours.reached, bw[1] != 0.0);
  EXPECT_NEAR(ours.hz, bw[0], 1e-9 * bw[0]);

  const StepFigures st = step_figures(cl);
  const auto& sp = fig.at("step")[0];
  EXPECT_NEAR(st.final_value, dc, 1e-15);
  EXPECT_NEAR(st.rise_time_s, sp[0], 1e-9 * kDt);
  EXPECT_NEAR(st.settling_time_s, sp[1], 1e-9 * kDt);
  EXPECT_NEAR(st.overshoot, sp[2], 1e-9);
  const auto& head = fig.at("step_head")[0];
  const std::vector<double> s = step_response(cl, head.size());
  for (std::size_t i = 0; i < head.size(); ++i) EXPECT_NEAR(s[i], head[i], 1e-13) << "s(" << i << ")";
}

TEST(KfResponse, MatchesStoredScipyFigures) {
  ASSERT_EQ(std::size(kStoredScipy), cases().size());
  std::size_t i = 0;
  for (const Case& c : cases()) {
    SCOPED_TRACE(c.name);
    const FilterDesign d = design_filter(c.model);
    // The figures belong to the design they were computed from: the args must still be ours
    // (to 1e-12; regenerate with the command above kf_response_scipy_figures.inc if not).
    std::istringstream want(kStoredScipy[i].args), have(scipy_args(d));
    std::string tw, th;
    while (want >> tw && have >> th) {
      if (tw.rfind("--", 0) == 0) {
        ASSERT_EQ(tw, th);
        continue;
      }
      ASSERT_NEAR(std::stod(tw), std::stod(th), 1e-12 * std::abs(std::stod(tw)) + 1e-300) << "stored design changed";
    }
    expect_matches_scipy(d, parse(kStoredScipy[i].figures));
    ++i;
  }
}

TEST(KfResponse, MatchesLiveScipy) {
  if (!scipy_available()) GTEST_SKIP() << "/usr/bin/python3 with scipy not available (stored figures still checked)";
  std::vector<FilterDesign> designs;
  std::vector<std::string> args;
  for (const Case& c : cases()) {
    designs.push_back(design_filter(c.model));
    args.push_back(scipy_args(designs.back()));
    std::cout << "scipy args " << c.name << ": " << args.back() << "\n";
  }
  const std::vector<std::string> out = run_scipy(args);
  ASSERT_EQ(out.size(), designs.size());
  for (std::size_t i = 0; i < designs.size(); ++i) {
    SCOPED_TRACE(cases()[i].name);
    expect_matches_scipy(designs[i], parse(out[i]));
  }
}

// Second method: the reference filter in the time domain, after its covariance has converged.
TEST(KfResponse, ReferenceFilterStepEqualsClosedForm) {
  for (const Case& c : cases()) {
    SCOPED_TRACE(c.name);
    const FilterDesign d = design_filter(c.model);
    const ClosedLoop cl = closed_loop(d, kDt);
    // The board's recursion is the design's Riccati iteration: converged after as many samples.
    const std::size_t lead = static_cast<std::size_t>(d.riccati_iterations) + 10;
    const StepFigures fig = step_figures(cl);
    const std::size_t len = fig.horizon + 10;
    const double height = 16.0;  // exact in a C3x word
    std::vector<double> in(lead + len, 0.0);
    for (std::size_t k = lead; k < in.size(); ++k) in[k] = height;
    ReferenceFilter ref(d.config);
    const std::vector<double> out = ref.run(kf_test::to_words(in));
    const std::vector<double> s = step_response(cl, len);
    double worst = 0.0;
    for (std::size_t j = 0; j < len; ++j) worst = std::max(worst, std::abs(out[lead + j] / height - s[j]));
    // The converged board gain equals the design's to ~1e-13; the rest is double rounding.
    EXPECT_LE(worst, 1e-10 * std::max(1.0, std::abs(fig.final_value) + fig.overshoot)) << "worst " << worst;
    // And the reference's converged gain is the one the closed form uses.
    const kf_snapshot snap = ref.snapshot();
    for (unsigned i = 0; i < d.n; ++i) EXPECT_NEAR(snap.k[i], cl.k(i), 1e-12) << "K" << i;
  }
}

// Least-squares fit y ~ a sin(w k) + b cos(w k) + c over [from, to): complex amplitude b - j a
// (so that the sinusoid is Re(C e^{j w k})).
std::complex<double> fit_sine(const std::vector<double>& y, std::size_t from, std::size_t to, double w) {
  Eigen::MatrixXd x(static_cast<Eigen::Index>(to - from), 3);
  Eigen::VectorXd v(x.rows());
  for (std::size_t k = from; k < to; ++k) {
    const auto r = static_cast<Eigen::Index>(k - from);
    x(r, 0) = std::sin(w * static_cast<double>(k));
    x(r, 1) = std::cos(w * static_cast<double>(k));
    x(r, 2) = 1.0;
    v(r) = y[k];
  }
  const Eigen::Vector3d p = x.colPivHouseholderQr().solve(v);
  return {p(1), -p(0)};
}

TEST(KfResponse, ReferenceFilterSineEqualsFrequencyResponse) {
  for (const Case& c : cases()) {
    SCOPED_TRACE(c.name);
    const FilterDesign d = design_filter(c.model);
    const ClosedLoop cl = closed_loop(d, kDt);
    const std::size_t lead = static_cast<std::size_t>(d.riccati_iterations) + 10;
    // Transient of the sine's start below 1e-12 of the state it excites.
    const std::size_t settle = transient_samples(cl, 1e-12);
    for (double f : {0.1, 1.0, 7.0, 31.0}) {
      SCOPED_TRACE("f = " + g17(f));
      const double w = 2.0 * std::numbers::pi * f * kDt;
      const double amp = 20.0;
      const std::size_t periods = std::max<std::size_t>(4, static_cast<std::size_t>(4 * f));
      const std::size_t fit_len = static_cast<std::size_t>(std::llround(static_cast<double>(periods) / (f * kDt)));
      std::vector<double> in(lead + settle + fit_len, 0.0);
      for (std::size_t k = lead; k < in.size(); ++k) in[k] = amp * std::sin(w * static_cast<double>(k));
      const std::vector<std::uint32_t> words = kf_test::to_words(in);
      ReferenceFilter ref(d.config);
      const std::vector<double> out = ref.run(words);
      // Fit the input as the board received it (C3x words) too: H = C_out / C_in.
      const std::vector<double> in_q = kf_test::to_values(words);
      const std::size_t from = lead + settle, to = in.size();
      const std::complex<double> h_meas = fit_sine(out, from, to, w) / fit_sine(in_q, from, to, w);
      const std::complex<double> h = frequency_response(cl, f);
      // The input words err by <= 2^-23 relative (C3x rounding): the output by at most
      // sum |h(k)| 2^-23 amp; a sine fit over whole periods moves C by at most 2 rms(error).
      double l1 = 0.0;
      for (double v : impulse_response(cl, settle)) l1 += std::abs(v);
      const double tol = 2.0 * l1 * std::ldexp(1.0, -23) + 1e-10;
      EXPECT_LE(std::abs(h_meas - h), tol) << "measured " << h_meas << " closed form " << h;
    }
  }
}

TEST(KfResponse, ImpulseMomentsGiveDcGainAndLowFrequencyDelay) {
  for (const Case& c : cases()) {
    SCOPED_TRACE(c.name);
    const ClosedLoop cl = closed_loop(design_filter(c.model), kDt);
    const std::vector<double> h = impulse_response(cl, transient_samples(cl, 1e-16) + 1);
    long double m0 = 0, m1 = 0;
    for (std::size_t k = 0; k < h.size(); ++k) {
      m0 += h[k];
      m1 += static_cast<long double>(k) * h[k];
    }
    EXPECT_NEAR(static_cast<double>(m0), dc_gain(cl), 1e-12);
    EXPECT_NEAR(static_cast<double>(m1 / m0) * kDt, group_delay_low_s(cl), 1e-9);
    // group_delay_s at a frequency tends to the limit.
    EXPECT_NEAR(group_delay_s(cl, 1e-7), group_delay_low_s(cl), 1e-9);
    // The transfer function evaluates to the resolvent form.
    const TransferFunction tf = transfer_function(cl);
    for (double f : {0.0, 0.3, 12.0}) {
      const std::complex<double> zi = std::polar(1.0, -2.0 * std::numbers::pi * f * kDt);
      std::complex<double> num = 0, den = 0, p = 1;
      for (std::size_t i = 0; i < tf.a.size(); ++i, p *= zi) {
        if (i < tf.b.size()) num += tf.b[i] * p;
        den += tf.a[i] * p;
      }
      EXPECT_LT(std::abs(num / den - frequency_response(cl, f)), 1e-12) << "f " << f;
    }
  }
}

TEST(KfResponse, BandwidthIsWhereGainFallsBy3dB) {
  for (const Case& c : cases()) {
    SCOPED_TRACE(c.name);
    const ClosedLoop cl = closed_loop(design_filter(c.model), kDt);
    const Bandwidth bw = bandwidth_3db(cl);
    const double level = std::abs(dc_gain(cl)) / std::sqrt(2.0);
    if (!bw.reached) {
      EXPECT_DOUBLE_EQ(bw.hz, 0.5 / kDt);
      for (int i = 0; i <= 5000; ++i) EXPECT_GT(gain(cl, 50.0 * i / 5000), level);
      continue;
    }
    EXPECT_NEAR(gain(cl, bw.hz), level, 1e-9 * level);
    for (int i = 0; i < 1000; ++i) EXPECT_GT(gain(cl, bw.hz * i / 1000), level * (1 - 1e-9));
  }
  // No filtering (R/Q = 1e-6): flat to Nyquist.
  EXPECT_FALSE(bandwidth_3db(closed_loop(design_filter(kf_test::paper_model(Form::paper, 1e-6)), kDt)).reached);
}

// Issue #9's figures for the published filter at R/Q = 100 (100 Hz).
TEST(KfResponse, PaperFormAtRq100UnderReadsAndLags) {
  const ClosedLoop cl = closed_loop(design_filter(kf_test::paper_model(Form::paper, 100.0)), kDt);
  const double dc = dc_gain(cl);
  EXPECT_NEAR(dc, 0.8213, 5e-4);                   // under-reads a constant rate by 17.9 %
  EXPECT_NEAR(group_delay_low_s(cl), 0.08826, 1e-4);  // 8.8 samples
  const StepFigures st = step_figures(cl);
  // Interpolated 10-90 % rise: 0.2047 s. The quoted "0.21 s" counts whole samples: the first
  // sample at or above 10 % is s(0), the first at or above 90 % is s(21).
  EXPECT_NEAR(st.rise_time_s, 0.2047, 5e-4);
  const std::vector<double> s = step_response(cl, 100);
  std::size_t i10 = 0, i90 = 0;
  while (s[i10] < 0.1 * dc) ++i10;
  while (s[i90] < 0.9 * dc) ++i90;
  EXPECT_EQ(i10, 0u);
  EXPECT_EQ(i90, 21u);
  EXPECT_NEAR(st.settling_time_s, 0.3545, 5e-4);
  EXPECT_EQ(st.overshoot, 0.0);  // monotone: real poles 0.898 and 0.043
  EXPECT_NEAR(bandwidth_3db(cl).hz, 1.7108, 5e-4);
}

TEST(KfResponse, RejectsBadInput) {
  const FilterDesign d = design_filter(kf_test::paper_model(Form::paper, 10.0));
  EXPECT_THROW(closed_loop(d, 0.0), std::invalid_argument);
  EXPECT_THROW(closed_loop(d, NAN), std::invalid_argument);
  EXPECT_THROW(closed_loop(StateMatrix::Identity(2, 2), StateVector::Zero(3), kDt), std::invalid_argument);
  const ClosedLoop cl = closed_loop(d, kDt);
  EXPECT_THROW(gain(cl, INFINITY), std::invalid_argument);
  EXPECT_THROW(transient_samples(cl, 0.0), std::invalid_argument);
  // An unstable loop is refused, not iterated forever.
  ClosedLoop bad = cl;
  bad.f(0, 0) = 1.0;
  bad.f(0, 1) = 0.0;
  EXPECT_THROW(transient_samples(bad, 1e-9, 10000), std::domain_error);
  EXPECT_THROW(step_figures(bad), std::domain_error);
}

}  // namespace
