// Overlapping Allan deviation via the phase (cumulative-sum) form: each tau costs one O(n) pass.
#include "rig/analysis/allan.hpp"

#include <algorithm>
#include <memory>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include <boost/math/distributions/chi_squared.hpp>
#include <Eigen/Core>
#include <fmt/format.h>

namespace rig::analysis {
namespace {

void check_factor(std::size_t n, std::size_t m) {
  if (m < 1 || m > n / 2)
    throw std::invalid_argument(fmt::format("allan: averaging factor {} outside 1..{} (n = {})", m, n / 2, n));
}

// Phase x[0..n]: x[k] = sum_{i<k} (y[i] - mean). Removing the mean changes no second difference
// but keeps |x| near sqrt(n) sigma instead of n |mean|; the long double running sum keeps the
// rounding of the accumulation below the final rounding of each x[k] to double. The buffer is
// left uninitialised until written (no zero-fill pass over 80 MB for 1e7 samples).
struct Phase {
  std::unique_ptr<double[]> x;
  std::size_t n = 0;  // samples; x holds n + 1 values
};

template <class T>
Phase phase_of(std::span<const T> y) {
  if (y.size() < 2) throw std::invalid_argument(fmt::format("allan: need at least 2 samples, got {}", y.size()));
  long double total = 0.0L;
  for (T v : y) total += static_cast<long double>(v);
  if (!std::isfinite(static_cast<double>(total))) {
    for (std::size_t i = 0; i < y.size(); ++i)
      if (!std::isfinite(static_cast<double>(y[i]))) throw std::invalid_argument(fmt::format("allan: sample {} is not finite", i));
  }
  const long double mean = total / static_cast<long double>(y.size());
  Phase ph;
  ph.n = y.size();
  ph.x.reset(new double[y.size() + 1]);
  double* x = ph.x.get();
  long double acc = 0.0L;
  x[0] = 0.0;
  for (std::size_t i = 0; i < y.size(); ++i) {
    acc += static_cast<long double>(y[i]) - mean;
    x[i + 1] = static_cast<double>(acc);
  }
  return ph;
}

// sum_j (x[j+2m] - 2 x[j+m] + x[j])^2 / (2 m^2 terms) for every factor, in ONE sweep over j in
// blocks of kBlock: the block x[j0..j0+kBlock) is read from memory once for all factors, and
// with octave factors the shifted blocks x[j0 + m ..] of one factor are the x[j0 + 2m' ..] of
// the previous one, so at 1e7 samples (an 80 MB phase, beyond every cache) each line of x comes
// from DRAM about once per distinct shift instead of three times per factor. Each block sum is
// Eigen's packet (SIMD) reduction; block sums are added in long double, so the error stays near
// one block's worth of double rounding at any length.
std::vector<double> avar_sweep(const Phase& ph, std::span<const std::size_t> factors) {
  constexpr std::size_t kBlock = 2048;
  const std::size_t n = ph.n;
  const double* x = ph.x.get();
  std::vector<long double> total(factors.size(), 0.0L);
  std::size_t max_terms = 0;
  for (std::size_t m : factors) max_terms = std::max(max_terms, n - 2 * m + 1);
  for (std::size_t j0 = 0; j0 < max_terms; j0 += kBlock) {
    for (std::size_t f = 0; f < factors.size(); ++f) {
      const std::size_t m = factors[f], terms = n - 2 * m + 1;
      if (j0 >= terms) continue;
      const auto len = static_cast<Eigen::Index>(std::min(kBlock, terms - j0));
      const Eigen::Map<const Eigen::ArrayXd> a(x + j0, len), b(x + j0 + m, len), c(x + j0 + 2 * m, len);
      total[f] += static_cast<long double>(((c - 2.0 * b) + a).square().sum());
    }
  }
  std::vector<double> out(factors.size());
  for (std::size_t f = 0; f < factors.size(); ++f) {
    const long double md = static_cast<long double>(factors[f]);
    out[f] = static_cast<double>(total[f] / (2.0L * md * md * static_cast<long double>(n - 2 * factors[f] + 1)));
  }
  return out;
}

AllanCurve curve_from_phase(const Phase& ph, double rate_hz, std::span<const std::size_t> factors, double confidence) {
  if (!(rate_hz > 0.0) || !std::isfinite(rate_hz))
    throw std::invalid_argument(fmt::format("allan: rate_hz must be positive, got {}", rate_hz));
  if (!(confidence > 0.0 && confidence < 1.0))
    throw std::invalid_argument(fmt::format("allan: confidence must be in (0, 1), got {}", confidence));
  const std::size_t n = ph.n;
  for (std::size_t m : factors) check_factor(n, m);
  AllanCurve curve;
  curve.rate_hz = rate_hz;
  curve.confidence = confidence;
  curve.n = n;
  const std::vector<double> avar = avar_sweep(ph, factors);
  for (std::size_t i = 0; i < factors.size(); ++i) {
    AllanPoint pt;
    pt.m = factors[i];
    pt.tau_s = static_cast<double>(pt.m) / rate_hz;
    pt.adev = std::sqrt(avar[i]);
    pt.n_terms = n - 2 * pt.m + 1;
    curve.points.push_back(pt);
  }
  // Local slopes pick each point's noise type (and so its EDF) when the taus increase.
  auto& pts = curve.points;
  bool increasing = pts.size() >= 2;
  for (std::size_t i = 1; i < pts.size(); ++i) increasing = increasing && pts[i].m > pts[i - 1].m;
  for (const auto& pt : pts) increasing = increasing && pt.adev > 0.0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (increasing) {
      const std::size_t lo = i == 0 ? 0 : i - 1, hi = i + 1 == pts.size() ? i : i + 1;
      pts[i].slope = (std::log(pts[hi].adev) - std::log(pts[lo].adev)) / (std::log(pts[hi].tau_s) - std::log(pts[lo].tau_s));
      pts[i].noise = noise_for_slope(pts[i].slope);
    }
    pts[i].edf = allan_edf(n, pts[i].m, pts[i].noise);
    const double p = (1.0 - confidence) / 2.0;
    const boost::math::chi_squared chi2(pts[i].edf);
    pts[i].lo = pts[i].adev * std::sqrt(pts[i].edf / boost::math::quantile(chi2, 1.0 - p));
    pts[i].hi = pts[i].adev * std::sqrt(pts[i].edf / boost::math::quantile(chi2, p));
  }
  return curve;
}

}  // namespace

