// ARMA(p, q) modelling of a pre-processed drift series (the paper's section 4): initial
// estimators (Yule-Walker, Burg, Hannan-Rissanen), the exact Gaussian likelihood through a
// Kalman filter, maximum-likelihood fitting, and model selection.
//
// Conventions (used everywhere in the rig):
//   x(k) = sum_i phi_i x(k-i) + a(k) + sum_j theta_j a(k-j),   a(k) ~ N(0, sigma2) white.
//   The paper's model: phi = (1.023, -0.042), theta = (-0.997).
//   The series is ZERO-MEAN: the caller removes the mean/trend first (detrending is a separate
//   step). No mean is estimated here; ArmaFit::residual_mean reports what is left.
//   Roots are reported as RECIPROCAL roots: the roots of z^p - phi1 z^(p-1) - ... - phi_p (AR)
//   and of z^q + theta1 z^(q-1) + ... + theta_q (MA). Stationary <=> every AR root |z| < 1;
//   invertible <=> every MA root |z| < 1. The paper's model: AR roots ~0.980 and ~0.043, MA 0.997.
//
// Kernels are pure functions; invalid arguments (orders out of range, too few samples,
// non-finite samples, mismatched spans) throw std::invalid_argument.
#pragma once

#include <complex>
#include <cstddef>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace rig::analysis {

inline constexpr int kMaxArOrder = 4;
inline constexpr int kMaxMaOrder = 2;

struct ArmaOrder {
  int p = 0;  // AR order, 0..kMaxArOrder
  int q = 0;  // MA order, 0..kMaxMaOrder
};

struct FitOptions {
  // Iteration budget of each optimizer stage (Nelder-Mead, BFGS, final Newton) for each start.
  int max_iterations = 2000;
  // Convergence verdict, in log-likelihood units: at the final estimate the Newton decrement
  // g' H^-1 g / 2 (numerical gradient and Hessian of the exact loglik in phi, theta), i.e. the
  // gain still predicted, must be below this and H must be positive definite.
  double tolerance = 1e-6;
  bool compute_standard_errors = true;
  // Warn when an AR reciprocal root and an MA reciprocal root are closer than this (distance in
  // the complex plane). The paper's model has 0.980 vs 0.997 (distance 0.017): it warns.
  double cancellation_distance = 0.05;
};

struct ArmaFit {
  int p = 0;
  int q = 0;
  std::vector<double> ar;     // phi_1..phi_p
  std::vector<double> ma;     // theta_1..theta_q
  std::vector<double> ar_se;  // standard errors (numerical Hessian of the exact loglik); empty if
  std::vector<double> ma_se;  //   not computed, NaN where the Hessian is not positive definite
  std::size_t n = 0;          // samples used
  double sigma2 = 0.0;        // innovation variance (ML, in the input's units squared)
  double loglik = 0.0;        // exact Gaussian log-likelihood at (ar, ma, sigma2)
  double aic = 0.0;           // -2 loglik + 2 k,      k = p + q + 1 (sigma2 counted)
  double bic = 0.0;           // -2 loglik + k ln(n)
  // The paper's Table 1 criterion: mean and variance (1/n, about the mean) of the one-step
  // prediction errors x(k) - E[x(k) | x(1..k-1)] from the exact (Kalman) filter.
  double residual_variance = 0.0;
  double residual_mean = 0.0;
  std::vector<std::complex<double>> ar_roots;  // reciprocal roots, see above
  std::vector<std::complex<double>> ma_roots;
  bool stationary = false;
  bool invertible = false;
  bool converged = false;  // the optimizer met its tolerance within max_iterations
  int iterations = 0;      // optimizer iterations of the winning start
  int evaluations = 0;     // likelihood evaluations, all starts
  std::string method;      // "exact ML (Kalman)", or "Yule-Walker" etc. for initial estimates
  std::string start;       // which start won ("Hannan-Rissanen", "Burg", "near-cancellation", ...)
  std::vector<std::string> warnings;  // e.g. nearly cancelling AR/MA roots
  // The optimum sits on the near-cancellation ridge: an AR root near 1 almost cancelled by an MA
  // root, i.e. a simpler model plus a slowly wandering bias; ridge_note says which, in words.
  bool ridge = false;
  std::string ridge_note;
  double newton_decrement = 0.0;  // at the result: the log-likelihood gain a Newton step predicts
  std::vector<double> residuals;  // the one-step prediction errors (length n), for residual tests

  std::string name() const;  // "AR(2)", "MA(1)", "ARMA(2,1)"
};

// Exact maximum-likelihood fit of a zero-mean ARMA(p, q), p <= 4, q <= 2, p + q >= 1.
// Scale-invariant: the series is standardised internally and results transformed back.
// The nested models (p-1, q) and (p, q-1) are fitted first (recursively) and their optima are
// starts, so the result's log-likelihood is at least each of theirs. The global search runs on
// the whole record (Whittle likelihood), every basin it finds within 50 log-likelihood units of
// the best is polished on the exact likelihood; the verdict is a Newton decrement on the exact
// Hessian (docs/analysis.md).
ArmaFit fit_arma(std::span<const double> x, ArmaOrder order, const FitOptions& options = {});

