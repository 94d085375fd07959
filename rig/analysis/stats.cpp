#include "rig/analysis/stats.hpp"
#include "rig/analysis/autocovariance.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <complex>
#include <limits>
#include <stdexcept>

#include <boost/math/distributions/chi_squared.hpp>
#include <boost/math/distributions/normal.hpp>
#include <boost/math/distributions/students_t.hpp>
#include <boost/math/special_functions/binomial.hpp>
#include <Eigen/Core>
#include <fmt/format.h>

namespace rig::analysis {
namespace {

// Round half away from zero to an integer by truncation: inline, where std::round is a libm
// call on the SSE2 baseline (|t| is far below 2^62 for any level index here).
inline long long round_to_integer(double t) { return static_cast<long long>(t + (t >= 0.0 ? 0.5 : -0.5)); }

double two_sided_t_p(double t, double dof) {
  if (!std::isfinite(t)) return 0.0;
  const boost::math::students_t dist(dof);
  return std::min(1.0, 2.0 * boost::math::cdf(boost::math::complement(dist, std::fabs(t))));
}

double binom(std::size_t n, std::size_t k) {
  if (k > n) return 0.0;
  return boost::math::binomial_coefficient<double>(static_cast<unsigned>(n), static_cast<unsigned>(k));
}

}  // namespace

double mean(std::span<const double> x) noexcept {
  if (x.empty()) return std::numeric_limits<double>::quiet_NaN();
  // Two-pass: a first mean, then the mean of the deviations (accurate for a large bias).
  double sum = 0.0;
  for (double v : x) sum += v;
  const double m0 = sum / static_cast<double>(x.size());
  double dev = 0.0;
  for (double v : x) dev += v - m0;
  return m0 + dev / static_cast<double>(x.size());
}

double median(std::span<const double> x) {
  if (x.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::vector<double> v(x.begin(), x.end());
  const std::size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(mid), v.end());
  const double hi = v[mid];
  if (v.size() % 2 == 1) return hi;
  const double lo = *std::max_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(mid));
  return lo + (hi - lo) / 2.0;
}

double variance(std::span<const double> x) noexcept {
  if (x.size() < 2) return std::numeric_limits<double>::quiet_NaN();
  const double m = mean(x);
  double ss = 0.0;
  for (double v : x) ss += (v - m) * (v - m);
  return ss / static_cast<double>(x.size() - 1);
}

double integrated_autocorrelation_time(std::span<const double> x) {
  const std::size_t n = x.size();
  if (n < 4) throw std::invalid_argument("autocorrelation time needs at least 4 samples");
  const double m = mean(x);
  // Geyer (1992) initial positive sequence: Gamma_m = rho_2m + rho_2m+1 while Gamma_m > 0. It
  // stops within a few lags on drift records: the lags are computed in growing batches (FFT,
  // zero padded), the whole record only when the sequence runs that long.
  // The first lags by blocked direct sums, 24 more at a time up to 120 (on drift records the
  // sequence stops within a few dozen lags: the ADIS16405 gyro_x at lag 68), then FFT batches.
  {
    const std::size_t direct_max = std::min<std::size_t>(n - 1, 120);
    std::vector<double> acov;
    double tau = -1.0;
    std::size_t m2 = 0;
    for (std::size_t upto = std::min<std::size_t>(direct_max, 24);; upto = std::min(direct_max, upto + 24)) {
      const std::vector<double> more = sample_autocovariances_direct(x, upto, m, acov.size());
      acov.insert(acov.end(), more.begin(), more.end());
      if (!(acov[0] > 0.0)) throw std::invalid_argument("autocorrelation time of a constant series");
      for (; m2 + 1 <= upto; m2 += 2) {
        const double gamma = (acov[m2] + acov[m2 + 1]) / acov[0];
        if (!(gamma > 0.0)) return std::max(tau, 1.0 / static_cast<double>(n));
        tau += 2.0 * gamma;
      }
      if (upto >= direct_max) break;
    }
    if (direct_max >= n - 1) return std::max(tau, 1.0 / static_cast<double>(n));
  }
  for (std::size_t lags = std::min<std::size_t>(n - 1, 1024);; lags = std::min(n - 1, lags * 16)) {
    const std::vector<double> acov = sample_autocovariances(x, lags, m);
    const double c0 = acov[0];
    double tau = -1.0;
    bool stopped = false;
    for (std::size_t m2 = 0; m2 + 1 <= lags; m2 += 2) {
      const double gamma = (acov[m2] + acov[m2 + 1]) / c0;
      if (!(gamma > 0.0)) {
        stopped = true;
        break;
      }
      tau += 2.0 * gamma;
    }
    if (stopped || lags >= n - 1) return std::max(tau, 1.0 / static_cast<double>(n));
  }
}