const char* to_string(AllanNoise noise) noexcept {
  switch (noise) {
    case AllanNoise::kWhitePM: return "white PM";
    case AllanNoise::kWhiteFM: return "white FM";
    case AllanNoise::kFlickerFM: return "flicker FM";
    case AllanNoise::kRandomWalkFM: return "random walk FM";
  }
  return "?";
}

AllanNoise noise_for_slope(double slope) noexcept {
  if (slope < -0.75) return AllanNoise::kWhitePM;
  if (slope < -0.25) return AllanNoise::kWhiteFM;
  if (slope < 0.25) return AllanNoise::kFlickerFM;
  return AllanNoise::kRandomWalkFM;
}

double allan_edf(std::size_t n, std::size_t m, AllanNoise noise) {
  const double big_n = static_cast<double>(n) + 1.0, md = static_cast<double>(m);
  double edf = 1.0;
  switch (noise) {
    case AllanNoise::kWhitePM: edf = (big_n + 1.0) * (big_n - 2.0 * md) / (2.0 * (big_n - md)); break;
    case AllanNoise::kWhiteFM: return allan_edf_white_fm(n, m);
    case AllanNoise::kFlickerFM:
      edf = m == 1 ? 2.0 * (big_n - 2.0) * (big_n - 2.0) / (2.3 * big_n - 4.9) : 5.0 * big_n * big_n / (4.0 * md * (big_n + 3.0 * md));
      break;
    case AllanNoise::kRandomWalkFM:
      edf = (big_n - 2.0) / md * ((big_n - 1.0) * (big_n - 1.0) - 3.0 * md * (big_n - 1.0) + 4.0 * md * md) /
            ((big_n - 3.0) * (big_n - 3.0));
      break;
  }
  return std::max(edf, 1.0);
}

