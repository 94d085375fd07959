// Reports of real stored runs (tests/reports/fixture.hpp: every shipped scenario through the real
// rig and emulator, a failing run, a dynamic-response run, damaged runs, 30 nightly runs), read
// as an acceptance engineer would: the HTML's content, then headless Chromium (one launch loads
// every report at the screen, A4 and Letter widths and measures every text element of every
// plot), the PDFs through poppler, and the real `rig report` command's exit codes.
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/core.h>
#include <gtest/gtest-spi.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "fixture.hpp"
#include "reports/chromium.hpp"
#include "reports/report.hpp"
#include "reports/svg.hpp"
#include "rig/db/results_db.hpp"
#include "rig/db/run_view.hpp"
#include "rig/support/sha256.hpp"

namespace fs = std::filesystem;
namespace fx = rig::reports::fixture;
using namespace rig::db;

namespace {

using fx::shell;
using fx::slurp;

std::size_t count(const std::string& s, const std::string& what) {
  std::size_t n = 0;
  for (auto p = s.find(what); p != std::string::npos; p = s.find(what, p + 1)) ++n;
  return n;
}

bool has(const std::string& s, const std::string& what) { return s.find(what) != std::string::npos; }

// The <svg> elements of a page.
std::vector<std::string> svgs_of(const std::string& html) {
  std::vector<std::string> out;
  for (auto p = html.find("<svg"); p != std::string::npos; p = html.find("<svg", p + 1)) {
    const auto end = html.find("</svg>", p);
    if (end == std::string::npos) break;
    out.push_back(html.substr(p, end + 6 - p));
  }
  return out;
}

std::string title_of(const std::string& svg) {
  const auto a = svg.find("<title>"), b = svg.find("</title>");
  return a == std::string::npos || b == std::string::npos ? std::string() : svg.substr(a + 7, b - a - 7);
}

// Every plot draws: its data group holds a polyline/polygon of more than `min_points` points or
// at least one shape.
void expect_every_plot_draws(const std::string& html, std::size_t min_points, const std::string& what) {
  const auto plots = svgs_of(html);
  EXPECT_FALSE(plots.empty()) << what;
  for (const auto& svg : plots) {
    const auto data = svg.find("<g class=\"data\"");
    ASSERT_NE(data, std::string::npos) << what << ": " << title_of(svg);
    const std::string body = svg.substr(data, svg.find("</g>\n<rect", data) - data);
    std::size_t best = 0;
    for (auto c : rig::reports::svg_point_counts(body)) best = std::max(best, c);
    // A line or band of more than `min_points` points, or bars, markers or filled bands.
    const bool shapes = has(body, "<rect ") || has(body, "<circle ") || has(body, "<polygon points=");
    EXPECT_TRUE(best > min_points || shapes) << what << ": plot '" << title_of(svg) << "' draws too little";
  }
}

// No requests: no scripts, stylesheets, images, fonts or frames from anywhere; the only URL is
// the SVG namespace name.
void expect_self_contained(const std::string& html) {
  EXPECT_FALSE(has(html, "<script"));
  EXPECT_FALSE(has(html, "<link"));
  EXPECT_FALSE(has(html, "<img"));
  EXPECT_FALSE(has(html, "<iframe"));
  EXPECT_FALSE(has(html, "url(http"));
  EXPECT_FALSE(has(html, "@import"));
  std::string stripped = html;
  const std::string ns = "http://www.w3.org/2000/svg";
  for (auto p = stripped.find(ns); p != std::string::npos; p = stripped.find(ns)) stripped.erase(p, ns.size());
  EXPECT_FALSE(has(stripped, "http://"));
  EXPECT_FALSE(has(stripped, "https://"));
}

class Reports : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // Run directly (not through ctest's fixture): build the runs first.
    if (!fs::exists(fx::index_file())) {
      ASSERT_EQ(shell(RIG_FIXTURE_EXE), 0);
    }
    index_ = new nlohmann::json(fx::index());
    out_ = new fs::path(fs::temp_directory_path() / fmt::format("rig-reports-test-{}", ::getpid()));
    fs::create_directories(*out_);
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    if (!std::getenv("RIG_KEEP_REPORTS")) fs::remove_all(*out_, ec);
    delete out_;
    delete index_;
  }
  static std::int64_t id(const std::string& name) { return (*index_)[name].get<std::int64_t>(); }
  static RunView view(const std::string& name) {
    auto db = ResultsDb::open(fx::results_db().string());
    return build_run_view(db, id(name));
  }
  static std::string report(const std::string& name, rig::reports::Paper paper = rig::reports::Paper::a4) {
    rig::reports::ReportOptions o;
    o.paper = paper;
    return rig::reports::render_run_report(view(name), o);
  }
  static std::string trend() {
    auto db = ResultsDb::open(fx::trend_db().string());
    return rig::reports::render_trend_report(build_trend_view(db, {}));
  }
  static std::string write(const std::string& name, const std::string& text) {
    const auto p = *out_ / name;
    std::ofstream(p, std::ios::binary) << text;
    return p.string();
  }
  static std::string console(const std::string& name) { return slurp(fx::dir() / "console" / (name + ".txt")); }

  static nlohmann::json* index_;
  static fs::path* out_;
};
nlohmann::json* Reports::index_ = nullptr;
fs::path* Reports::out_ = nullptr;

