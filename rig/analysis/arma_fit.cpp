// The maximum-likelihood ARMA fitter: a global search on the whole record with the Whittle
// (time-domain) approximation of the likelihood, then an exact-likelihood polish and verdict
// with several parameter sets evaluated per pass over the data. Method: docs/analysis.md.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <numbers>
#include <stdexcept>
#include <utility>
#include <chrono>
#include <cstdlib>

#include <Eigen/Dense>
#include <fmt/format.h>

#include "rig/analysis/arma.hpp"
#include "rig/analysis/arma_detail.hpp"
#include "rig/analysis/autocovariance.hpp"
#include "rig/analysis/model_file.hpp"
#include "rig/analysis/stats.hpp"

namespace rig::analysis {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kLog2PiPlus1 = 2.8378770664093453;  // ln(2 pi) + 1

using Beta = std::vector<double>;  // phi_1..phi_p, theta_1..theta_q

// ---------------------------------------------------------------------------------------------
// Exact likelihood of several models at once. The per-sample recursion of one model is a chain
// of dependent multiply-adds (latency bound); kLanes independent models in one pass keep the
// pipelines full and read the data once. Each lane runs the exact filter (Riccati recursion and
// all) until every lane's P has stopped changing, then the steady-state recursion. Sums are
// accumulated in blocks and compensated (Neumaier), so finite differences of the result are
// not drowned in rounding.

constexpr int kLanes = 8;

struct Compensated {
  double hi = 0.0, lo = 0.0;
  void add(double v) {
    const double t = hi + v;
    lo += std::abs(hi) >= std::abs(v) ? (hi - t) + v : (v - t) + hi;
    hi = t;
  }
  double value() const { return hi + lo; }
};

// kLanes doubles as one GCC/Clang vector: the lane loops below are written on whole vectors, so
// they compile to SSE2 pairs on the baseline, AVX2 or AVX-512 registers in the clones below.
using Lanes = double __attribute__((vector_size(kLanes * sizeof(double))));
using LaneMask = long long __attribute__((vector_size(kLanes * sizeof(long long))));

// Function multi-versioning (resolved once at load): the same source for the baseline and for
// AVX2 / AVX-512 machines. Not under the sanitizers (their runtime starts after ifunc resolvers).
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__SANITIZE_ADDRESS__) && !defined(__clang__)
#define RIG_LANE_CLONES __attribute__((target_clones("avx512f", "avx2", "default")))
#else
#define RIG_LANE_CLONES
#endif

struct LaneState {
  double ssq[kLanes];     // sum v^2 / f
  double logsum[kLanes];  // sum ln f
};

// The exact filter of kLanes models: transient (Riccati) until every lane's P has settled,
// then the steady-state recursion rewritten as a(k+1) = (phi - g) a0 + a(shifted) + g y(k), whose
// dependency chain per sample is one multiply and one add.
template <int R>
inline __attribute__((always_inline)) void exact_lanes(const double* y, std::size_t n, const double (&phi_in)[R][kLanes],
                                                        const double (&rr_in)[R][kLanes], const double (&p_in)[R][R][kLanes],
                                                        LaneState& out) {
  Lanes phi[R], rr[R], a[R], p[R][R];
  for (int i = 0; i < R; ++i) {
    for (int l = 0; l < kLanes; ++l) {
      phi[i][l] = phi_in[i][l];
      rr[i][l] = rr_in[i][l];
      a[i][l] = 0.0;
      for (int j = 0; j < R; ++j) p[i][j][l] = p_in[i][j][l];
    }
  }
  Compensated ssq[kLanes], logsum[kLanes];
  Lanes block = {}, prod;
  for (int l = 0; l < kLanes; ++l) prod[l] = 1.0;
  std::size_t t = 0;
  bool steady = false;
  int in_block = 0;
  auto flush = [&] {
    for (int l = 0; l < kLanes; ++l) {
      ssq[l].add(block[l]);
      logsum[l].add(std::log(prod[l]));
      block[l] = 0.0;
      prod[l] = 1.0;
    }
  };
  for (; t < n; ++t) {
    const double yt = y[t];
    const Lanes f = p[0][0];
    const Lanes inv_f = 1.0 / f;
    const Lanes v = yt - a[0];
    block += v * v * inv_f;
    prod *= f;
    if (++in_block == 32) {
      flush();
      in_block = 0;
    }
    Lanes pc[R];
    for (int i = 0; i < R; ++i) pc[i] = p[i][0];
    const Lanes a0 = a[0];
    for (int i = 0; i < R; ++i) {
      const Lanes gain = i + 1 < R ? phi[i] + pc[i + 1] * inv_f : phi[i];
      a[i] = i + 1 < R ? phi[i] * a0 + a[i + 1] + gain * v : phi[i] * a0 + gain * v;
    }
    // Convergence is checked every 16th step only (the check costs as much as the update).
    const bool check = (t & 15) == 15;
    LaneMask moving = {};
    // In place, ascending: entry (i, j) reads (i+1, j+1), not yet overwritten.
    for (int i = 0; i < R; ++i) {
      for (int j = 0; j < R; ++j) {
        const Lanes mij = (i + 1 < R && j + 1 < R) ? p[i + 1][j + 1] - pc[i + 1] * pc[j + 1] * inv_f : Lanes{};
        const Lanes pn = mij + rr[i] * rr[j];
        if (check) {
          const Lanes d = pn - p[i][j];
          moving |= (d * d > 1e-28 * pn * pn);  // |change| > 1e-14 |new|, squared: no abs needed
        }
        p[i][j] = pn;
      }
    }
    bool any = !check;
    for (int l = 0; l < kLanes && !any; ++l) any = moving[l] != 0;
    if (!any) {
      ++t;
      steady = true;
      break;
    }
  }
  flush();
  if (steady && t < n) {
    const Lanes f = p[0][0];
    Lanes c[R], g[R];
    for (int i = 0; i < R; ++i) {
      g[i] = i + 1 < R ? phi[i] + p[i + 1][0] / f : phi[i];
      c[i] = phi[i] - g[i];
    }
    for (int l = 0; l < kLanes; ++l) logsum[l].add(static_cast<double>(n - t) * std::log(f[l]));
    Compensated steady_sum[kLanes];
    Lanes s = {};
    while (t < n) {
      const std::size_t end = std::min(n, t + 256);
      for (; t < end; ++t) {
        const double yt = y[t];
        const Lanes v = yt - a[0];
        s += v * v;
        const Lanes a0 = a[0];
        for (int i = 0; i + 1 < R; ++i) a[i] = c[i] * a0 + (a[i + 1] + g[i] * yt);
        a[R - 1] = c[R - 1] * a0 + g[R - 1] * yt;
      }
      for (int l = 0; l < kLanes; ++l) steady_sum[l].add(s[l]);
      s = Lanes{};
    }
    for (int l = 0; l < kLanes; ++l) ssq[l].add(steady_sum[l].value() / f[l]);
  }
  for (int l = 0; l < kLanes; ++l) {
    out.ssq[l] = ssq[l].value();
    out.logsum[l] = logsum[l].value();
  }
}

#define RIG_EXACT_LANES(R)                                                                                     \
  RIG_LANE_CLONES void exact_lanes_##R(const double* y, std::size_t n, const double (&phi)[R][kLanes],          \
                                       const double (&rr)[R][kLanes], const double (&p)[R][R][kLanes], LaneState& out) { \
    exact_lanes<R>(y, n, phi, rr, p, out);                                                                     \
  }
RIG_EXACT_LANES(1)
RIG_EXACT_LANES(2)
RIG_EXACT_LANES(3)
RIG_EXACT_LANES(4)
#undef RIG_EXACT_LANES

