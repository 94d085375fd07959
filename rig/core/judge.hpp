// Metrics of one run and the verdicts of its criteria. A metric's unit and group come from the
// registry (rig/core/metric_registry.hpp); a name that is not registered is a programming error.
// Pure: no I/O.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "rig/core/scenario.hpp"
#include "rig/db/results_db.hpp"

namespace rig::core {

class MetricSheet {
 public:
  explicit MetricSheet(std::string signal_unit) : signal_unit_(std::move(signal_unit)) {}

  // Adds a measured metric. `base_value` is in the metric's base unit (u*sqrt(s) for an angle
  // random walk); the stored value is in the registry's unit for this signal unit. NaN = not
  // measured: say why in detail["why"]. Throws std::logic_error for a name not in the registry,
  // or one added twice.
  void add(std::string_view name, double base_value, nlohmann::json detail = nullptr);
  // A metric that cannot be measured in this run, and why: stored as NaN with detail {"why"}.
  void not_measured(std::string_view name, const std::string& why);
  // Why a metric is absent from this run (not stored; used when a criterion names it).
  void explain_absent(std::string_view name, std::string why) { absent_.emplace_back(std::string(name), std::move(why)); }
  std::string why_not_measured(std::string_view name) const;

  const rig::db::Metric* find(std::string_view name) const;
  const std::vector<rig::db::Metric>& metrics() const { return metrics_; }
  const std::string& signal_unit() const { return signal_unit_; }

 private:
  std::string signal_unit_;
  std::vector<rig::db::Metric> metrics_;
  std::vector<std::pair<std::string, std::string>> absent_;
};

// The verdict of one criterion on the sheet's value (NaN or absent: fails, "not measured").
// Marginal: passed, but within the metric's marginal band of a limit.
rig::db::CriterionRecord judge(const Criterion& criterion, const MetricSheet& sheet);

// "tracking_gain = 0.988038, limit within [0.995, 1.1]", "board_resets = 1 resets, limit <= 0", or
// "... was not measured (limit ...): why".
std::string failure_text(const rig::db::CriterionRecord& verdict, const MetricSheet& sheet);

}  // namespace rig::core