TEST_F(Reports, EveryShippedScenarioShowsIdentityVerdictAndItsFigures) {
  for (const char* name : fx::kShipped) {
    SCOPED_TRACE(name);
    const RunView v = view(name);
    const std::string html = rig::reports::render_run_report(v);
    expect_self_contained(html);
    expect_every_plot_draws(html, 8, name);
    EXPECT_TRUE(has(html, "<div class=\"verdict passed\"><div class=\"word\">PASSED</div>"));
    EXPECT_LT(html.find("PASSED"), html.find("<table"));
    // Identity: the one board id form, firmware, operator, the scenario's hash, the sign-off.
    const std::string sha = rig::sha256_hex(v.scenario.content);
    for (const std::string& s : {std::string("<th>Board id</th><td>0x1</td>"), std::string("<th>Firmware</th><td>1.0</td>"),
                                std::string("<th>Operator</th><td>A. Tester</td>"), sha, std::string("<th>DUT serial</th>"),
                                std::string("<th>Station</th>"), std::string("Tested by"), std::string("Reviewed by"),
                                std::string("Signature"), std::string("Date")})
      EXPECT_TRUE(has(html, s)) << s;
    EXPECT_FALSE(has(html, "input units"));
    EXPECT_FALSE(has(html, ">units<"));
    // One duration: the console's.
    std::smatch m;
    const std::string text = console(name);
    ASSERT_TRUE(std::regex_search(text, m, std::regex("samples, ([0-9.]+) s, board 0x1 fw 1.0 c3x"))) << text;
    EXPECT_TRUE(has(html, fmt::format("<th>Duration</th><td>{} s</td>", m[1].str()))) << "console said " << m[1];
    // Every criterion in its group with its unit.
    for (const auto& c : v.criteria)
      EXPECT_TRUE(has(html, fmt::format("<code>{}</code></td><td class=\"num\">{}</td><td>{}</td>", c.metric,
                                        rig::reports::html::number(c.value), c.unit)))
          << c.metric;
    EXPECT_TRUE(has(html, "CONFORMANCE: THE BOARD AGAINST ITS MODELS") || has(html, "Conformance: the board against its models"));
    // Conformance and health figures for every scenario; the offset stated with its reason.
    EXPECT_TRUE(has(html, "Board output minus the host&#39;s double-precision reference"));
    EXPECT_TRUE(has(html, "truncates toward &minus;&infin;"));
    EXPECT_TRUE(has(html, "single-precision ULP"));
    EXPECT_TRUE(has(html, "(<code>modelled_mismatch</code>)"));
    EXPECT_TRUE(has(html, "Board CPU cycles per sample against the budget"));
    // Table 2 only for the paper reproduction, with why its variance does not match.
    EXPECT_EQ(has(html, "The paper's Table 2 beside the measured figures"), std::string(name) == "paper");
    // Noise figures where the scenario judges noise or the record is all drift; the tracking
    // figures where the run stored a trace of its motion.
    const bool noise = rig::reports::shows_noise_figures(v);
    EXPECT_EQ(noise, std::any_of(v.criteria.begin(), v.criteria.end(), [](const CriterionRecord& c) { return c.group == "noise"; }) ||
                         (!v.metric("dc_gain") && !v.metric("tracking_error_rms")));
    EXPECT_EQ(has(html, "Allan deviation (overlapping"), noise);
    EXPECT_EQ(has(html, "Histogram of the raw input"), noise);
    const bool traced = std::any_of(v.metrics.begin(), v.metrics.end(), [](const Metric& m) {
      return (m.name == "dc_gain" || m.name == "tracking_error_rms") && m.detail.is_object() && m.detail.contains("trace");
    });
    EXPECT_EQ(has(html, "Tracking error: response"), traced);
    EXPECT_EQ(has(html, "Rate signal and the board&#39;s response"), traced);
    if (std::string(name) == "paper") {
      EXPECT_TRUE(noise);
    }
    if (std::string(name) == "rate-fidelity") {  // its motion's tracking error is drawn
      EXPECT_TRUE(traced);
    }
  }
}

