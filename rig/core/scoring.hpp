// Scoring kernels: the paper's figures (variance reduction, mean preservation, the Table 2
// "covariance"), agreement with the host reference, and confidence
// intervals that respect the series' autocorrelation. Pure functions over spans; no I/O.
// Every metric's name, unit and formula: docs/metrics.md.
#pragma once

#include <cstddef>
#include <span>
#include <vector>

namespace rig::core {

// An estimate with a two-sided confidence interval.
struct Interval {
  double value = 0.0;
  double lo = 0.0;
  double hi = 0.0;
  double confidence = 0.95;
  std::size_t batches = 0;  // batch-means batches the interval was built from
};

// Number of batches used for batch-means intervals, and the confidence they are stated at.
inline constexpr std::size_t kBatches = 20;
inline constexpr double kConfidence = 0.95;

// Sample mean and variance (1/(n-1)): rig/analysis/stats.hpp's mean() and variance(), which
// answer NaN where these throw (an empty series; fewer than 2 samples).
double mean_of(std::span<const double> x);
double variance_of(std::span<const double> x);
// Lag-1 autocovariance (1/n), the paper's Table 2 "covariance" (our reading, docs/metrics.md).
double lag1_autocovariance(std::span<const double> x);

// var(raw) / var(filtered), with a batch-means interval on log(ratio): the record is cut into
// kBatches contiguous batches, the log variance ratio computed per batch, and a Student-t
// interval formed from their spread (batches much longer than the correlation time behave as
// independent), then exponentiated and centred on the whole-record ratio. Needs n >= 20 * kBatches.
Interval variance_reduction(std::span<const double> raw, std::span<const double> filtered);

// mean(filtered) - mean(raw), with a batch-means Student-t interval on the per-batch differences
// of means (accounts for autocorrelation).
Interval mean_shift(std::span<const double> raw, std::span<const double> filtered);

struct Deviation {
  double max_abs = 0.0;
  double rms = 0.0;
  std::size_t worst_index = 0;
};
// |a - b| statistics (board minus reference).
Deviation deviation(std::span<const double> a, std::span<const double> b);

}  // namespace rig::core
