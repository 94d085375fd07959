// Allan deviation against published tables (NIST SP 1065 / Riley's test suite) and closed forms.
#include <cmath>
#include <array>
#include <cstdint>
#include <fstream>
#include <span>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "rig/analysis/allan.hpp"
#include "rig/analysis/rng.hpp"

namespace ra = rig::analysis;

namespace {

// NIST SP 1065 section 12.x / Riley "The Calculation of Time Domain Frequency Stability": 1000
// frequency values from the prime-modulus LCG n(i+1) = 16807 n(i) mod 2147483647, n(0) = 1234567890,
// y = n / 2147483647 (n(0) is the first value).
std::vector<double> nist_1000_point() {
  std::vector<double> y;
  std::uint64_t n = 1234567890;
  for (int i = 0; i < 1000; ++i) {
    y.push_back(static_cast<double>(n) / 2147483647.0);
    n = (16807 * n) % 2147483647;
  }
  return y;
}

// NBS 14 data set (SP 1065 Table 31 / Riley Table I): 9 frequency values.
const std::vector<double> kNbs14 = {892, 809, 823, 798, 671, 644, 883, 903, 677};

// Half a unit in the last published digit of a value printed with `digits` significant digits.
double half_ulp(double published, int digits) {
  return 0.5 * std::pow(10.0, std::floor(std::log10(std::abs(published))) - (digits - 1));
}

}  // namespace

TEST(Allan, Nist1000PointOverlappingTable) {
  const auto y = nist_1000_point();
  // SP 1065 p. 108 (Riley Table III): overlapping ADEV at tau = 1, 10, 100, 7 significant digits.
  const std::size_t m[] = {1, 10, 100};
  const double oadev[] = {2.922319e-01, 9.159953e-02, 3.241343e-02};
  for (int i = 0; i < 3; ++i)
    EXPECT_NEAR(std::sqrt(ra::overlapping_allan_variance(y, m[i])), oadev[i], half_ulp(oadev[i], 7)) << "m=" << m[i];
  const auto curve = ra::allan_deviation(y, 1.0, m);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(curve.points[i].adev, oadev[i], half_ulp(oadev[i], 7));
    EXPECT_DOUBLE_EQ(curve.points[i].tau_s, static_cast<double>(m[i]));
    EXPECT_EQ(curve.points[i].n_terms, 1000 - 2 * m[i] + 1);
  }
}

TEST(Allan, Nist1000PointNonOverlappingTable) {
  const auto y = nist_1000_point();
  const std::size_t m[] = {1, 10, 100};
  const double adev[] = {2.922319e-01, 9.965736e-02, 3.897804e-02};
  for (int i = 0; i < 3; ++i)
    EXPECT_NEAR(std::sqrt(ra::nonoverlapping_allan_variance(y, m[i])), adev[i], half_ulp(adev[i], 7)) << "m=" << m[i];
}

TEST(Allan, Nbs14Table) {
  // Riley Table I: ADEV(1) = 91.22945, ADEV(2) = 115.8082, overlapping ADEV(2) = 85.95287.
  EXPECT_NEAR(std::sqrt(ra::overlapping_allan_variance(kNbs14, 1)), 91.22945, half_ulp(91.22945, 7));
  EXPECT_NEAR(std::sqrt(ra::nonoverlapping_allan_variance(kNbs14, 1)), 91.22945, half_ulp(91.22945, 7));
  EXPECT_NEAR(std::sqrt(ra::nonoverlapping_allan_variance(kNbs14, 2)), 115.8082, half_ulp(115.8082, 7));
  EXPECT_NEAR(std::sqrt(ra::overlapping_allan_variance(kNbs14, 2)), 85.95287, half_ulp(85.95287, 7));
}

