// Sample autocovariances by FFT (FFTW, Debian's libfftw3): the O(n log n) kernel behind the
// Whittle likelihood of the ARMA fitter and the integrated autocorrelation time of the checks.
#pragma once

#include <cstddef>
#include <span>
#include <vector>

namespace rig::analysis {

// c(h) = (1/n) sum_{t} (x_t - centre)(x_{t+h} - centre), h = 0..min(max_lag, n - 1): the biased
// (1/n) estimator, linear (zero-padded, not circular) correlation. Thread-safe.
std::vector<double> sample_autocovariances(std::span<const double> x, std::size_t max_lag, double centre = 0.0);

// The same by direct sums, blocked so the record is read from memory once for all lags: cheaper
// than the FFT for a few hundred lags or fewer.
// Returns lags first_lag..max_lag (so max_lag - first_lag + 1 values).
std::vector<double> sample_autocovariances_direct(std::span<const double> x, std::size_t max_lag, double centre = 0.0,
                                                  std::size_t first_lag = 0);

}  // namespace rig::analysis