std::vector<std::size_t> allan_factors(std::size_t n, TauSpacing spacing) {
  if (n < 2) throw std::invalid_argument(fmt::format("allan: need at least 2 samples, got {}", n));
  const std::size_t max_m = n / 2;
  std::vector<std::size_t> out;
  switch (spacing) {
    case TauSpacing::kOctave:
      for (std::size_t m = 1; m <= max_m; m *= 2) out.push_back(m);
      break;
    case TauSpacing::kDecade:
      for (std::size_t d = 1; d <= max_m; d *= 10)
        for (std::size_t k : {1u, 2u, 4u})
          if (d * k <= max_m) out.push_back(d * k);
      break;
    case TauSpacing::kAll:
      if (n > kAllMaxSamples)
        throw std::invalid_argument(fmt::format(
            "allan: 'all' taus on {} samples would cost O(n^2); use octave, decade or a list (limit {} samples)",
            n, kAllMaxSamples));
      for (std::size_t m = 1; m <= max_m; ++m) out.push_back(m);
      break;
  }
  return out;
}

double overlapping_allan_variance(std::span<const double> y, std::size_t m) {
  const Phase ph = phase_of(y);
  check_factor(y.size(), m);
  const std::size_t f[] = {m};
  return avar_sweep(ph, f)[0];
}

double nonoverlapping_allan_variance(std::span<const double> y, std::size_t m) {
  if (y.size() < 2) throw std::invalid_argument(fmt::format("allan: need at least 2 samples, got {}", y.size()));
  for (std::size_t i = 0; i < y.size(); ++i)
    if (!std::isfinite(y[i])) throw std::invalid_argument(fmt::format("allan: sample {} is not finite", i));
  if (m < 1 || y.size() / m < 2)
    throw std::invalid_argument(fmt::format("allan: averaging factor {} leaves fewer than 2 averages", m));
  const std::size_t groups = y.size() / m;
  long double sum = 0.0L;
  long double prev = 0.0L;
  for (std::size_t k = 0; k < groups; ++k) {
    long double avg = 0.0L;
    for (std::size_t i = 0; i < m; ++i) avg += y[k * m + i];
    avg /= static_cast<long double>(m);
    if (k > 0) sum += (avg - prev) * (avg - prev);
    prev = avg;
  }
  return static_cast<double>(sum / (2.0L * static_cast<long double>(groups - 1)));
}

double allan_edf_white_fm(std::size_t n, std::size_t m) {
  const double big_n = static_cast<double>(n) + 1.0;  // phase points
  const double md = static_cast<double>(m);
  const double edf = (3.0 * (big_n - 1.0) / (2.0 * md) - 2.0 * (big_n - 2.0) / big_n) * 4.0 * md * md /
                     (4.0 * md * md + 5.0);
  return std::max(edf, 1.0);
}

AllanCurve allan_deviation(std::span<const double> y, double rate_hz, std::span<const std::size_t> factors,
                           double confidence) {
  if (!(rate_hz > 0.0) || !std::isfinite(rate_hz))
    throw std::invalid_argument(fmt::format("allan: rate_hz must be positive, got {}", rate_hz));
  return curve_from_phase(phase_of(y), rate_hz, factors, confidence);
}

AllanCurve allan_deviation(std::span<const float> y, double rate_hz, std::span<const std::size_t> factors,
                           double confidence) {
  if (!(rate_hz > 0.0) || !std::isfinite(rate_hz))
    throw std::invalid_argument(fmt::format("allan: rate_hz must be positive, got {}", rate_hz));
  return curve_from_phase(phase_of(y), rate_hz, factors, confidence);
}