// Readable without colour: in every legend, no two entries draw the same swatch once colours are
// ignored (they differ by dash pattern, marker shape, fill or hatching).
void expect_legends_readable_in_greyscale(const std::string& html, const std::string& what) {
  const std::regex colour("(stroke|fill)=\"#[0-9A-Fa-f]{6}\"|[a-z0-9]+=\"-?[0-9.]+\"|points=\"[^\"]*\"|d=\"[^\"]*\"|"
                          "url\\(#righatch[0-9_]+\\)");
  for (const auto& svg : svgs_of(html)) {
    std::vector<std::string> swatches;
    for (auto p = svg.find("<g class=\"swatch\">"); p != std::string::npos; p = svg.find("<g class=\"swatch\">", p + 1)) {
      std::string sw = svg.substr(p, svg.find("</g>", p) - p);
      const bool hatched = has(sw, "url(#righatch");
      sw = std::regex_replace(sw, colour, "");
      swatches.push_back(sw + (hatched ? " hatched" : ""));
    }
    for (std::size_t a = 0; a < swatches.size(); ++a)
      for (std::size_t b = a + 1; b < swatches.size(); ++b)
        EXPECT_NE(swatches[a], swatches[b]) << what << ": plot '" << title_of(svg) << "': legend entries " << a + 1
                                            << " and " << b + 1 << " differ only by colour";
  }
}

TEST_F(Reports, EveryLegendReadsWithoutColour) {
  for (const char* name : fx::kShipped) expect_legends_readable_in_greyscale(report(name), name);
  for (const char* name : {"failing", "dynamics"}) expect_legends_readable_in_greyscale(report(name), name);
  expect_legends_readable_in_greyscale(trend(), "trend");
  // And the check catches two swatches that differ by colour alone.
  rig::reports::Plot p("two", "x", "y");
  rig::reports::Series a, b;
  a.label = "a";
  b.label = "b";
  a.x = b.x = {0, 1};
  a.y = b.y = {0, 1};
  b.color = "#D55E00";
  p.add(a).add(b);
  EXPECT_NONFATAL_FAILURE(expect_legends_readable_in_greyscale(p.svg(), "canary"), "differ only by colour");
}

TEST_F(Reports, Table2StatesThePapersInconsistency) {
  const std::string html = report("paper");
  for (const char* s : {">2.4899<", ">3.2716e-07<", ">0.00066358<", ">1.6352e-09<", ">3.6743e-05<", ">18.06<",
                        "the paper is inconsistent with itself", "4.3452e-07", "1527 times more"})
    EXPECT_TRUE(has(html, s)) << s;
}

TEST_F(Reports, AllanLegendNamesOnlyTheLinesDrawn) {
  for (const char* name : {"paper", "soak"}) {
    const RunView v = view(name);
    const std::string html = rig::reports::render_run_report(v);
    std::set<std::string> stored;
    for (const char* m : {"raw_arw", "filtered_arw"})
      if (const Metric* mm = v.metric(m); mm && mm->detail.contains("read_off"))
        for (auto it = mm->detail["read_off"].begin(); it != mm->detail["read_off"].end(); ++it) stored.insert(it.key());
    ASSERT_TRUE(stored.count("arw")) << name;
    EXPECT_EQ(has(html, "slope \u22121/2 line"), stored.count("arw") == 1) << name;
    EXPECT_EQ(has(html, "slope 0 line"), stored.count("bias_instability") == 1) << name;
    EXPECT_EQ(has(html, "slope +1/2 line"), stored.count("rrw") == 1) << name;
    // The read-off points are ringed and named with their stored values and units.
    EXPECT_TRUE(has(html, "raw N = ")) << name;
    EXPECT_TRUE(has(html, "deg/sqrt(h)")) << name;
  }
}