ZeroMeanTest zero_mean_test(std::span<const double> x, double alpha) {
  if (x.size() < 2) throw std::invalid_argument("zero-mean test needs at least 2 samples");
  ZeroMeanTest r;
  r.n = x.size();
  r.alpha = alpha;
  r.mean = mean(x);
  r.std_dev = std::sqrt(variance(x));
  if (!(r.std_dev > 0.0)) throw std::invalid_argument("zero-mean test of a constant series");
  const double n = static_cast<double>(r.n);
  r.std_error = r.std_dev / std::sqrt(n);
  r.t_statistic = r.mean / r.std_error;
  r.dof = n - 1.0;
  r.p_value = two_sided_t_p(r.t_statistic, r.dof);
  r.pass = r.p_value >= alpha;
  if (r.n >= 4) {
    r.tau = integrated_autocorrelation_time(x);
    r.effective_n = n / r.tau;
    r.effective_std_error = r.std_dev / std::sqrt(r.effective_n);
    r.effective_t_statistic = r.mean / r.effective_std_error;
    r.effective_p_value = two_sided_t_p(r.effective_t_statistic, std::max(r.effective_n - 1.0, 1.0));
    r.effective_pass = r.effective_p_value >= alpha;
  } else {
    r.effective_n = n;
    r.effective_std_error = r.std_error;
    r.effective_t_statistic = r.t_statistic;
    r.effective_p_value = r.p_value;
    r.effective_pass = r.pass;
  }
  return r;
}

double runs_pmf(std::size_t n1, std::size_t n2, std::size_t r) {
  if (n1 == 0 || n2 == 0) throw std::invalid_argument("runs distribution needs n1, n2 >= 1");
  if (n1 + n2 > 1000) throw std::invalid_argument("exact runs distribution limited to n1 + n2 <= 1000");
  if (r < 2) return 0.0;
  const double total = binom(n1 + n2, n1);
  if (r % 2 == 0) {
    const std::size_t k = r / 2;
    return 2.0 * binom(n1 - 1, k - 1) * binom(n2 - 1, k - 1) / total;
  }
  const std::size_t k = (r - 1) / 2;
  return (binom(n1 - 1, k - 1) * binom(n2 - 1, k) + binom(n1 - 1, k) * binom(n2 - 1, k - 1)) / total;
}

double runs_cdf(std::size_t n1, std::size_t n2, std::size_t r) {
  double p = 0.0;
  for (std::size_t i = 2; i <= r && i <= n1 + n2; ++i) p += runs_pmf(n1, n2, i);
  return std::min(p, 1.0);
}

