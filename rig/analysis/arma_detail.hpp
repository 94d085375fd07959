// Internals of the ARMA module shared by the likelihood (arma.cpp) and the fitter (arma_fit.cpp).
// Not part of the public API.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <cstddef>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "rig/analysis/arma.hpp"

namespace rig::analysis::detail {

constexpr int kMaxState = std::max(kMaxArOrder, kMaxMaOrder + 1);

// The model in Harvey's form, padded to the state dimension r = max(p, q+1):
//   alpha(k+1) = T alpha(k) + R a(k+1),  x(k) = alpha_0(k),
//   T = [phi | I(r-1); 0],  R = (1, theta_1, ..., theta_(r-1)).
struct StateModel {
  int r = 1;
  std::array<double, kMaxState> phi{};
  std::array<double, kMaxState> rr{};
};

// Stationary state covariance (sigma2 = 1): P = T P T' + R R', solved as
// (I - T (x) T) vec(P) = vec(R R'); r <= 5, so at most 25 unknowns.
template <int R>
bool stationary_covariance(const StateModel& m, double (&p)[R][R]) {
  constexpr int kN = R * R;
  Eigen::Matrix<double, R, R> t = Eigen::Matrix<double, R, R>::Zero();
  for (int i = 0; i < R; ++i) {
    t(i, 0) = m.phi[static_cast<std::size_t>(i)];
    if (i + 1 < R) t(i, i + 1) = 1.0;
  }
  Eigen::Matrix<double, kN, kN> a;
  for (int i = 0; i < R; ++i)
    for (int j = 0; j < R; ++j)
      for (int k = 0; k < R; ++k)
        for (int l = 0; l < R; ++l) a(i * R + k, j * R + l) = -t(i, j) * t(k, l);
  a += Eigen::Matrix<double, kN, kN>::Identity();
  Eigen::Matrix<double, kN, 1> b;
  for (int i = 0; i < R; ++i)
    for (int k = 0; k < R; ++k) b(i * R + k) = m.rr[static_cast<std::size_t>(i)] * m.rr[static_cast<std::size_t>(k)];
  const Eigen::Matrix<double, kN, 1> v = a.partialPivLu().solve(b);
  for (int i = 0; i < R; ++i)
    for (int k = 0; k < R; ++k) p[i][k] = 0.5 * (v(i * R + k) + v(k * R + i));
  return std::isfinite(p[0][0]) && p[0][0] > 0.0;
}

struct KalmanSums {
  double ssq = 0.0;        // sum v^2 / f
  double sum_log_f = 0.0;  // sum ln f
  std::size_t steady_from = 0;
  bool ok = false;
};

// Levinson step-down: true when 1 - sum a_i z^i has all its roots outside the unit circle
// (optionally the partial autocorrelations); step-up is its inverse.
bool step_down_ok(std::span<const double> a, double* pacf = nullptr);
void step_up(const double* pacf, int m, double* a);
StateModel make_state_model(std::span<const double> ar, std::span<const double> ma);
KalmanSums run_filter(std::span<const double> x, std::span<const double> ar, std::span<const double> ma,
                      double* residuals);
double concentrated_from(const KalmanSums& s, std::size_t n, double* sigma2);
void require_series(std::span<const double> x, std::size_t min_n, const char* who);

// The fitter's unconstrained parametrisation: u -> partial autocorrelations tanh(u) ->
// coefficients (Jones 1980, Monahan 1984), separately for the AR polynomial and the MA
// polynomial (theta = -a), so every u is stationary and invertible. |u| is capped at 15
// (|pacf| < 1 - 1e-12).
constexpr double kUCap = 15.0;
struct Coefs {
  std::vector<double> ar, ma;
};
Coefs coefs_from_u(const Eigen::VectorXd& u, int p, int q);
Eigen::VectorXd u_from_coefs(const std::vector<double>& ar, const std::vector<double>& ma);
std::string format_root(std::complex<double> z);

}  // namespace rig::analysis::detail