TEST_F(Reports, FailingCriteriaComeFirstInTheirGroupsAndGroupsWithFailuresFirst) {
  const std::string html = report("failing");
  EXPECT_TRUE(has(html, "<div class=\"word\">FAILED</div>"));
  const auto table = html.find("<table class=\"criteria\">");
  ASSERT_NE(table, std::string::npos);
  const std::string criteria = html.substr(table, html.find("</table>", table) - table);
  // The stale board fails conformance (reference deviation): that group comes first, its failing row first.
  const auto first_group = criteria.find("<tr class=\"group\">");
  const auto first_row = criteria.find("<tr class=\"", first_group + 10);
  EXPECT_TRUE(criteria.compare(first_row, 27, "<tr class=\"fail-row\"><td><c") == 0) << criteria.substr(first_row, 80);
  EXPECT_LT(criteria.find("CONFORMANCE") == std::string::npos ? criteria.find("Conformance") : criteria.find("CONFORMANCE"),
            criteria.find("Noise"));
  // In every group, no failing row after a passing one.
  std::size_t pos = 0;
  bool seen_pass = false;
  while ((pos = criteria.find("<tr", pos + 1)) != std::string::npos) {
    if (criteria.compare(pos, 18, "<tr class=\"group\">") == 0) seen_pass = false;
    else if (criteria.compare(pos, 20, "<tr class=\"fail-row\"") == 0) EXPECT_FALSE(seen_pass) << criteria.substr(pos, 120);
    else if (criteria.compare(pos, 14, "<tr class=\"\"><") == 0 || criteria.compare(pos, 24, "<tr class=\"marginal-row\"") == 0)
      seen_pass = true;
  }
  // The stale board's offset from the reference is not put down to rounding.
  EXPECT_TRUE(has(html, "it is a defect of the board"));
  EXPECT_FALSE(has(html, "truncates toward &minus;&infin;"));
  // Marginal bands are shown with the limit.
  EXPECT_TRUE(has(html, "<td class=\"num\">&gt;= 10</td><td class=\"wrap\">[10, 11)</td>"))
      << "variance_reduction's 10 % band";
  EXPECT_TRUE(has(html, "<td>deg/s</td><td class=\"num\">&lt;= 5e-05</td><td class=\"wrap\">(4.5e-05, 5e-05]</td>"));
}

TEST_F(Reports, DynamicRunShowsStepGainPhaseAndTheMinus3dBPoint) {
  const RunView v = view("dynamics");
  const std::string html = rig::reports::render_run_report(v);
  expect_every_plot_draws(html, 5, "dynamics");
  for (const char* s : {"Step response, normalised", "Gain against frequency", "Phase against frequency",
                        "\u22123 dB at ", "\u22123 dB below the DC gain", "closed form of the configured filter",
                        "<code>rise_time_s</code>", "<code>bandwidth_3db_hz</code>", "Tracking error: response",
                        "The closed form: this filter passes a constant rate at 0.8213 of its value: it under-reads it by 17.9 %"})
    EXPECT_TRUE(has(html, s)) << s;
  // The measured figures beside the closed form's, from the stored *_expected metrics.
  EXPECT_TRUE(has(html, fmt::format("<code>rise_time_s</code> {} / {}",
                                    rig::reports::html::with_unit(v.metric("rise_time_s")->value, "s"),
                                    rig::reports::html::with_unit(v.metric("rise_time_expected_s")->value, "s"))));
  EXPECT_TRUE(has(html, fmt::format("\u22123 dB at {}", rig::reports::html::with_unit(v.metric("bandwidth_3db_hz")->value, "Hz"))));
  EXPECT_FALSE(has(html, "Histogram of the raw input"));
  EXPECT_FALSE(has(html, "Allan deviation (overlapping"));
  EXPECT_FALSE(has(html, "Table 2"));
}

TEST_F(Reports, EveryStringFromTheDatabaseIsEscaped) {
  const std::string html = report("evil");
  expect_self_contained(html);
  EXPECT_TRUE(has(html, "&lt;script&gt;alert(1)&lt;/script&gt;"));
  EXPECT_TRUE(has(html, "&lt;/pre&gt;&lt;script&gt;alert(2)&lt;/script&gt;"));
  EXPECT_TRUE(has(html, "&lt;img src=x onerror=alert(3)&gt;"));
  EXPECT_TRUE(has(html, "&lt;/p&gt;&lt;script&gt;alert(4)&lt;/script&gt;"));
  EXPECT_TRUE(has(html, "&lt;b&gt;c3x&lt;/b&gt;"));
  EXPECT_TRUE(has(html, "&lt;i&gt;op&lt;/i&gt;&quot; onload=&quot;x"));
  EXPECT_FALSE(has(html, "<b>"));
  // The running header is CSS: no quote or angle bracket gets through to close the rule or the style.
  const std::string style = html.substr(html.find("<style>"), html.find("</style>") - html.find("<style>"));
  EXPECT_TRUE(has(style, "\\3C script\\3E alert(1)\\3C /script\\3E "));
  EXPECT_FALSE(has(style, "<script"));
}

