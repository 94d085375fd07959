// Independent references: Student t and chi-square quantiles from published tables (3-4
// significant digits), the runs-test tables of Swed & Eisenhart (1943) and Bendat & Piersol
// ("Random Data", table of r_{n;alpha}), closed forms, and second computations in the tests.
#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <random>
#include <set>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

#include "rig/analysis/rng.hpp"
#include "rig/analysis/stats.hpp"

using namespace rig::analysis;
namespace ra = rig::analysis;

namespace {
std::vector<double> normals(std::uint64_t seed, std::size_t n, double sd = 1.0, double mu = 0.0) {
  NormalGenerator g(seed);
  std::vector<double> v(n);
  for (auto& x : v) x = mu + sd * g.normal();
  return v;
}
// Sequence of 2n values, n above and n below the median, with `runs` runs (2 <= runs <= 2n).
std::vector<double> sequence_with_runs(std::size_t n, std::size_t runs) {
  // Runs alternate starting "above"; all runs length 1 except the last of each side.
  const std::size_t above_runs = (runs + 1) / 2, below_runs = runs / 2;
  std::vector<std::size_t> above_len(above_runs, 1), below_len(below_runs, 1);
  above_len.back() += n - above_runs;
  below_len.back() += n - below_runs;
  std::vector<double> seq;
  double hi = 100.0, lo = 0.0;
  for (std::size_t r = 0; r < runs; ++r) {
    const bool above = r % 2 == 0;
    const std::size_t len = above ? above_len[r / 2] : below_len[r / 2];
    for (std::size_t i = 0; i < len; ++i) seq.push_back(above ? hi++ : lo++);
  }
  return seq;
}
}  // namespace

TEST(ZeroMean, HandComputedStatistic) {
  const std::vector<double> x{1, 2, 3, 4, 5};
  const auto t = zero_mean_test(x);
  EXPECT_DOUBLE_EQ(t.mean, 3.0);
  EXPECT_DOUBLE_EQ(t.std_dev, std::sqrt(2.5));
  EXPECT_DOUBLE_EQ(t.std_error, std::sqrt(0.5));
  EXPECT_NEAR(t.t_statistic, 3.0 / std::sqrt(0.5), 1e-12);
  EXPECT_EQ(t.dof, 4.0);
  // t = 4.243 lies between the table's t(0.99, 4) = 3.747 and t(0.995, 4) = 4.604.
  EXPECT_GT(t.p_value, 0.01);
  EXPECT_LT(t.p_value, 0.02);
  EXPECT_FALSE(t.pass);
}

TEST(ZeroMean, PValueAtPublishedTQuantiles) {
  // x = c + {-2..2}: se = sqrt(0.5), so t = c / sqrt(0.5). Table: t(0.975, 4) = 2.776.
  const double c = 2.776 * std::sqrt(0.5);
  const std::vector<double> x{c - 2, c - 1, c, c + 1, c + 2};
  EXPECT_NEAR(zero_mean_test(x).p_value, 0.05, 2e-4);
  // n = 11, dof 10: t(0.995, 10) = 3.169.
  std::vector<double> y;
  for (int i = -5; i <= 5; ++i) y.push_back(i);
  const double se = std::sqrt(11.0 / 11.0);  // variance of -5..5 is 11, se = sqrt(11/11)
  for (auto& v : y) v += 3.169 * se;
  const auto t = zero_mean_test(y, 0.05);
  EXPECT_NEAR(t.p_value, 0.01, 1e-4);
  EXPECT_FALSE(t.pass);
  EXPECT_TRUE(zero_mean_test(y, 0.005).pass);
}

TEST(ZeroMean, WhiteNoiseHasTauNearOne) {
  const auto x = normals(1, 100000);
  const double tau = integrated_autocorrelation_time(x);
  EXPECT_NEAR(tau, 1.0, 0.08);
}