template <int R>
void exact_chunk(std::span<const double> y, const detail::StateModel* models, int count, double* out) {
  double phi[R][kLanes], rr[R][kLanes], p[R][R][kLanes];
  bool valid[kLanes];
  for (int l = 0; l < kLanes; ++l) {
    const detail::StateModel& m = models[std::min(l, count - 1)];
    double pl[R][R];
    valid[l] = detail::stationary_covariance<R>(m, pl);
    for (int i = 0; i < R; ++i) {
      phi[i][l] = valid[l] ? m.phi[static_cast<std::size_t>(i)] : 0.0;
      rr[i][l] = valid[l] ? m.rr[static_cast<std::size_t>(i)] : (i == 0 ? 1.0 : 0.0);
      for (int j = 0; j < R; ++j) p[i][j][l] = valid[l] ? pl[i][j] : (i == 0 && j == 0 ? 1.0 : 0.0);
    }
  }
  LaneState st;
  if constexpr (R == 1) exact_lanes_1(y.data(), y.size(), phi, rr, p, st);
  else if constexpr (R == 2) exact_lanes_2(y.data(), y.size(), phi, rr, p, st);
  else if constexpr (R == 3) exact_lanes_3(y.data(), y.size(), phi, rr, p, st);
  else exact_lanes_4(y.data(), y.size(), phi, rr, p, st);
  const double dn = static_cast<double>(y.size());
  for (int l = 0; l < count; ++l) {
    const double s2 = st.ssq[l] / dn;
    const double f = 0.5 * dn * (kLog2PiPlus1 + std::log(s2)) + 0.5 * st.logsum[l];
    out[l] = valid[l] && s2 > 0.0 && std::isfinite(f) ? f : kInf;
  }
}

// -loglik (concentrated) of every beta, kLanes per pass over y. Non-stationary AR parts: +inf.
class ExactBatch {
 public:
  ExactBatch(std::span<const double> y, int p, int q) : y_(y), p_(p), q_(q) {}

  std::vector<double> operator()(const std::vector<Beta>& betas) {
    std::vector<double> out(betas.size(), kInf);
    std::vector<detail::StateModel> models;
    std::vector<std::size_t> index;
    for (std::size_t i = 0; i < betas.size(); ++i) {
      const std::span<const double> ar(betas[i].data(), static_cast<std::size_t>(p_));
      const std::span<const double> ma(betas[i].data() + p_, static_cast<std::size_t>(q_));
      if (!detail::step_down_ok(ar)) continue;
      models.push_back(detail::make_state_model(ar, ma));
      index.push_back(i);
    }
    for (std::size_t start = 0; start < models.size(); start += kLanes) {
      const int count = static_cast<int>(std::min<std::size_t>(kLanes, models.size() - start));
      double f[kLanes];
      switch (models[start].r) {
        case 1: exact_chunk<1>(y_, models.data() + start, count, f); break;
        case 2: exact_chunk<2>(y_, models.data() + start, count, f); break;
        case 3: exact_chunk<3>(y_, models.data() + start, count, f); break;
        default: exact_chunk<detail::kMaxState>(y_, models.data() + start, count, f); break;
      }
      for (int l = 0; l < count; ++l) out[index[start + static_cast<std::size_t>(l)]] = f[l];
      ++passes_;
    }
    evaluations_ += static_cast<int>(betas.size());
    return out;
  }
  double operator()(const Beta& b) { return (*this)(std::vector<Beta>{b})[0]; }
  int evaluations() const { return evaluations_; }
  int passes() const { return passes_; }

 private:
  std::span<const double> y_;
  int p_, q_;
  int evaluations_ = 0;
  int passes_ = 0;
};

// ---------------------------------------------------------------------------------------------
// The Whittle likelihood in the time domain: for an invertible model, x' Gamma^-1 x / n is
// approximately sum_h c(h) g(h), with c the sample autocovariances (1/n) and g the
// autocovariances of the inverse model theta(B) w = phi(B) e (unit variance), and
// ln det Gamma ~ n ln sigma2. Concentrated: -loglik = n/2 (ln 2 pi + 1 + ln sum_h c(h) g(h)).
// Its error against the exact likelihood comes from the record's two ends and is a few units,
// where moving between basins of the ADIS records changes the likelihood by tens to thousands;
// an evaluation costs O(lags) instead of O(n), so the whole record steers the global search.
class Whittle {
 public:
  // At least min_lag lags, and as many more as the FFT length (a power of two >= n + min_lag)
  // resolves without wrap-around, up to max_lag.
  Whittle(std::span<const double> y, std::size_t min_lag, std::size_t max_lag) : n_(static_cast<double>(y.size())) {
    const std::size_t n = y.size();
    std::size_t nfft = 1;
    while (nfft < n + min_lag) nfft <<= 1;
    c_ = sample_autocovariances(y, std::min({max_lag, nfft - n, n - 1}));
  }

  double operator()(std::span<const double> ar, std::span<const double> ma) {
    ++evaluations_;
    if (!detail::step_down_ok(ar) || !ma_is_invertible(ma)) return kInf;
    const std::size_t lags = lags_for(ma, ar.size());
    std::vector<double> inv_ar(ma.size()), inv_ma(ar.size());
    for (std::size_t j = 0; j < ma.size(); ++j) inv_ar[j] = -ma[j];
    for (std::size_t i = 0; i < ar.size(); ++i) inv_ma[i] = -ar[i];
    // The head by Brockwell-Davis, the tail by the AR recursion of the inverse model.
    const std::size_t head = std::min(lags, std::max(ar.size(), ma.size()) + 1);
    std::vector<double> g = arma_autocovariance(inv_ar, inv_ma, 1.0, head);
    double s = c_[0] * g[0];
    for (std::size_t h = 1; h <= head; ++h) s += 2.0 * c_[h] * g[h];
    double tail = 0.0;
    if (lags > head) {
      const std::size_t q = inv_ar.size();
      double g1 = g[head], g2 = head >= 1 ? g[head - 1] : 0.0;
      const double a1 = q > 0 ? inv_ar[0] : 0.0, a2 = q > 1 ? inv_ar[1] : 0.0;
      for (std::size_t h = head + 1; h <= lags; ++h) {
        const double gh = a1 * g1 + a2 * g2;
        tail += c_[h] * gh;
        g2 = g1;
        g1 = gh;
      }
    }
    s += 2.0 * tail;
    if (!(s > 0.0) || !std::isfinite(s)) return kInf;
    return 0.5 * n_ * (kLog2PiPlus1 + std::log(s));
  }