TEST(Allan, LinearRampIsSlopeTauOverRootTwo) {
  // y(t) = a t: adjacent tau-averages differ by exactly a tau, so ADEV = a tau / sqrt(2) at every tau.
  const double rate_hz = 50.0, a = 0.37;
  std::vector<double> y(20000);
  for (std::size_t i = 0; i < y.size(); ++i) y[i] = a * static_cast<double>(i) / rate_hz;
  const std::size_t m[] = {1, 3, 64, 1000, 10000};
  const auto curve = ra::allan_deviation(y, rate_hz, m);
  for (const auto& p : curve.points) {
    const double expect = a * p.tau_s / std::sqrt(2.0);
    EXPECT_NEAR(p.adev, expect, 1e-10 * expect) << "m=" << p.m;
  }
}

TEST(Allan, WhiteNoiseFallsAsOneOverRootM) {
  // White noise of standard deviation s: ADEV(m) = s / sqrt(m). Tolerance: the 99.9 % chi-square
  // interval from the white-FM EDF (fixed seed: deterministic).
  const double s = 2.0;
  ra::NormalGenerator gen(20261214);
  std::vector<double> y(200000);
  for (auto& v : y) v = 5.0 + s * gen.normal();
  const auto factors = ra::allan_factors(y.size(), ra::TauSpacing::kOctave);
  const auto curve = ra::allan_deviation(y, 10.0, factors, 0.999);
  ASSERT_EQ(curve.points.size(), factors.size());
  for (const auto& p : curve.points) {
    const double expect = s / std::sqrt(static_cast<double>(p.m));
    EXPECT_LE(p.lo, expect) << "m=" << p.m;
    EXPECT_GE(p.hi, expect) << "m=" << p.m;
    EXPECT_LT(p.lo, p.adev);
    EXPECT_GT(p.hi, p.adev);
  }
  // Angle random walk: ADEV(tau) = s / sqrt(rate tau)  =>  N = s / sqrt(rate_hz).
  const auto terms = ra::read_noise_terms(curve);
  ASSERT_TRUE(terms.arw.found);
  EXPECT_NEAR(terms.arw.value, s / std::sqrt(10.0), 0.02 * s / std::sqrt(10.0));
  EXPECT_FALSE(terms.rrw.found);
  EXPECT_FALSE(terms.bias_instability.found);  // still falling at the last octave
}

TEST(Allan, OffsetCostsNoPrecision) {
  // A constant offset leaves every second difference unchanged (the gyro bias of a static record).
  ra::NormalGenerator gen(7);
  std::vector<double> y(100000), shifted(y.size());
  for (std::size_t i = 0; i < y.size(); ++i) {
    y[i] = 1e-3 * gen.normal();
    shifted[i] = y[i] + 1.0e4;
  }
  for (std::size_t m : {1u, 16u, 1024u}) {
    const double a = std::sqrt(ra::overlapping_allan_variance(y, m));
    const double b = std::sqrt(ra::overlapping_allan_variance(shifted, m));
    // 1e4 carries 1e4 / 1e-3 = 1e7 times the noise: the inputs themselves are rounded at
    // ~1e-12 relative to the noise, so agreement to 1e-9 shows the kernel adds nothing worse.
    EXPECT_NEAR(b, a, 1e-9 * a) << "m=" << m;
  }
}

TEST(Allan, RateRandomWalkReadOff) {
  // White rate noise (ARW N) plus a random walk of the rate (RRW K): ADEV^2 = N^2/tau + K^2 tau/3.
  const double rate_hz = 100.0, n_arw = 0.02, k_rrw = 2e-4;
  const double dt = 1.0 / rate_hz;
  ra::NormalGenerator gen(99);
  std::vector<double> y(400000);
  double walk = 0.0;
  for (auto& v : y) {
    walk += k_rrw * std::sqrt(dt) * gen.normal();
    v = walk + n_arw / std::sqrt(dt) * gen.normal();
  }
  const auto factors = ra::allan_factors(y.size(), ra::TauSpacing::kOctave);
  const auto curve = ra::allan_deviation(y, rate_hz, factors);
  const auto terms = ra::read_noise_terms(curve);
  ASSERT_TRUE(terms.arw.found);
  ASSERT_TRUE(terms.rrw.found);
  ASSERT_TRUE(terms.bias_instability.found);
  EXPECT_NEAR(terms.arw.value, n_arw, 0.05 * n_arw);
  // The +1/2 region sits in the last octaves (few degrees of freedom) and the curve bends into it
  // from the minimum: the slope-line reading is good to a few tens of percent.
  EXPECT_NEAR(terms.rrw.value, k_rrw, 0.4 * k_rrw);
  const auto& pmin = curve.points[terms.bias_instability.point];
  EXPECT_DOUBLE_EQ(terms.bias_instability.value, pmin.adev / ra::kBiasInstabilityFactor);
  for (const auto& p : curve.points)
    if (p.edf >= 2.0) {
      EXPECT_GE(p.adev, pmin.adev);
    }
}