TEST_F(Reports, MillionSampleRecordIsDrawnAsEnvelopes) {
  const std::string html = report("soak");
  EXPECT_LT(html.size(), 2u * 1024 * 1024);  // not a million points
  EXPECT_TRUE(has(html, "1000000 samples drawn as min/max envelopes"));
  // The overview's raw envelope: one bucket per pixel column, two vertices each.
  const auto plots = svgs_of(html);
  const auto overview = std::find_if(plots.begin(), plots.end(),
                                     [](const std::string& s) { return has(title_of(s), "over the whole record"); });
  ASSERT_NE(overview, plots.end());
  const auto counts = rig::reports::svg_point_counts(*overview);
  ASSERT_GE(counts.size(), 2u);
  EXPECT_EQ(counts[0], 2u * static_cast<std::size_t>(900 - rig::reports::Plot::kDefaultLeft - rig::reports::Plot::kRight));
}

TEST_F(Reports, DamagedStreamsAreStatedOnThePageAndExitFour) {
  for (const auto& [name, why] : {std::pair<std::string, std::string>{"corrupt", "CRC-32 mismatch"},
                                  std::pair<std::string, std::string>{"missing", "is missing from the database"}}) {
    SCOPED_TRACE(name);
    const auto out = (*out_ / (name + ".html")).string(), err = (*out_ / (name + ".err")).string();
    EXPECT_EQ(shell(fmt::format("'{}' report {} --db '{}' --out '{}' 2>'{}' >/dev/null", RIG_EXE, id(name),
                                fx::results_db().string(), out, err)),
              4);  // rig::kExitDamaged
    EXPECT_TRUE(has(slurp(err), why)) << slurp(err);
    const std::string html = slurp(out);
    const auto banner = html.find("STORED DATA DAMAGED");
    ASSERT_NE(banner, std::string::npos);
    EXPECT_LT(banner, html.find("<div class=\"verdict"));  // before the verdict
    EXPECT_TRUE(has(html, why));
    EXPECT_TRUE(has(html, "not drawn:"));
    EXPECT_TRUE(has(html, "(DATA DAMAGED)"));  // in the running header of every printed page
  }
  EXPECT_EQ(shell(fmt::format("'{}' report {} --db '{}' --out '{}' >/dev/null", RIG_EXE, id("paper"),
                              fx::results_db().string(), (*out_ / "ok.html").string())),
            0);
}

TEST_F(Reports, TrendOverThirtyNightsHasDatesPanelsLimitsAndTheFirstCrossing) {
  auto db = ResultsDb::open(fx::trend_db().string());
  const TrendView t = build_trend_view(db, {});
  ASSERT_EQ(t.runs.size(), 60u);
  const std::string html = rig::reports::render_trend_report(t);
  expect_self_contained(html);
  expect_every_plot_draws(html, 20, "trend");
  // One panel per metric, every scenario that judged it in the same panel.
  const auto plots = svgs_of(html);
  ASSERT_EQ(plots.size(), 4u);  // max_reference_deviation, variance_reduction, mean_shift_abs, tracking_gain
  const auto dev = std::find_if(plots.begin(), plots.end(), [](const std::string& s) { return has(title_of(s), "max_reference_deviation"); });
  ASSERT_NE(dev, plots.end());
  EXPECT_TRUE(has(*dev, ">nightly-paper<"));
  EXPECT_TRUE(has(*dev, ">nightly-rate<"));
  // Dates on the x axis: MM-DD tick labels of November, the year in the runs table.
  const auto vr = std::find_if(plots.begin(), plots.end(), [](const std::string& s) { return has(title_of(s), "variance_reduction"); });
  ASSERT_NE(vr, plots.end());
  std::smatch m;
  std::set<std::string> dates;
  const std::regex date_label(">(11-[0-3][0-9])<");
  for (auto it = std::sregex_iterator(vr->begin(), vr->end(), date_label); it != std::sregex_iterator(); ++it) dates.insert((*it)[1]);
  EXPECT_GE(dates.size(), 4u);
  EXPECT_FALSE(has(*vr, ">0.5<"));  // no fractional run index
  // The limit line, the first crossing ringed and in the table: the 23rd night (2026-11-23).
  EXPECT_TRUE(has(*vr, "limit 10 (nightly-paper)"));
  std::int64_t first_fail = 0;
  for (const auto& r : t.runs)
    if (!first_fail && r.run.status == RunStatus::kFailed) first_fail = r.run.id;
  ASSERT_NE(first_fail, 0);
  EXPECT_TRUE(has(*vr, fmt::format("first failure: run {} (2026-11-23)", first_fail)));
  EXPECT_TRUE(has(html, fmt::format("<td class=\"num\">{}</td><td>2026-11-23 02:00</td>", first_fail)));
  // Values readable: the variance-reduction panel's y range follows its values (limit 10 inside),
  // while the reference deviation (2.4e-7 against a limit of 1e-5) keeps its scale and names the
  // limit as off scale instead of squashing the values flat.
  EXPECT_TRUE(has(*dev, "limit 1e-05 deg/s (nightly-paper, nightly-rate) (outside the plotted range)"));
  EXPECT_TRUE(has(*dev, "\u00D7 1e-7 deg/s"));
}

