#include "rig/core/scoring.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <boost/math/distributions/students_t.hpp>

#include "rig/analysis/stats.hpp"

namespace rig::core {
namespace {

void require_same(std::span<const double> a, std::span<const double> b, const char* what) {
  if (a.size() != b.size()) throw std::invalid_argument(std::string(what) + ": series lengths differ");
}

// Student-t interval half-width for the mean of `values`.
double t_half_width(const std::vector<double>& values, double confidence) {
  const std::size_t k = values.size();
  double m = 0;
  for (double v : values) m += v;
  m /= static_cast<double>(k);
  double s2 = 0;
  for (double v : values) s2 += (v - m) * (v - m);
  s2 /= static_cast<double>(k - 1);
  boost::math::students_t t(static_cast<double>(k - 1));
  double q = boost::math::quantile(boost::math::complement(t, (1.0 - confidence) / 2.0));
  return q * std::sqrt(s2 / static_cast<double>(k));
}

std::span<const double> batch(std::span<const double> x, std::size_t i, std::size_t batches) {
  const std::size_t len = x.size() / batches;
  return x.subspan(i * len, len);
}

}  // namespace

double mean_of(std::span<const double> x) {
  if (x.empty()) throw std::invalid_argument("mean of an empty series");
  return rig::analysis::mean(x);
}

double variance_of(std::span<const double> x) {
  if (x.size() < 2) throw std::invalid_argument("variance needs at least 2 samples");
  return rig::analysis::variance(x);
}

double lag1_autocovariance(std::span<const double> x) {
  if (x.size() < 2) throw std::invalid_argument("autocovariance needs at least 2 samples");
  const double m = mean_of(x);
  long double s = 0;
  for (std::size_t i = 1; i < x.size(); ++i) s += (x[i] - m) * (x[i - 1] - m);
  return static_cast<double>(s / static_cast<long double>(x.size()));
}

Interval variance_reduction(std::span<const double> raw, std::span<const double> filtered) {
  require_same(raw, filtered, "variance_reduction");
  if (raw.size() < 20 * kBatches) throw std::invalid_argument("variance_reduction: too few samples for batch means");
  Interval out;
  out.value = variance_of(raw) / variance_of(filtered);
  std::vector<double> logs;
  for (std::size_t i = 0; i < kBatches; ++i)
    logs.push_back(std::log(variance_of(batch(raw, i, kBatches)) / variance_of(batch(filtered, i, kBatches))));
  const double h = t_half_width(logs, kConfidence);
  out.lo = out.value * std::exp(-h);
  out.hi = out.value * std::exp(h);
  out.confidence = kConfidence;
  out.batches = kBatches;
  return out;
}

Interval mean_shift(std::span<const double> raw, std::span<const double> filtered) {
  require_same(raw, filtered, "mean_shift");
  if (raw.size() < 2 * kBatches) throw std::invalid_argument("mean_shift: too few samples for batch means");
  Interval out;
  out.value = mean_of(filtered) - mean_of(raw);
  std::vector<double> diffs;
  for (std::size_t i = 0; i < kBatches; ++i)
    diffs.push_back(mean_of(batch(filtered, i, kBatches)) - mean_of(batch(raw, i, kBatches)));
  const double h = t_half_width(diffs, kConfidence);
  out.lo = out.value - h;
  out.hi = out.value + h;
  out.confidence = kConfidence;
  out.batches = kBatches;
  return out;
}

Deviation deviation(std::span<const double> a, std::span<const double> b) {
  require_same(a, b, "deviation");
  Deviation d;
  long double s = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const double e = std::abs(a[i] - b[i]);
    s += static_cast<long double>(e) * e;
    if (e > d.max_abs) {
      d.max_abs = e;
      d.worst_index = i;
    }
  }
  d.rms = a.empty() ? 0.0 : std::sqrt(static_cast<double>(s / static_cast<long double>(a.size())));
  return d;
}

}  // namespace rig::core
