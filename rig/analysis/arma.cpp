// Exact Gaussian ARMA likelihood (Kalman filter on Harvey's state-space form) and the maximum-
// likelihood fitter built on it.
#include "rig/analysis/arma.hpp"
#include "rig/analysis/arma_detail.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

#include <Eigen/Dense>
#include <fmt/format.h>

namespace rig::analysis {
namespace detail {

constexpr double kNegInf = -std::numeric_limits<double>::infinity();

// Levinson step-down: true when 1 - sum a_i z^i has all its roots outside the unit circle.
bool step_down_ok(std::span<const double> a, double* pacf) {
  std::vector<double> cur(a.begin(), a.end());
  for (int k = static_cast<int>(cur.size()); k >= 1; --k) {
    const double rk = cur[static_cast<std::size_t>(k - 1)];
    if (!(std::abs(rk) < 1.0)) return false;
    if (pacf) pacf[k - 1] = rk;
    std::vector<double> next(static_cast<std::size_t>(k - 1));
    for (int j = 1; j < k; ++j) {
      next[static_cast<std::size_t>(j - 1)] =
          (cur[static_cast<std::size_t>(j - 1)] + rk * cur[static_cast<std::size_t>(k - j - 1)]) / (1.0 - rk * rk);
    }
    cur.swap(next);
  }
  return true;
}

// Levinson step-up: partial autocorrelations (|r| < 1) to the coefficients of 1 - sum a_i z^i.
void step_up(const double* pacf, int m, double* a) {
  std::array<double, 8> prev{};
  for (int k = 1; k <= m; ++k) {
    for (int j = 0; j < k - 1; ++j) prev[static_cast<std::size_t>(j)] = a[j];
    const double rk = pacf[k - 1];
    for (int j = 1; j < k; ++j) a[j - 1] = prev[static_cast<std::size_t>(j - 1)] - rk * prev[static_cast<std::size_t>(k - j - 1)];
    a[k - 1] = rk;
  }
}

StateModel make_state_model(std::span<const double> ar, std::span<const double> ma) {
  StateModel m;
  m.r = std::max<int>(static_cast<int>(ar.size()), static_cast<int>(ma.size()) + 1);
  if (m.r > kMaxState) {
    throw std::invalid_argument(fmt::format("ARMA likelihood: order ({}, {}) exceeds ({}, {})",
                                            ar.size(), ma.size(), kMaxArOrder, kMaxMaOrder));
  }
  for (std::size_t i = 0; i < ar.size(); ++i) m.phi[i] = ar[i];
  m.rr[0] = 1.0;
  for (std::size_t j = 0; j < ma.size(); ++j) m.rr[j + 1] = ma[j];
  return m;
}

// One pass of the filter with sigma2 = 1 (F = sigma2 f). The Riccati recursion does not depend
// on the data; once P stops changing (every entry within 1e-14 relative) the gain is frozen and
// the rest runs as the steady-state innovation recursion, a few flops per sample. With an MA
// root at 0.997, P settles after ~5e3 samples.
template <int R>
KalmanSums kalman_pass(std::span<const double> x, const StateModel& m, double* residuals) {
  KalmanSums out;
  double p[R][R];
  if (!stationary_covariance<R>(m, p)) return out;
  double phi[R], rr[R], a[R] = {};
  for (int i = 0; i < R; ++i) {
    phi[i] = m.phi[static_cast<std::size_t>(i)];
    rr[i] = m.rr[static_cast<std::size_t>(i)];
  }
  const std::size_t n = x.size();
  std::size_t t = 0;
  double gain[R];
  double f = p[0][0];
  bool steady = false;
  for (; t < n; ++t) {
    f = p[0][0];
    if (!(f > 0.0) || !std::isfinite(f)) return out;
    const double v = x[t] - a[0];
    if (residuals) residuals[t] = v;
    out.ssq += v * v / f;
    out.sum_log_f += std::log(f);
    double pc[R];  // P[:,0]
    for (int i = 0; i < R; ++i) pc[i] = p[i][0];
    for (int i = 0; i < R; ++i) gain[i] = phi[i] + (i + 1 < R ? pc[i + 1] / f : 0.0);
    const double a0 = a[0];
    for (int i = 0; i < R; ++i) a[i] = phi[i] * a0 + (i + 1 < R ? a[i + 1] : 0.0) + gain[i] * v;
    // P(k+1) = shift(P - P[:,0] P[0,:] / f) + R R'; T's structure makes the shift exact.
    double pn[R][R];
    double change = 0.0, scale = 0.0;
    for (int i = 0; i < R; ++i) {
      for (int j = 0; j < R; ++j) {
        const double mij = (i + 1 < R && j + 1 < R) ? p[i + 1][j + 1] - pc[i + 1] * pc[j + 1] / f : 0.0;
        pn[i][j] = mij + rr[i] * rr[j];
        change = std::max(change, std::abs(pn[i][j] - p[i][j]));
        scale = std::max(scale, std::abs(pn[i][j]));
      }
    }
    for (int i = 0; i < R; ++i)
      for (int j = 0; j < R; ++j) p[i][j] = pn[i][j];
    if (change <= 1e-14 * scale) {
      steady = true;
      ++t;
      break;
    }
  }
  if (steady && t < n) {
    out.steady_from = t;
    f = p[0][0];
    for (int i = 0; i < R; ++i) gain[i] = phi[i] + (i + 1 < R ? p[i + 1][0] / f : 0.0);
    double ssq0 = 0.0, ssq1 = 0.0;
    if (residuals == nullptr) {
      for (; t < n; ++t) {
        const double v = x[t] - a[0];
        ssq0 += v * v;
        const double a0 = a[0];
        for (int i = 0; i < R - 1; ++i) a[i] = phi[i] * a0 + a[i + 1] + gain[i] * v;
        a[R - 1] = phi[R - 1] * a0 + gain[R - 1] * v;
      }
    } else {
      for (; t < n; ++t) {
        const double v = x[t] - a[0];
        residuals[t] = v;
        ssq1 += v * v;
        const double a0 = a[0];
        for (int i = 0; i < R - 1; ++i) a[i] = phi[i] * a0 + a[i + 1] + gain[i] * v;
        a[R - 1] = phi[R - 1] * a0 + gain[R - 1] * v;
      }
    }
    out.ssq += (ssq0 + ssq1) / f;
    out.sum_log_f += static_cast<double>(n - out.steady_from) * std::log(f);
  } else {
    out.steady_from = n;
  }
  out.ok = std::isfinite(out.ssq) && std::isfinite(out.sum_log_f);
  return out;
}

KalmanSums run_filter(std::span<const double> x, std::span<const double> ar,
                      std::span<const double> ma, double* residuals) {
  if (!step_down_ok(ar)) return {};
  const StateModel m = make_state_model(ar, ma);
  switch (m.r) {
    case 1: return kalman_pass<1>(x, m, residuals);
    case 2: return kalman_pass<2>(x, m, residuals);
    case 3: return kalman_pass<3>(x, m, residuals);
    case 4: return kalman_pass<4>(x, m, residuals);
    default: return kalman_pass<kMaxState>(x, m, residuals);
  }
}

double concentrated_from(const KalmanSums& s, std::size_t n, double* sigma2) {
  const double dn = static_cast<double>(n);
  const double s2 = s.ssq / dn;
  if (sigma2) *sigma2 = s2;
  if (!s.ok || !(s2 > 0.0)) return kNegInf;
  return -0.5 * dn * (std::log(2.0 * std::numbers::pi) + 1.0 + std::log(s2)) - 0.5 * s.sum_log_f;
}

void require_series(std::span<const double> x, std::size_t min_n, const char* who) {
  if (x.size() < min_n) {
    throw std::invalid_argument(fmt::format("{}: {} samples, need at least {}", who, x.size(), min_n));
  }
  for (std::size_t k = 0; k < x.size(); ++k) {
    if (!std::isfinite(x[k])) throw std::invalid_argument(fmt::format("{}: sample {} is not finite", who, k));
  }
}

// ---------------------------------------------------------------------------------------------
// The fitter works on the standardised series y = x / s in an unconstrained parametrisation:
// u -> partial autocorrelations tanh(u) -> coefficients (Jones 1980, Monahan 1984), separately
// for the AR polynomial and for the MA polynomial (theta = -a), so every u is stationary and
// invertible. |u| is capped at 15 (|pacf| < 1 - 1e-12): the boundary can be approached closely.

Coefs coefs_from_u(const Eigen::VectorXd& u, int p, int q) {
  Coefs c;
  c.ar.assign(static_cast<std::size_t>(p), 0.0);
  c.ma.assign(static_cast<std::size_t>(q), 0.0);
  std::array<double, 8> r{};
  for (int i = 0; i < p; ++i) r[static_cast<std::size_t>(i)] = std::tanh(std::clamp(u(i), -kUCap, kUCap));
  step_up(r.data(), p, c.ar.data());
  for (int j = 0; j < q; ++j) r[static_cast<std::size_t>(j)] = std::tanh(std::clamp(u(p + j), -kUCap, kUCap));
  step_up(r.data(), q, c.ma.data());
  for (double& v : c.ma) v = -v;
  return c;
}

// Reflects reciprocal roots outside the unit circle inside and caps their modulus, so a start
// from a moment estimator is always admissible. Works on 1 - sum a_i z^i.
std::vector<double> admissible(std::vector<double> a, double max_modulus) {
  if (a.empty()) return a;
  std::vector<double> c(a.size());
  for (std::size_t i = 0; i < a.size(); ++i) c[i] = -a[i];
  auto roots = ma_reciprocal_roots(c);  // roots of z^m - a1 z^(m-1) - ...
  bool changed = false;
  for (auto& z : roots) {
    const double mod = std::abs(z);
    if (mod >= 1.0 && mod > 0.0) { z = 1.0 / std::conj(z); changed = true; }
    if (std::abs(z) > max_modulus) { z *= max_modulus / std::abs(z); changed = true; }
  }
  if (!changed && step_down_ok(a)) return a;
  // Rebuild prod (1 - z_i B) = 1 - sum a_j B^j.
  std::vector<std::complex<double>> poly{1.0};
  for (const auto& z : roots) {
    std::vector<std::complex<double>> next(poly.size() + 1, 0.0);
    for (std::size_t k = 0; k < poly.size(); ++k) {
      next[k] += poly[k];
      next[k + 1] -= z * poly[k];
    }
    poly.swap(next);
  }
  for (std::size_t j = 0; j < a.size(); ++j) a[j] = -poly[j + 1].real();
  return a;
}

Eigen::VectorXd u_from_coefs(const std::vector<double>& ar, const std::vector<double>& ma) {
  const int p = static_cast<int>(ar.size()), q = static_cast<int>(ma.size());
  Eigen::VectorXd u(p + q);
  std::array<double, 8> r{};
  const auto a_ar = admissible(ar, 0.995);
  if (!step_down_ok(a_ar, r.data())) r.fill(0.0);
  for (int i = 0; i < p; ++i) u(i) = std::atanh(r[static_cast<std::size_t>(i)]);
  std::vector<double> neg(ma.size());
  for (std::size_t j = 0; j < ma.size(); ++j) neg[j] = -ma[j];
  const auto a_ma = admissible(neg, 0.998);
  r.fill(0.0);
  if (!step_down_ok(a_ma, r.data())) r.fill(0.0);
  for (int j = 0; j < q; ++j) u(p + j) = std::atanh(r[static_cast<std::size_t>(j)]);
  return u;
}

std::string format_root(std::complex<double> z) {
  if (std::abs(z.imag()) < 1e-12) return fmt::format("{:.4f}", z.real());
  return fmt::format("{:.4f}{:+.4f}i", z.real(), z.imag());
}

}  // namespace detail

// ---------------------------------------------------------------------------------------------

bool ar_is_stationary(std::span<const double> ar) { return detail::step_down_ok(ar); }

bool ma_is_invertible(std::span<const double> ma) {
  std::vector<double> neg(ma.size());
  for (std::size_t j = 0; j < ma.size(); ++j) neg[j] = -ma[j];
  return detail::step_down_ok(neg);
}

std::string ArmaFit::name() const {
  if (q == 0) return fmt::format("AR({})", p);
  if (p == 0) return fmt::format("MA({})", q);
  return fmt::format("ARMA({},{})", p, q);
}

double arma_exact_loglik(std::span<const double> x, std::span<const double> ar,
                         std::span<const double> ma, double sigma2) {
  detail::require_series(x, 1, "arma_exact_loglik");
  if (!(sigma2 > 0.0) || !std::isfinite(sigma2)) {
    throw std::invalid_argument(fmt::format("arma_exact_loglik: sigma2 {} must be positive", sigma2));
  }
  const detail::KalmanSums s = detail::run_filter(x, ar, ma, nullptr);
  if (!s.ok) return detail::kNegInf;
  const double dn = static_cast<double>(x.size());
  return -0.5 * dn * std::log(2.0 * std::numbers::pi) - 0.5 * (s.sum_log_f + dn * std::log(sigma2)) -
         0.5 * s.ssq / sigma2;
}

ConcentratedLoglik arma_concentrated_loglik(std::span<const double> x, std::span<const double> ar,
                                            std::span<const double> ma) {
  detail::require_series(x, 1, "arma_concentrated_loglik");
  const detail::KalmanSums s = detail::run_filter(x, ar, ma, nullptr);
  ConcentratedLoglik out;
  out.loglik = detail::concentrated_from(s, x.size(), &out.sigma2);
  return out;
}

std::vector<double> arma_residuals(std::span<const double> x, std::span<const double> ar,
                                   std::span<const double> ma) {
  detail::require_series(x, 0, "arma_residuals");
  std::vector<double> v(x.size(), 0.0);
  const detail::KalmanSums s = detail::run_filter(x, ar, ma, v.data());
  if (!s.ok && !x.empty()) throw std::invalid_argument("arma_residuals: AR part is not stationary");
  return v;
}


ModelSelection select_model(std::span<const ArmaFit> fits, std::string_view rule) {
  if (fits.empty()) throw std::invalid_argument("select_model: no fitted models");
  if (rule != "paper" && rule != "bic") {
    throw std::invalid_argument(fmt::format("select_model: unknown rule '{}' (paper | bic)", rule));
  }
  ModelSelection sel;
  for (std::size_t i = 1; i < fits.size(); ++i) {
    if (fits[i].residual_variance < fits[sel.paper_rule].residual_variance) sel.paper_rule = i;
    if (fits[i].bic < fits[sel.bic].bic) sel.bic = i;
  }
  sel.used = std::string(rule);
  sel.chosen = rule == "paper" ? sel.paper_rule : sel.bic;
  return sel;
}

}  // namespace rig::analysis