TEST(ZeroMean, Ar1TauMatchesClosedForm) {
  // AR(1) with phi: tau = (1 + phi) / (1 - phi) = 3 for phi = 0.5, 19 for phi = 0.9.
  for (double phi : {0.5, 0.9}) {
    auto e = normals(2, 200000);
    std::vector<double> x(e.size());
    double prev = 0.0;
    for (std::size_t i = 0; i < e.size(); ++i) x[i] = prev = phi * prev + e[i];
    const double expected = (1 + phi) / (1 - phi);
    const auto t = zero_mean_test(x);
    EXPECT_NEAR(t.tau, expected, 0.06 * expected) << "phi = " << phi;
    EXPECT_NEAR(t.effective_n, x.size() / expected, 0.07 * x.size() / expected);
    EXPECT_NEAR(t.effective_std_error, t.std_error * std::sqrt(t.tau), 1e-12);
  }
}

TEST(ZeroMean, RefusesConstantAndTooShort) {
  const std::vector<double> c(10, 1.0), one{1.0};
  EXPECT_THROW(zero_mean_test(c), std::invalid_argument);
  EXPECT_THROW(zero_mean_test(one), std::invalid_argument);
}

TEST(RunsDistribution, SwedEisenhartCumulativeProbabilities) {
  // Swed & Eisenhart (1943), n1 = n2 = 10: P(R <= 6) = 0.019, P(R <= 7) = 0.051, P(R <= 8) = 0.128,
  // P(R <= 14) = 0.949, P(R <= 15) = 0.981; n1 = n2 = 5: P(R <= 3) = 0.040, P(R <= 4) = 0.167.
  EXPECT_NEAR(runs_cdf(10, 10, 6), 0.019, 5e-4);
  EXPECT_NEAR(runs_cdf(10, 10, 7), 0.051, 5e-4);
  EXPECT_NEAR(runs_cdf(10, 10, 8), 0.128, 5e-4);
  EXPECT_NEAR(runs_cdf(10, 10, 14), 0.949, 5e-4);
  EXPECT_NEAR(runs_cdf(10, 10, 15), 0.981, 5e-4);
  EXPECT_NEAR(runs_cdf(5, 5, 3), 0.040, 5e-4);
  EXPECT_NEAR(runs_cdf(5, 5, 4), 0.167, 5e-4);
}