RunsTest runs_test(std::span<const double> sequence, double alpha, std::string name) {
  RunsTest t;
  t.sequence = std::move(name);
  t.alpha = alpha;
  if (sequence.empty()) throw std::invalid_argument("runs test of an empty sequence");
  t.median = median(sequence);
  int previous = 0;
  for (double v : sequence) {
    if (v == t.median) {
      ++t.ties_dropped;
      continue;
    }
    const int side = v > t.median ? 1 : -1;
    (side > 0 ? t.n_above : t.n_below) += 1;
    if (side != previous) ++t.runs;
    previous = side;
  }
  t.n = t.n_above + t.n_below;
  if (t.n_above == 0 || t.n_below == 0)
    throw std::invalid_argument("runs test needs values both above and below the median");
  const double n1 = static_cast<double>(t.n_above), n2 = static_cast<double>(t.n_below);
  const double n = n1 + n2;
  t.expected_runs = 1.0 + 2.0 * n1 * n2 / n;
  t.variance_runs = 2.0 * n1 * n2 * (2.0 * n1 * n2 - n) / (n * n * (n - 1.0));
  const std::size_t max_runs = 2 * std::min(t.n_above, t.n_below) + (t.n_above != t.n_below ? 1 : 0);
  t.exact = t.n <= kRunsExactMaxN;
  if (t.exact) {
    std::vector<double> pmf(max_runs + 2, 0.0), cdf(max_runs + 2, 0.0), sf(max_runs + 2, 0.0);
    for (std::size_t r = 2; r <= max_runs; ++r) pmf[r] = runs_pmf(t.n_above, t.n_below, r);
    for (std::size_t r = 2; r <= max_runs; ++r) cdf[r] = cdf[r - 1] + pmf[r];  // P(R <= r)
    for (std::size_t r = max_runs; r >= 1; --r) sf[r] = sf[r + 1] + pmf[r];    // P(R >= r)
    auto upper_tail = [&](std::size_t r) { return sf[r]; };
    t.r_lower = 1;
    for (std::size_t r = 2; r <= max_runs; ++r)
      if (cdf[r] <= alpha / 2.0) t.r_lower = r;
    t.r_upper = max_runs;
    for (std::size_t r = max_runs; r >= 2; --r) {
      if (upper_tail(r) <= alpha / 2.0) t.r_upper = r - 1;
      else break;
    }
    t.p_value = std::min(1.0, 2.0 * std::min(cdf[t.runs], upper_tail(t.runs)));
  } else {
    const boost::math::normal std_normal;
    const double z = boost::math::quantile(std_normal, 1.0 - alpha / 2.0);
    const double sd = std::sqrt(t.variance_runs);
    // Continuity-corrected normal approximation: reject when |r - E| - 1/2 > z sd.
    const double lo = std::floor(t.expected_runs - 0.5 - z * sd);
    const double hi = std::ceil(t.expected_runs + 0.5 + z * sd) - 1.0;
    t.r_lower = lo < 1.0 ? 1 : static_cast<std::size_t>(lo);
    t.r_upper = hi > static_cast<double>(max_runs) ? max_runs : static_cast<std::size_t>(hi);
    const double zr = std::max(0.0, std::fabs(static_cast<double>(t.runs) - t.expected_runs) - 0.5) / sd;
    t.p_value = std::min(1.0, 2.0 * boost::math::cdf(boost::math::complement(std_normal, zr)));
  }
  t.pass = t.r_lower < t.runs && t.runs <= t.r_upper;
  return t;
}

IntervalStats interval_stats(std::span<const double> x, std::size_t intervals) {
  if (intervals < 2) throw std::invalid_argument("interval statistics need at least 2 intervals");
  if (x.size() < 2 * intervals)
    throw std::invalid_argument(fmt::format("{} samples are too few for {} intervals of at least 2 samples",
                                            x.size(), intervals));
  IntervalStats s;
  s.interval_length = x.size() / intervals;
  s.samples_left_out = x.size() - s.interval_length * intervals;
  for (std::size_t i = 0; i < intervals; ++i) {
    const auto part = x.subspan(i * s.interval_length, s.interval_length);
    double ms = 0.0;
    for (double v : part) ms += v * v;
    s.mean.push_back(mean(part));
    s.mean_square.push_back(ms / static_cast<double>(part.size()));
    s.variance.push_back(variance(part));
  }
  return s;
}

