// The report of one run, from the plain view rig/db builds (rig/db/run_view.hpp). Sections in
// order: integrity (a damaged stream), verdict, identity, criteria grouped, the figures each
// group measured, the paper's Table 2 (the paper reproduction only), informational metrics, link
// statistics, the scenario text, sign-off. Every figure draws stored data: the streams, the
// metrics' values and their JSON detail (docs/reports.md names the source of each).
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <optional>

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include "reports/report.hpp"
#include "reports/svg.hpp"
#include "rig/db/run_json.hpp"

namespace rig::reports {

using rig::db::CriterionRecord;
using rig::db::Metric;
using rig::db::RunStatus;
using rig::db::RunView;
using rig::db::StreamKind;
using rig::db::StreamState;
using rig::db::StreamView;
using html::group_rank;
using html::h;
using html::status_word;

namespace {

// Okabe-Ito colours (distinct for the common colour-vision deficiencies); series also differ by
// dash pattern, marker or hatching, so the page reads in greyscale too.
constexpr const char* kRawColor = "#0072B2";
constexpr const char* kBoardColor = "#D55E00";
constexpr const char* kGuideColor = "#444444";
constexpr const char* kLimitColor = "#B2182B";
constexpr const char* kSignalColor = "#555555";

std::string group_title(const std::string& g) {
  if (g == "conformance") return "Conformance: the board against its models";
  if (g == "noise") return "Noise: the paper's figures on the quiet scored samples";
  if (g == "dynamics") return "Dynamics: rate signals through the filter";
  if (g == "health") return "Board health";
  if (g == "link") return "Link";
  if (g == "model") return "Model and calibration";
  return g.empty() ? "Other (stored before groups existed)" : g;
}

std::string dash_if_empty(const std::string& s) { return s.empty() ? std::string("\u2014") : s; }

double json_number(const nlohmann::json& j, const char* key) {
  if (!j.is_object() || !j.contains(key) || !j[key].is_number()) return std::nan("");
  return j[key].get<double>();
}

std::vector<double> json_numbers(const nlohmann::json& j, const char* key) {
  std::vector<double> out;
  if (!j.is_object() || !j.contains(key) || !j[key].is_array()) return out;
  for (const auto& v : j[key]) out.push_back(v.is_number() ? v.get<double>() : std::nan(""));
  return out;
}

double metric_value(const RunView& v, const char* name) {
  const Metric* m = v.metric(name);
  return m ? m->value : std::nan("");
}

const nlohmann::json& metric_detail(const RunView& v, const char* name) {
  static const nlohmann::json kNull;
  const Metric* m = v.metric(name);
  return m ? m->detail : kNull;
}

std::string metric_unit(const RunView& v, const char* name) {
  const Metric* m = v.metric(name);
  return m ? m->unit : std::string();
}

const CriterionRecord* criterion(const RunView& v, const char* metric) {
  for (const auto& c : v.criteria)
    if (c.metric == metric) return &c;
  return nullptr;
}

std::string why_not_measured(const Metric* m) {
  if (m && m->detail.is_object() && m->detail.contains("why") && m->detail["why"].is_string())
    return m->detail["why"].get<std::string>();
  return {};
}

std::string interval_text(const nlohmann::json& d) {
  for (const char* key : {"ci", "signed_ci"}) {
    if (!d.is_object() || !d.contains(key) || !d[key].is_array() || d[key].size() != 2) continue;
    const auto& ci = d[key];
    if (!ci[0].is_number() || !ci[1].is_number()) continue;
    std::string conf;
    if (d.contains("confidence") && d["confidence"].is_number())
      conf = fmt::format(" ({:g} %)", d["confidence"].get<double>() * 100.0);
    return fmt::format("[{:.6g}, {:.6g}]{}{}", ci[0].get<double>(), ci[1].get<double>(), conf,
                       std::string(key) == "signed_ci" ? " signed" : "");
  }
  return {};
}

std::string json_scalar_text(const nlohmann::json& j) {
  if (j.is_string()) return j.get<std::string>();
  if (j.is_number_float()) return fmt::format("{:.6g}", j.get<double>());
  return j.dump();
}

// ---------------------------------------------------------------- identity

std::string duration_text(const RunView& v) {
  if (v.run.duration_s) return fmt::format("{:.2f} s", *v.run.duration_s);
  const double d = html::parse_utc(v.run.ended_at) - html::parse_utc(v.run.started_at);
  if (!std::isfinite(d)) return "\u2014";
  return fmt::format("{:.2f} s (from the stored start and end stamps: this run was stored before schema 4, which "
                     "keeps the figure the console printed)", d);
}

std::string split_text(const nlohmann::json& s) {
  if (!s.is_object() || !s.contains("calibration") || !s.contains("scored")) return "\u2014";
  auto window = [](const nlohmann::json& w) {
    const auto first = w.value("first", std::size_t{0}), n = w.value("samples", std::size_t{0});
    return fmt::format("samples {} to {} ({:g} s)", first, n ? first + n - 1 : first, w.value("duration_s", 0.0));
  };
  return fmt::format("calibration {} (<code>{}</code>): bias, trend, model, Q and R estimated there only; scored {}, "
                     "of which {} samples quiet (no rate signal; settling margin {} samples)",
                     window(s["calibration"]), h(s.value("rule", std::string())), window(s["scored"]),
                     s.value("quiet_samples", std::size_t{0}), s.value("settle_samples", std::size_t{0}));
}

std::string identity_section(const RunView& v) {
  const auto& id = v.identity;
  auto cell = [](const std::string& k, const std::string& escaped) {
    return fmt::format("<th>{}</th><td>{}</td>", k, escaped);
  };
  auto text = [](const std::string& s) { return h(dash_if_empty(s)); };
  std::string o = "<table class=\"identity\"><tbody>\n";
  auto row = [&](const std::string& a, const std::string& b) { o += "<tr>" + a + b + "</tr>\n"; };
  row(cell("DUT serial", text(id.dut_serial)), cell("Station", text(id.station)));
  row(cell("Board id", text(id.board_id)), cell("Firmware", text(id.firmware)));
  row(cell("Float format", id.float_format.empty() ? text("") : "<code>" + h(id.float_format) + "</code>"),
      cell("Port", id.port.empty() ? text("") : "<code>" + h(id.port) + "</code>"));
  row(cell("Operator", text(id.operator_name)), cell("Host", text(id.host)));
  row(cell("Rig version", text(id.rig_version)), cell("Seed", v.run.seed ? fmt::format("{}", *v.run.seed) : text("")));
  row(cell("Scenario", fmt::format("<code>{}</code>{}", h(dash_if_empty(v.scenario.name)),
                                   v.scenario.file_path.empty() ? std::string()
                                                                : fmt::format(" from <code>{}</code>", h(v.scenario.file_path)))),
      cell("Scenario SHA-256", fmt::format("<code style=\"word-break: break-all\">{}</code>", text(id.scenario_sha256))));
  row(cell("Started (UTC)", text(v.run.started_at)), cell("Ended (UTC)", text(v.run.ended_at)));
  row(cell("Duration", h(duration_text(v))), cell("Samples", fmt::format("{}", v.run.sample_count)));
  o += fmt::format("<tr><th>Signal unit</th><td>{}</td><th>Held-out split</th><td>{}</td></tr>\n",
                   v.run.signal_unit.empty() ? std::string("not recorded (run stored before schema 3)") : h(v.run.signal_unit),
                   split_text(v.run.segments));
  if (!v.run.failed_phase.empty())
    o += fmt::format("<tr><th>Failed phase</th><td><code>{}</code></td><th>Error kind</th><td>{}</td></tr>\n",
                     h(v.run.failed_phase), v.run.error_kind.empty() ? text("") : "<code>" + h(v.run.error_kind) + "</code>");
  if (v.run.recorded_schema > 0 && v.run.recorded_schema < 3)
    o += "<tr><th>Recorded by</th><td colspan=\"3\">schema 2: a metric limited on two sides kept only its last limit "
         "there; a failed limit that schema 2 overwrote was recovered from the run's reason (docs/database.md)</td></tr>\n";
  return o + "</tbody></table>\n";
}

// ---------------------------------------------------------------- criteria

std::string criteria_section(const RunView& v) {
  if (v.criteria.empty())
    return v.run.status == RunStatus::kAborted
               ? fmt::format("<p>No acceptance criteria were judged: the run aborted{} before its score phase.</p>\n",
                             v.run.failed_phase.empty() ? std::string() : " in its " + h(v.run.failed_phase) + " phase")
               : std::string("<p>No acceptance criteria were recorded.</p>\n");
  // Groups with a failure first, then the rest, each in the fixed order; inside a group failing
  // rows first, then marginal, then passing, each in the order judged.
  std::map<std::string, std::vector<const CriterionRecord*>> groups;
  for (const auto& c : v.criteria) groups[c.group].push_back(&c);
  std::vector<std::string> order;
  for (const auto& [g, rows] : groups) order.push_back(g);
  auto failing = [&](const std::string& g) {
    return std::any_of(groups[g].begin(), groups[g].end(), [](const CriterionRecord* c) { return !c->pass; });
  };
  std::stable_sort(order.begin(), order.end(), [&](const std::string& a, const std::string& b) {
    if (failing(a) != failing(b)) return failing(a);
    return group_rank(a) < group_rank(b);
  });
  std::string o =
      "<table class=\"criteria\"><thead><tr><th>Criterion</th><th>Measured</th><th>Unit</th><th>Limit</th>"
      "<th>Marginal band</th><th>95 % interval</th><th>Result</th></tr></thead><tbody>\n";
  for (const auto& g : order) {
    auto rows = groups[g];
    std::stable_sort(rows.begin(), rows.end(), [](const CriterionRecord* a, const CriterionRecord* b) {
      auto rank = [](const CriterionRecord* c) { return !c->pass ? 0 : c->marginal ? 1 : 2; };
      return rank(a) < rank(b);
    });
    const auto failed = std::count_if(rows.begin(), rows.end(), [](const CriterionRecord* c) { return !c->pass; });
    o += fmt::format("<tr class=\"group\"><th colspan=\"7\">{} &middot; {} of {} passed</th></tr>\n", h(group_title(g)),
                     rows.size() - static_cast<std::size_t>(failed), rows.size());
    for (const CriterionRecord* c : rows) {
      const Metric* m = v.metric(c->metric);
      const std::string verdict = c->verdict();
      std::string measured = h(html::number(c->value));
      if (!std::isfinite(c->value)) {
        const std::string why = why_not_measured(m);
        if (!why.empty()) measured += "<br><small>" + h(why) + "</small>";
      }
      std::string origin;
      if (c->origin == "schema-2") origin = "<br><small>stored by schema 2</small>";
      else if (c->origin == "schema-2-reason") origin = "<br><small>recovered from the run's reason</small>";
      const std::string band = rig::db::marginal_band_text(*c);
      o += fmt::format(
          "<tr class=\"{}\"><td><code>{}</code>{}</td><td class=\"num\">{}</td><td>{}</td><td class=\"num\">{}</td>"
          "<td class=\"wrap\">{}</td><td class=\"wrap\">{}</td><td class=\"verdict-{}\">{}</td></tr>\n",
          verdict == "fail" ? "fail-row" : verdict == "marginal" ? "marginal-row" : "", h(c->metric), origin, measured,
          h(c->unit), h(c->limit_text()), band.empty() ? "\u2014" : h(band), m ? h(interval_text(m->detail)) : std::string(),
          verdict, verdict == "fail" ? "FAIL" : verdict == "marginal" ? "MARGINAL" : "PASS");
    }
  }
  o += "</tbody></table>\n<p class=\"note\">Measured value, limit, marginal band and interval are in the row's unit "
       "(<code>1</code>: dimensionless). Marginal: passed, but within the metric's marginal band of its limit "
       "(docs/metrics.md); a marginal criterion still passes.</p>\n";
  return o;
}

// ---------------------------------------------------------------- figure helpers

std::string figure(const std::string& svg, const std::string& caption) {
  return "<figure>\n" + svg + (caption.empty() ? std::string() : "<figcaption>" + caption + "</figcaption>\n") +
         "</figure>\n";
}

std::string missing_figure(const std::string& what, const std::string& why) {
  return fmt::format("<p class=\"note\"><strong>{} not drawn:</strong> {}</p>\n", h(what), h(why));
}

// A record over time: every sample for short records, min/max per pixel column otherwise.
void add_record(Plot& plot, std::span<const double> y, double rate_hz, std::size_t first, const std::string& label,
                const std::string& color, Dash dash, bool hatched, double width = 1.2) {
  const std::size_t px = static_cast<std::size_t>(plot.data_width_px());
  const double dt = rate_hz > 0 ? 1.0 / rate_hz : 1.0;
  if (y.size() <= 2 * px) {
    Series s;
    s.label = label;
    s.color = color;
    s.width = width;
    s.dash = dash;
    for (std::size_t i = 0; i < y.size(); ++i) {
      s.x.push_back(static_cast<double>(first + i) * dt);
      s.y.push_back(y[i]);
    }
    plot.add(std::move(s));
    return;
  }
  Envelope env = min_max_envelope(y, px);
  Band b;
  b.label = label + " (min/max per pixel column)";
  b.color = color;
  b.hatched = hatched;
  for (double& x : env.x) x = (static_cast<double>(first) + x) * dt;
  b.x = std::move(env.x);
  b.lo = std::move(env.lo);
  b.hi = std::move(env.hi);
  plot.add(std::move(b));
}

struct Window {
  std::size_t first = 0, samples = 0;
};
std::vector<Window> windows_of(const nlohmann::json& segments, const char* key) {
  std::vector<Window> out;
  if (!segments.is_object() || !segments.contains(key) || !segments[key].is_array()) return out;
  for (const auto& w : segments[key]) out.push_back({w.value("first", std::size_t{0}), w.value("samples", std::size_t{0})});
  return out;
}

std::vector<double> gather(const std::vector<double>& x, const std::vector<Window>& ws) {
  std::vector<double> out;
  for (const auto& w : ws)
    if (w.first + w.samples <= x.size())
      out.insert(out.end(), x.begin() + static_cast<std::ptrdiff_t>(w.first),
                 x.begin() + static_cast<std::ptrdiff_t>(w.first + w.samples));
  return out;
}

std::string time_axis(double rate_hz) { return rate_hz > 0 ? "time (s)" : "sample"; }

// ---------------------------------------------------------------- noise

// Histogram of the quiet scored samples with the normal density of the STORED mean and
// variance of the same samples (raw_mean / raw_variance, filtered_*): the bins are the only
// thing counted here.
std::string histogram(const std::vector<double>& y, double mean, double variance, const std::string& title,
                      const std::string& color, const std::string& unit) {
  const double sd = std::sqrt(variance);
  Plot plot(title, "rate (" + unit + ")", "density (1/(" + unit + "))");
  plot.size(444, 300).css_class("half");
  const std::size_t bins = 60;
  const double lo = mean - 4 * sd, hi = mean + 4 * sd, w = (hi - lo) / static_cast<double>(bins);
  std::vector<double> counts(bins, 0.0);
  std::size_t outside = 0;
  for (double v : y) {
    if (!std::isfinite(v) || v < lo || v >= hi) {
      ++outside;
      continue;
    }
    counts[std::min(bins - 1, static_cast<std::size_t>((v - lo) / w))] += 1.0;
  }
  Bars bars;
  bars.label = "histogram";
  bars.color = color == std::string(kRawColor) ? "#9cc6e4" : "#f2b48f";
  for (std::size_t i = 0; i <= bins; ++i) bars.edges.push_back(lo + static_cast<double>(i) * w);
  for (double c : counts) bars.heights.push_back(c / (static_cast<double>(y.size()) * w));
  plot.add(std::move(bars));
  Series normal;
  normal.label = "normal, stored mean and sd";
  normal.color = color;
  normal.width = 2.0;
  normal.dash = Dash::dashed;
  for (int i = 0; i <= 200; ++i) {
    const double x = lo + (hi - lo) * i / 200.0, z = (x - mean) / sd;
    normal.x.push_back(x);
    normal.y.push_back(std::exp(-0.5 * z * z) / (sd * std::sqrt(2.0 * M_PI)));
  }
  plot.add(std::move(normal));
  (void)outside;
  return plot.svg();
}

struct AllanStored {
  std::vector<double> tau, adev;
  nlohmann::json read_off;
};
// The stored curve and where its slope lines were read (`*_arw` detail `read_off`); the bias
// instability's point also from `*_bias_instability` detail `first_flat_minimum` (tau_s,
// adev_minimum) when the read-off lacks it.
std::optional<AllanStored> allan_stored(const RunView& v, const char* metric, const char* bias_metric) {
  const auto& d = metric_detail(v, metric);
  AllanStored a{json_numbers(d, "tau"), json_numbers(d, "adev"),
                d.is_object() && d.contains("read_off") ? d["read_off"] : nlohmann::json::object()};
  if (a.tau.size() < 2 || a.tau.size() != a.adev.size()) return std::nullopt;
  const auto& b = metric_detail(v, bias_metric);
  if (!a.read_off.contains("bias_instability") && b.is_object() && b.contains("first_flat_minimum")) {
    const auto& m = b["first_flat_minimum"];
    a.read_off["bias_instability"] = {{"slope", 0.0}, {"tau_s", json_number(m, "tau_s")}, {"adev", json_number(m, "adev_minimum")}};
  }
  return a;
}

std::string allan_figure(const RunView& v, const std::string& unit) {
  const auto raw = allan_stored(v, "raw_arw", "raw_bias_instability");
  const auto filtered = allan_stored(v, "filtered_arw", "filtered_bias_instability");
  if (!raw && !filtered) return missing_figure("Allan deviation", "the run stored no Allan curve (raw_arw detail)");
  Plot p("Allan deviation (overlapping, octave taus) of the longest quiet stretch", "averaging time \u03C4 (s)",
         "Allan deviation (" + unit + ")");
  p.scales(Scale::kLog, Scale::kLog).size(900, 400);
  bool guide_drawn[3] = {false, false, false};
  const Dash guide_dash[3] = {Dash::dashed, Dash::dotted, Dash::dash_dot};
  const char* guide_key[3] = {"arw", "bias_instability", "rrw"};
  auto add_curve = [&](const AllanStored& a, const std::string& name, const std::string& color, Marker marker,
                       const char* arw_metric, const char* bi_metric) {
    Series s;
    s.label = name;
    s.color = color;
    s.marker = marker;
    s.width = 1.8;
    s.x = a.tau;
    s.y = a.adev;
    p.add(std::move(s));
    const double t0 = a.tau.front(), t1 = a.tau.back();
    for (int g = 0; g < 3; ++g) {
      if (!a.read_off.is_object() || !a.read_off.contains(guide_key[g])) continue;
      const auto& r = a.read_off[guide_key[g]];
      const double slope = json_number(r, "slope"), tau_ref = json_number(r, "tau_s"), adev_ref = json_number(r, "adev");
      if (!std::isfinite(slope) || !(tau_ref > 0) || !(adev_ref > 0)) continue;
      Series line;
      line.color = color;
      line.dash = guide_dash[g];
      line.width = 1.1;
      for (int i = 0; i <= 40; ++i) {
        const double tau = t0 * std::pow(t1 / t0, i / 40.0);
        line.x.push_back(tau);
        line.y.push_back(adev_ref * std::pow(tau / tau_ref, slope));
      }
      p.add(std::move(line));
      guide_drawn[g] = true;
      if (g == 0)
        p.add(Annotation{tau_ref, adev_ref, fmt::format("{} N = {}", name, html::with_unit(metric_value(v, arw_metric), metric_unit(v, arw_metric))), color});
      if (g == 1)
        p.add(Annotation{tau_ref, adev_ref, fmt::format("{} B = {}", name, html::with_unit(metric_value(v, bi_metric), metric_unit(v, bi_metric))), color});
    }
  };
  if (raw) add_curve(*raw, "raw", kRawColor, Marker::circle, "raw_arw", "raw_bias_instability");
  if (filtered) add_curve(*filtered, "filtered", kBoardColor, Marker::square, "filtered_arw", "filtered_bias_instability");
  const char* guide_name[3] = {"slope \u22121/2 line (ARW N, read at \u03C4 = 1 s)", "slope 0 line (bias instability B at the minimum)",
                               "slope +1/2 line (rate random walk K, read at \u03C4 = 3 s)"};
  for (int g = 0; g < 3; ++g)
    if (guide_drawn[g]) {
      Series legend;
      legend.label = guide_name[g];
      legend.color = kGuideColor;
      legend.dash = guide_dash[g];
      p.add(std::move(legend));
    }
  std::string caption =
      "The curves and slope lines are the ones the run stored (<code>raw_arw</code> / <code>filtered_arw</code> "
      "detail: tau, adev and where each line was read); N = the \u22121/2 line at \u03C4 = 1 s, B = the minimum / "
      "0.664 (docs/allan.md). The legend names only the lines drawn.";
  if (!guide_drawn[0] && !guide_drawn[1])
    caption += " This run stored no read-off points (stored before they were), so no slope lines are drawn.";
  return figure(p.svg(), caption);
}

std::string noise_figures(const RunView& v, const std::string& unit) {
  const StreamView& raw = v.stream(StreamKind::kRaw);
  const StreamView& board = v.stream(StreamKind::kBoard);
  const double rate = raw.rate_hz > 0 ? raw.rate_hz : board.rate_hz;
  const double fs = rate > 0 ? rate : 1.0;
  std::string o = "<h3>Noise</h3>\n";
  if (raw.state != StreamState::ok || board.state != StreamState::ok) {
    o += missing_figure("Time series and histograms",
                        raw.state != StreamState::ok ? raw.problem : board.problem);
  } else {
    Plot p("Input (raw) and board output over the whole record", time_axis(rate), "rate (" + unit + ")");
    add_record(p, raw.values, fs, 0, "raw input", kRawColor, Dash::solid, false, 1.0);
    add_record(p, board.values, fs, 0, "board output", kBoardColor, Dash::long_dash, true, 1.6);
    const std::size_t calibration = v.run.segments.is_object() && v.run.segments.contains("calibration")
                                        ? v.run.segments["calibration"].value("samples", std::size_t{0})
                                        : 0;
    if (calibration > 0) {
      Rule r;
      r.horizontal = false;
      r.at = static_cast<double>(calibration) / fs;
      r.label = "calibration | scored";
      r.color = kGuideColor;
      r.dash = Dash::dotted;
      p.add(std::move(r));
    }
    const std::size_t n = std::max(raw.values.size(), board.values.size());
    o += figure(p.svg(), n > static_cast<std::size_t>(2 * p.data_width_px())
                             ? fmt::format("{} samples drawn as min/max envelopes, one bucket per pixel column (every "
                                           "excursion stays visible). Left of the dotted line: the calibration segment.",
                                           n)
                             : std::string("Every sample drawn. Left of the dotted line: the calibration segment."));
    // An excerpt of 500 samples from the middle of the longest quiet stretch, every sample drawn.
    auto quiet = windows_of(v.run.segments, "quiet");
    Window longest{0, std::min(raw.values.size(), board.values.size())};
    if (!quiet.empty())
      longest = *std::max_element(quiet.begin(), quiet.end(), [](const Window& a, const Window& b) { return a.samples < b.samples; });
    const std::size_t len = std::min<std::size_t>(500, longest.samples);
    const std::size_t start = longest.first + (longest.samples - len) / 2;
    if (len > 1 && start + len <= raw.values.size() && start + len <= board.values.size()) {
      Plot e(fmt::format("Excerpt: samples {} to {}, every sample drawn", start, start + len - 1), time_axis(rate),
             "rate (" + unit + ")");
      add_record(e, std::span<const double>(raw.values).subspan(start, len), fs, start, "raw input", kRawColor, Dash::solid,
                 false, 1.0);
      add_record(e, std::span<const double>(board.values).subspan(start, len), fs, start, "board output", kBoardColor,
                 Dash::long_dash, false, 2.0);
      o += figure(e.svg(), "");
    }
    // Histograms of the quiet scored samples, against the stored mean and variance of the same samples.
    const double rm = metric_value(v, "raw_mean"), rv = metric_value(v, "raw_variance");
    const double fm = metric_value(v, "filtered_mean"), fv = metric_value(v, "filtered_variance");
    if (!quiet.empty() && std::isfinite(rm) && rv > 0 && std::isfinite(fm) && fv > 0) {
      o += "<figure><div class=\"pair\">\n";
      o += histogram(gather(raw.values, quiet), rm, rv, "Histogram of the raw input", kRawColor, unit);
      o += histogram(gather(board.values, quiet), fm, fv, "Histogram of the board output", kBoardColor, unit);
      o += fmt::format("</div><figcaption>The quiet scored samples ({} of them), 60 bins over the stored mean "
                       "&plusmn; 4 sd; dashed: the normal density of the stored mean and variance (raw {} and {}, "
                       "board {} and {}).</figcaption></figure>\n",
                       v.run.segments.value("quiet_samples", std::size_t{0}), h(html::with_unit(rm, unit)),
                       h(html::with_unit(rv, metric_unit(v, "raw_variance"))), h(html::with_unit(fm, unit)),
                       h(html::with_unit(fv, metric_unit(v, "filtered_variance"))));
    } else {
      o += missing_figure("Histograms", "the run stored no mean and variance of its quiet scored samples");
    }
  }
  o += allan_figure(v, unit);
  return o;
}

// ---------------------------------------------------------------- conformance

std::string conformance_figures(const RunView& v, const std::string& unit) {
  const Metric* max_dev = v.metric("max_reference_deviation");
  if (!max_dev) return {};
  std::string o = "<h3>Conformance</h3>\n";
  const StreamView& board = v.stream(StreamKind::kBoard);
  const StreamView& ref = v.stream(StreamKind::kReference);
  const auto& rms_detail = metric_detail(v, "rms_reference_deviation");
  const double mean = json_number(rms_detail, "mean"), mean_ulp = json_number(rms_detail, "mean_ulp");
  const std::string format = v.identity.float_format;
  if (board.state != StreamState::ok || ref.state != StreamState::ok || board.values.size() != ref.values.size()) {
    o += missing_figure("Board minus reference",
                        board.state != StreamState::ok ? board.problem
                        : ref.state != StreamState::ok ? ref.problem
                                                       : "the board and reference streams differ in length");
  } else {
    std::vector<double> diff(board.values.size());
    for (std::size_t i = 0; i < diff.size(); ++i) diff[i] = board.values[i] - ref.values[i];
    const double rate = board.rate_hz;
    Plot p("Board output minus the host's double-precision reference", time_axis(rate), "difference (" + unit + ")");
    add_record(p, diff, rate > 0 ? rate : 1.0, 0, "board \u2212 reference", "#7B3294", Dash::solid, false, 1.0);
    Rule zero;
    zero.at = 0.0;
    zero.color = kGuideColor;
    zero.dash = Dash::dotted;
    zero.width = 1.0;
    zero.legend = "zero: the reference";
    p.add(std::move(zero));
    if (std::isfinite(mean)) {
      Rule m;
      m.at = mean;
      m.color = kLimitColor;
      m.dash = Dash::dashed;
      m.label = std::isfinite(mean_ulp) ? fmt::format("mean offset {} ({:+.2f} ULP)", html::with_unit(mean, unit), mean_ulp)
                                        : fmt::format("mean offset {}", html::with_unit(mean, unit));
      p.add(std::move(m));
    }
    o += figure(p.svg(), "");
  }
  std::string text;
  const Metric* mismatch = v.metric("modelled_mismatch");
  const bool differs_from_model = mismatch && std::isfinite(mismatch->value) && mismatch->value > 0;
  if (std::isfinite(mean)) {
    text = fmt::format("Mean offset of the board from the reference: {}{} (stored with <code>rms_reference_deviation</code>). ",
                       h(html::with_unit(mean, unit)),
                       std::isfinite(mean_ulp) ? fmt::format(", {:+.3f} single-precision ULP", mean_ulp) : std::string());
    if (differs_from_model)
      text += "The board does not compute what its bit-exact model computes (below), so its deviation from the "
              "reference is not the rounding of its arithmetic: it is a defect of the board. ";
    else if (format == "c3x")
      text += "Expected for a C3x board: each result is stored to single precision by STF, which drops the 8 low "
              "mantissa bits of the 40-bit register, i.e. truncates toward &minus;&infin; (docs/c3x-float.md), "
              "while the reference rounds to nearest in double; truncation sits on average half an ULP low, so a "
              "correct board shows about &minus;0.5 ULP. A board that rounded would show about 0. ";
    else if (format == "ieee32")
      text += "An IEEE single board rounds to nearest: its mean offset should be near 0 ULP. ";
  } else {
    text = "This run stored no mean offset of board &minus; reference (stored before it was). ";
  }
  text += fmt::format("Largest deviation {} at sample {}. ", h(html::with_unit(max_dev->value, max_dev->unit)),
                      max_dev->detail.is_object() ? json_scalar_text(max_dev->detail.value("worst_index", nlohmann::json(0)))
                                                  : std::string("?"));
  if (const Metric* mm = v.metric("modelled_mismatch")) {
    if (std::isfinite(mm->value))
      text += fmt::format("The host's bit-exact model of the board's arithmetic differs from the board's output at "
                          "<strong>{:.0f} of {} samples</strong> (<code>modelled_mismatch</code>){}.",
                          mm->value, v.run.sample_count,
                          mm->value > 0 && mm->detail.is_object() && mm->detail.contains("first_index")
                              ? fmt::format(", first at sample {}", json_scalar_text(mm->detail["first_index"]))
                              : std::string(": the board computed exactly what the model says"));
    else
      text += fmt::format("Modelled mismatch not measured: {}.", h(why_not_measured(mm)));
  }
  return o + "<p class=\"note\">" + text + "</p>\n";
}

// ---------------------------------------------------------------- dynamics

// The test window's signal, response and error as min/max per bucket: `dc_gain` detail `trace`
// (the [dynamics] test signal), or `tracking_error_rms` detail `trace` (runs before [dynamics]).
std::string tracking_figures(const RunView& v, const std::string& unit, double rate) {
  const nlohmann::json* trace = nullptr;
  std::string source;
  for (const char* name : {"dc_gain", "tracking_error_rms"}) {
    const auto& d = metric_detail(v, name);
    if (d.is_object() && d.contains("trace") && d["trace"].is_object()) {
      trace = &d["trace"];
      source = name;
      break;
    }
  }
  if (!trace) {
    if (v.metric("tracking_error_rms")) return missing_figure("Tracking", "this run stored no tracking trace (stored before it was)");
    return {};
  }
  const auto& t = *trace;
  const auto at = json_numbers(t, "bucket_first_sample");
  const auto smin = json_numbers(t, "signal_min"), smax = json_numbers(t, "signal_max");
  const auto rmin = json_numbers(t, "response_min"), rmax = json_numbers(t, "response_max");
  const auto emin = json_numbers(t, "error_min"), emax = json_numbers(t, "error_max");
  if (at.empty() || smin.size() != at.size() || smax.size() != at.size() || rmin.size() != at.size() ||
      rmax.size() != at.size() || emin.size() != at.size() || emax.size() != at.size())
    return missing_figure("Tracking", "the stored tracking trace is incomplete");
  const double fs = rate > 0 ? rate : 1.0;
  std::vector<double> x(at.size());
  for (std::size_t i = 0; i < at.size(); ++i) x[i] = at[i] / fs;
  std::string o;
  {
    Plot p("Rate signal and the board's response (output \u2212 calibrated bias and trend)", time_axis(rate),
           "rate (" + unit + ")");
    p.add(Band{"response (min/max per bucket)", kBoardColor, x, rmin, rmax, 0.5, true});
    p.add(Band{"rate signal (the truth)", kSignalColor, x, smin, smax, 0.9, false});
    o += figure(p.svg(), "");
  }
  {
    Plot p("Tracking error: response \u2212 signal", time_axis(rate), "error (" + unit + ")");
    p.add(Band{"error (min/max per bucket)", "#7B3294", x, emin, emax, 0.55, false});
    const Metric* m = v.metric("tracking_error_rms");
    if (m && std::isfinite(m->value)) {
      for (double sign : {1.0, -1.0}) {
        Rule r;
        r.at = sign * m->value;
        r.color = kGuideColor;
        r.dash = Dash::dashed;
        if (sign > 0) {
          r.label = fmt::format("\u00B1 RMS {}", html::with_unit(m->value, m->unit));
          r.legend = "\u00B1 the stored RMS error";
        }
        p.add(std::move(r));
      }
    }
    if (const CriterionRecord* c = criterion(v, "tracking_error_rms"); c && c->upper) {
      Rule r;
      r.at = *c->upper;
      r.color = kLimitColor;
      r.dash = Dash::long_dash;
      r.label = fmt::format("limit on the RMS: {} {}", c->limit_text(), c->unit);
      p.add(std::move(r));
    }
    o += figure(p.svg(), fmt::format("From sample {}, {} buckets of min/max stored by the run (<code>{}</code> detail "
                                     "<code>trace</code>). The response includes what the filter does to the drift.",
                                     json_scalar_text(t.value("first_sample", nlohmann::json(0))), at.size(), source));
  }
  return o;
}

// "measured / closed form" for a figure and its *_expected metric (a `detail.expected` when the
// run stored the expectation with the measurement).
std::string measured_and_expected(const RunView& v, const char* measured, const char* expected) {
  const Metric* m = v.metric(measured);
  if (!m) return {};
  double e = metric_value(v, expected);
  if (!std::isfinite(e)) e = json_number(m->detail, "expected");
  return fmt::format("<code>{}</code> {} / {}", measured, h(html::with_unit(m->value, m->unit)),
                     h(html::with_unit(e, m->unit)));
}

// The normalised step response the score phase stored (`rise_time_s` detail `step_response`:
// t_s, measured, expected) beside the closed form's.
std::string step_figure(const RunView& v) {
  const auto& d = metric_detail(v, "rise_time_s");
  if (!d.is_object() || !d.contains("step_response")) return {};
  const auto& t = d["step_response"];
  const auto ts = json_numbers(t, "t_s"), measured = json_numbers(t, "measured"), expected = json_numbers(t, "expected");
  if (ts.empty() || measured.size() != ts.size()) return missing_figure("Step response", "the stored step response is incomplete");
  Plot p("Step response, normalised (0 before the step, 1 after)", "time after the step (s)", "normalised response (1)");
  Series m, e;
  m.label = "board (measured)";
  m.color = kBoardColor;
  m.width = 1.8;
  m.marker = measured.size() <= 120 ? Marker::circle : Marker::none;
  e.label = "closed form of the configured filter";
  e.color = kGuideColor;
  e.dash = Dash::dashed;
  e.width = 1.4;
  m.x = ts;
  m.y = measured;
  if (expected.size() == ts.size()) e.x = ts, e.y = expected;
  p.add(std::move(m)).add(std::move(e));
  for (double level : {0.1, 0.9}) {
    Rule r;
    r.at = level;
    r.color = "#777777";
    r.dash = Dash::dotted;
    r.width = 1.0;
    r.label = fmt::format("{:.0f} %", level * 100);
    p.add(std::move(r));
  }
  std::string caption;
  for (const auto& [a, b] : {std::pair{"rise_time_s", "rise_time_expected_s"}, {"settling_time_s", "settling_time_expected_s"},
                             {"overshoot", "overshoot_expected"}, {"group_delay_s", "group_delay_expected_s"}}) {
    const std::string part = measured_and_expected(v, a, b);
    if (!part.empty()) caption += (caption.empty() ? "" : "; ") + part;
  }
  return figure(p.svg(), "Stored figures, measured / closed form: " + caption + ".");
}

// Gain and phase per stepped-sine burst (`sine_gain_error` detail `frequencies`) against the
// closed form's curve (`bandwidth_3db_expected_hz` detail `curve`), with the -3 dB level and
// frequency.
std::string frequency_figures(const RunView& v) {
  const auto& d = metric_detail(v, "sine_gain_error");
  if (!d.is_object() || !d.contains("frequencies") || !d["frequencies"].is_array() || d["frequencies"].empty()) return {};
  std::vector<double> f, gain_db, phase, ef, egain_db, ephase;
  for (const auto& pt : d["frequencies"]) {
    const double hz = json_number(pt, "f_hz"), g = json_number(pt, "gain");
    if (!(hz > 0)) continue;
    f.push_back(hz);
    gain_db.push_back(g > 0 ? 20 * std::log10(g) : std::nan(""));
    phase.push_back(json_number(pt, "phase_deg"));
  }
  if (f.empty()) return missing_figure("Gain and phase", "the stored frequency points are incomplete");
  const auto& curve = metric_detail(v, "bandwidth_3db_expected_hz");
  if (curve.is_object() && curve.contains("curve")) {
    ef = json_numbers(curve["curve"], "f_hz");
    for (double g : json_numbers(curve["curve"], "gain")) egain_db.push_back(g > 0 ? 20 * std::log10(g) : std::nan(""));
    ephase = json_numbers(curve["curve"], "phase_deg");
  }
  if (ef.empty() || egain_db.size() != ef.size() || ephase.size() != ef.size()) {  // the per-burst expectations
    ef = f;
    egain_db.clear();
    ephase.clear();
    for (const auto& pt : d["frequencies"]) {
      if (!(json_number(pt, "f_hz") > 0)) continue;
      const double g = json_number(pt, "gain_expected");
      egain_db.push_back(g > 0 ? 20 * std::log10(g) : std::nan(""));
      ephase.push_back(json_number(pt, "phase_expected_deg"));
    }
  }
  const double dc = metric_value(v, "dc_gain"), bw = metric_value(v, "bandwidth_3db_hz");
  const double bw_expected = metric_value(v, "bandwidth_3db_expected_hz");
  const std::string hz_unit = metric_unit(v, "bandwidth_3db_hz");
  auto plot = [&](const char* title, const char* y_label, const std::vector<double>& measured,
                  const std::vector<double>& expected, Marker marker, bool label_bandwidth) {
    Plot p(title, "frequency (Hz)", y_label);
    p.scales(Scale::kLog, Scale::kLinear);
    Series e{"closed form of the configured filter", kGuideColor, ef, expected, Dash::dashed};
    Series m{"board (measured)", kBoardColor, f, measured, Dash::solid, marker};
    m.line = false;
    p.add(std::move(e)).add(std::move(m));
    if (bw > 0) {
      Rule r;
      r.horizontal = false;
      r.at = bw;
      r.color = kLimitColor;
      r.dash = Dash::long_dash;
      r.legend = "\u22123 dB frequency, measured";
      if (label_bandwidth) r.label = fmt::format("\u22123 dB at {}", html::with_unit(bw, hz_unit));
      p.add(std::move(r));
    }
    return p;
  };
  std::string o;
  {
    Plot p = plot("Gain against frequency (stepped sine)", "gain (dB)", gain_db, egain_db, Marker::circle, true);
    if (dc > 0) {
      const double level = 20 * std::log10(dc) - 10 * std::log10(2.0);
      Rule r;
      r.at = level;
      r.color = "#777777";
      r.dash = Dash::dotted;
      r.label = fmt::format("\u22123 dB below the DC gain ({:.2f} dB)", level);
      p.add(std::move(r));
      if (bw > 0) p.add(Annotation{bw, level, "", kLimitColor});  // the -3 dB point
    }
    o += figure(p.svg(), "");
  }
  {
    Plot p = plot("Phase against frequency (stepped sine)", "phase (deg)", phase, ephase, Marker::square, false);
    std::string caption = fmt::format(
        "Measured gain and phase per burst (<code>sine_gain_error</code> detail) and the closed form of the configured "
        "filter they are judged against; DC gain {}; \u22123 dB bandwidth {} measured, {} closed form.",
        measured_and_expected(v, "dc_gain", "dc_gain_expected"), h(html::with_unit(bw, hz_unit)),
        h(html::with_unit(bw_expected, hz_unit)));
    const auto& finding = metric_detail(v, "dc_gain_expected");
    if (finding.is_object() && finding.contains("finding") && finding["finding"].is_string())
      caption += " The closed form: " + h(finding["finding"].get<std::string>()) + ".";
    o += figure(p.svg(), caption);
  }
  return o;
}

std::string dynamics_figures(const RunView& v, const std::string& unit) {
  const double rate = v.stream(StreamKind::kRaw).rate_hz;
  std::string o = tracking_figures(v, unit, rate) + step_figure(v) + frequency_figures(v);
  return o.empty() ? o : "<h3 id=\"dynamics\">Dynamics</h3>\n" + o;
}

// ---------------------------------------------------------------- health

std::string health_figures(const RunView& v) {
  const double mean = metric_value(v, "cycles_per_sample"), worst = metric_value(v, "cycles_per_sample_worst");
  if (!std::isfinite(mean) && !std::isfinite(worst)) return {};
  const auto& d = metric_detail(v, "cpu_budget_fraction");
  const double cpu_hz = json_number(d, "cpu_hz"), rate = json_number(d, "rate_hz");
  const double budget = cpu_hz > 0 && rate > 0 ? cpu_hz / 2.0 / rate : std::nan("");
  Plot p("Board CPU cycles per sample against the budget", "cycles per sample (log scale)", "");
  p.scales(Scale::kLog, Scale::kLinear).size(900, 230).y_categories({"mean", "worst batch"});
  const double top = std::isfinite(budget) ? budget * 3 : std::max(mean, worst) * 10;
  p.x_range(1.0, std::pow(10.0, std::ceil(std::log10(top))));
  if (std::isfinite(mean)) p.add(Band{"measured (cycles_per_sample, _worst)", kRawColor, {1.0, mean}, {0.65, 0.65}, {1.35, 1.35}, 0.7, false});
  if (std::isfinite(worst)) p.add(Band{"", kRawColor, {1.0, worst}, {1.65, 1.65}, {2.35, 2.35}, 0.7, false});
  if (std::isfinite(budget)) {
    Rule r;
    r.horizontal = false;
    r.at = budget;
    r.color = kGuideColor;
    r.dash = Dash::solid;
    r.width = 2.0;
    r.label = fmt::format("budget {:.0f}", budget);
    r.legend = "budget: cpu_hz / 2 / rate";
    p.add(std::move(r));
    if (const CriterionRecord* c = criterion(v, "cpu_budget_fraction_worst"); c && c->upper) {
      Rule l;
      l.horizontal = false;
      l.at = *c->upper * budget;
      l.color = kLimitColor;
      l.dash = Dash::dashed;
      l.label = fmt::format("limit {:.0f}", *c->upper * budget);
      l.legend = fmt::format("limit: worst batch {} of the budget", c->limit_text());
      p.add(std::move(l));
    }
  }
  std::string caption = fmt::format("Mean {} and worst batch {} cycles per sample", html::number(mean), html::number(worst));
  if (std::isfinite(budget))
    caption += fmt::format(" of a budget of {:.0f} (the board's HELLO clock {:g} Hz, one instruction per two clocks, at "
                           "{:g} Hz): {} and {} of it",
                           budget, cpu_hz, rate, h(html::with_unit(metric_value(v, "cpu_budget_fraction"), "")),
                           h(html::with_unit(metric_value(v, "cpu_budget_fraction_worst"), "")));
  else
    caption += "; no budget: the board's HELLO reports no CPU clock";
  return "<h3>Board health</h3>\n" + figure(p.svg(), caption + ".");
}

// ---------------------------------------------------------------- Table 2

std::string table2_section(const RunView& v) {
  struct Row { const char* what; const char* metric; double paper; };
  const Row rows[] = {
      {"Original: mean", "raw_mean", PaperTable2::kRawMean},
      {"Original: covariance", "raw_covariance", PaperTable2::kRawCovariance},
      {"Original: variance", "raw_variance", PaperTable2::kRawVariance},
      {"Filtered: mean", "filtered_mean", PaperTable2::kFilteredMean},
      {"Filtered: covariance", "filtered_covariance", PaperTable2::kFilteredCovariance},
      {"Filtered: variance", "filtered_variance", PaperTable2::kFilteredVariance},
  };
  std::string o =
      "<h2>The paper's Table 2 beside the measured figures</h2>\n"
      "<table class=\"table2\"><thead><tr><th>Quantity</th><th>Paper (Table 2)</th><th>Measured</th><th>Unit</th>"
      "<th>Measured / paper</th></tr></thead><tbody>\n";
  for (const auto& r : rows) {
    const Metric* m = v.metric(r.metric);
    const double x = m ? m->value : std::nan("");
    o += fmt::format("<tr><td>{} <code>{}</code></td><td class=\"num\">{:.5g}</td><td class=\"num\">{}</td><td>{}</td>"
                     "<td class=\"num\">{}</td></tr>\n",
                     r.what, r.metric, r.paper, h(html::number(x)), m ? h(m->unit) : std::string(),
                     std::isfinite(x) ? fmt::format("{:.3g}", x / r.paper) : std::string("\u2014"));
  }
  const double paper_ratio = PaperTable2::kRawVariance / PaperTable2::kFilteredVariance;
  const double vr = metric_value(v, "variance_reduction");
  o += fmt::format("<tr><td>Variance reduction (original / filtered) <code>variance_reduction</code></td>"
                   "<td class=\"num\">{:.4g}</td><td class=\"num\">{}</td><td>1</td><td class=\"num\">{}</td></tr>\n",
                   paper_ratio, h(html::number(vr)), std::isfinite(vr) ? fmt::format("{:.3g}", vr / paper_ratio) : std::string("\u2014"));
  const double raw_var = metric_value(v, "raw_variance");
  o += "</tbody></table>\n";
  o += fmt::format(
      "<p class=\"note\"><strong>Why the variances do not match Table 2:</strong> the paper is inconsistent with "
      "itself. Its Table 1 gives the variance of the same original series as {:.5g}, its Table 2 as {:.5g}, "
      "{:.0f} times more; both cannot describe one record. The rig synthesizes the drift from the paper's fitted "
      "ARMA(2,1) model, so its raw variance ({}) follows Table 1 ({:.3g} of it) and sits about {:.2g} of Table 2. "
      "What the paper's acceptance rests on is the ratio: the variance reduction (Table 2: {:.4g}) and the unchanged "
      "mean, and those are what the criteria judge. Covariance: the lag-1 autocovariance, our reading of the "
      "&ldquo;covariance&rdquo; Table 2 does not define.</p>\n",
      PaperTable2::kTable1RawVariance, PaperTable2::kRawVariance, PaperTable2::kRawVariance / PaperTable2::kTable1RawVariance,
      h(html::with_unit(raw_var, metric_unit(v, "raw_variance"))), raw_var / PaperTable2::kTable1RawVariance,
      raw_var / PaperTable2::kRawVariance, paper_ratio);
  return o;
}

// ---------------------------------------------------------------- the rest

std::string info_section(const RunView& v) {
  std::vector<const Metric*> info;
  for (const auto& m : v.metrics)
    if (std::none_of(v.criteria.begin(), v.criteria.end(), [&](const CriterionRecord& c) { return c.metric == m.name; }))
      info.push_back(&m);
  if (info.empty()) return {};
  std::stable_sort(info.begin(), info.end(), [](const Metric* a, const Metric* b) { return group_rank(a->group) < group_rank(b->group); });
  std::string o = "<h2>Informational metrics</h2>\n<table class=\"info\"><thead><tr><th>Metric</th><th>Value</th><th>Unit</th>"
                  "<th>95 % interval</th></tr></thead><tbody>\n";
  std::string group = "\x01";
  for (const Metric* m : info) {
    if (m->group != group) {
      group = m->group;
      o += fmt::format("<tr class=\"group\"><th colspan=\"4\">{}</th></tr>\n", h(group_title(group)));
    }
    std::string value = h(html::number(m->value));
    if (!std::isfinite(m->value)) {
      const std::string why = why_not_measured(m);
      if (!why.empty()) value += "<br><small>" + h(why) + "</small>";
    }
    o += fmt::format("<tr><td><code>{}</code></td><td class=\"num\">{}</td><td>{}</td><td class=\"num\">{}</td></tr>\n",
                     h(m->name), value, h(m->unit), h(interval_text(m->detail)));
  }
  return o + "</tbody></table>\n";
}

std::string link_section(const RunView& v) {
  if (!v.run.link_stats.is_object() || v.run.link_stats.empty()) return {};
  std::string o = "<h2>Link statistics</h2>\n<table class=\"link\"><tbody>\n";
  for (auto it = v.run.link_stats.begin(); it != v.run.link_stats.end(); ++it)
    o += fmt::format("<tr><th><code>{}</code></th><td class=\"num\">{}</td></tr>\n", h(it.key()), h(json_scalar_text(it.value())));
  return o + "</tbody></table>\n";
}

std::string signoff_section(const RunView& v) {
  return fmt::format(
      "<section class=\"signoff\"><h2>Sign-off</h2>\n"
      "<div class=\"line\"><span>Tested by</span><div class=\"printed\">{}</div><span>Signature</span><div></div>"
      "<span>Date</span><div></div></div>\n"
      "<div class=\"line\"><span>Reviewed by</span><div class=\"printed\"></div><span>Signature</span><div></div>"
      "<span>Date</span><div></div></div>\n"
      "<p class=\"note\">Run {} of <code>{}</code>, DUT serial {}, board {}: {}.</p></section>\n",
      h(v.identity.operator_name), v.run.id, h(v.scenario.name), h(dash_if_empty(v.identity.dut_serial)),
      h(dash_if_empty(v.identity.board_id)), status_word(v.run.status));
}

}  // namespace

bool shows_noise_figures(const RunView& v) {
  if (!std::isfinite(metric_value(v, "raw_variance"))) return false;
  const bool judged = std::any_of(v.criteria.begin(), v.criteria.end(), [](const CriterionRecord& c) { return c.group == "noise"; });
  const bool signals = v.run.segments.is_object() && v.run.segments.contains("signals") &&
                       v.run.segments["signals"].is_array() && !v.run.segments["signals"].empty();
  const bool motion = signals || v.metric("tracking_error_rms") || v.metric("dc_gain");
  return judged || !motion;
}

std::string render_run_report(const RunView& v, const ReportOptions& options) {
  const std::string word = status_word(v.run.status);
  std::string css_class = word;
  std::transform(css_class.begin(), css_class.end(), css_class.begin(), [](unsigned char c) { return std::tolower(c); });
  std::string o;
  if (v.damaged()) {
    o += "<div class=\"integrity\"><div class=\"word\">STORED DATA DAMAGED &mdash; THIS REPORT IS INCOMPLETE</div><ul>\n";
    for (const auto& p : v.integrity_problems) o += "<li>" + h(p) + "</li>\n";
    o += "</ul>The figures drawn from these streams are missing below. Do not sign this report; re-run the scenario "
         "or restore the database from a copy (docs/database.md).</div>\n";
  }
  o += fmt::format("<div class=\"verdict {}\"><div class=\"word\">{}</div>", css_class, word);
  if (!v.run.reason.empty()) o += fmt::format("<div class=\"reason\">{}</div>", h(v.run.reason));
  const auto count = rig::db::count_criteria(v.criteria);
  o += fmt::format("<div class=\"reason\">{} of {} acceptance criteria passed{}</div></div>\n", count.passed, count.total,
                   count.marginal ? fmt::format(" ({} marginal)", count.marginal) : std::string());
  o += fmt::format("<h1>Acceptance report &middot; run {} &middot; {}</h1>\n", v.run.id,
                   h(v.scenario.name.empty() ? "(no scenario)" : v.scenario.name));
  if (!v.scenario.purpose.empty()) o += "<p class=\"purpose\">" + h(v.scenario.purpose) + "</p>\n";
  o += identity_section(v);
  o += "<h2 id=\"criteria\">Acceptance criteria</h2>\n" + criteria_section(v);

  const std::string unit = v.run.signal_unit.empty() ? std::string("unit not recorded") : v.run.signal_unit;
  // Each group's figures where the run measured that group. The noise figures are of the quiet
  // scored samples; they are shown when the scenario judges noise, or when the record is all
  // drift (no motion measured): a motion scenario that does not judge noise gets none.
  std::string figs;
  figs += conformance_figures(v, unit);
  if (shows_noise_figures(v)) figs += noise_figures(v, unit);
  figs += dynamics_figures(v, unit);
  figs += health_figures(v);
  if (!figs.empty()) o += "<h2 id=\"figures\">Figures</h2>\n" + figs;
  if (v.scenario.reproduces == "paper-table2") o += table2_section(v);
  o += info_section(v);
  o += link_section(v);
  o += "<h2>Scenario file</h2>\n";
  o += v.scenario.content.empty() ? std::string("<p>Not stored.</p>\n") : fmt::format("<pre>{}</pre>\n", h(v.scenario.content));
  o += signoff_section(v);

  html::PageSpec spec;
  spec.title = fmt::format("Run {} {} {}", v.run.id, v.scenario.name, word);
  spec.body = std::move(o);
  spec.header_left = fmt::format("Run {} \u00B7 {} \u00B7 DUT {} \u00B7 {}", v.run.id, dash_if_empty(v.scenario.name),
                                 dash_if_empty(v.identity.dut_serial), v.damaged() ? word + " (DATA DAMAGED)" : word);
  spec.header_right = fmt::format("board {} fw {} {} \u00B7 rig {}", dash_if_empty(v.identity.board_id),
                                  dash_if_empty(v.identity.firmware), v.identity.float_format,
                                  dash_if_empty(v.identity.rig_version));
  spec.footer_left = fmt::format("scenario SHA-256 {} \u00B7 started {} UTC",
                                 v.identity.scenario_sha256.empty() ? std::string("\u2014") : v.identity.scenario_sha256.substr(0, 16) + "\u2026",
                                 dash_if_empty(v.run.started_at));
  spec.options = options;
  return html::page(spec);
}

}  // namespace rig::reports
