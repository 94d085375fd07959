// Overlapping Allan deviation of rate samples (gyro practice: IEEE Std 952 / 1554; formulas from
// NIST SP 1065, Riley, "Handbook of Frequency Stability Analysis"), its confidence interval, and
// the slope-line read-off of angle random walk, bias instability and rate random walk.
// Pure functions over spans, no I/O. Conventions and derivations: docs/allan.md.
#pragma once

#include <cstddef>
#include <span>
#include <string>
#include <vector>

namespace rig::analysis {

// Averaging-factor sets m (tau = m / rate_hz), all with 1 <= m <= floor(n / 2), n = sample count:
//   kOctave  1, 2, 4, 8, ...
//   kDecade  1, 2, 4, 10, 20, 40, 100, ... (Stable32's "decade" spacing, 3 per decade)
//   kAll     every m from 1 to floor(n / 2); cost O(n^2 / 2): meant for short records
//            (allan_factors refuses n > kAllMaxSamples).
enum class TauSpacing { kOctave, kDecade, kAll };
inline constexpr std::size_t kAllMaxSamples = 200000;

// Throws std::invalid_argument for n < 2, or n > kAllMaxSamples with kAll.
std::vector<std::size_t> allan_factors(std::size_t n, TauSpacing spacing);

// Overlapping Allan variance at averaging factor m of n rate samples y (SP 1065 eq. 11, written
// with the phase x = cumulative sum of y):
//   avar(m) = sum_{j=0}^{n-2m} (x[j+2m] - 2 x[j+m] + x[j])^2 / (2 m^2 (n - 2m + 1)).
// The mean is removed first and x accumulated in long double, so offsets (gyro bias) cost no
// precision. Needs 1 <= m <= n / 2 (throws std::invalid_argument otherwise).
double overlapping_allan_variance(std::span<const double> y, std::size_t m);

// Non-overlapping Allan variance (SP 1065 eq. 6): M = floor(n / m) adjacent averages ybar_k,
//   avar(m) = sum_{k=0}^{M-2} (ybar_{k+1} - ybar_k)^2 / (2 (M - 1)). Needs M >= 2.
// A second, independent estimator, used to check against the published ADEV tables.
double nonoverlapping_allan_variance(std::span<const double> y, std::size_t m);

// Equivalent degrees of freedom of the overlapping estimator for white FM noise (the noise that
// gives the -1/2 slope: angle random walk for a gyro), Howe, Allan & Barnes 1981, SP 1065 Table 5:
//   edf = [3 (N - 1) / (2m) - 2 (N - 2) / N] * 4 m^2 / (4 m^2 + 5),  N = n + 1 phase points.
// Clamped below at 1.
double allan_edf_white_fm(std::size_t n, std::size_t m);

// The power-law noise types of frequency-stability practice, named for a rate (gyro) record:
// white FM = white rate noise (ARW, ADEV slope -1/2), flicker FM = the flat floor (bias
// instability, slope 0), random walk FM = rate random walk (slope +1/2), white PM = white angle
// noise (slope -1; e.g. quantization of an integrated angle output).
enum class AllanNoise { kWhitePM, kWhiteFM, kFlickerFM, kRandomWalkFM };
const char* to_string(AllanNoise noise) noexcept;
// The noise whose ADEV slope (-1, -1/2, 0, +1/2) is nearest to `slope`.
AllanNoise noise_for_slope(double slope) noexcept;
// Equivalent degrees of freedom of the overlapping ADEV for each noise type: the Howe, Allan &
// Barnes (1981) approximations tabulated in NIST SP 1065 (Riley 2008) Table 5, N = n + 1 phase
// points:
//   white PM:  (N + 1)(N - 2m) / (2 (N - m))
//   white FM:  allan_edf_white_fm
//   flicker FM: m = 1: 2 (N - 2)^2 / (2.3 N - 4.9);  m >= 2: 5 N^2 / (4 m (N + 3m))
//   RW FM:     (N - 2) / m * ((N - 1)^2 - 3 m (N - 1) + 4 m^2) / (N - 3)^2
// Clamped below at 1. IEEE Std 1554-2005 (annex on Allan variance) and IEEE Std 952-1997
// annex C take their confidence intervals from the same chi-square treatment.
double allan_edf(std::size_t n, std::size_t m, AllanNoise noise);

struct AllanPoint {
  std::size_t m = 0;        // averaging factor (samples)
  double tau_s = 0.0;       // m / rate_hz
  double adev = 0.0;        // overlapping Allan deviation, units of the input
  double lo = 0.0;          // chi-square confidence bounds on adev at `confidence`
  double hi = 0.0;
  double edf = 0.0;         // allan_edf(n, m, noise)
  std::size_t n_terms = 0;  // second differences averaged: n - 2m + 1
  double slope = 0.0;       // local log-log slope (central difference; one-sided at the ends)
  AllanNoise noise = AllanNoise::kWhiteFM;  // noise_for_slope(slope): picks the EDF formula
};

struct AllanCurve {
  double rate_hz = 0.0;
  double confidence = 0.683;
  std::size_t n = 0;
  std::vector<AllanPoint> points;
};

// Curve at the given factors (each must satisfy 1 <= m <= n/2; duplicates are kept in order).
// Each point's noise type comes from its local slope (when the factors increase strictly; else
// white FM), its EDF from allan_edf. Bounds: adev * sqrt(edf / chi2_{1-p}(edf)) ..
// adev * sqrt(edf / chi2_{p}(edf)), p = (1-c)/2 (Boost.Math chi_squared quantiles).
// Throws std::invalid_argument for rate_hz <= 0, n < 2, a bad factor, confidence outside (0, 1)
// or non-finite samples. All factors are computed in one blocked sweep over the phase.
// The float overload reads single-precision samples (a raw f32 file mapped into memory) without
// converting them to a double array first.
AllanCurve allan_deviation(std::span<const double> y, double rate_hz, std::span<const std::size_t> factors,
                           double confidence = 0.683);
AllanCurve allan_deviation(std::span<const float> y, double rate_hz, std::span<const std::size_t> factors,
                           double confidence = 0.683);

// Noise terms read off the curve by the IEEE 952 slope-line method (details in docs/allan.md).
// Each term carries the point it was read at, and the chi-square interval of that point's
// ADEV (the point's own EDF, at the curve's confidence) carried through the same line; a term
// whose region is not in the curve has found = false and value NaN.
//   arw: slope -1/2 line through the point whose slope is closest to -1/2 (within 0.25), left of
//        the global minimum, read at tau = 1 s: N = adev * sqrt(tau). Units: input units * sqrt(s)
//        (deg/s input: deg/sqrt(s); times 60 for deg/sqrt(h)).
//   bias_instability: the FIRST flat minimum: the first interior local minimum of the curve
//        (points with at least 2 edf), B = adev / sqrt(2 ln 2 / pi) = adev / 0.664. Units: input
//        units. `minimum` is the ADEV there (what a datasheet's "in-run bias stability" quotes).
//   bias_instability_global: the same at the smallest ADEV of the curve (points with >= 2 edf),
//        when interior and the next point is not lower (a curve still falling has no floor);
//        often the same point; on a record of a few hours a later dip rests on few degrees of
//        freedom.
//   rrw: slope +1/2 line through the point whose slope is closest to +1/2 (within 0.25), right of
//        the global minimum, read at tau = 3 s: K = adev * sqrt(3 / tau). Units: input units / sqrt(s).
struct NoiseTerm {
  bool found = false;
  double value = 0.0;
  double lo = 0.0;        // confidence interval of value (the curve's confidence)
  double hi = 0.0;
  double edf = 0.0;       // degrees of freedom of the point it was read at
  double minimum = 0.0;   // ADEV at that point (bias instability terms)
  std::size_t point = 0;  // index into AllanCurve::points the line passes through
  double slope = 0.0;     // the local slope there
};
struct NoiseTerms {
  NoiseTerm arw;
  NoiseTerm bias_instability;         // first flat minimum
  NoiseTerm bias_instability_global;  // global minimum
  NoiseTerm rrw;
};
inline constexpr double kBiasInstabilityFactor = 0.66428;  // sqrt(2 ln 2 / pi)
NoiseTerms read_noise_terms(const AllanCurve& curve);

}  // namespace rig::analysis