// Fits every order in `orders` (default: the paper's AR(1), AR(2), AR(3), ARMA(1,1), ARMA(2,1)),
// sharing the autocovariances and the nested fits between them (cheaper than one fit_arma each,
// same results).
std::vector<ArmaFit> fit_arma_models(std::span<const double> x, std::span<const ArmaOrder> orders,
                                     const FitOptions& options = {});
// The paper's candidate orders: AR(1), AR(2), AR(3), ARMA(1,1), ARMA(2,1).
inline std::vector<ArmaOrder> paper_model_orders() { return {{1, 0}, {2, 0}, {3, 0}, {1, 1}, {2, 1}}; }

// Exact Gaussian log-likelihood of x under the ARMA model:
//   loglik = -n/2 ln(2 pi) - 1/2 sum_k ln(F_k) - 1/2 sum_k v_k^2 / F_k,
// with v_k the one-step prediction errors and F_k their variances from the Kalman filter on
// Harvey's state-space form (state dimension max(p, q+1)), initial state covariance the
// stationary one. Equals ln N(x; 0, Gamma_n) with Gamma_n the n x n autocovariance matrix.
// Returns -infinity for a non-stationary AR part. An MA root on or outside the unit circle is
// allowed (the likelihood is still defined).
double arma_exact_loglik(std::span<const double> x, std::span<const double> ar,
                         std::span<const double> ma, double sigma2);

// The likelihood with sigma2 concentrated out: sigma2_ml = (1/n) sum v_k^2 / f_k, where
// F_k = sigma2 f_k; loglik is arma_exact_loglik(x, ar, ma, sigma2_ml).
struct ConcentratedLoglik {
  double sigma2 = 0.0;
  double loglik = 0.0;
};
ConcentratedLoglik arma_concentrated_loglik(std::span<const double> x, std::span<const double> ar,
                                            std::span<const double> ma);

// One-step prediction errors v_k = x(k) - E[x(k) | x(1..k-1)] of the exact filter (they
// converge to the innovations a(k) for an invertible model). Same length as x.
std::vector<double> arma_residuals(std::span<const double> x, std::span<const double> ar,
                                   std::span<const double> ma);

// Autocovariances gamma(0..max_lag) of the ARMA process with innovation variance sigma2.
std::vector<double> arma_autocovariance(std::span<const double> ar, std::span<const double> ma,
                                        double sigma2, std::size_t max_lag);

// Reciprocal roots (see the convention above). ar_reciprocal_roots({1.023, -0.042}) ~ {0.980,
// 0.043}; ma_reciprocal_roots({-0.997}) = {0.997}.
std::vector<std::complex<double>> ar_reciprocal_roots(std::span<const double> ar);
std::vector<std::complex<double>> ma_reciprocal_roots(std::span<const double> ma);

// Stationarity / invertibility of coefficient sets (every reciprocal root strictly inside the
// unit circle), decided exactly by the Levinson step-down recursion.
bool ar_is_stationary(std::span<const double> ar);
bool ma_is_invertible(std::span<const double> ma);

// Asymptotic covariance matrix (row-major, (p+q) x (p+q), order phi_1..phi_p, theta_1..theta_q)
// of the ML estimates for n samples: the inverse of n times the per-sample Fisher information
// (Box & Jenkins). Used to judge what precision a given record length allows.
std::vector<double> arma_asymptotic_covariance(std::span<const double> ar,
                                               std::span<const double> ma, std::size_t n);

// ---- initial estimators (also usable on their own; method names them) ----
struct InitialEstimate {
  std::vector<double> ar;
  std::vector<double> ma;
  double sigma2 = 0.0;
  std::string method;
};
// Yule-Walker: solves the Toeplitz system of the biased sample autocovariances (1/n).
InitialEstimate yule_walker(std::span<const double> x, int p);
// Burg's method (always stationary).
InitialEstimate burg(std::span<const double> x, int p);
// Hannan-Rissanen: a long AR (Burg, order max(2(p+q), ceil(ln(n)^1.5)), at most n/8) gives innovation estimates,
// then least squares of x(k) on x(k-1..k-p) and a(k-1..k-q). Not guaranteed stationary /
// invertible.
InitialEstimate hannan_rissanen(std::span<const double> x, int p, int q);

// ---- model selection ----
struct ModelSelection {
  std::size_t paper_rule = 0;  // index of the smallest residual_variance (the paper's Table 1)
  std::size_t bic = 0;         // index of the smallest BIC
  std::size_t chosen = 0;      // the one `rule` picks
  std::string used;            // "paper" or "bic"
};
// rule: "paper" or "bic"; throws std::invalid_argument for another rule or an empty list.
ModelSelection select_model(std::span<const ArmaFit> fits, std::string_view rule);

}  // namespace rig::analysis