TEST_F(Reports, CommandErrorsAndPaperOption) {
  const auto err = (*out_ / "err.txt").string();
  const auto missing = (*out_ / "missing.sqlite").string();
  const auto x = (*out_ / "x.html").string();
  EXPECT_EQ(shell(fmt::format("'{}' report 1 --db '{}' --out '{}' 2>'{}'", RIG_EXE, missing, x, err)), 2);
  EXPECT_TRUE(has(slurp(err), "no such results database")) << slurp(err);
  EXPECT_FALSE(fs::exists(missing));
  EXPECT_EQ(shell(fmt::format("'{}' report 999 --db '{}' --out '{}' 2>'{}'", RIG_EXE, fx::results_db().string(), x, err)), 2);
  EXPECT_TRUE(has(slurp(err), "run 999: no such run")) << slurp(err);
  EXPECT_FALSE(fs::exists(x));
  EXPECT_EQ(shell(fmt::format("'{}' report --trend --db '{}' --since yesterday --out '{}' 2>'{}'", RIG_EXE,
                              fx::trend_db().string(), x, err)),
            2);
  EXPECT_EQ(shell(fmt::format("'{}' report 1 --paper legal --db '{}' --out '{}' 2>'{}'", RIG_EXE,
                              fx::results_db().string(), x, err)),
            2);
  const auto t = (*out_ / "t.html").string();
  EXPECT_EQ(shell(fmt::format("'{}' report --trend --scenario nightly-rate --paper letter --db '{}' --out '{}' >/dev/null",
                              RIG_EXE, fx::trend_db().string(), t)),
            0);
  const std::string trend = slurp(t);
  EXPECT_TRUE(has(trend, "First limit crossings"));
  EXPECT_TRUE(has(trend, "size: letter;"));
  EXPECT_TRUE(has(trend, "30 runs of 1 scenario"));
}

// ---- as a person sees it: headless Chromium ----

class Browser : public Reports {
 protected:
  void SetUp() override {
    auto exe = rig::reports::find_chromium();
    if (!exe) GTEST_SKIP() << "chromium not installed (scripts/setup.sh installs it): browser checks skipped";
    exe_ = *exe;
  }
  std::string exe_;
};

// In each plot of each page, at each width: the bounding boxes (getBoundingClientRect) of every
// pair of text elements, every text box against the plot's own box, that the data group draws,
// and that every plot of a page is scaled by one factor no larger than 1 (drawn size or smaller:
// its text prints at one size).
const char* kOverlapScript = R"JS(
function checkPage(doc, name, out) {
  const svgs = Array.from(doc.querySelectorAll('svg.plot'));
  const scales = [];
  svgs.forEach((svg, i) => {
    const title = (svg.querySelector('title') || {}).textContent || '';
    const where = name + ' plot ' + (i + 1) + ' "' + title + '"';
    const sr = svg.getBoundingClientRect();
    if (!(sr.width > 0 && sr.height > 0)) { out.push(where + ': not rendered'); return; }
    scales.push(sr.width / svg.width.baseVal.value);
    const texts = Array.from(svg.querySelectorAll('text')).filter(t => t.textContent.length > 0);
    const boxes = texts.map(t => t.getBoundingClientRect());
    for (let a = 0; a < boxes.length; a++) {
      const A = boxes[a];
      if (!(A.width > 0)) out.push(where + ': text "' + texts[a].textContent + '" has no box');
      if (A.left < sr.left - 0.5 || A.right > sr.right + 0.5 || A.top < sr.top - 0.5 || A.bottom > sr.bottom + 0.5)
        out.push(where + ': text "' + texts[a].textContent + '" leaves the plot');
      for (let b = a + 1; b < boxes.length; b++) {
        const B = boxes[b];
        const ix = Math.min(A.right, B.right) - Math.max(A.left, B.left);
        const iy = Math.min(A.bottom, B.bottom) - Math.max(A.top, B.top);
        if (ix > 0 && iy > 0)
          out.push(where + ': "' + texts[a].textContent + '" overlaps "' + texts[b].textContent + '" by ' +
                   ix.toFixed(2) + ' x ' + iy.toFixed(2) + ' px');
      }
    }
    let drawn = 0;
    for (const d of svg.querySelectorAll('g.data *')) {
      const r = d.getBoundingClientRect();
      if (r.width > 0 || r.height > 0) drawn++;
    }
    if (drawn === 0) out.push(where + ': empty');
  });
  if (scales.length) {
    const lo = Math.min(...scales), hi = Math.max(...scales);
    if (hi > 1.0001) out.push(name + ': a plot is stretched beyond its drawn size (scale ' + hi.toFixed(4) + ')');
    if (hi - lo > 0.01 * hi) out.push(name + ': plots scaled differently (' + lo.toFixed(3) + ' to ' + hi.toFixed(3) + ')');
  }
  return svgs.length;
}
window.addEventListener('load', () => {
  const out = [];
  const pages = {};
  for (const f of document.querySelectorAll('iframe')) pages[f.dataset.name] = checkPage(f.contentDocument, f.dataset.name, out);
  document.getElementById('result').textContent = JSON.stringify({pages: pages, problems: out});
});
)JS";

