// The trend of every criterion over many runs, from rig/db's TrendView: the first limit
// crossings, then one panel per metric with every scenario that judged it (dates on the x axis,
// the limits as lines, the first failure ringed), then the runs. docs/reports.md.
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <set>

#include <fmt/core.h>

#include "reports/report.hpp"
#include "reports/svg.hpp"
#include "rig/db/run_json.hpp"

namespace rig::reports {

using rig::db::CriterionRecord;
using rig::db::RunStatus;
using rig::db::TrendRun;
using rig::db::TrendView;
using html::group_rank;
using html::h;
using html::status_word;

namespace {

constexpr const char* kColors[] = {"#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000"};
constexpr Marker kMarkers[] = {Marker::circle, Marker::square, Marker::triangle, Marker::diamond};
constexpr Dash kDashes[] = {Dash::solid, Dash::dashed, Dash::dotted, Dash::dash_dot, Dash::long_dash};
constexpr const char* kFailColor = "#B2182B";
std::string date_of(const std::string& iso) { return iso.size() >= 16 ? iso.substr(0, 10) + " " + iso.substr(11, 5) : iso; }

struct Point {
  double t;  // seconds since 1970
  double value;
  std::string verdict;
  std::int64_t run;
  std::string started_at;
};
struct Track {  // one scenario's values of one metric
  std::string scenario, unit;
  std::vector<Point> points;
  std::set<std::pair<std::string, std::string>> limits;  // limit text, comparison
  std::vector<std::pair<std::optional<double>, std::optional<double>>> bounds;
};

struct Crossing {
  std::string scenario, metric, limit, unit, date;
  std::int64_t run;
  double value;
};

}  // namespace

std::string render_trend_report(const TrendView& t, const ReportOptions& options) {
  // metric -> scenario -> track, and per (scenario, metric, limit) the first failure.
  std::map<std::string, std::map<std::string, Track>> by_metric;
  std::map<std::string, std::string> group_of;
  std::set<std::string> scenarios;
  std::vector<Crossing> crossings;
  std::set<std::tuple<std::string, std::string, std::string>> crossed;
  for (const TrendRun& r : t.runs) {
    const std::string scenario = r.run.scenario.empty() ? "(none)" : r.run.scenario;
    scenarios.insert(scenario);
    const double when = html::parse_utc(r.run.started_at);
    for (const CriterionRecord& c : r.criteria) {
      Track& tr = by_metric[c.metric][scenario];
      tr.scenario = scenario;
      if (tr.unit.empty()) tr.unit = c.unit;
      group_of.emplace(c.metric, c.group);
      tr.points.push_back({when, c.value, c.verdict(), r.run.id, r.run.started_at});
      if (tr.limits.insert({c.limit_text(), c.comparison}).second) tr.bounds.emplace_back(c.lower, c.upper);
      if (!c.pass && crossed.insert({scenario, c.metric, c.limit_text()}).second)
        crossings.push_back({scenario, c.metric, c.limit_text(), c.unit, r.run.started_at, r.run.id, c.value});
    }
  }
  std::vector<std::string> scenario_list(scenarios.begin(), scenarios.end());
  auto style = [&](const std::string& scenario) {
    const auto i = static_cast<std::size_t>(std::find(scenario_list.begin(), scenario_list.end(), scenario) - scenario_list.begin());
    return std::tuple{kColors[i % std::size(kColors)], kMarkers[i % std::size(kMarkers)], kDashes[i % std::size(kDashes)]};
  };

  std::string o = "<h1>Trend report</h1>\n";
  const std::string first = t.runs.empty() ? "" : t.runs.front().run.started_at, last = t.runs.empty() ? "" : t.runs.back().run.started_at;
  o += fmt::format("<p>{} runs of {} scenario{}{}{}, from <code>{}</code>{}.</p>\n", t.runs.size(), scenarios.size(),
                   scenarios.size() == 1 ? "" : "s",
                   t.filter.scenario ? fmt::format(" (scenario <code>{}</code>)", h(*t.filter.scenario)) : std::string(),
                   t.filter.since ? fmt::format(" since {}", h(*t.filter.since)) : std::string(), h(t.database_path),
                   t.runs.empty() ? std::string() : fmt::format(", {} to {} (UTC)", h(date_of(first)), h(date_of(last))));
  if (t.runs.empty()) o += "<p>No runs match.</p>\n";

  o += "<h2>First limit crossings</h2>\n";
  if (crossings.empty()) {
    o += "<p>No criterion crossed its limit in these runs.</p>\n";
  } else {
    o += "<table class=\"crossings\"><thead><tr><th>Scenario</th><th>Criterion</th><th>Limit</th><th>Unit</th>"
         "<th>First failing run</th><th>Started (UTC)</th><th>Value</th></tr></thead><tbody>\n";
    for (const auto& c : crossings)
      o += fmt::format("<tr class=\"fail-row\"><td><code>{}</code></td><td><code>{}</code></td><td class=\"num\">{}</td>"
                       "<td>{}</td><td class=\"num\">{}</td><td>{}</td><td class=\"num\">{}</td></tr>\n",
                       h(c.scenario), h(c.metric), h(c.limit), h(c.unit), c.run, h(date_of(c.date)), h(html::number(c.value)));
    o += "</tbody></table>\n";
  }

  // One panel per metric, in group order.
  std::vector<std::string> metrics;
  for (const auto& [m, tracks] : by_metric) metrics.push_back(m);
  std::stable_sort(metrics.begin(), metrics.end(),
                   [&](const std::string& a, const std::string& b) { return group_rank(group_of[a]) < group_rank(group_of[b]); });
  if (!metrics.empty()) o += "<h2>Criteria over time</h2>\n";
  for (const auto& metric : metrics) {
    const auto& tracks = by_metric[metric];
    std::string unit;
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (const auto& [s, tr] : tracks) {
      if (unit.empty()) unit = tr.unit;
      for (const auto& p : tr.points)
        if (std::isfinite(p.value)) lo = std::min(lo, p.value), hi = std::max(hi, p.value);
    }
    Plot p(fmt::format("{} ({})", metric, group_of[metric].empty() ? "no group" : group_of[metric]), "date (UTC)",
           fmt::format("value ({})", unit.empty() ? "unit not recorded" : unit));
    p.scales(Scale::kDate, Scale::kLinear).size(900, 280);
    // Limits: one line per distinct limit value; the plotted range takes a limit in when it lies
    // within one data span of the values, else the line is named as off scale (values stay readable).
    std::map<double, std::vector<std::string>> limit_lines;
    for (const auto& [s, tr] : tracks)
      for (const auto& [lower, upper] : tr.bounds) {
        if (lower) limit_lines[*lower].push_back(s);
        if (upper && (!lower || *upper != *lower)) limit_lines[*upper].push_back(s);
      }
    double rlo = lo, rhi = hi;
    const double span = std::isfinite(lo) ? std::max(hi - lo, std::max(std::fabs(hi), 1e-300) * 0.02) : 1.0;
    for (const auto& [at, who] : limit_lines)
      if (!std::isfinite(lo) || (at >= lo - span && at <= hi + span)) rlo = std::min(rlo, at), rhi = std::max(rhi, at);
    if (std::isfinite(rlo) && std::isfinite(rhi)) {
      const double pad = rhi > rlo ? (rhi - rlo) * 0.08 : std::max(std::fabs(rhi), 1.0) * 0.05;
      p.y_range(rlo - pad, rhi + pad);
    }
    for (const auto& [at, who] : limit_lines) {
      std::string names;
      for (const auto& n : who) names += (names.empty() ? "" : ", ") + n;
      Rule r;
      r.at = at;
      r.color = kFailColor;
      r.dash = Dash::dashed;
      r.label = fmt::format("limit {:g}{} ({})", at, unit.empty() || unit == "1" ? std::string() : " " + unit, names);
      p.add(std::move(r));
    }
    for (const auto& [s, tr] : tracks) {
      const auto [color, marker, dash] = style(s);
      Series ser;
      ser.label = s;
      ser.color = color;
      ser.marker = marker;
      ser.dash = dash;
      ser.width = 1.2;
      for (const auto& pt : tr.points) {
        ser.x.push_back(pt.t);
        ser.y.push_back(pt.value);
        ser.point_markers.push_back(pt.verdict == "fail" ? Marker::cross : pt.verdict == "marginal" ? Marker::open_circle : marker);
        ser.marker_colors.push_back(pt.verdict == "fail" ? kFailColor : color);
      }
      p.add(std::move(ser));
      const auto failed = std::find_if(tr.points.begin(), tr.points.end(), [](const Point& pt) { return pt.verdict == "fail"; });
      if (failed != tr.points.end() && std::isfinite(failed->value))
        p.add(Annotation{failed->t, failed->value,
                         fmt::format("first failure: run {} ({})", failed->run, failed->started_at.substr(0, 10)), kFailColor});
    }
    Series legend_fail;
    legend_fail.label = "failed";
    legend_fail.color = kFailColor;
    legend_fail.marker = Marker::cross;
    legend_fail.line = false;
    p.add(std::move(legend_fail));
    o += "<figure>\n" + p.svg() + "</figure>\n";
  }
  if (!t.runs.empty() && metrics.empty()) o += "<p>No acceptance criteria recorded for these runs.</p>\n";

  o += "<h2>Runs</h2>\n<table class=\"runs\"><thead><tr><th>Started (UTC)</th><th>Run</th><th>Scenario</th><th>Board</th>"
       "<th>Status</th><th>Criteria passed</th><th>Reason</th></tr></thead><tbody>\n";
  for (const TrendRun& r : t.runs) {
    const auto n = rig::db::count_criteria(r.criteria);
    o += fmt::format("<tr class=\"{}\"><td>{}</td><td class=\"num\">{}</td><td><code>{}</code></td><td>{}</td><td>{}</td>"
                     "<td class=\"num\">{}/{}</td><td>{}</td></tr>\n",
                     r.run.status == RunStatus::kPassed ? "" : "fail-row", h(date_of(r.run.started_at)), r.run.id,
                     h(r.run.scenario), r.run.board ? h(fmt::format("{} fw {} {}", rig::db::board_id_string(r.run.board->board_id),
                                                                     rig::db::fw_version_string(r.run.board->fw_version),
                                                                     r.run.board->float_format))
                                                    : std::string("\u2014"),
                     status_word(r.run.status), n.passed, n.total, h(r.run.reason));
  }
  o += "</tbody></table>\n";

  html::PageSpec spec;
  spec.title = "Trend report";
  spec.body = std::move(o);
  spec.header_left = fmt::format("Trend report \u00B7 {} runs \u00B7 {}", t.runs.size(),
                                 t.filter.scenario ? *t.filter.scenario : std::string("all scenarios"));
  spec.header_right = t.database_path;
  spec.footer_left = t.runs.empty() ? std::string() : fmt::format("{} to {} UTC", date_of(first), date_of(last));
  spec.options = options;
  return html::page(spec);
}

}  // namespace rig::reports
