#include "rig/analysis/autocovariance.hpp"

#include <algorithm>
#include <cstring>
#include <memory>
#include <mutex>
#include <new>

#include <Eigen/Core>
#include <fftw3.h>

namespace rig::analysis {
namespace {

// FFTW's planner is not thread-safe (fftw_execute is): plans are made and destroyed under a lock
// (runs may fit models on several threads).
std::mutex& planner_mutex() {
  static std::mutex m;
  return m;
}

struct FftwFree {
  void operator()(void* p) const { fftw_free(p); }
};

}  // namespace

std::vector<double> sample_autocovariances(std::span<const double> x, std::size_t max_lag, double centre) {
  const std::size_t n = x.size();
  if (n == 0) return {};
  max_lag = std::min(max_lag, n - 1);
  // Zero padding to a power of two >= n + max_lag makes the circular correlation linear for
  // lags <= max_lag.
  std::size_t nfft = 1;
  while (nfft < n + max_lag) nfft <<= 1;
  const std::size_t nc = nfft / 2 + 1;
  std::unique_ptr<double, FftwFree> buf(static_cast<double*>(fftw_malloc(sizeof(double) * nfft)));
  std::unique_ptr<fftw_complex, FftwFree> spec(static_cast<fftw_complex*>(fftw_malloc(sizeof(fftw_complex) * nc)));
  if (!buf || !spec) throw std::bad_alloc();
  fftw_plan fwd, inv;
  {
    std::lock_guard<std::mutex> lock(planner_mutex());
    fwd = fftw_plan_dft_r2c_1d(static_cast<int>(nfft), buf.get(), spec.get(), FFTW_ESTIMATE);
    inv = fftw_plan_dft_c2r_1d(static_cast<int>(nfft), spec.get(), buf.get(), FFTW_ESTIMATE);
  }
  double* b = buf.get();
  for (std::size_t i = 0; i < n; ++i) b[i] = x[i] - centre;
  std::fill(b + n, b + nfft, 0.0);
  fftw_execute(fwd);
  fftw_complex* s = spec.get();
  for (std::size_t k = 0; k < nc; ++k) {
    s[k][0] = s[k][0] * s[k][0] + s[k][1] * s[k][1];
    s[k][1] = 0.0;
  }
  fftw_execute(inv);  // unnormalised: nfft times the correlation
  std::vector<double> c(max_lag + 1);
  const double scale = 1.0 / (static_cast<double>(nfft) * static_cast<double>(n));
  for (std::size_t h = 0; h <= max_lag; ++h) c[h] = b[h] * scale;
  {
    std::lock_guard<std::mutex> lock(planner_mutex());
    fftw_destroy_plan(fwd);
    fftw_destroy_plan(inv);
  }
  return c;
}

namespace {

using Vec8 = double __attribute__((vector_size(64)));

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__SANITIZE_ADDRESS__) && !defined(__clang__)
#define RIG_ACF_CLONES __attribute__((target_clones("avx512f", "avx2", "default")))
#else
#define RIG_ACF_CLONES
#endif

// sum_{i < m} d[i] d[i + k] with two 8-wide accumulators (unaligned loads by memcpy).
RIG_ACF_CLONES double lagged_dot(const double* d, std::size_t m, std::size_t k) {
  Vec8 s0 = {}, s1 = {};
  std::size_t i = 0;
  for (; i + 16 <= m; i += 16) {
    Vec8 a0, b0, a1, b1;
    std::memcpy(&a0, d + i, sizeof a0);
    std::memcpy(&b0, d + i + k, sizeof b0);
    std::memcpy(&a1, d + i + 8, sizeof a1);
    std::memcpy(&b1, d + i + k + 8, sizeof b1);
    s0 += a0 * b0;
    s1 += a1 * b1;
  }
  const Vec8 s = s0 + s1;
  double total = 0.0;
  for (int l = 0; l < 8; ++l) total += s[l];
  for (; i < m; ++i) total += d[i] * d[i + k];
  return total;
}

}  // namespace

std::vector<double> sample_autocovariances_direct(std::span<const double> x, std::size_t max_lag, double centre,
                                                  std::size_t first_lag) {
  const std::size_t n = x.size();
  if (n == 0) return {};
  max_lag = std::min(max_lag, n - 1);
  if (first_lag > max_lag) return {};
  constexpr std::size_t kBlock = 2048;
  std::vector<long double> acc(max_lag + 1, 0.0L);
  std::vector<double> buf(kBlock + max_lag);
  for (std::size_t b = 0; b < n; b += kBlock) {
    const std::size_t len = std::min(kBlock, n - b), have = std::min(n - b, kBlock + max_lag);
    for (std::size_t i = 0; i < have; ++i) buf[i] = x[b + i] - centre;
    for (std::size_t k = first_lag; k <= max_lag; ++k) {
      // Products d[i] d[i + k] with i in this block and i + k < n.
      const std::size_t m = std::min(len, have > k ? have - k : 0);
      if (m == 0) break;
      acc[k] += lagged_dot(buf.data(), m, k);
    }
  }
  std::vector<double> out;
  for (std::size_t k = first_lag; k <= max_lag; ++k) out.push_back(static_cast<double>(acc[k] / static_cast<long double>(n)));
  return out;
}

}  // namespace rig::analysis