StationarityTest stationarity_test(std::span<const double> x, std::size_t intervals, double alpha) {
  const IntervalStats s = interval_stats(x, intervals);
  StationarityTest t;
  t.intervals = intervals;
  t.interval_length = s.interval_length;
  t.mean_square = runs_test(s.mean_square, alpha, "mean_square");
  t.mean = runs_test(s.mean, alpha, "mean");
  t.variance = runs_test(s.variance, alpha, "variance");
  t.pass = t.mean_square.pass;
  return t;
}

namespace {
ChiSquareTest chi_square_impl(std::span<const double> x, std::size_t bins, BinRule rule, double alpha,
                              const Quantization* q);
}  // namespace

ChiSquareTest chi_square_normal_test(std::span<const double> x, std::size_t bins, BinRule rule, double alpha) {
  if (rule == BinRule::kQuantizationLevels)
    throw std::invalid_argument("chi-square test: quantization-level cells need the step (chi_square_normal_lsb_test)");
  return chi_square_impl(x, bins, rule, alpha, nullptr);
}

ChiSquareTest chi_square_normal_lsb_test(std::span<const double> x, const Quantization& q, double alpha) {
  if (!q.quantized || !(q.lsb > 0.0)) throw std::invalid_argument("chi-square test: the series is not quantized");
  return chi_square_impl(x, q.levels, BinRule::kQuantizationLevels, alpha, &q);
}

