// Closed-form dynamic response of a configured filter: the steady-state Kalman filter as a linear
// time-invariant system from the de-trended input u to the output, its transfer function,
// frequency response, group delay, -3 dB bandwidth and step-response figures. Pure functions of
// a FilterDesign; no I/O. Docs: docs/filter.md, "Dynamic response".
//
// Once the covariance recursion has converged every form (paper, arma, steady) runs
//   x(k) = F x(k-1) + K u(k),   F = (I - K Z) T,   y(k) = Z x(k) = x_0(k)
// (kf_core.c: x_p = T x; x = x_p + K (u - x_p[0]); out = x[0] + m(k)), so
//   H(z) = Z (I - F z^-1)^-1 K,   h(0) = K_0,   h(k) = Z F^k K.
#pragma once

#include <complex>
#include <cstddef>
#include <vector>

#include <Eigen/Core>

#include "kf_host.hpp"

namespace dsp::filter {

// The steady-state closed loop, zero-padded to 4 states (padding adds decoupled states with zero
// gain: the transfer function is unchanged).
struct ClosedLoop {
  unsigned n = 0;                          // state dimension of the design (1..4)
  Eigen::Matrix4d f = Eigen::Matrix4d::Zero();  // (I - K Z) T
  Eigen::Vector4d k = Eigen::Vector4d::Zero();  // steady-state gain
  double sample_period_s = 0.0;
};

// From the design's quantised transition T and the gain the board settles to: the steady-state
// gain K (double) for the full forms, the configured gain words for STEADY. The sample period
// is the board's (1 / rate); it is a parameter because the design's dt only scales the trend
// and may be 0. Throws std::invalid_argument for a bad period or dimension.
ClosedLoop closed_loop(const FilterDesign& design, double sample_period_s);
// From explicit matrices (n x n transition, n-vector gain).
ClosedLoop closed_loop(const StateMatrix& transition, const StateVector& gain, double sample_period_s);

// H(z) = (b_0 + b_1 z^-1 + ... + b_{n-1} z^-(n-1)) / (1 + a_1 z^-1 + ... + a_n z^-n)
// (Faddeev-LeVerrier on F: a = characteristic polynomial, b_{j-1} = Z M_j K).
struct TransferFunction {
  std::vector<double> b;  // numerator, n coefficients
  std::vector<double> a;  // denominator, n + 1 coefficients, a[0] = 1
};
TransferFunction transfer_function(const ClosedLoop& cl);

// H(e^{j 2 pi f T_s}); f in Hz (any finite f; above Nyquist it aliases).
std::complex<double> frequency_response(const ClosedLoop& cl, double f_hz);
double dc_gain(const ClosedLoop& cl);                 // H(1)
double gain(const ClosedLoop& cl, double f_hz);       // |H|
double phase_rad(const ClosedLoop& cl, double f_hz);  // arg H in (-pi, pi]; negative = lag

// Group delay -d arg H / d omega in seconds, exact (derivative of the resolvent), NaN where
// H = 0. group_delay_low_s is its limit at f -> 0: Z (I-F)^-1 F (I-F)^-1 K / H(1), which equals
// the first moment of the impulse response sum k h(k) / sum h(k) times T_s.
double group_delay_s(const ClosedLoop& cl, double f_hz);
double group_delay_low_s(const ClosedLoop& cl);

// The lowest frequency in (0, Nyquist] where |H| falls to |H(1)| / sqrt(2). reached = false when
// it never does below Nyquist (hz is then the Nyquist frequency, a lower bound) or when H(1) = 0
// (hz NaN). Found by a scan (geometric near 0 and uniform, 6000 points) and bisection to
// 1e-12 relative; a dip narrower than the scan step that only touches the level can be missed.
struct Bandwidth {
  double hz = 0.0;
  bool reached = false;
};
Bandwidth bandwidth_3db(const ClosedLoop& cl);

// Samples after which every entry of F^k stays below tol in the infinity norm: the smallest k
// with ||F^k|| <= tol / M, M = sup_j ||F^j|| (so ||F^(k+j)|| <= tol for all j >= 0). A transient
// started at sample 0 has decayed to tol (relative to the state it started from) after it. Throws
// std::domain_error when F is not stable (spectral radius >= 1 - 1e-9: such a loop would take
// ~1e10 samples to settle) or the transient outlasts `limit` samples.
std::size_t transient_samples(const ClosedLoop& cl, double tol, std::size_t limit = 1u << 24);

// Response to a unit step u(k) = 1 for k >= 0 from x = 0: s(k) = Z sum_{j<=k} F^j K, k = 0..n-1.
std::vector<double> step_response(const ClosedLoop& cl, std::size_t samples);
// Response to a unit impulse at k = 0: h(k) = Z F^k K.
std::vector<double> impulse_response(const ClosedLoop& cl, std::size_t samples);

// Step-response figures. Convention (the same for the closed form and for measurements): the
// step is applied at sample 0 (t = 0), the sequence is s(k) at t = k T_s with s(-1) = 0, and
// between samples the response is linear. With v = s / s_final:
//   rise_time_s     = t(v first reaches 0.9) - t(v first reaches 0.1)
//   settling_time_s = the time after which |v - 1| <= 0.02 for good (>= 0)
//   overshoot       = max(0, max v - 1)
// (a delay-free identity reads rise 0.8 T_s, settling 0). final_value = H(1).
struct StepFigures {
  double final_value = 0.0;
  double rise_time_s = 0.0;
  double settling_time_s = 0.0;
  double overshoot = 0.0;
  std::size_t horizon = 0;  // samples evaluated: past it |v - 1| <= 1e-9 for good
};
// NaN figures when H(1) = 0. Throws std::domain_error when F is not stable (as transient_samples).
StepFigures step_figures(const ClosedLoop& cl);

}  // namespace dsp::filter
