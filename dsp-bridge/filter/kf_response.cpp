#include "kf_response.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>

#include "c3x_float.h"

namespace dsp::filter {

namespace {

using Matrix4cd = Eigen::Matrix<std::complex<double>, 4, 4>;
using Vector4cd = Eigen::Matrix<std::complex<double>, 4, 1>;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double omega_of(const ClosedLoop& cl, double f_hz) {
  if (!std::isfinite(f_hz)) throw std::invalid_argument("kf_response: frequency must be finite");
  return 2.0 * std::numbers::pi * f_hz * cl.sample_period_s;
}

// (I - F e^{-j omega})^-1 K; also returns the LU of the resolvent's argument for reuse.
Vector4cd resolvent_times_gain(const ClosedLoop& cl, double omega, Eigen::PartialPivLU<Matrix4cd>& lu) {
  const std::complex<double> e = std::polar(1.0, -omega);
  const Matrix4cd m = Matrix4cd::Identity() - cl.f.cast<std::complex<double>>() * e;
  lu.compute(m);
  return lu.solve(cl.k.cast<std::complex<double>>());
}

// |H(e^{j omega})|^2.
double power_at(const ClosedLoop& cl, double omega) {
  Eigen::PartialPivLU<Matrix4cd> lu;
  return std::norm(resolvent_times_gain(cl, omega, lu)(0));
}

double inf_norm(const Eigen::Matrix4d& m) { return m.cwiseAbs().rowwise().sum().maxCoeff(); }

void require_stable(const ClosedLoop& cl, const char* who) {
  const double radius = Eigen::EigenSolver<Eigen::Matrix4d>(cl.f, false).eigenvalues().cwiseAbs().maxCoeff();
  if (!(radius < 1.0 - 1e-9))
    throw std::domain_error(std::string(who) + ": closed loop not stable (spectral radius " + std::to_string(radius) +
                            ")");
}

}  // namespace

ClosedLoop closed_loop(const StateMatrix& transition, const StateVector& gain, double sample_period_s) {
  const auto n = transition.rows();
  if (n < 1 || n > 4 || transition.cols() != n || gain.size() != n)
    throw std::invalid_argument("closed_loop: transition must be n x n and gain n, n in 1..4 (got " +
                                std::to_string(transition.rows()) + "x" + std::to_string(transition.cols()) +
                                " and " + std::to_string(gain.size()) + ")");
  if (!(sample_period_s > 0.0) || !std::isfinite(sample_period_s))
    throw std::invalid_argument("closed_loop: sample period must be finite and > 0 s");
  ClosedLoop cl;
  cl.n = static_cast<unsigned>(n);
  cl.sample_period_s = sample_period_s;
  // F = (I - K Z) T = T - K T[0,:]
  cl.f.topLeftCorner(n, n) = transition - gain * transition.row(0);
  cl.k.head(n) = gain;
  return cl;
}

ClosedLoop closed_loop(const FilterDesign& design, double sample_period_s) {
  // The gain the board runs with: the converged Riccati gain for the full forms (the board's
  // recursion converges to it), the configured words for STEADY (rounded to C3x singles).
  StateVector k = design.gain;
  if (design.config.form == KF_FORM_STEADY)
    for (Eigen::Index i = 0; i < k.size(); ++i) k(i) = c3x_to_double(design.config.gain_word[i]);
  return closed_loop(design.transition, k, sample_period_s);
}

TransferFunction transfer_function(const ClosedLoop& cl) {
  const Eigen::Index n = cl.n;
  using Small = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 4, 4>;
  const Small f = cl.f.topLeftCorner(n, n);
  const Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 4, 1> k = cl.k.head(n);
  TransferFunction tf;
  tf.a.assign(static_cast<std::size_t>(n) + 1, 0.0);
  tf.b.assign(static_cast<std::size_t>(n), 0.0);
  tf.a[0] = 1.0;
  // Faddeev-LeVerrier: adj(zI - F) = sum_{j=1..n} M_j z^(n-j), M_1 = I, M_j = F M_{j-1} + c_{j-1} I,
  // c_j = -tr(F M_j) / j.
  Small m = Small::Identity(n, n);
  for (Eigen::Index j = 1; j <= n; ++j) {
    if (j > 1) m = (f * m).eval() + tf.a[static_cast<std::size_t>(j - 1)] * Small::Identity(n, n);
    tf.a[static_cast<std::size_t>(j)] = -(f * m).trace() / static_cast<double>(j);
    tf.b[static_cast<std::size_t>(j - 1)] = (m * k)(0);
  }
  return tf;
}

std::complex<double> frequency_response(const ClosedLoop& cl, double f_hz) {
  Eigen::PartialPivLU<Matrix4cd> lu;
  return resolvent_times_gain(cl, omega_of(cl, f_hz), lu)(0);
}

double dc_gain(const ClosedLoop& cl) {
  const Eigen::Vector4d w = (Eigen::Matrix4d::Identity() - cl.f).partialPivLu().solve(cl.k);
  return w(0);
}

double gain(const ClosedLoop& cl, double f_hz) { return std::abs(frequency_response(cl, f_hz)); }

double phase_rad(const ClosedLoop& cl, double f_hz) { return std::arg(frequency_response(cl, f_hz)); }

double group_delay_s(const ClosedLoop& cl, double f_hz) {
  const double omega = omega_of(cl, f_hz);
  Eigen::PartialPivLU<Matrix4cd> lu;
  const Vector4cd y = resolvent_times_gain(cl, omega, lu);
  const std::complex<double> h = y(0);
  if (h == 0.0) return kNaN;
  // d/domega (I - F e^{-j w})^-1 K = -M^-1 (j F e^{-j w}) M^-1 K
  const std::complex<double> j_e = std::complex<double>(0.0, 1.0) * std::polar(1.0, -omega);
  const Vector4cd fy = cl.f.cast<std::complex<double>>() * y;
  const std::complex<double> dh = -j_e * lu.solve(fy)(0);
  return -(dh / h).imag() * cl.sample_period_s;
}

double group_delay_low_s(const ClosedLoop& cl) {
  const auto lu = (Eigen::Matrix4d::Identity() - cl.f).partialPivLu();
  const Eigen::Vector4d w = lu.solve(cl.k);
  if (w(0) == 0.0) return kNaN;
  const Eigen::Vector4d v = lu.solve(cl.f * w);
  return v(0) / w(0) * cl.sample_period_s;
}

Bandwidth bandwidth_3db(const ClosedLoop& cl) {
  const double nyquist_hz = 0.5 / cl.sample_period_s;
  const double h0 = dc_gain(cl);
  if (h0 == 0.0 || !std::isfinite(h0)) return {kNaN, false};
  const double level = 0.5 * h0 * h0;
  // Scan: geometric from pi 1e-8 (dense where a slow filter's corner lies) merged with uniform.
  constexpr int kGeometric = 4000, kUniform = 2000;
  std::vector<double> grid;
  grid.reserve(kGeometric + kUniform);
  const double pi = std::numbers::pi;
  for (int i = 0; i < kGeometric; ++i) grid.push_back(pi * std::pow(1e-8, 1.0 - static_cast<double>(i) / (kGeometric - 1)));
  for (int i = 1; i <= kUniform; ++i) grid.push_back(pi * static_cast<double>(i) / kUniform);
  std::sort(grid.begin(), grid.end());
  double lo = 0.0;
  for (double w : grid) {
    if (power_at(cl, w) <= level) {
      double hi = w;
      for (int it = 0; it < 200 && hi - lo > 1e-12 * hi; ++it) {
        const double mid = 0.5 * (lo + hi);
        (power_at(cl, mid) <= level ? hi : lo) = mid;
      }
      return {0.5 * (lo + hi) / (2.0 * pi * cl.sample_period_s), true};
    }
    lo = w;
  }
  return {nyquist_hz, false};
}

std::size_t transient_samples(const ClosedLoop& cl, double tol, std::size_t limit) {
  if (!(tol > 0.0)) throw std::invalid_argument("transient_samples: tolerance must be > 0");
  require_stable(cl, "transient_samples");
  // M = sup_j ||F^j||: with k1 the first power whose norm is <= 1/2, every later power is bounded
  // by half the maximum over the powers before k1, so M is that maximum.
  Eigen::Matrix4d p = Eigen::Matrix4d::Identity();
  double sup = 1.0;
  std::size_t k = 0;
  for (; inf_norm(p) > 0.5; ++k) {
    if (k >= limit)
      throw std::domain_error("transient_samples: ||F^k|| still above 1/2 after " + std::to_string(limit) +
                              " samples (closed loop not stable)");
    sup = std::max(sup, inf_norm(p));
    p = cl.f * p;
  }
  // Now continue from k to the first power below tol / sup.
  for (; inf_norm(p) > tol / sup; ++k) {
    if (k >= limit)
      throw std::domain_error("transient_samples: transient above tolerance after " + std::to_string(limit) +
                              " samples");
    p = cl.f * p;
  }
  return k;
}

std::vector<double> step_response(const ClosedLoop& cl, std::size_t samples) {
  std::vector<double> s(samples);
  Eigen::Vector4d x = Eigen::Vector4d::Zero();
  for (std::size_t i = 0; i < samples; ++i) {
    x = cl.f * x + cl.k;
    s[i] = x(0);
  }
  return s;
}

std::vector<double> impulse_response(const ClosedLoop& cl, std::size_t samples) {
  std::vector<double> h(samples);
  Eigen::Vector4d x = cl.k;
  for (std::size_t i = 0; i < samples; ++i) {
    h[i] = x(0);
    x = cl.f * x;
  }
  return h;
}

StepFigures step_figures(const ClosedLoop& cl) {
  require_stable(cl, "step_figures");
  StepFigures fig;
  const auto lu = (Eigen::Matrix4d::Identity() - cl.f).partialPivLu();
  const Eigen::Vector4d w = lu.solve(cl.k);  // s(k) = H(1) - Z F^(k+1) w
  fig.final_value = w(0);
  if (!std::isfinite(fig.final_value)) throw std::domain_error("step_figures: I - F is singular");
  if (fig.final_value == 0.0) {
    fig.rise_time_s = fig.settling_time_s = fig.overshoot = kNaN;
    return fig;
  }
  const double w_norm = std::max(w.cwiseAbs().maxCoeff(), std::numeric_limits<double>::min());
  // |v(k) - 1| <= ||F^(k+1)|| ||w|| / |H(1)|: past the horizon below 1e-9, far inside the band.
  fig.horizon = transient_samples(cl, 1e-9 * std::abs(fig.final_value) / w_norm) + 1;
  const double ts = cl.sample_period_s;
  double t10 = kNaN, t90 = kNaN, vmax = 0.0;
  long last_out = -1;            // last sample index with |v - 1| > 0.02 (s(-1) = 0 is out)
  double v_last_out = 0.0, v_after = kNaN;
  double v_prev = 0.0;
  Eigen::Vector4d x = Eigen::Vector4d::Zero();
  for (std::size_t i = 0; i < fig.horizon; ++i) {
    x = cl.f * x + cl.k;
    const double v = x(0) / fig.final_value;
    const double t_prev = static_cast<double>(i) - 1.0;
    if (std::isnan(t10) && v >= 0.1) t10 = t_prev + (0.1 - v_prev) / (v - v_prev);
    if (std::isnan(t90) && v >= 0.9) t90 = t_prev + (0.9 - v_prev) / (v - v_prev);
    vmax = std::max(vmax, v);
    if (std::abs(v - 1.0) > 0.02) {
      last_out = static_cast<long>(i);
      v_last_out = v;
      v_after = kNaN;
    } else if (std::isnan(v_after)) {
      v_after = v;
    }
    v_prev = v;
  }
  fig.rise_time_s = (t90 - t10) * ts;
  // Enter the band between last_out and last_out + 1 on the edge v_last_out was beyond.
  const double edge = v_last_out > 1.0 ? 1.02 : 0.98;
  const double t_settle = static_cast<double>(last_out) + (edge - v_last_out) / (v_after - v_last_out);
  fig.settling_time_s = std::max(0.0, t_settle) * ts;
  fig.overshoot = std::max(0.0, vmax - 1.0);
  return fig;
}

}  // namespace dsp::filter