TEST(RunsDistribution, HandCountedSmallCase) {
  // n1 = 2, n2 = 1: arrangements AAB, ABA, BAA -> runs 2, 3, 2.
  EXPECT_DOUBLE_EQ(runs_pmf(2, 1, 2), 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(runs_pmf(2, 1, 3), 1.0 / 3.0);
  // n1 = n2 = 2: AABB ABAB ABBA BAAB BABA BBAA -> runs 2, 4, 3, 3, 4, 2.
  EXPECT_DOUBLE_EQ(runs_pmf(2, 2, 2), 2.0 / 6.0);
  EXPECT_DOUBLE_EQ(runs_pmf(2, 2, 3), 2.0 / 6.0);
  EXPECT_DOUBLE_EQ(runs_pmf(2, 2, 4), 2.0 / 6.0);
}

TEST(RunsDistribution, SumsToOneWithClosedFormMeanAndVariance) {
  for (auto [n1, n2] : {std::pair<std::size_t, std::size_t>{10, 10}, {7, 13}, {20, 20}, {3, 30}}) {
    double s = 0, m = 0, m2 = 0;
    for (std::size_t r = 2; r <= n1 + n2; ++r) {
      const double p = runs_pmf(n1, n2, r);
      s += p;
      m += r * p;
      m2 += double(r) * r * p;
    }
    const double n = double(n1 + n2);
    const double e = 1 + 2.0 * n1 * n2 / n;
    const double v = 2.0 * n1 * n2 * (2.0 * n1 * n2 - n) / (n * n * (n - 1));
    EXPECT_NEAR(s, 1.0, 1e-12);
    EXPECT_NEAR(m, e, 1e-10);
    EXPECT_NEAR(m2 - m * m, v, 1e-9);
  }
}

TEST(RunsTest, BendatPiersolAcceptanceRegions) {
  // Bendat & Piersol, percentage points r_{n;alpha} of the run distribution (n = N/2), alpha =
  // 0.05: accept r_{n;0.975} < r <= r_{n;0.025}. n = 10: 6, 15; n = 15: 10, 21; n = 20: 14, 27
  // (exact distribution); n = 50: 40, 61; n = 100: 86, 115 (normal approximation).
  struct Row { std::size_t n, lower, upper; bool exact; };
  for (const Row& row : {Row{10, 6, 15, true}, Row{15, 10, 21, true}, Row{20, 14, 27, true},
                         Row{50, 40, 61, false}, Row{100, 86, 115, false}}) {
    const auto t = runs_test(sequence_with_runs(row.n, row.n + 1), 0.05);
    EXPECT_EQ(t.n_above, row.n);
    EXPECT_EQ(t.n_below, row.n);
    EXPECT_EQ(t.runs, row.n + 1);
    EXPECT_EQ(t.r_lower, row.lower) << "n = " << row.n;
    EXPECT_EQ(t.r_upper, row.upper) << "n = " << row.n;
    EXPECT_EQ(t.exact, row.exact);
    EXPECT_TRUE(t.pass);
  }
}

TEST(RunsTest, VerdictAtTheRegionEdgesForN20) {
  // N = 20 intervals: accept 7..15 runs, reject 6 and 16.
  for (std::size_t r = 2; r <= 20; ++r) {
    const auto t = runs_test(sequence_with_runs(10, r), 0.05, "mean_square");
    EXPECT_EQ(t.runs, r);
    EXPECT_EQ(t.pass, r >= 7 && r <= 15) << "runs = " << r;
  }
  const auto t = runs_test(sequence_with_runs(10, 6));
  EXPECT_NEAR(t.p_value, 2 * 0.019, 1e-3);  // 2 P(R <= 6), Swed & Eisenhart
  EXPECT_DOUBLE_EQ(t.expected_runs, 11.0);
  EXPECT_NEAR(t.variance_runs, 2.0 * 100 * 180 / (400.0 * 19), 1e-12);
}

TEST(RunsTest, TiesWithTheMedianAreDropped) {
  const std::vector<double> x{1, 5, 3, 5, 9, 5, 2, 8, 7};  // median 5, three ties
  const auto t = runs_test(x);
  EXPECT_EQ(t.median, 5.0);
  EXPECT_EQ(t.ties_dropped, 3u);
  EXPECT_EQ(t.n_below, 3u);  // 1 3 2
  EXPECT_EQ(t.n_above, 3u);  // 9 8 7
  EXPECT_EQ(t.runs, 4u);     // - - + - + +  ->  (1 3) (9) (2) (8 7)
}

TEST(IntervalStats, HandComputed) {
  const std::vector<double> x{1, 3, 2, 2, 0, 4, 9};  // 3 intervals of 2, one left out
  const auto s = interval_stats(x, 3);
  EXPECT_EQ(s.interval_length, 2u);
  EXPECT_EQ(s.samples_left_out, 1u);
  EXPECT_EQ(s.mean, (std::vector<double>{2, 2, 2}));
  EXPECT_EQ(s.mean_square, (std::vector<double>{5, 4, 8}));
  EXPECT_EQ(s.variance, (std::vector<double>{2, 0, 8}));
}

TEST(Stationarity, TrendIsRejectedWhiteNoiseAccepted) {
  auto x = normals(3, 20000);
  const auto white = stationarity_test(x, 20);
  EXPECT_EQ(white.intervals, 20u);
  EXPECT_EQ(white.interval_length, 1000u);
  EXPECT_TRUE(white.pass);
  // A growing amplitude makes the interval mean squares nearly monotone: a few runs at most
  // (sampling noise can cross the median near the middle), far below the region's 7.
  for (std::size_t i = 0; i < x.size(); ++i) x[i] *= 1.0 + 3.0 * i / x.size();
  const auto growing = stationarity_test(x, 20);
  EXPECT_LE(growing.mean_square.runs, 4u);
  EXPECT_FALSE(growing.pass);
}

TEST(ChiSquare, CriticalValuesMatchPublishedTable) {
  // chi-square upper 5 % points: dof 1: 3.841, 5: 11.070, 10: 18.307, 17: 27.587, 27: 40.113.
  const auto x = normals(4, 20000);
  struct Row { std::size_t bins; double critical; };
  for (const Row& row : {Row{4, 3.841}, Row{8, 11.070}, Row{13, 18.307}, Row{20, 27.587}, Row{30, 40.113}}) {
    const auto t = chi_square_normal_test(x, row.bins);
    EXPECT_EQ(t.dof, row.bins - 3.0);
    EXPECT_NEAR(t.critical_value, row.critical, 6e-4) << "bins = " << row.bins;
  }
  // 1 % point, dof 17: 33.409.
  EXPECT_NEAR(chi_square_normal_test(x, 20, BinRule::kEqualProbability, 0.01).critical_value, 33.409, 6e-4);
}

namespace {
double phi_cdf(double z) { return 0.5 * std::erfc(-z / std::sqrt(2.0)); }
double phi_inv(double p) {  // bisection on erfc: a second method for the normal quantile
  double lo = -40, hi = 40;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (phi_cdf(mid) < p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}
}  // namespace

TEST(ChiSquare, EqualProbabilityStatisticBySecondMethod) {
  const auto x = normals(5, 10000, 2.0, 1.0);
  const std::size_t k = 20;
  double m = 0;
  for (double v : x) m += v;
  m /= x.size();
  double ss = 0;
  for (double v : x) ss += (v - m) * (v - m);
  const double sd = std::sqrt(ss / (x.size() - 1));
  std::vector<double> counts(k, 0), inner_edges;
  for (std::size_t i = 1; i < k; ++i) inner_edges.push_back(m + sd * phi_inv(double(i) / k));
  for (double v : x) {
    std::size_t cell = 0;
    while (cell + 1 < k && v >= inner_edges[cell]) ++cell;
    counts[cell] += 1;
  }
  double stat = 0;
  const double e = double(x.size()) / k;
  for (double c : counts) stat += (c - e) * (c - e) / e;
  const auto t = chi_square_normal_test(x, k);
  EXPECT_EQ(t.bins, k);
  EXPECT_NEAR(t.statistic, stat, 1e-9 * stat);
  EXPECT_EQ(t.observed, counts);
}

TEST(ChiSquare, EqualWidthStatisticBySecondMethod) {
  const auto x = normals(6, 5000);
  const auto t = chi_square_normal_test(x, 16, BinRule::kEqualWidth);
  const double m = t.mean, sd = t.std_dev;
  // Recompute from the reported (merged) edges with erfc.
  double stat = 0, total_e = 0, total_o = 0;
  for (std::size_t i = 0; i < t.bins; ++i) {
    const double a = t.edges[i], b = t.edges[i + 1];
    const double e = x.size() * (phi_cdf((b - m) / sd) - (std::isinf(a) ? 0.0 : phi_cdf((a - m) / sd)));
    double o = 0;
    for (double v : x) o += (v >= a && v < b) ? 1 : 0;
    EXPECT_GE(e, 5.0);
    EXPECT_EQ(o, t.observed[i]);
    stat += (o - e) * (o - e) / e;
    total_e += e;
    total_o += o;
  }
  EXPECT_NEAR(total_e, double(x.size()), 1e-6);
  EXPECT_EQ(total_o, double(x.size()));
  EXPECT_NEAR(t.statistic, stat, 1e-8 * stat);
  EXPECT_LT(t.bins, 16u);  // the sparse tails were merged
  EXPECT_EQ(t.dof, t.bins - 3.0);
}

TEST(ChiSquare, UniformDataFailsNormality) {
  NormalGenerator g(7);
  std::vector<double> x(20000);
  for (auto& v : x) v = g.uniform();
  EXPECT_FALSE(chi_square_normal_test(x, 20).pass);
  EXPECT_FALSE(chi_square_normal_test(x, 20, BinRule::kEqualWidth).pass);
  EXPECT_LT(chi_square_normal_test(x, 20).p_value, 1e-10);
}

TEST(ChiSquare, RefusesTooFewSamplesOrBins) {
  const auto x = normals(8, 50);
  EXPECT_THROW(chi_square_normal_test(x, 20), std::invalid_argument);  // 2.5 per bin
  EXPECT_THROW(chi_square_normal_test(x, 3), std::invalid_argument);
}

// ---- quantization, LSB-aligned chi-square, portmanteau tests (issue #11 item 3) ----

namespace {
std::vector<double> quantized_normal(std::size_t n, double sd, double lsb, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, sd);
  std::vector<double> x(n);
  for (auto& v : x) v = std::round(normal(rng) / lsb) * lsb;
  return x;
}
}  // namespace

TEST(Quantization, FindsTheStepOfARoundedSeries) {
  const auto x = quantized_normal(100000, 0.35, 0.05, 7);
  const auto q = ra::detect_quantization(x);
  ASSERT_TRUE(q.quantized) << q.reason;
  EXPECT_NEAR(q.lsb, 0.05, 1e-12);
  EXPECT_NEAR(q.offset, 0.0, 1e-12);
  EXPECT_LE(q.max_deviation, 1e-12);
  // Levels occupied: exactly the distinct values.
  std::set<long> levels;
  for (double v : x) levels.insert(std::lround(v / 0.05));
  EXPECT_EQ(q.levels, levels.size());
  // Decimal text rounding (0.35 is not a multiple of 0.05 in binary) is tolerated; an offset grid too.
  std::vector<double> shifted{0.35 + 0.01, -0.05 + 0.01, 0.8 + 0.01, 0.75 + 0.01, 0.01};
  const auto qs = ra::detect_quantization(shifted);
  ASSERT_TRUE(qs.quantized) << qs.reason;
  EXPECT_NEAR(qs.lsb, 0.05, 1e-12);
  EXPECT_NEAR(qs.offset, 0.01, 1e-12);
}

TEST(Quantization, ContinuousDataIsNotQuantized) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<double> x(5000);
  for (auto& v : x) v = normal(rng);
  const auto q = ra::detect_quantization(x);
  EXPECT_FALSE(q.quantized);
  EXPECT_FALSE(q.reason.empty());
  // One sample off the grid anywhere (here past the prefix that proposes the step) is enough.
  auto y = quantized_normal(30000, 0.35, 0.05, 1);
  y[25000] += 0.013;
  const auto qy = ra::detect_quantization(y);
  EXPECT_FALSE(qy.quantized);
  EXPECT_NE(qy.reason.find("sample 25000"), std::string::npos) << qy.reason;
}