namespace {
ChiSquareTest chi_square_impl(std::span<const double> x, std::size_t bins, BinRule rule, double alpha,
                              const Quantization* q) {
  if (bins < 4) throw std::invalid_argument("chi-square test needs at least 4 bins (dof = bins - 3)");
  const std::size_t n = x.size();
  ChiSquareTest t;
  t.rule = rule;
  t.bins_requested = bins;
  t.alpha = alpha;
  // Mean, (n-1) variance, minimum and maximum in one pass (sums about the first sample, so a
  // large bias costs no digits; block sums in long double).
  double x_min = x.empty() ? 0.0 : x[0], x_max = x_min;
  {
    const double shift = x.empty() ? 0.0 : x[0];
    long double s1 = 0.0L, s2 = 0.0L;
    for (std::size_t start = 0; start < n; start += 1024) {
      const std::size_t end = std::min(n, start + 1024);
      double b1 = 0.0, b2 = 0.0;
      for (std::size_t i = start; i < end; ++i) {
        const double d = x[i] - shift;
        b1 += d;
        b2 += d * d;
        x_min = std::min(x_min, x[i]);
        x_max = std::max(x_max, x[i]);
      }
      s1 += b1;
      s2 += b2;
    }
    const long double nl = static_cast<long double>(n);
    t.mean = static_cast<double>(shift + s1 / nl);
    t.std_dev = n > 1 ? std::sqrt(static_cast<double>(std::max(0.0L, (s2 - s1 * s1 / nl) / (nl - 1.0L)))) : 0.0;
  }
  if (!(t.std_dev > 0.0)) throw std::invalid_argument("chi-square test of a constant series");
  const double nd = static_cast<double>(n);
  const boost::math::normal fitted(t.mean, t.std_dev);
  constexpr double kInf = std::numeric_limits<double>::infinity();

  std::vector<double> edges;  // bins + 1, outer ones infinite
  if (rule == BinRule::kEqualProbability) {
    if (nd / static_cast<double>(bins) < 5.0)
      throw std::invalid_argument(fmt::format("{} samples are too few for {} equal-probability bins "
                                              "(expected count per bin must be >= 5)", n, bins));
    edges.push_back(-kInf);
    for (std::size_t i = 1; i < bins; ++i)
      edges.push_back(boost::math::quantile(fitted, static_cast<double>(i) / static_cast<double>(bins)));
    edges.push_back(kInf);
  } else if (rule == BinRule::kEqualWidth) {
    const double lo = x_min, width = (x_max - x_min) / static_cast<double>(bins);
    edges.push_back(-kInf);
    for (std::size_t i = 1; i < bins; ++i) edges.push_back(lo + width * static_cast<double>(i));
    edges.push_back(kInf);
  } else {
    // One cell per quantization level k: [(k - 1/2) lsb, (k + 1/2) lsb) + offset, the outer two
    // open. The edges fall midway between levels, so no level is split between two cells.
    const double k_lo = std::round((x_min - q->offset) / q->lsb), k_hi = std::round((x_max - q->offset) / q->lsb);
    edges.push_back(-kInf);
    for (double k = k_lo; k < k_hi; k += 1.0) edges.push_back((k + 0.5) * q->lsb + q->offset);
    edges.push_back(kInf);
    t.bins_requested = edges.size() - 1;
  }
  auto cell_probability = [&](double a, double b) {
    const double pa = std::isinf(a) ? 0.0 : boost::math::cdf(fitted, a);
    const double pb = std::isinf(b) ? 1.0 : boost::math::cdf(fitted, b);
    return pb - pa;
  };
  std::vector<double> observed(edges.size() - 1, 0.0);
  if (rule == BinRule::kQuantizationLevels) {
    // The cell is the level index itself.
    const double k_lo = std::round((x_min - q->offset) / q->lsb);
    const auto last = static_cast<long long>(observed.size()) - 1;
    const double inv_lsb = 1.0 / q->lsb;  // samples sit within 1e-6 lsb of a level: no rounding doubt
    for (double v : x) {
      const auto k = round_to_integer((v - q->offset) * inv_lsb) - static_cast<long long>(k_lo);
      observed[static_cast<std::size_t>(std::clamp(k, 0LL, last))] += 1.0;
    }
  } else {
    // Cell i holds edges[i] <= v < edges[i+1]: the number of inner edges <= v. A table over a
    // uniform grid of [min, max] gives it for every grid cell that no edge crosses (nearly all),
    // so a sample costs a multiply and a lookup; four sets of counters so runs of samples in one
    // cell do not wait on each other's increments.
    const std::vector<double> inner(edges.begin() + 1, edges.end() - 1);
    const std::size_t m = inner.size(), cells = observed.size();
    auto count_le = [&](double v) {
      std::uint32_t c = 0;
      for (std::size_t j = 0; j < m; ++j) c += inner[j] <= v ? 1u : 0u;
      return c;
    };
    const double lo = x_min, span = x_max - x_min;
    constexpr std::size_t kGrid = 4096;
    const double scale = span > 0.0 ? static_cast<double>(kGrid) / span : 0.0;
    // A grid cell is "exact" when no edge lies within it widened by a margin far above the
    // rounding of (v - lo) * scale: every sample mapped there has that count.
    const double step = scale > 0.0 ? 1.0 / scale : 1.0, margin = 1e-6 * step;
    std::vector<std::uint32_t> at_lo(kGrid), exact(kGrid);
    for (std::size_t g = 0; g < kGrid; ++g) {
      const double a = lo + static_cast<double>(g) * step;
      at_lo[g] = count_le(a - margin);
      exact[g] = at_lo[g] == count_le(a + step + margin) ? 1u : 0u;
    }
    std::vector<std::uint32_t> counts(4 * cells, 0);
    for (std::size_t i = 0; i < x.size(); ++i) {
      const double v = x[i];
      const auto g = std::min(kGrid - 1, static_cast<std::size_t>((v - lo) * scale));
      const std::uint32_t c = exact[g] ? at_lo[g] : count_le(v);
      ++counts[(i & 3) * cells + c];
    }
    for (std::size_t c = 0; c < cells; ++c)
      observed[c] = static_cast<double>(counts[c]) + counts[cells + c] + counts[2 * cells + c] + counts[3 * cells + c];
  }
  std::vector<double> expected(observed.size());
  for (std::size_t i = 0; i < observed.size(); ++i)
    expected[i] = rule == BinRule::kEqualProbability ? nd / static_cast<double>(bins)
                                                     : nd * cell_probability(edges[i], edges[i + 1]);

  if (rule != BinRule::kEqualProbability) {
    // Merge left to right until each group expects >= 5; a short tail joins the last group.
    std::vector<double> e2{edges.front()}, o2, x2;
    double o_acc = 0.0, e_acc = 0.0;
    for (std::size_t i = 0; i < observed.size(); ++i) {
      o_acc += observed[i];
      e_acc += expected[i];
      if (e_acc >= 5.0) {
        o2.push_back(o_acc);
        x2.push_back(e_acc);
        e2.push_back(edges[i + 1]);
        o_acc = e_acc = 0.0;
      }
    }
    if (e_acc > 0.0 || o_acc > 0.0) {
      if (o2.empty()) {
        o2.push_back(o_acc);
        x2.push_back(e_acc);
        e2.push_back(edges.back());
      } else {
        o2.back() += o_acc;
        x2.back() += e_acc;
        e2.back() = edges.back();
      }
    }
    e2.back() = kInf;
    edges = std::move(e2);
    observed = std::move(o2);
    expected = std::move(x2);
  }
  t.bins = observed.size();
  if (t.bins < 4)
    throw std::invalid_argument(fmt::format("chi-square test: only {} bins left after merging (need >= 4)", t.bins));
  for (std::size_t i = 0; i < t.bins; ++i) {
    const double d = observed[i] - expected[i];
    t.statistic += d * d / expected[i];
  }
  t.dof = static_cast<double>(t.bins) - 3.0;
  const boost::math::chi_squared chi2(t.dof);
  t.critical_value = boost::math::quantile(chi2, 1.0 - alpha);
  t.p_value = boost::math::cdf(boost::math::complement(chi2, t.statistic));
  t.pass = t.statistic <= t.critical_value;
  t.edges = std::move(edges);
  t.observed = std::move(observed);
  t.expected = std::move(expected);
  return t;
}
}  // namespace

