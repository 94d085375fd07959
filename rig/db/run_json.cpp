#include "rig/db/run_json.hpp"

#include <cmath>

#include <fmt/format.h>

#include "rig/support/text.hpp"

namespace rig::db {
namespace {
nlohmann::json number_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }
nlohmann::json optional_number(std::optional<double> v) { return v ? number_or_null(*v) : nlohmann::json(nullptr); }
nlohmann::json text_or_null(const std::string& s) { return s.empty() ? nlohmann::json(nullptr) : nlohmann::json(s); }
}  // namespace

std::string fw_version_string(std::uint32_t fw_version) {
  return fmt::format("{}.{}", fw_version >> 16, fw_version & 0xFFFFu);
}

std::string board_id_string(std::uint32_t board_id) { return fmt::format("0x{:X}", board_id); }

nlohmann::json metric_to_json(const Metric& m) {
  nlohmann::json j;
  j["name"] = m.name;
  j["value"] = number_or_null(m.value);
  j["unit"] = m.unit;
  j["group"] = m.group;
  j["detail"] = m.detail;
  return j;
}

nlohmann::json criterion_to_json(const CriterionRecord& c) {
  nlohmann::json j;
  j["metric"] = c.metric;
  j["group"] = c.group;
  j["comparison"] = c.comparison;
  j["lower"] = optional_number(c.lower);
  j["upper"] = optional_number(c.upper);
  j["limit"] = c.limit_text();
  j["value"] = number_or_null(c.value);
  j["unit"] = c.unit;
  j["verdict"] = c.verdict();
  j["pass"] = c.pass;
  j["keys"] = c.keys;
  j["origin"] = c.origin;
  j["marginal_band"] = c.marginal_band;
  return j;
}

CriteriaCount count_criteria(std::span<const CriterionRecord> criteria) {
  CriteriaCount n;
  for (const auto& c : criteria) {
    ++n.total;
    n.passed += c.pass ? 1 : 0;
    n.marginal += c.marginal ? 1 : 0;
  }
  return n;
}

nlohmann::json run_to_json(const RunRecord& r, std::span<const Metric> metrics,
                           std::span<const CriterionRecord> criteria) {
  nlohmann::json j;
  j["id"] = r.id;
  j["scenario"] = r.scenario;
  j["scenario_sha256"] = r.scenario_sha256;
  j["status"] = to_string(r.status);
  j["reason"] = r.reason;
  j["started_at"] = r.started_at;
  j["ended_at"] = r.ended_at.empty() ? nlohmann::json(nullptr) : nlohmann::json(r.ended_at);
  j["host"] = r.host;
  j["operator"] = r.operator_name;
  j["operator_source"] = text_or_null(r.operator_source);
  j["dut"] = text_or_null(r.dut);
  j["station"] = text_or_null(r.station);
  j["rig_version"] = r.rig_version;
  j["port"] = r.port;
  j["writer_pid"] = r.writer_pid;
  j["sample_count"] = r.sample_count;
  j["seed"] = r.seed ? nlohmann::json(*r.seed) : nlohmann::json(nullptr);
  if (r.board)
    j["board"] = {{"board_id", r.board->board_id},
                  {"fw_version", fw_version_string(r.board->fw_version)},
                  {"float_format", r.board->float_format}};
  else
    j["board"] = nullptr;
  j["link_stats"] = r.link_stats;
  j["signal_unit"] = r.signal_unit;
  j["segments"] = r.segments;
  j["failed_phase"] = text_or_null(r.failed_phase);
  j["error_kind"] = text_or_null(r.error_kind);
  j["recorded_schema"] = r.recorded_schema;
  j["duration_s"] = r.duration_s ? nlohmann::json(*r.duration_s) : nlohmann::json(nullptr);
  nlohmann::json cs = nlohmann::json::array();
  for (const auto& c : criteria) cs.push_back(criterion_to_json(c));
  j["criteria"] = std::move(cs);
  const CriteriaCount n = count_criteria(criteria);
  j["criteria_passed"] = n.passed;
  j["criteria_total"] = n.total;
  nlohmann::json ms = nlohmann::json::array();
  for (const auto& m : metrics) ms.push_back(metric_to_json(m));
  j["metrics"] = std::move(ms);
  // A database written before the UTF-8 checks may hold invalid bytes (e.g. an operator name):
  // the document stays printable, each such byte shown as U+FFFD (docs/database.md).
  rig::make_strings_valid_utf8(j);
  return j;
}

}  // namespace rig::db
