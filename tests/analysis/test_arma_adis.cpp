// The fitter at the optimum on the real ADIS16405 record (issue #11 item 1): on all three axes
// (mean removed, deg/s) the ARMA(2,1) result is at least the best that R's arima and statsmodels
// reach from several starts (within 0.01), converged by its own criterion, with standard errors;
// every order is at least its nested models; the gyro_y optimum sits on the near-cancellation
// ridge and says so (there R stops short: from ridge starts its optim fails with "non-finite
// value supplied by optim"; statsmodels from a ridge start reaches -408598.387, 0.65 below the
// rig; R's evaluator at the rig's point gives the rig's figure, -408597.741). Reference figures: tests/analysis/oracles/adis_arma_R.txt (script
// adis_arma_R.R) and adis_arma_statsmodels.txt (adis_arma_statsmodels.py). Skips without the
// record (../shared/data, CC BY-NC-SA: never copied into the repository).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "rig/analysis/arma.hpp"
#include "rig/analysis/record_io.hpp"

namespace ra = rig::analysis;

namespace {

std::string record_path() { return std::string(RIG_SHARED_DIR) + "/data/adis16405-static-100hz.csv"; }

std::vector<double> axis(const std::string& column) {
  ra::ReadOptions o;
  o.rate_hz = 100.0;
  o.column = column;
  auto x = ra::read_record(record_path(), o).values;
  double m = 0.0;
  for (double v : x) m += v;
  m /= static_cast<double>(x.size());
  for (double& v : x) v -= m;
  return x;
}

struct Reference {
  const char* column;
  double r_best;             // best R arima(method = "ML") loglik over its starts
  double statsmodels_best;   // best statsmodels ARIMA(2,0,1) loglik over its starts (NaN: not run)
  bool ridge;                // the optimum is on the near-cancellation ridge
  double r_se[3];            // R's standard errors at its optimum (adis_arma_se_R.txt; NaN: not run)
};

// From adis_arma_R.txt / adis_arma_statsmodels.txt (R 4.2.2, statsmodels 0.13.5).
constexpr double kNotRun = std::numeric_limits<double>::quiet_NaN();
const Reference kReferences[] = {
    {"gyro_x_dps", -354921.089, -354921.133, false, {0.0329, 0.00591, 0.0329}},
    {"gyro_y_dps", -409723.865, -408598.387, true, {kNotRun, kNotRun, kNotRun}},
    {"gyro_z_dps", -468311.146, -468311.147, false, {0.00164, 0.000928, 0.00165}},
};

}  // namespace

class AdisArma : public ::testing::TestWithParam<Reference> {};

TEST_P(AdisArma, AtLeastTheOraclesAndEveryNestedModel) {
  if (!std::filesystem::exists(record_path())) GTEST_SKIP() << "real record not present (" << record_path() << "): skipped";
  const Reference& ref = GetParam();
  const auto x = axis(ref.column);
  const std::vector<ra::ArmaOrder> orders{{1, 0}, {0, 1}, {2, 0}, {1, 1}, {2, 1}};
  const auto fits = ra::fit_arma_models(x, orders);
  const auto& ar1 = fits[0];
  const auto& ma1 = fits[1];
  const auto& ar2 = fits[2];
  const auto& arma11 = fits[3];
  const auto& f = fits[4];
  // Nested models: (p-1, q) and (p, q-1) optima are lower bounds.
  EXPECT_GE(ar2.loglik, ar1.loglik);
  EXPECT_GE(arma11.loglik, ar1.loglik);
  EXPECT_GE(arma11.loglik, ma1.loglik);
  EXPECT_GE(f.loglik, ar2.loglik);
  EXPECT_GE(f.loglik, arma11.loglik);
  // The oracles' best, within 0.01.
  EXPECT_GE(f.loglik, ref.r_best - 0.01) << ref.column;
  if (!std::isnan(ref.statsmodels_best)) {
    EXPECT_GE(f.loglik, ref.statsmodels_best - 0.01) << ref.column;
  }
  EXPECT_TRUE(f.converged) << ref.column << " decrement " << f.newton_decrement;
  EXPECT_LT(f.newton_decrement, 1e-6);
  ASSERT_EQ(f.ar_se.size(), 2u);
  for (double se : f.ar_se) EXPECT_TRUE(std::isfinite(se) && se > 0.0) << ref.column;
  EXPECT_TRUE(std::isfinite(f.ma_se[0]) && f.ma_se[0] > 0.0) << ref.column;
  // Standard errors from the exact Hessian agree with R's (its optim Hessian) where R got there.
  for (int i = 0; i < 3; ++i) {
    if (std::isnan(ref.r_se[i])) continue;
    const double se = i < 2 ? f.ar_se[static_cast<std::size_t>(i)] : f.ma_se[0];
    EXPECT_NEAR(se, ref.r_se[i], 0.05 * ref.r_se[i]) << ref.column << " coefficient " << i;
  }
  EXPECT_EQ(f.ridge, ref.ridge) << ref.column;
  if (ref.ridge) {
    // A wandering bias on top of AR(1): the statement says which simpler model it resembles.
    EXPECT_NE(f.ridge_note.find("AR(1)"), std::string::npos) << f.ridge_note;
    EXPECT_NE(f.ridge_note.find("wandering bias"), std::string::npos) << f.ridge_note;
    EXPECT_GT(std::abs(f.ar_roots[0]), 0.999);
    EXPECT_GT(std::abs(f.ma_roots[0]), 0.999);
  }
  // The R/statsmodels figures are for ARMA(2,1) and its nested fits alike (adis_arma_R.txt).
  if (std::string(ref.column) == "gyro_x_dps") {
    EXPECT_NEAR(ar1.loglik, -355298.086, 0.01);
    EXPECT_NEAR(ar2.loglik, -354946.104, 0.01);
    EXPECT_NEAR(arma11.loglik, -354924.546, 0.01);
  }
}

INSTANTIATE_TEST_SUITE_P(Axes, AdisArma, ::testing::ValuesIn(kReferences),
                         [](const auto& info) { return std::string(info.param.column).substr(0, 6); });
