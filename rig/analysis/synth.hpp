// Synthesis of drift records: an ARMA(p, q) process plus bias, linear and quadratic trend and
// optional white measurement noise, from the reproducible generator of rng.hpp. The same spec and
// seed give the same samples on every platform (docs/synthesis.md is the specification).
//
//   arma(k) = sum_i phi_i arma(k-i) + a(k) + sum_j theta_j a(k-j),  a(k) = sqrt(sigma2) g_a(k)
//   x(k)    = bias + trend_per_s t + trend2_per_s2 t^2 + arma(k) + noise_sigma g_w(k),  t = k / rate_hz
//
// with g standard normals drawn from one NormalGenerator in this order: for every step of the
// recursion (burn-in steps first, then the output steps) g_a(k); then, for an output step and
// only when noise_sigma > 0, g_w(k). The recursion starts from zero history and runs burn_in
// steps that are discarded, so the output starts (to within 1e-12 of the AR decay) stationary.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

#include "rig/support/paper_figures.hpp"

namespace rig::analysis {

struct SynthSpec {
  std::vector<double> ar;      // phi_1..phi_p (stationary: all reciprocal roots inside |z| < 1)
  std::vector<double> ma;      // theta_1..theta_q
  double sigma2 = 0.0;         // innovation variance, units^2
  double bias = 0.0;           // units
  double trend_per_s = 0.0;    // units/s
  double trend2_per_s2 = 0.0;  // units/s^2
  double noise_sigma = 0.0;    // standard deviation of added white noise, units
  double rate_hz = 100.0;
  std::optional<std::size_t> burn_in;  // unset: default_burn_in(ar)
};

// The paper's ARMA(2,1) drift model, phi = (1.023, -0.042), theta = (-0.997), bias 2.4899.
// sigma2 = 4.3099e-7 makes the process variance gamma(0) = 1.00820 sigma2 equal Table 1's
// "original" variance 4.3452e-7 (the paper's Table-1 ARMA(2,1) residual variance, 1.1516e-8, is
// not consistent with these coefficients: for them the innovations carry 99 % of the variance).
SynthSpec paper_synth_spec(double rate_hz = 100.0);
inline constexpr double kPaperSigma2 = 4.3099e-7;
inline constexpr double kPaperBias = rig::paper::kBias;

// Burn-in length: the smallest multiple of 1024 that is >= log(1e-12) / log(rho), rho the largest
// AR reciprocal-root modulus, and at least 1024 (1024 for a pure MA). Throws
// std::invalid_argument for a non-stationary AR part.
std::size_t default_burn_in(const std::vector<double>& ar);

// `samples` output samples of the spec with generator seed `seed`. Throws std::invalid_argument
// for a non-stationary AR part, negative sigma2/noise or a non-positive rate.
std::vector<double> synthesize(const SynthSpec& spec, std::size_t samples, std::uint64_t seed);

}  // namespace rig::analysis
