// One JSON shape for a run, shared by `rig runs --json`, `rig show --json` and `rig run --json`:
//   {"id", "scenario", "scenario_sha256", "status", "reason", "started_at", "ended_at" (null while
//    running), "host", "operator", "operator_source", "dut", "station" (the last three null when
//    not recorded: runs before schema 4), "rig_version", "port", "writer_pid", "sample_count", "seed" (or
//    null), "board": {"board_id", "fw_version" ("major.minor"), "float_format"} or null,
//    "link_stats" (object or null), "signal_unit", "segments" (object or null),
//    "failed_phase" and "error_kind" (null unless aborted with them), "recorded_schema",
//    "duration_s" (the console's wall time; null for runs before schema 4),
//    "criteria": [{"metric", "group", "comparison", "lower", "upper" (null when not a bound),
//                  "limit" (text), "value" (null for NaN), "unit", "verdict" ("pass", "marginal",
//                  "fail"), "pass", "keys", "origin", "marginal_band" (fraction, 0 for none)}],
//    "criteria_passed", "criteria_total",
//    "metrics": [{"name", "value" (null for NaN), "unit", "group", "detail"}]}
// Documented in docs/database.md.
#pragma once

#include <span>

#include <nlohmann/json.hpp>

#include "rig/db/results_db.hpp"

namespace rig::db {

nlohmann::json metric_to_json(const Metric& metric);
nlohmann::json criterion_to_json(const CriterionRecord& criterion);
nlohmann::json run_to_json(const RunRecord& run, std::span<const Metric> metrics,
                           std::span<const CriterionRecord> criteria);
std::string fw_version_string(std::uint32_t fw_version);  // "major.minor"
// The one form of a board id in every output (console, `rig runs`, reports): "0x33".
std::string board_id_string(std::uint32_t board_id);

// "k/n" of a run's criteria ("-" for none): the figure `rig runs` and the reports show.
struct CriteriaCount {
  std::size_t passed = 0, total = 0, marginal = 0;
};
CriteriaCount count_criteria(std::span<const CriterionRecord> criteria);

}  // namespace rig::db