TEST(Allan, FactorSets) {
  EXPECT_EQ(ra::allan_factors(20, ra::TauSpacing::kOctave), (std::vector<std::size_t>{1, 2, 4, 8}));
  EXPECT_EQ(ra::allan_factors(1000, ra::TauSpacing::kDecade),
            (std::vector<std::size_t>{1, 2, 4, 10, 20, 40, 100, 200, 400}));
  EXPECT_EQ(ra::allan_factors(9, ra::TauSpacing::kAll), (std::vector<std::size_t>{1, 2, 3, 4}));
  EXPECT_THROW(ra::allan_factors(ra::kAllMaxSamples + 1, ra::TauSpacing::kAll), std::invalid_argument);
  EXPECT_THROW(ra::allan_factors(1, ra::TauSpacing::kOctave), std::invalid_argument);
}

TEST(Allan, RejectsBadInput) {
  const std::vector<double> y = {1, 2, 3, 4};
  EXPECT_THROW(ra::overlapping_allan_variance(y, 3), std::invalid_argument);
  EXPECT_THROW(ra::overlapping_allan_variance(y, 0), std::invalid_argument);
  const std::size_t m[] = {1};
  EXPECT_THROW(ra::allan_deviation(y, 0.0, m), std::invalid_argument);
  const std::vector<double> bad = {1, NAN, 3, 4};
  EXPECT_THROW(ra::allan_deviation(bad, 1.0, m), std::invalid_argument);
}

TEST(Allan, EdfWhiteFm) {
  // Closed form at N = 1001 phase points, m = 1: (3*1000/2 - 2*999/1001) * 4/9.
  EXPECT_NEAR(ra::allan_edf_white_fm(1000, 1), (1500.0 - 1998.0 / 1001.0) * 4.0 / 9.0, 1e-9);
}

// ---- noise-type EDF, read-offs with intervals, first flat minimum (issue #11 item 4) ----

namespace {
// Monte Carlo EDF: 2 avar^2 / Var(avar_hat) over independent records (the chi-square relation
// the EDF stands for).
double monte_carlo_edf(std::size_t n, std::size_t m, bool random_walk, std::uint64_t seed) {
  ra::NormalGenerator gen(seed);
  const int reps = 3000;
  std::vector<double> est;
  std::vector<double> y(n);
  for (int r = 0; r < reps; ++r) {
    double walk = 0.0;
    for (auto& v : y) {
      walk += gen.normal();
      v = random_walk ? walk : gen.normal();
    }
    est.push_back(ra::overlapping_allan_variance(y, m));
  }
  double mean = 0.0;
  for (double e : est) mean += e;
  mean /= reps;
  double var = 0.0;
  for (double e : est) var += (e - mean) * (e - mean);
  var /= reps - 1;
  return 2.0 * mean * mean / var;
}
}  // namespace