  // The Whittle likelihood minimised over phi for given theta (exact: the criterion is a
  // quadratic form in (1, -phi) whose matrix is the autocovariances of u = theta(B)^-1 y, a
  // Toeplitz system solved by Levinson). Returns -loglik and sets phi.
  double profile(std::span<const double> ma, int p, std::vector<double>& phi) {
    ++evaluations_;
    phi.assign(static_cast<std::size_t>(p), 0.0);
    if (!ma_is_invertible(ma)) return kInf;
    // Where the inverse model outlives the autocovariances at hand, the truncated sum is no
    // likelihood at all (it can look better than any real basin): such theta are left to the
    // explicit near-cancellation search on the exact likelihood.
    if (!lags_suffice(ma)) return kInf;
    const std::size_t lags = std::min(lags_for(ma, 0), c_.size() - 1 - static_cast<std::size_t>(p));
    // gamma_w: autocovariances of theta(B) w = e, unit variance.
    std::vector<double> inv_ar(ma.size());
    for (std::size_t j = 0; j < ma.size(); ++j) inv_ar[j] = -ma[j];
    std::vector<double> gw = arma_autocovariance(inv_ar, {}, 1.0, std::min<std::size_t>(lags, 3));
    gw.resize(lags + 1);
    for (std::size_t h = 4; h <= lags; ++h) {
      double v = 0.0;
      for (std::size_t j = 0; j < inv_ar.size(); ++j) v += inv_ar[j] * gw[h - j - 1];
      gw[h] = v;
    }
    // R_u(h) = sum_m gamma_w(m) c(h - m), h = 0..p.
    std::vector<double> ru(static_cast<std::size_t>(p) + 1, 0.0);
    for (int h = 0; h <= p; ++h) {
      double acc = 0.0;
      for (std::size_t m = 0; m <= lags; ++m) {
        const auto hm = static_cast<std::ptrdiff_t>(h) - static_cast<std::ptrdiff_t>(m);
        acc += gw[m] * c_[static_cast<std::size_t>(std::abs(hm))];
        if (m > 0) acc += gw[m] * c_[static_cast<std::size_t>(h) + m];
      }
      ru[static_cast<std::size_t>(h)] = acc;
    }
    if (!(ru[0] > 0.0)) return kInf;
    // Levinson-Durbin on ru.
    double v = ru[0];
    std::vector<double> prev;
    for (int k = 1; k <= p; ++k) {
      double acc = ru[static_cast<std::size_t>(k)];
      for (int j = 1; j < k; ++j) acc -= phi[static_cast<std::size_t>(j - 1)] * ru[static_cast<std::size_t>(k - j)];
      const double r = acc / v;
      if (!(std::abs(r) < 1.0)) return kInf;
      prev.assign(phi.begin(), phi.begin() + k - 1);
      for (int j = 1; j < k; ++j)
        phi[static_cast<std::size_t>(j - 1)] = prev[static_cast<std::size_t>(j - 1)] - r * prev[static_cast<std::size_t>(k - j - 1)];
      phi[static_cast<std::size_t>(k - 1)] = r;
      v *= 1.0 - r * r;
    }
    if (!(v > 0.0) || !std::isfinite(v)) return kInf;
    return 0.5 * n_ * (kLog2PiPlus1 + std::log(v));
  }

  double of_beta(const Beta& b, int p) {
    return (*this)(std::span<const double>(b.data(), static_cast<std::size_t>(p)),
                   std::span<const double>(b.data() + p, b.size() - static_cast<std::size_t>(p)));
  }
  const std::vector<double>& autocovariance() const { return c_; }
  int evaluations() const { return evaluations_; }

 private:
  // Lags until the inverse model's autocovariances (which decay like the largest MA root
  // modulus to the power h) are below 1e-13 of their start; at most what c_ holds.
  std::size_t lags_for(std::span<const double> ma, std::size_t p) const {
    double rho = 0.0;
    for (const auto& z : ma_reciprocal_roots(ma)) rho = std::max(rho, std::abs(z));
    std::size_t lags = p + 2;
    if (rho > 1e-12) {
      const double need = std::log(1e-13) / std::log(rho) + static_cast<double>(p) + 2.0;
      lags = need >= static_cast<double>(c_.size() - 1) ? c_.size() - 1 : std::max(lags, static_cast<std::size_t>(need));
    }
    return std::min(lags, c_.size() - 1);
  }
  bool lags_suffice(std::span<const double> ma) const {
    double rho = 0.0;
    for (const auto& z : ma_reciprocal_roots(ma)) rho = std::max(rho, std::abs(z));
    return rho < 1e-12 || std::log(1e-13) / std::log(rho) < static_cast<double>(c_.size() - 8);
  }
  double n_;
  std::vector<double> c_;
  int evaluations_ = 0;
};

struct Optimum {
  Eigen::VectorXd u;
  double f = kInf;
  int iterations = 0;
};

// Nelder-Mead to get into a basin from a rough start.
template <class Obj>
Optimum nelder_mead(const Obj& obj, const Eigen::VectorXd& u0, int max_iterations, double f_spread) {
  const int k = obj.dim();
  std::vector<Eigen::VectorXd> s(static_cast<std::size_t>(k) + 1, u0);
  std::vector<double> fs(static_cast<std::size_t>(k) + 1);
  for (int i = 0; i < k; ++i) s[static_cast<std::size_t>(i) + 1](i) += 0.25;
  for (std::size_t i = 0; i < s.size(); ++i) fs[i] = obj(s[i]);
  int it = 0;
  std::vector<std::size_t> idx(s.size());
  for (; it < max_iterations; ++it) {
    for (std::size_t i = 0; i < idx.size(); ++i) idx[i] = i;
    std::sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) { return fs[a] < fs[b]; });
    const std::size_t best = idx.front(), worst = idx.back(), second = idx[idx.size() - 2];
    if (std::isfinite(fs[worst]) && fs[worst] - fs[best] < f_spread) break;
    Eigen::VectorXd centroid = Eigen::VectorXd::Zero(k);
    for (std::size_t i = 0; i + 1 < idx.size(); ++i) centroid += s[idx[i]];
    centroid /= static_cast<double>(k);
    const Eigen::VectorXd xr = centroid + (centroid - s[worst]);
    const double fr = obj(xr);
    if (fr < fs[best]) {
      const Eigen::VectorXd xe = centroid + 2.0 * (centroid - s[worst]);
      const double fe = obj(xe);
      if (fe < fr) { s[worst] = xe; fs[worst] = fe; } else { s[worst] = xr; fs[worst] = fr; }
    } else if (fr < fs[second]) {
      s[worst] = xr; fs[worst] = fr;
    } else {
      const bool outside = fr < fs[worst];
      const Eigen::VectorXd xc = outside ? Eigen::VectorXd(centroid + 0.5 * (xr - centroid))
                                         : Eigen::VectorXd(centroid + 0.5 * (s[worst] - centroid));
      const double fc = obj(xc);
      if (fc < std::min(fr, fs[worst])) {
        s[worst] = xc; fs[worst] = fc;
      } else {
        for (std::size_t i = 0; i < s.size(); ++i) {
          if (i == best) continue;
          s[i] = s[best] + 0.5 * (s[i] - s[best]);
          fs[i] = obj(s[i]);
        }
      }
    }
  }
  const auto best = static_cast<std::size_t>(std::min_element(fs.begin(), fs.end()) - fs.begin());
  return {s[best], fs[best], it};
}

// ---------------------------------------------------------------------------------------------
// Coefficient-space helpers.

Beta to_beta(const std::vector<double>& ar, const std::vector<double>& ma) {
  Beta b(ar);
  b.insert(b.end(), ma.begin(), ma.end());
  return b;
}
std::vector<double> ar_of(const Beta& b, int p) { return {b.begin(), b.begin() + p}; }
std::vector<double> ma_of(const Beta& b, int p) { return {b.begin() + p, b.end()}; }

bool admissible_beta(const Beta& b, int p) {
  const auto ar = ar_of(b, p), ma = ma_of(b, p);
  return detail::step_down_ok(ar) && ma_is_invertible(ma);
}

// 1 - max reciprocal-root modulus of either polynomial: how close to a boundary beta is.
double boundary_distance(const Beta& b, int p) {
  double rho = 0.0;
  for (const auto& z : ar_reciprocal_roots(ar_of(b, p))) rho = std::max(rho, std::abs(z));
  for (const auto& z : ma_reciprocal_roots(ma_of(b, p))) rho = std::max(rho, std::abs(z));
  return std::max(1.0 - rho, 1e-9);
}

// (1 - sum a_i B^i)(1 - c B) = 1 - sum b_i B^i.
std::vector<double> times_factor(const std::vector<double>& a, double c) {
  std::vector<double> b(a.size() + 1, 0.0);
  for (std::size_t i = 0; i < a.size(); ++i) b[i] += a[i];
  b[0] += c;
  for (std::size_t i = 0; i < a.size(); ++i) b[i + 1] -= c * a[i];
  return b;
}

