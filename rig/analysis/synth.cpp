#include "rig/analysis/synth.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <Eigen/Dense>
#include <fmt/format.h>

#include "rig/analysis/rng.hpp"

namespace rig::analysis {
namespace {

double largest_ar_root_modulus(const std::vector<double>& ar) {
  const auto p = static_cast<Eigen::Index>(ar.size());
  if (p == 0) return 0.0;
  Eigen::MatrixXd companion = Eigen::MatrixXd::Zero(p, p);
  for (Eigen::Index i = 0; i < p; ++i) companion(0, i) = ar[static_cast<std::size_t>(i)];
  for (Eigen::Index i = 1; i < p; ++i) companion(i, i - 1) = 1.0;
  const Eigen::VectorXcd eig = companion.eigenvalues();
  double rho = 0.0;
  for (Eigen::Index i = 0; i < eig.size(); ++i) rho = std::max(rho, std::abs(eig(i)));
  return rho;
}

}  // namespace

SynthSpec paper_synth_spec(double rate_hz) {
  SynthSpec s;
  s.ar.assign(rig::paper::kAr.begin(), rig::paper::kAr.end());
  s.ma.assign(rig::paper::kMa.begin(), rig::paper::kMa.end());
  s.sigma2 = kPaperSigma2;
  s.bias = kPaperBias;
  s.rate_hz = rate_hz;
  return s;
}

std::size_t default_burn_in(const std::vector<double>& ar) {
  for (double v : ar)
    if (!std::isfinite(v)) throw std::invalid_argument("AR coefficients must be finite");
  const double rho = largest_ar_root_modulus(ar);
  if (rho >= 1.0)
    throw std::invalid_argument(fmt::format("AR part is not stationary (largest root modulus {:.6f} >= 1)", rho));
  constexpr std::size_t kBlock = 1024;
  if (rho <= 0.0) return kBlock;
  // portable_log keeps the count identical across libms.
  const double steps = portable_log(1e-12) / portable_log(rho);
  if (steps > 1e8) throw std::invalid_argument(fmt::format("AR root modulus {} too close to 1 for a burn-in", rho));
  const auto needed = static_cast<std::size_t>(std::ceil(steps));
  return std::max<std::size_t>(kBlock, (needed + kBlock - 1) / kBlock * kBlock);
}

std::vector<double> synthesize(const SynthSpec& spec, std::size_t samples, std::uint64_t seed) {
  if (!(spec.sigma2 >= 0.0) || !std::isfinite(spec.sigma2)) throw std::invalid_argument("sigma2 must be >= 0");
  if (!(spec.noise_sigma >= 0.0) || !std::isfinite(spec.noise_sigma)) throw std::invalid_argument("noise sigma must be >= 0");
  if (!(spec.rate_hz > 0.0) || !std::isfinite(spec.rate_hz)) throw std::invalid_argument("rate_hz must be positive");
  for (double v : spec.ma)
    if (!std::isfinite(v)) throw std::invalid_argument("MA coefficients must be finite");
  const std::size_t burn = spec.burn_in ? *spec.burn_in : default_burn_in(spec.ar);
  if (spec.burn_in) (void)default_burn_in(spec.ar);  // still refuse a non-stationary AR part

  NormalGenerator gen(seed);
  const double sigma = std::sqrt(spec.sigma2);
  const std::size_t p = spec.ar.size(), q = spec.ma.size();
  // Ring buffers of past values, newest first.
  std::vector<double> x_hist(p, 0.0), a_hist(q, 0.0);
  std::vector<double> out;
  out.reserve(samples);
  for (std::size_t k = 0; k < burn + samples; ++k) {
    const double a = sigma * gen.normal();
    double x = a;
    for (std::size_t i = 0; i < p; ++i) x += spec.ar[i] * x_hist[i];
    for (std::size_t j = 0; j < q; ++j) x += spec.ma[j] * a_hist[j];
    if (p > 0) {
      std::copy_backward(x_hist.begin(), x_hist.end() - 1, x_hist.end());
      x_hist[0] = x;
    }
    if (q > 0) {
      std::copy_backward(a_hist.begin(), a_hist.end() - 1, a_hist.end());
      a_hist[0] = a;
    }
    if (k < burn) continue;
    const double t = static_cast<double>(k - burn) / spec.rate_hz;
    double y = spec.bias + spec.trend_per_s * t + spec.trend2_per_s2 * t * t + x;
    if (spec.noise_sigma > 0.0) y += spec.noise_sigma * gen.normal();
    out.push_back(y);
  }
  return out;
}

}  // namespace rig::analysis