TEST(ChiSquareLsb, CellsAlignedToLevelsMatchADirectComputation) {
  // n = 1e6 rounded normal draws: the equal-probability edges split levels and reject hugely;
  // the level-aligned cells see a normal (the rounding of a normal is what the cells integrate).
  const double sd = 0.35, lsb = 0.05;
  const auto x = quantized_normal(1000000, sd, lsb, 11);
  const auto q = ra::detect_quantization(x);
  ASSERT_TRUE(q.quantized);
  const auto eq = ra::chi_square_normal_test(x, 20, ra::BinRule::kEqualProbability);
  const auto lv = ra::chi_square_normal_lsb_test(x, q);
  EXPECT_FALSE(eq.pass);
  EXPECT_GT(eq.statistic, 100.0 * lv.statistic);
  EXPECT_TRUE(lv.pass) << lv.statistic << " on " << lv.dof;
  EXPECT_EQ(std::string(ra::to_string(lv.rule)), "quantization_levels");
  // Second method: counts per level with a map, expected from erfc, tails merged while < 5.
  const double m = ra::mean(x), s = std::sqrt(ra::variance(x));
  std::map<long, double> count;
  for (double v : x) count[std::lround(v / lsb)] += 1.0;
  const long k_lo = count.begin()->first, k_hi = count.rbegin()->first;
  auto cdf = [&](double z) { return 0.5 * std::erfc(-(z - m) / (s * std::sqrt(2.0))); };
  std::vector<double> o, e;
  double oa = 0, ea = 0;
  for (long k = k_lo; k <= k_hi; ++k) {
    const double lo = k == k_lo ? 0.0 : cdf((static_cast<double>(k) - 0.5) * lsb);
    const double hi = k == k_hi ? 1.0 : cdf((static_cast<double>(k) + 0.5) * lsb);
    oa += count.count(k) ? count[k] : 0.0;
    ea += 1e6 * (hi - lo);
    if (ea >= 5.0) { o.push_back(oa); e.push_back(ea); oa = ea = 0; }
  }
  if (ea > 0 || oa > 0) { o.back() += oa; e.back() += ea; }
  double stat = 0;
  for (std::size_t i = 0; i < o.size(); ++i) stat += (o[i] - e[i]) * (o[i] - e[i]) / e[i];
  EXPECT_EQ(lv.bins, o.size());
  EXPECT_NEAR(lv.statistic, stat, 1e-6 * stat);
  EXPECT_EQ(lv.dof, static_cast<double>(o.size()) - 3.0);
}