// Central-difference Hessian of a scalar function of beta (step h per coordinate).
template <class F>
Eigen::MatrixXd hessian_of(F&& f, const Beta& b, double f0, double h) {
  const int k = static_cast<int>(b.size());
  Eigen::MatrixXd hess(k, k);
  for (int i = 0; i < k; ++i) {
    Beta bp = b, bm = b;
    bp[static_cast<std::size_t>(i)] += h;
    bm[static_cast<std::size_t>(i)] -= h;
    hess(i, i) = (f(bp) + f(bm) - 2.0 * f0) / (h * h);
    for (int j = i + 1; j < k; ++j) {
      Beta pp = b, pm = b, mp = b, mm = b;
      pp[static_cast<std::size_t>(i)] += h; pp[static_cast<std::size_t>(j)] += h;
      pm[static_cast<std::size_t>(i)] += h; pm[static_cast<std::size_t>(j)] -= h;
      mp[static_cast<std::size_t>(i)] -= h; mp[static_cast<std::size_t>(j)] += h;
      mm[static_cast<std::size_t>(i)] -= h; mm[static_cast<std::size_t>(j)] -= h;
      hess(i, j) = hess(j, i) = (f(pp) - f(pm) - f(mp) + f(mm)) / (4.0 * h * h);
    }
  }
  return hess;
}

// Finite-difference steps scaled to the distance from the stationarity/invertibility boundary
// (the likelihood curves ever more sharply as a root approaches the unit circle).
double hessian_step(const Beta& b, int p) { return std::clamp(0.05 * boundary_distance(b, p), 1e-7, 1e-4); }
double gradient_step(const Beta& b, int p) { return 0.01 * hessian_step(b, p); }

// Lanes for f(b) and the central-difference gradient at b.
std::vector<Beta> gradient_lanes(const Beta& b, double hg) {
  std::vector<Beta> lanes{b};
  for (std::size_t i = 0; i < b.size(); ++i) {
    Beta bp = b, bm = b;
    bp[i] += hg;
    bm[i] -= hg;
    lanes.push_back(bp);
    lanes.push_back(bm);
  }
  return lanes;
}
Eigen::VectorXd gradient_from(const std::vector<double>& f, std::size_t k, double hg, std::size_t offset = 0) {
  Eigen::VectorXd g(static_cast<Eigen::Index>(k));
  for (std::size_t i = 0; i < k; ++i) g(static_cast<Eigen::Index>(i)) = (f[offset + 1 + 2 * i] - f[offset + 2 + 2 * i]) / (2.0 * hg);
  return g;
}

// Makes a symmetric matrix positive definite by adding a multiple of the identity.
Eigen::MatrixXd positive_definite(Eigen::MatrixXd h) {
  const int k = static_cast<int>(h.rows());
  double shift = 0.0;
  const double scale = std::max(1e-8, h.diagonal().cwiseAbs().maxCoeff());
  for (int tries = 0; tries < 60; ++tries) {
    Eigen::LLT<Eigen::MatrixXd> llt(h + shift * Eigen::MatrixXd::Identity(k, k));
    if (llt.info() == Eigen::Success) return h + shift * Eigen::MatrixXd::Identity(k, k);
    shift = shift == 0.0 ? 1e-10 * scale : shift * 10.0;
  }
  return Eigen::MatrixXd::Identity(k, k) * scale;
}

struct Polished {
  Beta beta;
  double f = kInf;
  int iterations = 0;
  std::string start;
};

// Exact-likelihood descent from b: the exact gradient (one pass: f and the 2k difference lanes),
// the Whittle Hessian (cheap, and close to the exact one away from the record's ends) for the
// step; the trial point is evaluated together with its own gradient lanes, so an accepted full
// step costs a single pass. Stops when the predicted gain is below `tolerance`.
Polished polish(ExactBatch& exact, Whittle& whittle, int p, Beta b, int max_iterations, double tolerance) {
  const std::size_t k = b.size();
  double hg = gradient_step(b, p);
  std::vector<double> fl = exact(gradient_lanes(b, hg));
  double f = fl[0];
  Eigen::VectorXd g = gradient_from(fl, k, hg);
  int it = 0;
  for (; it < max_iterations && std::isfinite(f); ++it) {
    const double hw = hessian_step(b, p);
    auto fw = [&](const Beta& x) { return whittle.of_beta(x, p); };
    const Eigen::MatrixXd h = positive_definite(hessian_of(fw, b, fw(b), hw));
    const Eigen::VectorXd d = -h.llt().solve(g);
    if (0.5 * -g.dot(d) < tolerance) break;
    bool accepted = false;
    for (double alpha = 1.0; alpha > 1e-6; alpha *= 0.5) {
      Beta trial = b;
      for (std::size_t i = 0; i < k; ++i) trial[i] += alpha * d(static_cast<Eigen::Index>(i));
      if (!admissible_beta(trial, p)) continue;
      const double hgt = gradient_step(trial, p);
      const std::vector<double> ft = exact(gradient_lanes(trial, hgt));
      if (ft[0] < f) {
        b = trial;
        f = ft[0];
        hg = hgt;
        g = gradient_from(ft, k, hg);
        accepted = true;
        break;
      }
    }
    if (!accepted) break;
  }
  return {b, f, it, {}};
}

// Exact inverse of coefs_from_u (no capping of roots): u = atanh of the partial autocorrelations.
Eigen::VectorXd u_of_beta(const Beta& b, int p) {
  const int q = static_cast<int>(b.size()) - p;
  Eigen::VectorXd u(p + q);
  std::array<double, 8> r{};
  const auto ar = ar_of(b, p);
  detail::step_down_ok(ar, r.data());
  for (int i = 0; i < p; ++i) u(i) = std::atanh(std::clamp(r[static_cast<std::size_t>(i)], -1.0 + 1e-15, 1.0 - 1e-15));
  std::vector<double> neg;
  for (double v : ma_of(b, p)) neg.push_back(-v);
  r.fill(0.0);
  detail::step_down_ok(neg, r.data());
  for (int j = 0; j < q; ++j) u(p + j) = std::atanh(std::clamp(r[static_cast<std::size_t>(j)], -1.0 + 1e-15, 1.0 - 1e-15));
  return u;
}
Beta beta_of_u(const Eigen::VectorXd& u, int p) {
  const detail::Coefs c = detail::coefs_from_u(u, p, static_cast<int>(u.size()) - p);
  return to_beta(c.ar, c.ma);
}

// The final verdict at b, in the unconstrained coordinates u (partial autocorrelations through
// atanh): there a root near the unit circle is far from the edge of the parameter space, so
// finite differences of one step size resolve the curvature on the near-cancellation ridge as
// well as anywhere else. Exact gradient and exact Hessian in one batch of lanes; Newton steps
// while the budget lasts. Converged when H is positive definite and the Newton decrement
// g' H^-1 g / 2 (the gain still predicted; the same in any coordinates) is below `tolerance`.
struct Verdict {
  Beta beta;
  double f = kInf;
  bool converged = false;
  bool hessian_ok = false;
  Eigen::MatrixXd covariance;  // of beta: J H_u^-1 J'
  int iterations = 0;
  double decrement = kInf;
};