TEST(AllanEdf, HoweAllanBarnesFormulasAgainstMonteCarlo) {
  // SP 1065 Table 5 at N = 1001 phase points, m = 10, against 3000 simulated records (the
  // Monte Carlo EDF has ~3 % relative standard error; the approximations claim a few %).
  const double white = ra::allan_edf(1000, 10, ra::AllanNoise::kWhiteFM);
  const double rw = ra::allan_edf(1000, 10, ra::AllanNoise::kRandomWalkFM);
  EXPECT_NEAR(white, (3.0 * 1000 / 20 - 2.0 * 999 / 1001) * 400.0 / 405.0, 1e-9);
  EXPECT_NEAR(rw, 999.0 / 10 * (1000.0 * 1000 - 30.0 * 1000 + 400) / (998.0 * 998.0), 1e-9);
  EXPECT_NEAR(monte_carlo_edf(1000, 10, false, 5), white, 0.12 * white);
  EXPECT_NEAR(monte_carlo_edf(1000, 10, true, 6), rw, 0.15 * rw);
  // Flicker FM (the flat floor) has far fewer degrees of freedom than white FM at long tau:
  // 5 N^2 / (4 m (N + 3m)) at N = 1e6 + 1, m = 8192 is 149, white FM gives 181.
  EXPECT_NEAR(ra::allan_edf(1000000, 8192, ra::AllanNoise::kFlickerFM), 5e12 / (4.0 * 8192 * (1e6 + 3 * 8192)), 1.0);
  EXPECT_NEAR(ra::allan_edf(1000000, 8192, ra::AllanNoise::kWhiteFM), 181.1, 0.1);
  EXPECT_EQ(ra::noise_for_slope(-0.5), ra::AllanNoise::kWhiteFM);
  EXPECT_EQ(ra::noise_for_slope(0.02), ra::AllanNoise::kFlickerFM);
  EXPECT_EQ(ra::noise_for_slope(0.5), ra::AllanNoise::kRandomWalkFM);
  EXPECT_EQ(ra::noise_for_slope(-1.0), ra::AllanNoise::kWhitePM);
}

TEST(AllanReadOff, FirstFlatMinimumAndGlobalMinimumWithIntervals) {
  // A hand-built curve: falls at -1/2, a first flat dip at point 4, rises, a lower late dip at 7.
  ra::AllanCurve c;
  c.rate_hz = 1.0;
  const double adev[] = {1.0, 0.707, 0.5, 0.354, 0.30, 0.32, 0.31, 0.25, 0.40};
  for (int i = 0; i < 9; ++i) {
    ra::AllanPoint p;
    p.m = std::size_t{1} << i;
    p.tau_s = static_cast<double>(p.m);
    p.adev = adev[i];
    p.edf = 100.0 / (i + 1);
    p.lo = 0.9 * p.adev;
    p.hi = 1.2 * p.adev;
    c.points.push_back(p);
  }
  const auto t = ra::read_noise_terms(c);
  ASSERT_TRUE(t.bias_instability.found);
  EXPECT_EQ(t.bias_instability.point, 4u);
  EXPECT_DOUBLE_EQ(t.bias_instability.value, 0.30 / ra::kBiasInstabilityFactor);
  EXPECT_DOUBLE_EQ(t.bias_instability.lo, 0.9 * 0.30 / ra::kBiasInstabilityFactor);
  EXPECT_DOUBLE_EQ(t.bias_instability.hi, 1.2 * 0.30 / ra::kBiasInstabilityFactor);
  EXPECT_DOUBLE_EQ(t.bias_instability.edf, 20.0);
  EXPECT_DOUBLE_EQ(t.bias_instability.minimum, 0.30);
  ASSERT_TRUE(t.bias_instability_global.found);
  EXPECT_EQ(t.bias_instability_global.point, 7u);
  EXPECT_DOUBLE_EQ(t.bias_instability_global.edf, 12.5);
  // ARW from the -1/2 region left of the first minimum, its interval through the same line.
  ASSERT_TRUE(t.arw.found);
  const auto& p = c.points[t.arw.point];
  EXPECT_DOUBLE_EQ(t.arw.value, p.adev * std::sqrt(p.tau_s));
  EXPECT_DOUBLE_EQ(t.arw.lo, p.lo * std::sqrt(p.tau_s));
  EXPECT_DOUBLE_EQ(t.arw.hi, p.hi * std::sqrt(p.tau_s));
  EXPECT_LE(t.arw.point, 4u);
}

