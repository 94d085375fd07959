#include "rig/core/judge.hpp"

#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

#include "rig/core/metric_registry.hpp"

namespace rig::core {

void MetricSheet::add(std::string_view name, double base_value, nlohmann::json detail) {
  const MetricDef* def = find_metric(name);
  if (!def) throw std::logic_error(fmt::format("metric '{}' is not in the metric registry", name));
  if (find(name)) throw std::logic_error(fmt::format("metric '{}' measured twice", name));
  const Unit unit = unit_for(def->unit, signal_unit_);
  rig::db::Metric m;
  m.name = std::string(name);
  m.value = base_value * unit.scale;
  m.unit = unit.text;
  m.group = std::string(to_string(def->group));
  m.detail = std::move(detail);
  metrics_.push_back(std::move(m));
}

void MetricSheet::not_measured(std::string_view name, const std::string& why) {
  add(name, std::nan(""), {{"why", why}});
}

std::string MetricSheet::why_not_measured(std::string_view name) const {
  if (const rig::db::Metric* m = find(name); m && m->detail.is_object() && m->detail.contains("why"))
    return m->detail["why"].get<std::string>();
  for (const auto& [n, why] : absent_)
    if (n == name) return why;
  return {};
}

const rig::db::Metric* MetricSheet::find(std::string_view name) const {
  for (const auto& m : metrics_)
    if (m.name == name) return &m;
  return nullptr;
}

rig::db::CriterionRecord judge(const Criterion& c, const MetricSheet& sheet) {
  const MetricDef* def = find_metric(c.metric);
  if (!def) throw std::logic_error(fmt::format("criterion on '{}', which is not in the metric registry", c.metric));
  rig::db::CriterionRecord r;
  r.metric = c.metric;
  r.group = std::string(to_string(def->group));
  r.comparison = std::string(to_string(c.comparator));
  r.unit = unit_for(def->unit, sheet.signal_unit()).text;
  for (const auto& k : c.keys) r.keys += (r.keys.empty() ? "" : ", ") + k;
  switch (c.comparator) {
    case Comparator::at_least: r.lower = c.lower; break;
    case Comparator::at_most: r.upper = c.upper; break;
    case Comparator::within:
    case Comparator::equal:
      r.lower = c.lower;
      r.upper = c.upper;
      break;
  }
  const rig::db::Metric* m = sheet.find(c.metric);
  const double v = m ? m->value : std::nan("");
  r.value = v;
  if (std::isnan(v)) return r;  // not measured: fails (an infinite value is compared like any other)
  const double f = def->marginal_fraction;
  r.marginal_band = f;
  switch (c.comparator) {
    case Comparator::at_least:
      r.pass = v >= c.lower;
      r.marginal = r.pass && f > 0 && v < c.lower + f * std::abs(c.lower);
      break;
    case Comparator::at_most:
      r.pass = v <= c.upper;
      r.marginal = r.pass && f > 0 && v > c.upper - f * std::abs(c.upper);
      break;
    case Comparator::within:
      r.pass = v >= c.lower && v <= c.upper;
      r.marginal = r.pass && f > 0 && std::min(v - c.lower, c.upper - v) < f * (c.upper - c.lower);
      break;
    case Comparator::equal:
      r.pass = v == c.lower;
      break;
  }
  return r;
}

std::string failure_text(const rig::db::CriterionRecord& r, const MetricSheet& sheet) {
  if (!std::isnan(r.value))  // a dimensionless value ("1") is written without its unit
    return fmt::format("{} = {:.6g}{}, limit {}", r.metric, r.value, r.unit == "1" || r.unit.empty() ? "" : " " + r.unit,
                       r.limit_text());
  const std::string why = sheet.why_not_measured(r.metric);
  return fmt::format("{} was not measured (limit {}){}", r.metric, r.limit_text(), why.empty() ? "" : ": " + why);
}

}  // namespace rig::core