// `accurate` = false: off-diagonal Hessian terms by the forward form (1 + 4k + k(k-1)/2 lanes:
// two passes for ARMA(2,1)), good for Newton directions; true: the central form (four passes),
// for the verdict and standard errors of a result (the forward form's O(h) error shifted the
// standard errors of a weakly identified fit by 30 %).
Verdict verdict(ExactBatch& exact, int p, Beta b, double f_b, int budget, double tolerance, bool accurate = true) {
  Verdict out;
  const std::size_t k = b.size();
  const double h = 2e-3, hg = 1e-4;
  Eigen::VectorXd u = u_of_beta(b, p);
  for (int it = 0;; ++it) {
    std::vector<Eigen::VectorXd> us{u};
    for (std::size_t i = 0; i < k; ++i) {
      for (const double s : {hg, -hg}) {
        Eigen::VectorXd x = u;
        x(static_cast<Eigen::Index>(i)) += s;
        us.push_back(x);
      }
    }
    const std::size_t diag0 = us.size();
    for (std::size_t i = 0; i < k; ++i) {
      for (const double s : {h, -h}) {
        Eigen::VectorXd x = u;
        x(static_cast<Eigen::Index>(i)) += s;
        us.push_back(x);
      }
    }
    const std::size_t off0 = us.size();
    for (std::size_t i = 0; i < k; ++i)
      for (std::size_t j = i + 1; j < k; ++j)
        for (const double si : {1.0, -1.0})
          for (const double sj : {1.0, -1.0}) {
            if (!accurate && !(si > 0.0 && sj > 0.0)) continue;
            Eigen::VectorXd x = u;
            x(static_cast<Eigen::Index>(i)) += si * h;
            x(static_cast<Eigen::Index>(j)) += sj * h;
            us.push_back(x);
          }
    std::vector<Beta> lanes;
    for (const auto& x : us) lanes.push_back(beta_of_u(x, p));
    const std::vector<double> f = exact(lanes);
    const double f0 = f[0];
    const Eigen::VectorXd g = gradient_from(f, k, hg);
    const auto kk = static_cast<Eigen::Index>(k);
    Eigen::MatrixXd hess(kk, kk);
    for (std::size_t i = 0; i < k; ++i) {
      const auto ii = static_cast<Eigen::Index>(i);
      hess(ii, ii) = (f[diag0 + 2 * i] + f[diag0 + 2 * i + 1] - 2.0 * f0) / (h * h);
    }
    std::size_t o = off0;
    for (std::size_t i = 0; i < k; ++i)
      for (std::size_t j = i + 1; j < k; ++j) {
        const auto ii = static_cast<Eigen::Index>(i), jj = static_cast<Eigen::Index>(j);
        if (accurate) {
          hess(ii, jj) = hess(jj, ii) = (f[o] - f[o + 1] - f[o + 2] + f[o + 3]) / (4.0 * h * h);
          o += 4;
        } else {
          hess(ii, jj) = hess(jj, ii) = (f[o] - f[diag0 + 2 * i] - f[diag0 + 2 * j] + f0) / (h * h);
          o += 1;
        }
      }
    bool finite = true;
    for (double v : f) finite = finite && std::isfinite(v);
    out.beta = beta_of_u(u, p);
    out.f = std::isfinite(f0) ? f0 : f_b;
    out.iterations = it;
    if (!finite) return out;
    Eigen::LLT<Eigen::MatrixXd> llt(hess);
    out.hessian_ok = llt.info() == Eigen::Success;
    const Eigen::VectorXd step = out.hessian_ok ? Eigen::VectorXd(-llt.solve(g))
                                                : Eigen::VectorXd(-positive_definite(hess).llt().solve(g));
    out.decrement = 0.5 * -g.dot(step);
    if (out.hessian_ok) {
      // Delta method: cov(beta) = J H_u^-1 J', J = d beta / d u.
      Eigen::MatrixXd jac(kk, kk);
      for (std::size_t j = 0; j < k; ++j) {
        Eigen::VectorXd up = u, dn = u;
        const double e = 1e-6;
        up(static_cast<Eigen::Index>(j)) += e;
        dn(static_cast<Eigen::Index>(j)) -= e;
        const Beta bp = beta_of_u(up, p), bm = beta_of_u(dn, p);
        for (std::size_t i = 0; i < k; ++i) jac(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) = (bp[i] - bm[i]) / (2.0 * e);
      }
      out.covariance = jac * llt.solve(Eigen::MatrixXd::Identity(kk, kk)) * jac.transpose();
    }
    if (out.hessian_ok && out.decrement < tolerance) {
      out.converged = true;
      return out;
    }
    if (it >= budget) return out;
    bool accepted = false;
    for (double alpha = 1.0; alpha > 1e-6 && !accepted; alpha *= 0.5) {
      const Eigen::VectorXd trial = u + alpha * step;
      const double ft = exact(beta_of_u(trial, p));
      if (ft < f0) {
        u = trial;
        f_b = ft;
        accepted = true;
      }
    }
    if (!accepted) return out;
  }
}

// ---------------------------------------------------------------------------------------------
// The fitter proper.

struct OrderKey {
  int p, q;
  bool operator<(const OrderKey& o) const { return p != o.p ? p < o.p : q < o.q; }
};

struct Context {
  std::span<const double> x;  // caller's series
  std::vector<double> y;      // standardised
  double scale = 1.0;
  Whittle whittle;
  const FitOptions& options;
  std::map<OrderKey, ArmaFit> fits;  // exact fits on the caller's scale, by order
  std::set<OrderKey> finished;        // fits with verdict, standard errors and residuals
  std::map<OrderKey, double> f_standardised;  // -loglik of the standardised series at each fit
  std::map<OrderKey, Beta> whittle_optima;
  int evaluations = 0;

  Context(std::span<const double> xs, std::vector<double> ys, double s, const FitOptions& o)
      : x(xs), y(std::move(ys)), scale(s), whittle(y, 16384, 65536), options(o) {}
};

// Prefix used only to compute moment starts (Hannan-Rissanen's long AR): a start is a point to
// optimise from, never a reason to drop a basin.
std::span<const double> start_sample(const Context& ctx) {
  return std::span<const double>(ctx.y).first(std::min<std::size_t>(ctx.y.size(), 50000));
}

struct Start {
  std::string name;
  Beta beta;
};

std::vector<Start> make_starts(Context& ctx, int p, int q) {
  std::vector<Start> starts;
  const auto sample = start_sample(ctx);
  std::vector<double> zero_ma(static_cast<std::size_t>(q), 0.0);
  auto embed = [&](const char* what, int pp, int qq, const Beta& nested) {
    // Nested (pp, qq) optimum padded with zeros to (p, q).
    Beta b(static_cast<std::size_t>(p + q), 0.0);
    for (int i = 0; i < pp; ++i) b[static_cast<std::size_t>(i)] = nested[static_cast<std::size_t>(i)];
    for (int j = 0; j < qq; ++j) b[static_cast<std::size_t>(p + j)] = nested[static_cast<std::size_t>(pp + j)];
    starts.push_back({fmt::format("{} {}", what, model_name(pp, qq)), b});
  };
  if (q == 0) {
    starts.push_back({"Burg", to_beta(burg(sample, p).ar, {})});
    // Yule-Walker on the whole record's autocovariances (already at hand).
    const auto& c = ctx.whittle.autocovariance();
    if (c.size() > static_cast<std::size_t>(p)) {
      Eigen::MatrixXd t(p, p);
      Eigen::VectorXd r(p);
      for (int i = 0; i < p; ++i) {
        r(i) = c[static_cast<std::size_t>(i + 1)];
        for (int j = 0; j < p; ++j) t(i, j) = c[static_cast<std::size_t>(std::abs(i - j))];
      }
      const Eigen::VectorXd phi = t.ldlt().solve(r);
      starts.push_back({"Yule-Walker", Beta(phi.data(), phi.data() + p)});
    }
  } else {
    const auto hr = hannan_rissanen(sample, p, q);
    starts.push_back({"Hannan-Rissanen", to_beta(hr.ar, hr.ma)});
    starts.push_back({p > 0 ? "Burg + theta 0" : "theta 0", to_beta(p > 0 ? burg(sample, p).ar : std::vector<double>{}, zero_ma)});
  }
  // Nested models' optima: the result can only be at least as likely as these.
  for (const auto& [key, fit] : ctx.fits) {
    if ((key.p == p - 1 && key.q == q) || (key.p == p && key.q == q - 1)) embed("nested", key.p, key.q, to_beta(fit.ar, fit.ma));
  }
  if (p + q == 1) starts.push_back({"white noise", Beta(1, 0.0)});
  return starts;
}

ArmaFit finish(Context& ctx, int p, int q, const Beta& beta, const Verdict& v, const std::string& start, int iterations);