const char* to_string(BinRule rule) noexcept {
  switch (rule) {
    case BinRule::kEqualProbability: return "equal_probability";
    case BinRule::kEqualWidth: return "equal_width";
    case BinRule::kQuantizationLevels: return "quantization_levels";
  }
  return "?";
}

Quantization detect_quantization(std::span<const double> x, std::size_t max_levels) {
  Quantization q;
  if (x.size() < 2) {
    q.reason = "fewer than 2 samples";
    return q;
  }
  // Candidate step: the smallest gap between distinct values of a prefix (cheap, and a
  // quantized record shows its adjacent levels within the first few thousand samples).
  std::vector<double> u(x.begin(), x.begin() + static_cast<std::ptrdiff_t>(std::min<std::size_t>(x.size(), 20000)));
  std::sort(u.begin(), u.end());
  u.erase(std::unique(u.begin(), u.end()), u.end());
  if (u.size() < 2) {
    q.reason = "the record's first samples are all equal";
    return q;
  }
  double step = std::numeric_limits<double>::infinity();
  for (std::size_t i = 1; i < u.size(); ++i) step = std::min(step, u[i] - u[i - 1]);
  const double scale = std::max(std::fabs(u.front()), std::fabs(u.back()));
  // Values printed in decimal are multiples of the step only to within their rounding.
  const double tol = 1e-6 * step + 64.0 * std::numeric_limits<double>::epsilon() * scale;
  if (!(step > 16.0 * tol)) {
    q.reason = "distinct values closer than the resolution of their decimal form";
    return q;
  }
  q.offset = u.front() - std::floor(u.front() / step) * step;
  if (q.offset > step - tol) q.offset -= step;
  const auto [lo_it, hi_it] = std::minmax_element(x.begin(), x.end());
  const double k_lo = std::round((*lo_it - q.offset) / step), k_hi = std::round((*hi_it - q.offset) / step);
  if (k_hi - k_lo + 1.0 > static_cast<double>(max_levels)) {
    q.reason = fmt::format("more than {} levels of step {:g}: not a quantized record", max_levels, step);
    return q;
  }
  std::vector<char> seen(static_cast<std::size_t>(k_hi - k_lo) + 1, 0);
  double worst = 0.0;
  const double inv_step = 1.0 / step;  // the deviation check below catches any rounding doubt
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double k = static_cast<double>(round_to_integer((x[i] - q.offset) * inv_step));
    const double off = std::fabs(x[i] - q.offset - k * step);
    worst = std::max(worst, off);
    if (off > tol) {
      q.reason = fmt::format("sample {} ({:g}) is not a multiple of {:g}", i, x[i], step);
      return q;
    }
    seen[static_cast<std::size_t>(k - k_lo)] = 1;
  }
  q.quantized = true;
  q.lsb = step;
  q.levels = static_cast<std::size_t>(std::count(seen.begin(), seen.end(), 1));
  q.span_levels = seen.size();
  q.max_deviation = worst;
  return q;
}

