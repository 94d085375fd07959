#include "rig/analysis/detrend.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <Eigen/Dense>
#include <boost/math/distributions/fisher_f.hpp>
#include <fmt/format.h>

namespace rig::analysis {
namespace {

struct ScaledFit {
  PolynomialFit fit;
  std::vector<double> residual;
};

ScaledFit fit_scaled(std::span<const double> x, std::span<const double> time_s, int degree, bool keep_residual = true) {
  if (degree < 0 || degree > kMaxTrendDegree)
    throw std::invalid_argument(fmt::format("trend degree {} outside 0..{}", degree, kMaxTrendDegree));
  if (time_s.size() != x.size()) throw std::invalid_argument("trend fit: time and values differ in length");
  const auto n = static_cast<Eigen::Index>(x.size());
  if (n <= degree + 1)
    throw std::invalid_argument(fmt::format("trend of degree {} needs more than {} samples", degree, degree + 1));
  const double t0 = time_s.front();
  const double half = (time_s.back() - t0) / 2.0;  // c' = half as well: the midpoint from t0
  if (!(half > 0.0)) throw std::invalid_argument("trend fit: time does not advance");
  const int cols = degree + 1;
  // Normal equations in u in [-1, 1]: the Gram matrix of 1, u, u^2 there has a condition number
  // below 20, so accumulating sum u^(j+k) and sum u^j x in long double loses nothing a QR of the
  // n x 3 design would keep, at one pass over the data instead of a Householder sweep per column.
  long double su[5] = {}, sy[3] = {};
  const double inv_half = 1.0 / half;
  auto u_of = [&](std::size_t i) { return ((time_s[i] - t0) - half) * inv_half; };
  // Sums in double over blocks of 1024, block sums in long double.
  for (std::size_t start = 0; start < x.size(); start += 1024) {
    const std::size_t end = std::min(x.size(), start + 1024);
    double bu[5] = {}, by[3] = {};
    for (std::size_t i = start; i < end; ++i) {
      const double u = u_of(i), u2 = u * u;
      const double xi = x[i];
      bu[0] += 1.0;
      bu[1] += u;
      bu[2] += u2;
      bu[3] += u2 * u;
      bu[4] += u2 * u2;
      by[0] += xi;
      by[1] += u * xi;
      by[2] += u2 * xi;
    }
    for (int k = 0; k < 5; ++k) su[k] += bu[k];
    for (int k = 0; k < 3; ++k) sy[k] += by[k];
  }
  Eigen::MatrixXd gram(cols, cols);
  Eigen::VectorXd rhs(cols);
  for (int j = 0; j < cols; ++j) {
    rhs(j) = static_cast<double>(sy[j]);
    for (int k = 0; k < cols; ++k) gram(j, k) = static_cast<double>(su[j + k]);
  }
  const Eigen::VectorXd b = gram.ldlt().solve(rhs);
  std::vector<double> residual(keep_residual ? x.size() : 0);
  long double rss = 0.0L;
  for (std::size_t start = 0; start < x.size(); start += 1024) {
    const std::size_t end = std::min(x.size(), start + 1024);
    double block = 0.0;
    for (std::size_t i = start; i < end; ++i) {
      const double u = u_of(i);
      double fitted = 0.0;
      for (int j = cols - 1; j >= 0; --j) fitted = fitted * u + b(j);
      const double r = x[i] - fitted;
      if (keep_residual) residual[i] = r;
      block += r * r;
    }
    rss += block;
  }
  ScaledFit out;
  out.residual = std::move(residual);
  out.fit.degree = degree;
  out.fit.rss = static_cast<double>(rss);
  // b0 + b1 u + b2 u^2 with u = (t - h) / h, t from the first sample: expand in powers of t.
  const double h = half;
  const double b0 = b(0), b1 = cols > 1 ? b(1) : 0.0, b2 = cols > 2 ? b(2) : 0.0;
  std::vector<double> c{b0 - b1 + b2, b1 / h - 2.0 * b2 / h, b2 / (h * h)};
  c.resize(static_cast<std::size_t>(cols));
  out.fit.coefficients = std::move(c);
  return out;
}

}  // namespace

PolynomialFit fit_polynomial(std::span<const double> x, std::span<const double> time_s, int degree) {
  return fit_scaled(x, time_s, degree).fit;
}

DetrendResult detrend(std::span<const double> x, std::span<const double> time_s, const DetrendOptions& options) {
  DetrendResult result;
  TrendFit& trend = result.trend;
  trend.alpha = options.alpha;
  if (options.degree) {
    ScaledFit f = fit_scaled(x, time_s, *options.degree);
    trend.degree = *options.degree;
    trend.coefficients = f.fit.coefficients;
    trend.method = "forced";
    trend.rss = {f.fit.rss};
    result.residual = std::move(f.residual);
    return result;
  }
  trend.method = fmt::format("sequential F-test, alpha = {}", options.alpha);
  std::vector<ScaledFit> fits;
  // RSS of every degree first (no residual arrays); the chosen degree's residual at the end.
  for (int d = 0; d <= kMaxTrendDegree; ++d) fits.push_back(fit_scaled(x, time_s, d, false));
  for (const auto& f : fits) trend.rss.push_back(f.fit.rss);
  const double n = static_cast<double>(x.size());
  int chosen = 0;
  for (int d = 0; d < kMaxTrendDegree; ++d) {
    DegreeTest test;
    test.from_degree = d;
    test.dof_denominator = n - static_cast<double>(d) - 2.0;
    const double rss_big = fits[static_cast<std::size_t>(d + 1)].fit.rss;
    const double rss_small = fits[static_cast<std::size_t>(d)].fit.rss;
    if (test.dof_denominator < 1.0) break;
    if (rss_big > 0.0) {
      test.f_statistic = std::max(0.0, rss_small - rss_big) / (rss_big / test.dof_denominator);
      const boost::math::fisher_f dist(1.0, test.dof_denominator);
      test.p_value = boost::math::cdf(boost::math::complement(dist, test.f_statistic));
    } else {
      // An exact fit of the larger degree: significant unless the smaller one is exact too.
      test.f_statistic = rss_small > 0.0 ? std::numeric_limits<double>::infinity() : 0.0;
      test.p_value = rss_small > 0.0 ? 0.0 : 1.0;
    }
    test.significant = test.p_value < options.alpha;
    trend.tests.push_back(test);
    if (!test.significant) break;
    chosen = d + 1;
  }
  trend.degree = chosen;
  trend.coefficients = fits[static_cast<std::size_t>(chosen)].fit.coefficients;
  result.residual = fit_scaled(x, time_s, chosen).residual;
  return result;
}

DetrendResult detrend(std::span<const double> x, double rate_hz, const DetrendOptions& options) {
  if (!(rate_hz > 0.0)) throw std::invalid_argument("detrend: rate_hz must be positive");
  std::vector<double> t(x.size());
  for (std::size_t i = 0; i < t.size(); ++i) t[i] = static_cast<double>(i) / rate_hz;
  return detrend(x, t, options);
}

std::vector<double> evaluate_polynomial(std::span<const double> coefficients, std::span<const double> time_s) {
  std::vector<double> out(time_s.size(), 0.0);
  for (std::size_t i = 0; i < time_s.size(); ++i) {
    double acc = 0.0;
    for (std::size_t j = coefficients.size(); j-- > 0;) acc = acc * time_s[i] + coefficients[j];
    out[i] = acc;
  }
  return out;
}

}  // namespace rig::analysis
