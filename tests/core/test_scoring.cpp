// Scoring kernels against closed forms: white noise through known linear filters, hand-computed
// deviations.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "rig/core/scoring.hpp"

using namespace rig::core;

namespace {
std::vector<double> white(std::size_t n, double sigma, unsigned seed) {
  std::mt19937_64 g(seed);
  std::normal_distribution<double> d(0.0, sigma);  // platform reproducibility not needed here
  std::vector<double> x(n);
  for (auto& v : x) v = d(g);
  return x;
}
}  // namespace

TEST(Scoring, MeanVarianceLag1ClosedForms) {
  std::vector<double> x{1, 2, 3, 4};
  EXPECT_DOUBLE_EQ(mean_of(x), 2.5);
  EXPECT_DOUBLE_EQ(variance_of(x), 5.0 / 3.0);  // sum (x-m)^2 = 5, n-1 = 3
  // lag-1: (-0.5*-1.5 + 0.5*-0.5 + 1.5*0.5)/4 = (0.75 - 0.25 + 0.75)/4
  EXPECT_DOUBLE_EQ(lag1_autocovariance(x), 1.25 / 4.0);
}

TEST(Scoring, VarianceReductionOfAMovingAverageIsItsNoiseGain) {
  // y(k) = (x(k) + ... + x(k-3)) / 4 on white x: var y = var x / 4 exactly in expectation.
  auto x = white(200000, 1.0, 11);
  std::vector<double> y(x.size());
  for (std::size_t k = 0; k < x.size(); ++k) {
    double s = 0;
    for (std::size_t j = 0; j < 4; ++j) s += k >= j ? x[k - j] : 0.0;
    y[k] = s / 4.0;
  }
  Interval vr = variance_reduction(x, y);
  EXPECT_NEAR(vr.value, 4.0, 0.05);
  EXPECT_LT(vr.lo, 4.0);
  EXPECT_GT(vr.hi, 4.0);
  EXPECT_GT(vr.lo, 3.8);  // the interval is informative, not a blanket
  EXPECT_LT(vr.hi, 4.2);
}

TEST(Scoring, MeanShiftIntervalCoversTheTrueShift) {
  auto x = white(100000, 1.0, 5);
  std::vector<double> y(x);
  for (auto& v : y) v += 0.25;
  Interval ms = mean_shift(x, y);
  EXPECT_NEAR(ms.value, 0.25, 1e-12);
  EXPECT_NEAR(ms.lo, 0.25, 1e-9);  // identical noise: zero spread across batches
  EXPECT_NEAR(ms.hi, 0.25, 1e-9);
}

TEST(Scoring, MeanShiftIntervalWidensWithAutocorrelation) {
  // AR(1), phi = 0.99, unit innovations: long-run variance 1/(1-phi)^2 = 1e4, so the interval on
  // its mean is ~100x wider than for unit white noise.
  auto a = white(100000, 1.0, 3);
  std::vector<double> ar(a.size());
  double s = 0;
  for (std::size_t k = 0; k < a.size(); ++k) ar[k] = s = 0.99 * s + a[k];
  std::vector<double> zero(a.size(), 0.0);
  auto w = white(100000, 1.0, 4);
  Interval m_white = mean_shift(w, zero);
  Interval m_ar = mean_shift(ar, zero);
  // A naive iid interval would only widen by sqrt(var) = sqrt(1/(1-phi^2)) ~ 7x; batch means
  // must see the autocorrelation (20 batches: the width itself is uncertain by ~16 %).
  const double ratio = (m_ar.hi - m_ar.lo) / (m_white.hi - m_white.lo);
  EXPECT_GT(ratio, 50.0);
  EXPECT_LT(ratio, 150.0);
}

TEST(Scoring, DeviationHandComputed) {
  std::vector<double> a{1.0, 2.0, 3.0}, b{1.0, 2.5, 2.0};
  Deviation d = deviation(a, b);
  EXPECT_DOUBLE_EQ(d.max_abs, 1.0);
  EXPECT_EQ(d.worst_index, 2u);
  EXPECT_DOUBLE_EQ(d.rms, std::sqrt((0.25 + 1.0) / 3.0));
}

TEST(Scoring, RejectsMismatchedAndShortSeries) {
  std::vector<double> a(10), b(11);
  EXPECT_THROW(deviation(a, b), std::invalid_argument);
  EXPECT_THROW(variance_reduction(a, a), std::invalid_argument);
}