namespace {
// rho_1..rho_lags about the mean, biased (as R's acf); Eigen's vectorised dot products.
std::vector<double> autocorrelations(std::span<const double> x, std::size_t lags) {
  const std::vector<double> c = sample_autocovariances_direct(x, lags, mean(x));
  if (!(c[0] > 0.0)) throw std::invalid_argument("portmanteau test of a constant series");
  std::vector<double> rho;
  for (std::size_t k = 1; k <= lags; ++k) rho.push_back(c[k] / c[0]);
  return rho;
}

PortmanteauTest portmanteau(const std::vector<double>& rho, std::size_t n, std::size_t lags, std::size_t fitted, double alpha,
                            bool ljung) {
  PortmanteauTest t;
  t.name = ljung ? "Ljung-Box" : "Box-Pierce";
  t.lags = lags;
  t.fitted = fitted;
  t.alpha = alpha;
  t.autocorrelations = rho;
  const double nd = static_cast<double>(n);
  double q = 0.0;
  for (std::size_t k = 1; k <= lags; ++k) {
    const double r = rho[k - 1];
    q += ljung ? r * r / (nd - static_cast<double>(k)) : r * r;
  }
  t.statistic = ljung ? nd * (nd + 2.0) * q : nd * q;
  t.dof = static_cast<double>(lags - fitted);
  const boost::math::chi_squared chi2(t.dof);
  t.critical_value = boost::math::quantile(chi2, 1.0 - alpha);
  t.p_value = boost::math::cdf(boost::math::complement(chi2, t.statistic));
  t.pass = t.statistic <= t.critical_value;
  return t;
}

void check_portmanteau(std::size_t n, std::size_t lags, std::size_t fitted, const char* name) {
  if (lags <= fitted)
    throw std::invalid_argument(fmt::format("{} test: {} lags leave no degrees of freedom after {} fitted parameters",
                                            name, lags, fitted));
  if (n <= lags + 1) throw std::invalid_argument(fmt::format("{} test: {} samples for {} lags", name, n, lags));
}
}  // namespace

PortmanteauTest ljung_box_test(std::span<const double> x, std::size_t lags, std::size_t fitted, double alpha) {
  check_portmanteau(x.size(), lags, fitted, "Ljung-Box");
  return portmanteau(autocorrelations(x, lags), x.size(), lags, fitted, alpha, true);
}
PortmanteauTest box_pierce_test(std::span<const double> x, std::size_t lags, std::size_t fitted, double alpha) {
  check_portmanteau(x.size(), lags, fitted, "Box-Pierce");
  return portmanteau(autocorrelations(x, lags), x.size(), lags, fitted, alpha, false);
}
std::pair<PortmanteauTest, PortmanteauTest> portmanteau_tests(std::span<const double> x, std::size_t lags, std::size_t fitted,
                                                              double alpha) {
  check_portmanteau(x.size(), lags, fitted, "Ljung-Box");
  const auto rho = autocorrelations(x, lags);
  return {portmanteau(rho, x.size(), lags, fitted, alpha, true), portmanteau(rho, x.size(), lags, fitted, alpha, false)};
}

}  // namespace rig::analysis