TEST_F(Browser, NoTwoTextBoxesIntersectInAnyPlotOfAnyReportAtAnyWidth) {
  std::vector<std::pair<std::string, std::string>> pages;  // name, file
  for (const char* name : fx::kShipped) pages.emplace_back(name, write(std::string(name) + ".html", report(name)));
  for (const char* name : {"failing", "dynamics", "evil", "corrupt"})
    pages.emplace_back(name, write(std::string(name) + ".html", report(name)));
  pages.emplace_back("trend", write("trend.html", trend()));
  // A canary the check must catch (or it checks nothing): two labels on one spot, a label out of
  // its plot, and a plot that draws nothing.
  pages.emplace_back("canary", write("canary.html",
      "<!DOCTYPE html><html><body><svg xmlns=\"http://www.w3.org/2000/svg\" class=\"plot full\" width=\"400\" "
      "height=\"100\" viewBox=\"0 0 400 100\"><title>canary</title><g class=\"data\"></g><g class=\"labels\">"
      "<text x=\"10\" y=\"20\" font-size=\"11\">first label</text><text x=\"40\" y=\"24\" font-size=\"11\">second</text>"
      "<text x=\"380\" y=\"60\" font-size=\"11\">leaves the plot</text></g></svg></body></html>\n"));
  // The widths the page is read at: a wide screen (the body's 964 px maximum), and the text
  // widths of A4 and Letter pages (186 mm and 191.9 mm at 96 px/in) plus the screen body padding.
  const int widths[] = {1000, 735, 757};
  std::string harness = "<!DOCTYPE html><html><body><pre id=\"result\">not run</pre>\n";
  for (const auto& [name, file] : pages)
    for (int w : widths)
      harness += fmt::format("<iframe data-name=\"{}@{}\" src=\"{}\" style=\"width:{}px;height:300px\"></iframe>\n", name,
                             w, rig::reports::file_url(file), w);
  harness += std::string("<script>") + kOverlapScript + "</script></body></html>\n";
  const auto harness_path = write("harness.html", harness);
  // One browser for every page and width.
  const auto r = rig::reports::run_chromium(
      exe_, {"--allow-file-access-from-files", "--enable-logging=stderr", "--v=0", "--dump-dom"},
      rig::reports::file_url(harness_path));
  ASSERT_FALSE(r.timed_out);
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  EXPECT_FALSE(has(r.stderr_text, "Uncaught")) << r.stderr_text;
  std::smatch m;
  ASSERT_TRUE(std::regex_search(r.stdout_text, m, std::regex("<pre id=\"result\">([^<]*)</pre>"))) << r.stdout_text.substr(0, 500);
  // The DOM dump escapes the text: undo &quot; &lt; &gt; &amp; (the last last).
  std::string json = m[1];
  json = std::regex_replace(json, std::regex("&quot;"), "\"");
  json = std::regex_replace(json, std::regex("&lt;"), "<");
  json = std::regex_replace(json, std::regex("&gt;"), ">");
  json = std::regex_replace(json, std::regex("&amp;"), "&");
  const auto result = nlohmann::json::parse(json, nullptr, false);
  ASSERT_TRUE(result.is_object()) << json;
  std::size_t plots = 0;
  for (const auto& [name, file] : pages)
    for (int w : widths) {
      const std::string key = fmt::format("{}@{}", name, w);
      ASSERT_TRUE(result["pages"].contains(key)) << key;
      const std::size_t n = result["pages"][key].get<std::size_t>();
      EXPECT_EQ(n, svgs_of(slurp(file)).size()) << key;
      plots += n;
    }
  EXPECT_GE(plots, 3u * 40u);
  std::set<std::string> canary;
  for (const auto& p : result["problems"]) {
    const std::string problem = p.get<std::string>();
    if (problem.rfind("canary@", 0) == 0) canary.insert(problem.substr(problem.find(' ') + 1));
    else ADD_FAILURE() << problem;
  }
  const std::set<std::string> want = {"plot 1 \"canary\": \"first label\" overlaps \"second\" by",
                                      "plot 1 \"canary\": text \"leaves the plot\" leaves the plot",
                                      "plot 1 \"canary\": empty"};
  std::set<std::string> got;
  for (const auto& c : canary) got.insert(c.substr(0, c.find(" by ") == std::string::npos ? c.size() : c.find(" by ") + 3));
  EXPECT_EQ(got, want) << "the check missed what the canary page puts wrong";
}

