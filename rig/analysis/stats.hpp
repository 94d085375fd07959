// The paper's section-2 checks of a drift record: zero mean, stationarity (runs test on interval
// statistics), normality (chi-square goodness of fit). Pure functions over spans; formulas and
// conventions are in docs/analysis.md.
#pragma once

#include <cstddef>
#include <span>
#include <string>
#include <utility>
#include <vector>

namespace rig::analysis {

// Sample mean and unbiased (n-1) variance; NaN for empty (mean) or n < 2 (variance).
double mean(std::span<const double> x) noexcept;
double variance(std::span<const double> x) noexcept;
// The middle value; for an even count, the midpoint of the two middle values. NaN when empty.
double median(std::span<const double> x);

// Zero-mean test: H0 E[x] = 0, two-sided, Student t with n-1 degrees of freedom.
// `t_statistic`/`p_value`/`pass` are the paper's plain test (independent samples assumed).
// Drift is autocorrelated, which makes the plain standard error too small; the `effective_*`
// fields repeat the test with n replaced by n_eff = n / tau, tau = 1 + 2 sum_k rho_k (Geyer's
// initial positive sequence estimator, computed by FFT autocorrelation).
struct ZeroMeanTest {
  std::size_t n = 0;
  double mean = 0.0;
  double std_dev = 0.0;
  double std_error = 0.0;    // std_dev / sqrt(n)
  double t_statistic = 0.0;  // mean / std_error
  double dof = 0.0;          // n - 1
  double p_value = 1.0;      // two-sided
  double alpha = 0.05;
  bool pass = true;          // p_value >= alpha: zero mean not rejected
  double tau = 1.0;          // integrated autocorrelation time (samples)
  double effective_n = 0.0;
  double effective_std_error = 0.0;
  double effective_t_statistic = 0.0;
  double effective_p_value = 1.0;
  bool effective_pass = true;
};
// Needs n >= 2 and a non-zero spread (throws std::invalid_argument otherwise).
ZeroMeanTest zero_mean_test(std::span<const double> x, double alpha = 0.05);

// Integrated autocorrelation time tau = 1 + 2 sum_{k>=1} rho_k, summed by Geyer's initial
// positive sequence (pairs rho_{2m} + rho_{2m+1} while positive); never below 1/n.
double integrated_autocorrelation_time(std::span<const double> x);

// Runs test (above/below the median) of a sequence. Values equal to the median are dropped
// (reported in `ties_dropped`). Acceptance region r_lower < runs <= r_upper at level alpha,
// two-sided, following Bendat & Piersol's r_{n;1-alpha/2} < r <= r_{n;alpha/2}.
struct RunsTest {
  std::string sequence;        // "mean_square", "mean", "variance" or "values"
  std::size_t n = 0;           // values used (after ties)
  std::size_t n_above = 0;
  std::size_t n_below = 0;
  std::size_t ties_dropped = 0;
  double median = 0.0;
  std::size_t runs = 0;
  double expected_runs = 0.0;  // 1 + 2 n1 n2 / n
  double variance_runs = 0.0;  // 2 n1 n2 (2 n1 n2 - n) / (n^2 (n - 1))
  std::size_t r_lower = 0;     // accept when r_lower < runs <= r_upper
  std::size_t r_upper = 0;
  bool exact = true;           // exact distribution (n <= kRunsExactMaxN) or normal approximation
  double p_value = 1.0;        // two-sided: 2 min(P(R <= r), P(R >= r)), capped at 1
  double alpha = 0.05;
  bool pass = true;
};
inline constexpr std::size_t kRunsExactMaxN = 40;
// Needs at least one value above and one below the median (throws std::invalid_argument).
RunsTest runs_test(std::span<const double> sequence, double alpha = 0.05, std::string name = "values");

// Exact distribution of the number of runs R for n1 and n2 symbols (Swed & Eisenhart 1943):
// P(R = 2k) = 2 C(n1-1,k-1) C(n2-1,k-1) / C(n,n1),
// P(R = 2k+1) = [C(n1-1,k-1) C(n2-1,k) + C(n1-1,k) C(n2-1,k-1)] / C(n,n1).
double runs_pmf(std::size_t n1, std::size_t n2, std::size_t r);
double runs_cdf(std::size_t n1, std::size_t n2, std::size_t r);  // P(R <= r)

// Interval statistics of x split into `intervals` equal consecutive parts (the remainder
// samples, fewer than `intervals`, are left out of the last part and reported).
struct IntervalStats {
  std::size_t interval_length = 0;
  std::size_t samples_left_out = 0;
  std::vector<double> mean;
  std::vector<double> mean_square;
  std::vector<double> variance;  // (n-1) within each interval
};
IntervalStats interval_stats(std::span<const double> x, std::size_t intervals);

// The paper's stationarity check: runs tests on the interval mean squares (the verdict), and
// on interval means and variances (reported alongside).
struct StationarityTest {
  std::size_t intervals = 0;
  std::size_t interval_length = 0;
  RunsTest mean_square;
  RunsTest mean;
  RunsTest variance;
  bool pass = true;  // == mean_square.pass
};
StationarityTest stationarity_test(std::span<const double> x, std::size_t intervals = 20, double alpha = 0.05);

// Quantization of a record: the step (LSB) every sample is a multiple of (up to an offset and
// the rounding of its decimal form), found as the smallest gap between distinct values and
// checked on every sample. The ADIS16405 gyro: lsb 0.05 deg/s.
struct Quantization {
  bool quantized = false;
  double lsb = 0.0;
  double offset = 0.0;           // levels are offset + k lsb (0 for the usual sensor)
  std::size_t levels = 0;        // distinct levels occupied
  std::size_t span_levels = 0;   // levels from the minimum to the maximum
  double max_deviation = 0.0;    // largest |x - nearest level|
  std::string reason;            // why not quantized
};
Quantization detect_quantization(std::span<const double> x, std::size_t max_levels = 100000);

// Chi-square goodness of fit to a normal with the sample mean and variance.
enum class BinRule { kEqualProbability, kEqualWidth, kQuantizationLevels };
struct ChiSquareTest {
  BinRule rule = BinRule::kEqualProbability;
  std::size_t bins_requested = 0;
  std::size_t bins = 0;  // after merging bins with expected count < 5 (equal-width only)
  double mean = 0.0;
  double std_dev = 0.0;
  std::vector<double> edges;         // bins + 1 edges; first -inf, last +inf
  std::vector<double> observed;
  std::vector<double> expected;
  double statistic = 0.0;            // sum (O - E)^2 / E
  double dof = 0.0;                  // bins - 1 - 2 (mean and variance estimated)
  double critical_value = 0.0;       // chi-square quantile 1 - alpha
  double p_value = 1.0;
  double alpha = 0.05;
  bool pass = true;                  // statistic <= critical_value
};
// Equal-probability: edges at mean + sd z_{i/bins}. Equal-width: bins equal-width cells spanning
// [min, max] of x, the outer two extended to -inf/+inf; adjacent cells with expected count < 5
// merged. Equal-probability cells need n / bins >= 5. Needs dof >= 1 (bins >= 4) after merging
// (throws std::invalid_argument otherwise).
ChiSquareTest chi_square_normal_test(std::span<const double> x, std::size_t bins = 20,
                                     BinRule rule = BinRule::kEqualProbability, double alpha = 0.05);

// Cells aligned to the quantization: one per level (edges midway between levels), merged left to
// right until each expects >= 5. On a quantized record the equal-probability edges fall between
// levels at arbitrary fractions, and the test then measures the binning, not the distribution.
ChiSquareTest chi_square_normal_lsb_test(std::span<const double> x, const Quantization& q, double alpha = 0.05);

const char* to_string(BinRule rule) noexcept;

// Portmanteau tests of residual whiteness on the sample autocorrelations rho_1..rho_h (about the
// mean, biased: as R's acf): Ljung-Box Q = n (n + 2) sum rho_k^2 / (n - k), Box-Pierce
// Q = n sum rho_k^2, against chi-square with h - fitted degrees of freedom (fitted = p + q of
// the model whose residuals these are; R's Box.test(x, lag = h, type, fitdf = fitted)).
struct PortmanteauTest {
  std::string name;  // "Ljung-Box" or "Box-Pierce"
  std::size_t lags = 0;
  std::size_t fitted = 0;
  double statistic = 0.0;
  double dof = 0.0;
  double critical_value = 0.0;
  double p_value = 1.0;
  double alpha = 0.05;
  bool pass = true;  // whiteness not rejected
  std::vector<double> autocorrelations;
};
// Throws std::invalid_argument when lags <= fitted or n <= lags + 1.
PortmanteauTest ljung_box_test(std::span<const double> x, std::size_t lags, std::size_t fitted, double alpha = 0.05);
PortmanteauTest box_pierce_test(std::span<const double> x, std::size_t lags, std::size_t fitted, double alpha = 0.05);
// Both from one set of autocorrelations: {Ljung-Box, Box-Pierce}.
std::pair<PortmanteauTest, PortmanteauTest> portmanteau_tests(std::span<const double> x, std::size_t lags, std::size_t fitted,
                                                              double alpha = 0.05);

}  // namespace rig::analysis
