// Phase "plan": Q and R by the scenario's rule, the filter design (C3x words, steady-state gain by
// Riccati, dsp-bridge/filter/kf_host), the input words the board will receive, and the settling
// margin the quiet part of the scored segment keeps after a rate signal.
#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Eigenvalues>
#include <fmt/format.h>

#include "c3x_float.h"
#include "rig/core/phases.hpp"

namespace rig::core {

std::size_t settling_samples(const dsp::filter::FilterDesign& d, double* radius) {
  // x(k|k) = (I - K Z) T x(k-1|k-1) + K u(k), Z = [1 0 ...]: the impulse response decays as
  // rho^k, rho the spectral radius of (I - K Z) T.
  const auto n = static_cast<Eigen::Index>(d.n);
  Eigen::MatrixXd a = d.transition.topLeftCorner(n, n);
  Eigen::MatrixXd ikz = Eigen::MatrixXd::Identity(n, n);
  ikz.col(0) -= d.gain.head(n);
  a = ikz * a;
  const double rho = a.eigenvalues().cwiseAbs().maxCoeff();
  if (radius) *radius = rho;
  if (!(rho > 0)) return 1;
  constexpr double kNever = 1e15;  // samples: "never settles" (no quiet part), and no overflowing cast
  const double samples = rho < 1 ? std::ceil(std::log(1e-3) / std::log(rho)) : kNever;
  return static_cast<std::size_t>(std::min(samples, kNever));
}

Plan plan_phase(const Scenario& sc, const SourceRecord& src, const Calibration& cal) {
  Plan plan;
  const FilterSpec& f = sc.filter;
  const double q = f.q_rule == "model" ? cal.sigma2 : f.q_value;
  double r = 0;
  if (f.r_rule == "ratio") r = f.r_over_q * q;
  else if (f.r_rule == "value") r = f.r_value;
  else r = *cal.residual_variance;  // residual: variance of the model's one-step error
  auto& mc = plan.model;
  mc.form = static_cast<dsp::filter::Form>(f.form);  // the filter core's forms are the wire's (fw_kf_ops.c checks)
  mc.phi = cal.phi;
  mc.theta = cal.theta;
  mc.sigma2 = q;
  mc.r = r;
  mc.p0 = f.p0;
  auto coef = [&](std::size_t i) { return i < cal.trend.coefficients.size() ? cal.trend.coefficients[i] : 0.0; };
  mc.bias = coef(0);
  mc.trend1_per_s = coef(1);
  mc.trend2_per_s2 = coef(2);
  mc.dt_s = 1.0 / src.rate_hz;
  try {
    plan.design = dsp::filter::design_filter(mc);
  } catch (const dsp::filter::DesignError& e) {
    throw PhaseError(Phase::plan, fmt::format("filter design: {}", e.what()));
  }
  plan.input_words.resize(src.measured.size());
  for (std::size_t k = 0; k < plan.input_words.size(); ++k) plan.input_words[k] = c3x_from_double(src.measured[k]);
  std::size_t own = settling_samples(plan.design, &plan.closed_loop_radius);
  // A rate signal of a gyro's size (tens of deg/s) leaves a transient that 1e-3 of it is still far
  // above the drift: the margin lasts until rho^k x the largest rate falls below 1e-3 of the
  // drift's innovation standard deviation sqrt(Q).
  double largest = 0.0;
  for (double v : src.signal) largest = std::max(largest, std::abs(v));
  const double rho = plan.closed_loop_radius;
  if (largest > 0 && q > 0 && rho > 0 && rho < 1) {
    const double tol = 1e-3 * std::sqrt(q) / largest;
    if (tol < 1e-3) own = std::max(own, static_cast<std::size_t>(std::min(std::ceil(std::log(tol) / std::log(rho)), 1e15)));
  }
  plan.settle_samples =
      sc.scoring.settle_s ? static_cast<std::size_t>(std::min(std::ceil(*sc.scoring.settle_s * src.rate_hz), 1e15)) : own;
  return plan;
}

}  // namespace rig::core