TEST_F(Browser, PdfHasRunningHeaderPageNumbersUnitsAndSearchableText) {
  for (const auto& [name, paper, size] : {std::tuple<std::string, std::string, std::string>{"paper", "a4", "x 841.92 pts (A4)"},
                                          std::tuple<std::string, std::string, std::string>{"rate-fidelity", "letter", "612 x 792 pts (letter)"}}) {
    SCOPED_TRACE(name);
    const auto html = (*out_ / (name + "-pdf.html")).string(), pdf = (*out_ / (name + ".pdf")).string();
    ASSERT_EQ(shell(fmt::format("'{}' report {} --db '{}' --out '{}' --pdf '{}' --paper {} >/dev/null", RIG_EXE, id(name),
                                fx::results_db().string(), html, pdf, paper)),
              0);
    const auto info_txt = (*out_ / (name + ".info")).string(), text_txt = (*out_ / (name + ".txt")).string();
    ASSERT_EQ(shell(fmt::format("pdfinfo '{}' > '{}'", pdf, info_txt)), 0);
    std::smatch m;
    const std::string info = slurp(info_txt);
    ASSERT_TRUE(std::regex_search(info, m, std::regex("Pages:\\s+([0-9]+)")));
    const int pages = std::stoi(m[1]);
    EXPECT_GE(pages, 2);
    EXPECT_LE(pages, 14);
    EXPECT_TRUE(has(info, size)) << info;
    ASSERT_EQ(shell(fmt::format("pdftotext -layout '{}' '{}'", pdf, text_txt)), 0);
    const std::string text = slurp(text_txt);
    // Every page: "page X of Y" and the running header with run, scenario and DUT.
    for (int p = 1; p <= pages; ++p) EXPECT_TRUE(has(text, fmt::format("page {} of {}", p, pages))) << p;
    EXPECT_EQ(count(text, fmt::format("Run {} \u00B7 {} \u00B7 DUT ", id(name), name)), static_cast<std::size_t>(pages));
    const RunView v = view(name);
    EXPECT_TRUE(has(text, "DUT serial"));
    EXPECT_EQ(count(text, fmt::format("DUT {}", v.identity.dut_serial.empty() ? "\u2014" : v.identity.dut_serial)),
              static_cast<std::size_t>(pages));
    // Every criterion with its unit on its line of the table.
    std::istringstream lines(text);
    std::vector<std::string> all;
    for (std::string line; std::getline(lines, line);) all.push_back(line);
    for (const auto& c : v.criteria) {
      const bool found = std::any_of(all.begin(), all.end(), [&](const std::string& l) {
        return has(l, c.metric) && has(l, rig::reports::html::number(c.value)) && has(l, " " + c.unit + " ");
      });
      EXPECT_TRUE(found) << c.metric << " with its value and unit " << c.unit;
    }
    for (const char* s : {"PASSED", "Tested by", "Reviewed by", "Signature", "Board CPU cycles per sample"})
      EXPECT_TRUE(has(text, s)) << s;
    // Plot text is text in the PDF (selectable, searchable), not an image.
    EXPECT_TRUE(has(text, "Board output minus the host's double-precision reference"));
    EXPECT_TRUE(has(text, "time (s)"));
  }
}

}  // namespace
