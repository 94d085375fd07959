// Test scenarios written from text whose purpose is not rate fidelity (the command line, the lab,
// the link, the fitter) state the waiver the scenario loader asks of a noise criterion without a
// rate bound (docs/scenarios.md "Rate fidelity"): `acceptance` with the waiver line appended when
// it states a noise criterion and no waiver or rate bound of its own (dc_gain_expected_min, or
// dc_gain_min with bandwidth_3db_min_hz).
#pragma once

#include <string>

namespace test_common {

inline std::string with_rate_waiver(const std::string& acceptance) {
  bool noise = false;
  for (const char* key : {"variance_reduction_min", "mean_shift_max", "mean_shift_sigma_max", "truth_mean_error_max",
                          "arw_ratio_max", "bias_instability_ratio_max"})
    noise |= acceptance.find(key) != std::string::npos;
  const auto has = [&](const char* key) { return acceptance.find(key) != std::string::npos; };
  if (!noise || has("rate_fidelity_waiver") || has("dc_gain_expected_min") ||
      (has("dc_gain_min") && has("bandwidth_3db_min_hz")))
    return acceptance;
  std::string out = acceptance;
  if (!out.empty() && out.back() != '\n') out += '\n';
  return out + "rate_fidelity_waiver = \"a test fixture: it exercises the rig, not the filter's rate fidelity\"\n";
}

}  // namespace test_common