TEST(Portmanteau, MatchesRBoxTestWithFitdf) {
  // tests/analysis/oracles/box_test_R.R (R 4.2.2 Box.test), figures in box_test_R.txt.
  std::vector<double> sine(1000), mod(1000);
  for (long k = 0; k < 1000; ++k) {
    sine[static_cast<std::size_t>(k)] = std::sin(0.3 * static_cast<double>(k)) + 0.5 * static_cast<double>((k * 7919) % 1000) / 1000.0;
    mod[static_cast<std::size_t>(k)] = static_cast<double>((k * k * 7919 + k * 104729) % 1009) / 1009.0;
  }
  struct Ref { const std::vector<double>* x; bool ljung; std::size_t lag, fitdf; double stat, p; };
  const Ref refs[] = {
      {&sine, true, 20, 3, 8535.801254, 0.0},          {&sine, false, 10, 0, 4420.522115, 0.0},
      {&mod, true, 20, 3, 52.94815046, 1.456043218e-05}, {&mod, true, 10, 0, 35.72112557, 9.398683355e-05},
      {&mod, true, 5, 2, 9.297978001, 0.02558056012},    {&mod, true, 40, 3, 90.32383418, 2.361982161e-06},
      {&mod, false, 20, 3, 52.34321122, 1.814921535e-05}, {&mod, false, 5, 2, 9.255627834, 0.0260783413},
      {&mod, false, 40, 3, 88.50950943, 4.15085972e-06},
  };
  for (const auto& r : refs) {
    const auto t = r.ljung ? ra::ljung_box_test(*r.x, r.lag, r.fitdf) : ra::box_pierce_test(*r.x, r.lag, r.fitdf);
    EXPECT_NEAR(t.statistic, r.stat, 1e-8 * r.stat) << t.name << " lag " << r.lag;
    EXPECT_EQ(t.dof, static_cast<double>(r.lag - r.fitdf));
    EXPECT_NEAR(t.p_value, r.p, 1e-8 + 1e-7 * r.p) << t.name << " lag " << r.lag;
  }
  EXPECT_THROW(ra::ljung_box_test(mod, 3, 3), std::invalid_argument);
}