// `full`: the fit is returned to the caller (verdict, standard errors, residuals); otherwise it
// is a nested model, needed only for its optimum (a start and a lower bound), and stops there.
ArmaFit fit_order(Context& ctx, int p, int q, bool full = true) {
  const OrderKey key{p, q};
  const FitOptions& opt = ctx.options;
  if (auto it = ctx.fits.find(key); it != ctx.fits.end()) {
    if (!full || ctx.finished.count(key)) return it->second;
    // A nested fit now asked for itself: the verdict and the report from its optimum.
    ExactBatch exact(ctx.y, p, q);
    const Verdict v = verdict(exact, p, to_beta(it->second.ar, it->second.ma), ctx.f_standardised[key],
                              std::min(10, opt.max_iterations), opt.tolerance);
    ctx.evaluations += exact.evaluations();
    ArmaFit fit = finish(ctx, p, q, v.beta, v, it->second.start, it->second.iterations + v.iterations);
    ctx.fits[key] = fit;
    ctx.finished.insert(key);
    return fit;
  }
  // Nested orders first (p-1, q) and (p, q-1): their optima are starts and lower bounds.
  if (p + q > 1) {
    if (p > 0 && p - 1 + q >= 1) fit_order(ctx, p - 1, q, false);
    if (q > 0 && p + q - 1 >= 1) fit_order(ctx, p, q - 1, false);
  }
  ExactBatch exact(ctx.y, p, q);

  // Global phase on the whole record: the Whittle likelihood profiled over phi (solved exactly
  // for each theta), searched over theta on a grid of the MA partial autocorrelations, then
  // refined by Nelder-Mead from every grid local minimum and from every start's theta.
  const bool trace = std::getenv("RIG_ARMA_TRACE") != nullptr;
  auto t_mark = std::chrono::steady_clock::now();
  std::string laps;
  auto lap = [&](const char* what) {
    if (!trace) return;
    const auto now = std::chrono::steady_clock::now();
    laps += fmt::format(" {} {:.1f}", what, std::chrono::duration<double, std::milli>(now - t_mark).count());
    t_mark = now;
  };
  const auto starts = make_starts(ctx, p, q);
  lap("starts");
  struct Candidate {
    Beta beta;
    double fw;
    std::string start;
    int iterations;
  };
  std::vector<Candidate> candidates;
  struct ProfileU {
    Whittle& w;
    int p, q;
    double operator()(const Eigen::VectorXd& u) const {
      std::vector<double> phi;
      return w.profile(detail::coefs_from_u(u, 0, q).ma, p, phi);
    }
    int dim() const { return q; }
  } prof{ctx.whittle, p, q};
  auto add_candidate = [&](const Eigen::VectorXd& u_ma, const std::string& name, int iterations) {
    std::vector<double> phi;
    const std::vector<double> ma = detail::coefs_from_u(u_ma, 0, q).ma;
    const double fw = ctx.whittle.profile(ma, p, phi);
    if (std::isfinite(fw)) candidates.push_back({to_beta(phi, ma), fw, name, iterations});
  };
  if (q == 0) {
    add_candidate(Eigen::VectorXd(0), "Yule-Walker (whole record)", 0);
  } else {
    const int nm_budget = std::min(opt.max_iterations, 200);
    auto refine = [&](const Eigen::VectorXd& u0, const std::string& name) {
      const Optimum nm = nelder_mead(prof, u0, nm_budget, 1e-4);
      add_candidate(nm.u, name, nm.iterations);
    };
    const int per_axis = q == 1 ? 41 : 15;
    const double span = q == 1 ? 7.5 : 6.0;
    std::vector<Eigen::VectorXd> grid;
    std::vector<double> fg;
    for (int i = 0; i < per_axis; ++i) {
      for (int j = 0; j < (q == 1 ? 1 : per_axis); ++j) {
        Eigen::VectorXd u(q);
        u(0) = -span + 2.0 * span * i / (per_axis - 1);
        if (q == 2) u(1) = -span + 2.0 * span * j / (per_axis - 1);
        grid.push_back(u);
        fg.push_back(prof(u));
      }
    }
    auto at = [&](int i, int j) { return fg[static_cast<std::size_t>(q == 1 ? i : i * per_axis + j)]; };
    for (int i = 0; i < per_axis; ++i) {
      for (int j = 0; j < (q == 1 ? 1 : per_axis); ++j) {
        const double f0 = at(i, j);
        if (!std::isfinite(f0)) continue;
        bool local_min = true;
        for (int di = -1; di <= 1; ++di)
          for (int dj = (q == 1 ? 0 : -1); dj <= (q == 1 ? 0 : 1); ++dj) {
            const int ii = i + di, jj = j + dj;
            if ((di == 0 && dj == 0) || ii < 0 || ii >= per_axis || jj < 0 || jj >= (q == 1 ? 1 : per_axis)) continue;
            if (at(ii, jj) < f0) local_min = false;
          }
        if (local_min) refine(grid[static_cast<std::size_t>(q == 1 ? i : i * per_axis + j)], "profile grid");
      }
    }
    for (const auto& st : starts) refine(detail::u_from_coefs({}, ma_of(st.beta, p)), st.name);
  }
  if (candidates.empty()) throw std::runtime_error(fmt::format("fit_arma: no start gave a finite likelihood for ({}, {})", p, q));
  std::sort(candidates.begin(), candidates.end(), [](const Candidate& a, const Candidate& b) { return a.fw < b.fw; });
  ctx.whittle_optima[key] = candidates.front().beta;

  lap("whittle");
  // Exact phase: every distinct basin within a margin far above the Whittle approximation's
  // error is polished on the exact likelihood; none is dropped on a prefix.
  // Two candidates are the same basin when the quadratic model of the better one (its Whittle
  // Hessian) puts the other within 2 log-likelihood units: Nelder-Mead stops anywhere on a
  // weakly identified optimum's plateau, a coefficient distance alone would call them distinct.
  std::vector<Candidate> distinct;
  std::vector<Eigen::MatrixXd> distinct_hessian;
  auto fw_beta = [&](const Beta& b) { return ctx.whittle.of_beta(b, p); };
  for (const auto& c : candidates) {
    if (c.fw > candidates.front().fw + 50.0) break;
    bool seen = false;
    for (std::size_t d = 0; d < distinct.size() && !seen; ++d) {
      Eigen::VectorXd diff(static_cast<Eigen::Index>(c.beta.size()));
      for (std::size_t i = 0; i < c.beta.size(); ++i) diff(static_cast<Eigen::Index>(i)) = c.beta[i] - distinct[d].beta[i];
      seen = diff.cwiseAbs().maxCoeff() < 1e-3 || 0.5 * diff.dot(distinct_hessian[d] * diff) < 2.0;
    }
    if (seen) continue;
    distinct.push_back(c);
    distinct_hessian.push_back(hessian_of(fw_beta, c.beta, c.fw, hessian_step(c.beta, p)));
    if (trace) {
      std::string b;
      for (double v : c.beta) b += fmt::format(" {:.5f}", v);
      fmt::print(stderr, "candidate ({},{}) {}: fw {:.4f} beta{}\n", p, q, c.start, c.fw, b);
    }
  }
  const int polish_budget = std::max(0, std::min(50, opt.max_iterations - 1));
  Polished best;
  bool ridge_covered = false;  // a polished basin already lies on the near-cancellation ridge
  for (const auto& c : distinct) {
    Polished pl = polish(exact, ctx.whittle, p, c.beta, polish_budget, opt.tolerance);
    pl.start = c.start;
    pl.iterations += c.iterations;
    if (std::isfinite(pl.f) && p > 0 && q > 0) {
      for (const auto& za : ar_reciprocal_roots(ar_of(pl.beta, p)))
        for (const auto& zm : ma_reciprocal_roots(ma_of(pl.beta, p)))
          ridge_covered = ridge_covered || (std::abs(za) > 0.99 && std::abs(za - zm) < opt.cancellation_distance);
    }
    if (pl.f < best.f) best = pl;
  }
  // The near-cancellation ridge: the (p-1, q-1) optimum times a common factor on both sides,
  // AR root r_a and MA root r_m just below 1 (a slowly wandering bias on top of the simpler
  // model). The Whittle search cannot see it (the component lives at lags beyond its reach), and
  // on some records it is the optimum, so it is always tried on the exact likelihood: a grid of
  // (r_a, r_m) in one pass, refinements, then Newton on the exact Hessian from the best.
  const int passes_polish = exact.passes();
  lap("polish");
  // Skipped when the Whittle search found the ridge itself (its lags reached it) and that basin
  // has been polished on the exact likelihood already.
  if (p > 0 && q > 0 && !ridge_covered) {
    const ArmaFit& lower = p - 1 + q - 1 > 0 ? fit_order(ctx, p - 1, q - 1, false) : ArmaFit{};
    const std::vector<double> ar0 = lower.ar;
    std::vector<double> neg_ma0;
    for (double v : lower.ma) neg_ma0.push_back(-v);
    // The common factor in the coordinates s = ln(1 - r): a grid, then a few 3 x 3 refinements
    // (8 lanes: one pass each) before Newton takes over on all coefficients.
    auto ridge_beta = [&](double sa, double sm) {
      auto ma = times_factor(neg_ma0, 1.0 - std::exp(sm));
      for (double& v : ma) v = -v;
      return to_beta(times_factor(ar0, 1.0 - std::exp(sa)), ma);
    };
    std::vector<std::pair<double, double>> pts;
    for (const double ra : {0.9995, 0.9999, 0.99998, 0.999995})
      for (const double rm : {0.998, 0.9995}) pts.emplace_back(std::log(1.0 - ra), std::log(1.0 - rm));
    auto evaluate = [&](const std::vector<std::pair<double, double>>& at) {
      std::vector<Beta> lanes;
      for (const auto& [sa, sm] : at) lanes.push_back(ridge_beta(sa, sm));
      return exact(lanes);
    };
    std::vector<double> fg = evaluate(pts);
    auto ib = static_cast<std::size_t>(std::min_element(fg.begin(), fg.end()) - fg.begin());
    std::pair<double, double> at = pts[ib];
    double f_at = fg[ib];
    // Refinement gains were at most ~60 units on the ADIS records: a grid 500 below is left.
    for (double step = 0.8; step > 0.15 && std::isfinite(f_at) && f_at < best.f + 500.0; step *= 0.5) {
      std::vector<std::pair<double, double>> around;
      for (int i = -1; i <= 1; ++i)
        for (int j = -1; j <= 1; ++j)
          if (i != 0 || j != 0) around.emplace_back(at.first + i * step, at.second + j * step);
      const std::vector<double> fa = evaluate(around);
      const auto ia = static_cast<std::size_t>(std::min_element(fa.begin(), fa.end()) - fa.begin());
      if (fa[ia] < f_at) {
        f_at = fa[ia];
        at = around[ia];
      }
    }
    // Newton on every coefficient when the refined ridge is within 50 log-likelihood units of the
    // best basin so far (on the ADIS records these last steps gained at most 9 units).
    if (std::isfinite(f_at) && f_at < best.f + 50.0) {
      const Verdict rv = verdict(exact, p, ridge_beta(at.first, at.second), f_at, std::min(12, opt.max_iterations), opt.tolerance,
                                 false);
      if (std::getenv("RIG_ARMA_TRACE"))
        fmt::print(stderr, "ridge ({},{}): grid best {:.4f}, refined {:.4f} at r_a {:.6f} r_m {:.6f}, Newton {:.4f} in {} iterations; ordinary {:.4f}\n", p, q,
                   fg[ib], f_at, 1.0 - std::exp(at.first), 1.0 - std::exp(at.second), rv.f, rv.iterations, best.f);
      if (rv.f < best.f) best = {rv.beta, rv.f, rv.iterations, "near-cancellation ridge"};
    } else if (std::getenv("RIG_ARMA_TRACE")) {
      fmt::print(stderr, "ridge ({},{}): refined {:.4f}, {:.1f} below the best {:.4f}: not polished\n", p, q, f_at, f_at - best.f, best.f);
    }
  }
  // Lower bounds: every nested exact optimum. Should the polished result fall below one (it
  // would take a basin the Whittle phase misjudged), the nested optimum is polished too.
  std::vector<const Start*> nested;
  std::vector<Beta> nested_betas;
  for (const auto& s : starts)
    if (s.name.rfind("nested", 0) == 0) {
      nested.push_back(&s);
      nested_betas.push_back(s.beta);
    }
  const std::vector<double> f_nested = nested_betas.empty() ? std::vector<double>{} : exact(nested_betas);
  for (std::size_t i = 0; i < nested.size(); ++i) {
    const Start& s = *nested[i];
    const double fs = f_nested[i];
    if (fs < best.f - 1e-9) {
      Polished pl = polish(exact, ctx.whittle, p, s.beta, polish_budget, opt.tolerance);
      pl.start = s.name;
      if (pl.f < best.f) best = pl;
    }
  }
  if (!std::isfinite(best.f)) throw std::runtime_error(fmt::format("fit_arma: no start gave a finite likelihood for ({}, {})", p, q));
  const int verdict_budget = std::min(10, std::max(0, opt.max_iterations - best.iterations));
  lap("ridge+nested");
  ctx.f_standardised[key] = best.f;
  if (!full) {
    ArmaFit light;
    light.p = p;
    light.q = q;
    light.n = ctx.x.size();
    light.ar = ar_of(best.beta, p);
    light.ma = ma_of(best.beta, p);
    light.loglik = -best.f - static_cast<double>(ctx.x.size()) * std::log(ctx.scale);
    light.method = "exact ML (Kalman)";
    light.start = best.start;
    light.iterations = best.iterations;
    ctx.evaluations += exact.evaluations();
    ctx.fits[key] = light;
    return light;
  }
  const int passes_before_verdict = exact.passes();
  const Verdict v = verdict(exact, p, best.beta, best.f, verdict_budget, opt.tolerance);
  ctx.evaluations += exact.evaluations();
  if (std::getenv("RIG_ARMA_TRACE"))
    fmt::print(stderr, "trace ({},{}): {} candidates, {} distinct, exact passes {} polish, {} ridge/nested (+{} verdict), whittle evals {}, best {} f {:.4f}\n", p, q,
               candidates.size(), distinct.size(), passes_polish, passes_before_verdict - passes_polish, exact.passes() - passes_before_verdict,
               ctx.whittle.evaluations(), best.start, best.f);
  lap("verdict");
  ArmaFit fit = finish(ctx, p, q, v.beta, v, best.start, best.iterations + v.iterations);
  lap("finish");
  if (trace) fmt::print(stderr, "times ({},{}) ms:{}\n", p, q, laps);
  ctx.fits[key] = fit;
  ctx.finished.insert(key);
  return fit;
}