NoiseTerms read_noise_terms(const AllanCurve& curve) {
  NoiseTerms out;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  out.arw.value = out.bias_instability.value = out.bias_instability_global.value = out.rrw.value = nan;
  const auto& pts = curve.points;
  if (pts.size() < 2) return out;
  for (const auto& p : pts)
    if (!(p.adev > 0.0) || !(p.tau_s > 0.0)) return out;  // log-log slope undefined
  for (std::size_t i = 1; i < pts.size(); ++i)
    if (!(pts[i].tau_s > pts[i - 1].tau_s)) return out;  // needs increasing tau

  std::vector<double> slope(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const std::size_t lo = i == 0 ? 0 : i - 1;
    const std::size_t hi = i + 1 == pts.size() ? i : i + 1;
    slope[i] = (std::log(pts[hi].adev) - std::log(pts[lo].adev)) / (std::log(pts[hi].tau_s) - std::log(pts[lo].tau_s));
  }

  // The global minimum, among points with at least 2 degrees of freedom (the last octaves of a
  // record rest on a handful of differences and scatter by tens of percent).
  std::size_t imin = pts.size();
  for (std::size_t i = 0; i < pts.size(); ++i)
    if (pts[i].edf >= 2.0 && (imin == pts.size() || pts[i].adev < pts[imin].adev)) imin = i;
  if (imin == pts.size()) imin = 0;
  // The first flat minimum: the first interior local minimum (with >= 2 edf).
  std::size_t ifirst = pts.size();
  for (std::size_t i = 1; i + 1 < pts.size() && ifirst == pts.size(); ++i)
    if (pts[i].edf >= 2.0 && pts[i].adev < pts[i - 1].adev && pts[i].adev <= pts[i + 1].adev) ifirst = i;

  auto closest = [&](std::size_t from, std::size_t to, double target) {
    NoiseTerm t;
    double best = 0.25;
    for (std::size_t i = from; i <= to; ++i) {
      const double d = std::abs(slope[i] - target);
      if (d <= best) {
        best = d;
        t.found = true;
        t.point = i;
        t.slope = slope[i];
      }
    }
    return t;
  };
  // A term's interval: the point's ADEV interval carried through the same line (factor).
  auto finish = [&](NoiseTerm& t, double factor) {
    if (!t.found) return;
    const AllanPoint& p = pts[t.point];
    t.value = p.adev * factor;
    t.lo = p.lo * factor;
    t.hi = p.hi * factor;
    t.edf = p.edf;
    t.minimum = p.adev;
  };

  out.arw = closest(0, ifirst < pts.size() ? ifirst : imin, -0.5);
  if (out.arw.found) finish(out.arw, std::sqrt(pts[out.arw.point].tau_s));

  out.rrw = closest(imin, pts.size() - 1, 0.5);
  if (out.rrw.found) finish(out.rrw, std::sqrt(3.0 / pts[out.rrw.point].tau_s));

  // A minimum at either end of the curve is no flat region: the curve is still falling (record
  // too short) or rises from the start.
  // ... and only where the curve rises after it: the smallest of the points with >= 2 edf may be
  // the last of them on a curve still falling (then there is no floor yet).
  if (imin > 0 && imin + 1 < pts.size() && pts[imin].adev <= pts[imin + 1].adev) {
    out.bias_instability_global.found = true;
    out.bias_instability_global.point = imin;
    out.bias_instability_global.slope = slope[imin];
    finish(out.bias_instability_global, 1.0 / kBiasInstabilityFactor);
  }
  if (ifirst < pts.size()) {
    out.bias_instability.found = true;
    out.bias_instability.point = ifirst;
    out.bias_instability.slope = slope[ifirst];
    finish(out.bias_instability, 1.0 / kBiasInstabilityFactor);
  }
  return out;
}

}  // namespace rig::analysis