namespace {
// Sample autocovariances g0..g3 (about the mean, 1/n), by direct sums.
std::array<double, 4> autocovariances_0_to_3(const std::vector<double>& y) {
  const std::size_t n = y.size();
  double mean = 0.0;
  for (double s : y) mean += s;
  mean /= static_cast<double>(n);
  std::array<double, 4> g{};
  for (std::size_t k = 0; k < 4; ++k) {
    for (std::size_t i = k; i < n; ++i) g[k] += (y[i] - mean) * (y[i - k] - mean);
    g[k] /= static_cast<double>(n);
  }
  return g;
}
// avar(1) = g0 - g1; avar(2) = (4 g0 + 2 (g1 - 2 g2 - g3)) / 8 (second differences of pair means).
double predicted_first_octave_slope(const std::array<double, 4>& g) {
  return 0.5 * std::log2(((4 * g[0] + 2 * (g[1] - 2 * g[2] - g[3])) / 8.0) / (g[0] - g[1]));
}
double measured_first_octave_slope(const std::vector<double>& y) {
  const std::size_t f[] = {1, 2};
  const auto c = ra::allan_deviation(y, 100.0, f);
  return std::log2(c.points[1].adev / c.points[0].adev);
}
}  // namespace

TEST(AllanShortTau, SlopeFollowsTheLag1AutocorrelationNotQuantization) {
  // An AR(1) rate with rho = 0.17 quantized at 0.05 (the ADIS16405's statistics). Quantizing a
  // RATE adds white rate noise (slope -1/2, not the -1 of quantized angle), so the first octave's
  // slope is set by the autocorrelation: avar(1) = g0 - g1, avar(2) = (4 g0 + 2 (g1 - 2 g2 - g3)) / 8
  // (second differences of pair means), with g the sample autocovariances.
  ra::NormalGenerator gen(17);
  const std::size_t n = 400000;
  std::vector<double> y(n);
  double v = 0.0;
  for (auto& s : y) {
    v = 0.17 * v + 0.345 * gen.normal();
    s = std::round(v / 0.05) * 0.05;
  }
  const auto g = autocovariances_0_to_3(y);
  const double predicted = predicted_first_octave_slope(g);
  const double measured = measured_first_octave_slope(y);
  EXPECT_NEAR(measured, predicted, 0.003);
  EXPECT_NEAR(measured, -0.32, 0.02);  // far from -1/2 (white) and from -1 (quantized angle)
}

TEST(AllanShortTau, AdisRecordSlopeIsItsAutocorrelation) {
  const std::string path = std::string(RIG_SHARED_DIR) + "/data/adis16405-static-100hz.csv";
  std::ifstream in(path);
  if (!in) GTEST_SKIP() << "real record not present (" << path << "): skipped";
  std::string line;
  std::getline(in, line);
  std::vector<double> y;
  while (std::getline(in, line)) y.push_back(std::stod(line.substr(0, line.find(','))));
  const auto g = autocovariances_0_to_3(y);
  EXPECT_NEAR(g[1] / g[0], 0.17, 0.005);  // lag-1 autocorrelation of gyro_x
  const double predicted = predicted_first_octave_slope(g);
  const double measured = measured_first_octave_slope(y);
  EXPECT_NEAR(measured, -0.31, 0.005);
  EXPECT_NEAR(measured, predicted, 0.002);
}

TEST(Allan, FloatSamplesGiveTheDoubleCurve) {
  ra::NormalGenerator gen(3);
  std::vector<float> yf(50000);
  for (auto& v : yf) v = static_cast<float>(2.5 + 0.01 * gen.normal());
  const std::vector<double> yd(yf.begin(), yf.end());
  const auto factors = ra::allan_factors(yf.size(), ra::TauSpacing::kOctave);
  const auto a = ra::allan_deviation(std::span<const float>(yf), 100.0, factors);
  const auto b = ra::allan_deviation(std::span<const double>(yd), 100.0, factors);
  for (std::size_t i = 0; i < factors.size(); ++i) EXPECT_DOUBLE_EQ(a.points[i].adev, b.points[i].adev);
}