ArmaFit finish(Context& ctx, int p, int q, const Beta& beta, const Verdict& v, const std::string& start, int iterations) {
  const FitOptions& opt = ctx.options;
  const std::size_t n = ctx.x.size();
  const int k = p + q;
  ArmaFit fit;
  fit.p = p;
  fit.q = q;
  fit.n = n;
  fit.method = "exact ML (Kalman)";
  fit.start = start;
  fit.ar = ar_of(beta, p);
  fit.ma = ma_of(beta, p);
  fit.converged = v.converged && iterations <= opt.max_iterations;
  fit.iterations = iterations;
  fit.evaluations = ctx.evaluations + ctx.whittle.evaluations();
  fit.newton_decrement = v.decrement;

  // Log-likelihood and residuals from one run of the exact filter on the caller's scale.
  fit.residuals.assign(n, 0.0);
  const detail::KalmanSums sums = detail::run_filter(ctx.x, fit.ar, fit.ma, fit.residuals.data());
  fit.loglik = detail::concentrated_from(sums, n, &fit.sigma2);
  const double npar = static_cast<double>(k + 1);
  fit.aic = -2.0 * fit.loglik + 2.0 * npar;
  fit.bic = -2.0 * fit.loglik + npar * std::log(static_cast<double>(n));
  // The residuals' mean and their variance about it over n (not n - 1).
  fit.residual_mean = mean(fit.residuals);
  fit.residual_variance = n > 1 ? variance(fit.residuals) * static_cast<double>(n - 1) / static_cast<double>(n) : 0.0;

  if (opt.compute_standard_errors) {
    fit.ar_se.assign(static_cast<std::size_t>(p), std::numeric_limits<double>::quiet_NaN());
    fit.ma_se.assign(static_cast<std::size_t>(q), std::numeric_limits<double>::quiet_NaN());
    // The Hessian of the profile likelihood in (phi, theta) is scale-free: reuse it.
    if (v.hessian_ok) {
      const Eigen::MatrixXd& cov = v.covariance;
      for (int i = 0; i < p; ++i) fit.ar_se[static_cast<std::size_t>(i)] = std::sqrt(cov(i, i));
      for (int j = 0; j < q; ++j) fit.ma_se[static_cast<std::size_t>(j)] = std::sqrt(cov(p + j, p + j));
    } else {
      fit.warnings.push_back("the log-likelihood Hessian is not positive definite: no standard errors");
    }
  }

  fit.ar_roots = ar_reciprocal_roots(fit.ar);
  fit.ma_roots = ma_reciprocal_roots(fit.ma);
  fit.stationary = std::all_of(fit.ar_roots.begin(), fit.ar_roots.end(), [](auto z) { return std::abs(z) < 1.0; });
  fit.invertible = std::all_of(fit.ma_roots.begin(), fit.ma_roots.end(), [](auto z) { return std::abs(z) < 1.0; });
  // Nearly cancelling root pairs: the closest AR/MA pair decides the simpler model it resembles.
  double closest = kInf;
  std::size_t ia = 0, im = 0;
  for (std::size_t a = 0; a < fit.ar_roots.size(); ++a) {
    for (std::size_t m = 0; m < fit.ma_roots.size(); ++m) {
      const double d = std::abs(fit.ar_roots[a] - fit.ma_roots[m]);
      if (d < opt.cancellation_distance) {
        fit.warnings.push_back(fmt::format(
            "AR root {} and MA root {} nearly cancel (distance {:.3g} < {:.3g}): the model is close "
            "to a lower order one and its coefficients are weakly identified",
            detail::format_root(fit.ar_roots[a]), detail::format_root(fit.ma_roots[m]), d, opt.cancellation_distance));
      }
      if (d < closest) {
        closest = d;
        ia = a;
        im = m;
      }
    }
  }
  if (closest < opt.cancellation_distance && std::abs(fit.ar_roots[ia]) > 0.99) {
    // The ridge: a common factor (1 - r B) on both sides, r near 1, leaves the model with one AR
    // and one MA root fewer plus a slowly wandering component (AR root r) of small amplitude.
    std::vector<std::complex<double>> ar_rest, ma_rest;
    for (std::size_t a = 0; a < fit.ar_roots.size(); ++a) if (a != ia) ar_rest.push_back(fit.ar_roots[a]);
    for (std::size_t m = 0; m < fit.ma_roots.size(); ++m) if (m != im) ma_rest.push_back(fit.ma_roots[m]);
    auto poly = [](const std::vector<std::complex<double>>& roots) {
      std::vector<std::complex<double>> c{1.0};
      for (const auto& z : roots) {
        std::vector<std::complex<double>> next(c.size() + 1, 0.0);
        for (std::size_t i = 0; i < c.size(); ++i) { next[i] += c[i]; next[i + 1] -= z * c[i]; }
        c.swap(next);
      }
      return c;
    };
    const auto pa = poly(ar_rest), pm = poly(ma_rest);
    std::string simple = model_name(static_cast<int>(ar_rest.size()), static_cast<int>(ma_rest.size()));
    std::string coefs;
    for (std::size_t i = 1; i < pa.size(); ++i) coefs += fmt::format("{}phi{} = {:.4f}", coefs.empty() ? "" : ", ", i, -pa[i].real());
    for (std::size_t i = 1; i < pm.size(); ++i) coefs += fmt::format("{}theta{} = {:.4f}", coefs.empty() ? "" : ", ", i, -pm[i].real());
    if (ar_rest.empty() && ma_rest.empty()) simple = "white noise";
    const double r = std::abs(fit.ar_roots[ia]);
    fit.ridge = true;
    fit.ridge_note = fmt::format(
        "on the near-cancellation ridge: AR root {:.5f} and MA root {:.5f} almost cancel, so the model is {}{} plus a "
        "slowly wandering bias (an AR(1) component with root {:.5f}, time constant {:.3g} samples)",
        std::abs(fit.ar_roots[ia]), std::abs(fit.ma_roots[im]), simple,
        coefs.empty() ? std::string{} : " (" + coefs + ")", r, 1.0 / (1.0 - r));
  }
  for (const auto& zm : fit.ma_roots) {
    if (std::abs(zm) > 0.999) {
      fit.warnings.push_back(fmt::format("MA root {} is at the invertibility boundary", detail::format_root(zm)));
    }
  }
  if (!fit.converged) {
    fit.warnings.push_back(fmt::format("the optimizer did not converge within {} iterations (Newton decrement {:.3g})",
                                       opt.max_iterations, v.decrement));
  }
  return fit;
}

