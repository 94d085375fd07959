// The text of a criterion's limits and verdict: apart from results_db.cpp so the scenario
// loader (and its fuzz target) links it without the database.
#include <fmt/format.h>

#include "rig/db/results_db.hpp"

namespace rig::db {

std::string format_limits(const std::string& comparison, std::optional<double> lower, std::optional<double> upper) {
  auto num = [](std::optional<double> v) { return v ? fmt::format("{:g}", *v) : std::string("?"); };
  if (comparison == "within") return fmt::format("within [{}, {}]", num(lower), num(upper));
  if (comparison == ">=" || comparison == ">") return fmt::format("{} {}", comparison, num(lower));
  if (comparison == "<=" || comparison == "<") return fmt::format("{} {}", comparison, num(upper));
  if (comparison == "==") return fmt::format("== {}", num(lower ? lower : upper));
  return comparison;
}

std::string CriterionRecord::limit_text() const { return format_limits(comparison, lower, upper); }
std::string CriterionRecord::verdict() const { return !pass ? "fail" : marginal ? "marginal" : "pass"; }

}  // namespace rig::db
