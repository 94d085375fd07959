// The metric registry: consistent names and keys, units derived from the signal unit, the
// verdict rules, and docs/metrics.md equal to what the registry prints.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "rig/core/judge.hpp"
#include "rig/core/metric_registry.hpp"
#include "rig/core/scenario.hpp"

using namespace rig::core;

namespace {

std::string slurp(const std::filesystem::path& p) {
  std::ifstream f(p);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

bool ends_with(std::string_view s, std::string_view tail) {
  return s.size() >= tail.size() && s.substr(s.size() - tail.size()) == tail;
}

Criterion crit(const char* metric, Comparator c, double lo, double hi) {
  Criterion k;
  k.metric = metric;
  k.comparator = c;
  k.lower = lo;
  k.upper = hi;
  return k;
}

}  // namespace

TEST(MetricRegistry, NamesAndKeysAreUniqueAndFollowTheSuffixRule) {
  std::set<std::string_view> names, keys;
  for (const auto& m : metric_registry()) {
    EXPECT_TRUE(names.insert(m.name).second) << "duplicate metric " << m.name;
    EXPECT_FALSE(m.definition.empty()) << m.name;
    EXPECT_FALSE(m.computation.empty()) << m.name;
    EXPECT_EQ(m.definition.find('|'), std::string_view::npos) << m.name;  // a Markdown table cell
    EXPECT_EQ(m.computation.find('|'), std::string_view::npos) << m.name;
    EXPECT_GE(m.marginal_fraction, 0.0);
    EXPECT_LT(m.marginal_fraction, 0.5);
    int equal = 0;
    for (const auto& k : m.keys) {
      EXPECT_TRUE(keys.insert(k.key).second) << "duplicate key " << k.key;
      switch (k.bound) {
        // A limit in a unit other than the metric's name says names it: _max_s, _min_hz, _max_deg, _max_ms.
        case Bound::lower: EXPECT_TRUE(ends_with(k.key, "_min") || ends_with(k.key, "_min_hz")) << k.key; break;
        case Bound::upper:
          EXPECT_TRUE(ends_with(k.key, "_max") || ends_with(k.key, "_max_s") || ends_with(k.key, "_max_hz") ||
                      ends_with(k.key, "_max_deg") || ends_with(k.key, "_max_ms"))
              << k.key;
          break;
        case Bound::equal: EXPECT_TRUE(ends_with(k.key, "_equals")) << k.key; ++equal; break;
      }
    }
    if (equal) {
      EXPECT_EQ(m.keys.size(), 1u) << m.name << ": an == key stands alone";
    }
  }
  for (const auto& r : retired_acceptance_keys()) EXPECT_FALSE(keys.count(r.key)) << r.key;
  // The issue #9 figure that could not fail is gone.
  EXPECT_EQ(find_metric("link_unrecovered_errors"), nullptr);
}

TEST(MetricRegistry, UnitsFollowTheSignalUnit) {
  EXPECT_EQ(unit_for(UnitRule::signal, "deg/s").text, "deg/s");
  EXPECT_EQ(unit_for(UnitRule::signal_squared, "deg/s").text, "(deg/s)^2");
  EXPECT_EQ(unit_for(UnitRule::signal_squared, "mV").text, "mV^2");
  EXPECT_EQ(unit_for(UnitRule::one, "deg/s").text, "1");
  // ARW: adev(1 s) * sqrt(1 s) in deg/s * sqrt(s) = deg/sqrt(s) = 60 deg/sqrt(h).
  const Unit arw = unit_for(UnitRule::angle_random_walk, "deg/s");
  EXPECT_EQ(arw.text, "deg/sqrt(h)");
  EXPECT_DOUBLE_EQ(arw.scale, 60.0);
  // deg/h * sqrt(s) = deg * sqrt(h) / (60 h) = deg/sqrt(h) / 60.
  const Unit arw_h = unit_for(UnitRule::angle_random_walk, "deg/h");
  EXPECT_EQ(arw_h.text, "deg/sqrt(h)");
  EXPECT_DOUBLE_EQ(arw_h.scale, 1.0 / 60.0);
  EXPECT_EQ(unit_for(UnitRule::angle_random_walk, "LSB").text, "LSB*sqrt(s)");
  EXPECT_DOUBLE_EQ(unit_for(UnitRule::angle_random_walk, "LSB").scale, 1.0);
  for (const auto& m : metric_registry()) {
    const std::string u = unit_for(m.unit, "deg/s").text;
    EXPECT_FALSE(u.empty()) << m.name;
    EXPECT_EQ(u.find("unit"), std::string::npos) << m.name;
  }
}

TEST(MetricRegistry, SheetRefusesUnregisteredAndConvertsUnits) {
  MetricSheet sheet("deg/s");
  EXPECT_THROW(sheet.add("no_such_metric", 1.0), std::logic_error);
  sheet.add("raw_arw", 1e-4);
  EXPECT_THROW(sheet.add("raw_arw", 1e-4), std::logic_error);  // measured twice
  ASSERT_TRUE(sheet.find("raw_arw"));
  EXPECT_DOUBLE_EQ(sheet.find("raw_arw")->value, 6e-3);
  EXPECT_EQ(sheet.find("raw_arw")->unit, "deg/sqrt(h)");
  EXPECT_EQ(sheet.find("raw_arw")->group, "noise");
}

TEST(MetricRegistry, VerdictsOfEveryComparator) {
  MetricSheet sheet("deg/s");
  sheet.add("dc_gain", 0.988278);
  sheet.add("variance_reduction", 10.5);
  sheet.add("numeric_fault_flags", 0.0);
  sheet.add("board_resets", 1.0);
  sheet.not_measured("convergence_samples", "not claimed: the board differs from its model");

  auto within = judge(crit("dc_gain", Comparator::within, 0.995, 1.1), sheet);
  EXPECT_FALSE(within.pass);  // one side fails: the criterion fails
  EXPECT_EQ(within.limit_text(), "within [0.995, 1.1]");
  EXPECT_EQ(failure_text(within, sheet), "dc_gain = 0.988278, limit within [0.995, 1.1]");
  within = judge(crit("dc_gain", Comparator::within, 0.9, 1.1), sheet);
  EXPECT_TRUE(within.pass);
  EXPECT_FALSE(within.marginal);  // 0.088 from the lower edge, band 0.2, marginal band 1 %: 0.002
  within = judge(crit("dc_gain", Comparator::within, 0.988, 1.1), sheet);
  EXPECT_TRUE(within.pass);
  EXPECT_TRUE(within.marginal);  // 0.000278 from the edge < 1 % of 0.112

  auto at_least = judge(crit("variance_reduction", Comparator::at_least, 10.0, 0.0), sheet);
  EXPECT_TRUE(at_least.pass);
  EXPECT_TRUE(at_least.marginal);  // 10.5 < 10 + 10 %
  EXPECT_EQ(at_least.verdict(), "marginal");
  EXPECT_FALSE(judge(crit("variance_reduction", Comparator::at_least, 10.6, 0.0), sheet).pass);
  EXPECT_FALSE(judge(crit("variance_reduction", Comparator::at_least, 9.0, 0.0), sheet).marginal);

  EXPECT_TRUE(judge(crit("numeric_fault_flags", Comparator::equal, 0.0, 0.0), sheet).pass);
  EXPECT_FALSE(judge(crit("board_resets", Comparator::at_most, 0.0, 0.0), sheet).pass);
  EXPECT_FALSE(judge(crit("board_resets", Comparator::at_most, 0.0, 0.0), sheet).marginal);

  auto missing = judge(crit("convergence_samples", Comparator::at_most, 0.0, 500.0), sheet);
  EXPECT_FALSE(missing.pass);
  EXPECT_EQ(failure_text(missing, sheet),
            "convergence_samples was not measured (limit <= 500): not claimed: the board differs from its model");
  sheet.explain_absent("dc_gain_error", "the scenario states no [dynamics] test signal");
  auto absent = judge(crit("dc_gain_error", Comparator::at_most, 0.0, 0.01), sheet);
  EXPECT_FALSE(absent.pass);
  EXPECT_NE(failure_text(absent, sheet).find("no [dynamics] test signal"), std::string::npos);
}

TEST(MetricRegistry, DocsMetricsMdIsTheRegistry) {
  const std::string doc = slurp(std::filesystem::path(RIG_SOURCE_DIR) / "docs/metrics.md");
  const std::string begin = "<!-- BEGIN GENERATED: rig metrics --markdown -->\n", end = "<!-- END GENERATED -->";
  const auto b = doc.find(begin), e = doc.find(end);
  ASSERT_NE(b, std::string::npos) << "docs/metrics.md lost its generated block";
  ASSERT_NE(e, std::string::npos);
  EXPECT_EQ(doc.substr(b + begin.size(), e - b - begin.size()), metrics_markdown())
      << "docs/metrics.md disagrees with the registry: regenerate it: scripts/update-metrics-doc.sh";
}