Context make_context(std::span<const double> x, const FitOptions& options) {
  detail::require_series(x, 50, "fit_arma");
  if (options.max_iterations < 1) throw std::invalid_argument("fit_arma: max_iterations must be >= 1");
  const std::size_t n = x.size();
  double ms = 0.0;
  for (double v : x) ms += v * v;
  const double scale = std::sqrt(ms / static_cast<double>(n));
  if (!(scale > 0.0)) throw std::invalid_argument("fit_arma: series is identically zero");
  std::vector<double> y(x.begin(), x.end());
  for (double& v : y) v /= scale;
  return Context(x, std::move(y), scale, options);
}

void check_order(ArmaOrder order, std::size_t n) {
  const int p = order.p, q = order.q;
  if (p < 0 || p > kMaxArOrder || q < 0 || q > kMaxMaOrder || p + q < 1) {
    throw std::invalid_argument(fmt::format("fit_arma: order ({}, {}) outside p <= {}, q <= {}, p + q >= 1", p, q,
                                            kMaxArOrder, kMaxMaOrder));
  }
  const std::size_t need = static_cast<std::size_t>(std::max(50, 10 * (p + q + 1)));
  if (n < need) throw std::invalid_argument(fmt::format("fit_arma: {} samples, need at least {}", n, need));
}

}  // namespace

ArmaFit fit_arma(std::span<const double> x, ArmaOrder order, const FitOptions& options) {
  check_order(order, x.size());
  Context ctx = make_context(x, options);
  return fit_order(ctx, order.p, order.q);
}

std::vector<ArmaFit> fit_arma_models(std::span<const double> x, std::span<const ArmaOrder> orders,
                                     const FitOptions& options) {
  for (const auto& o : orders) check_order(o, x.size());
  std::vector<ArmaFit> fits;
  if (orders.empty()) return fits;
  Context ctx = make_context(x, options);
  fits.reserve(orders.size());
  for (const auto& o : orders) fits.push_back(fit_order(ctx, o.p, o.q));
  return fits;
}

}  // namespace rig::analysis
