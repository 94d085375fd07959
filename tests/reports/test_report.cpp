// Reports rendered from a real results database (written through rig::db with synthetic but
// realistic streams: the paper's ARMA(2,1) drift around its 2.4899 bias, a first-order filtered
// version as the board output, the host reference a hair away), then checked as a person sees
// them: headless Chromium loads each page (screenshot + console log, DOM after load), the PDF is
// read back with poppler's pdfinfo/pdftotext, and the real `rig report` command is run.
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/core.h>
#include <gtest/gtest.h>
#include <zlib.h>

#include "reports/chromium.hpp"
#include "reports/report.hpp"
#include "reports/svg.hpp"
#include "rig/db/results_db.hpp"

namespace fs = std::filesystem;
using namespace rig::db;
using rig::reports::find_chromium;

namespace {

const char* kPaperToml =
    "name = \"paper\"\n[source]\nkind = \"synth\"\nmodel = \"paper\"\nsamples = 20000\nrate_hz = 100.0\n"
    "bias = 2.4899          # the paper's mean\n[acceptance]\nvariance_reduction_min = 10.0\n";
const char* kRateToml =
    "name = \"rate-fidelity\"\n[source]\nkind = \"synth\"\nrate_hz = 100.0\nbias = 2.4899\n"
    "[[signals]]\nkind = \"step\"\nstart_s = 50.0\namplitude = 0.05\n";
const char* kEvilName = "<script>alert(1)</script>";

struct Streams {
  std::vector<double> raw, board, ref;
};

// Paper model drift x_t = 1.023 x_{t-1} - 0.042 x_{t-2} + a_t - 0.997 a_{t-1} plus the bias and
// an optional step; the board is an exponential smoother of it (a stand-in for the Kalman output).
Streams make_streams(std::size_t n, std::uint64_t seed, double step_at = -1.0) {
  std::mt19937_64 gen(seed);
  std::normal_distribution<double> a_dist(0.0, 0.0257);
  Streams s;
  s.raw.resize(n);
  s.board.resize(n);
  s.ref.resize(n);
  double x1 = 0, x2 = 0, a1 = 0, f = 2.4899;
  for (std::size_t i = 0; i < n; ++i) {
    const double a = a_dist(gen);
    const double x = 1.023 * x1 - 0.042 * x2 + a - 0.997 * a1;
    x2 = x1;
    x1 = x;
    a1 = a;
    const double signal = step_at >= 0 && static_cast<double>(i) >= step_at ? 0.05 : 0.0;
    s.raw[i] = 2.4899 + x + signal;
    f += 0.05 * (s.raw[i] - f);
    s.board[i] = static_cast<double>(static_cast<float>(f));
    s.ref[i] = f;
  }
  return s;
}

Metric metric(std::string name, double value, std::string unit, nlohmann::json detail = nullptr) {
  Metric m;
  m.name = std::move(name);
  m.value = value;
  m.unit = std::move(unit);
  m.detail = std::move(detail);
  return m;
}

CriterionRecord criterion(std::string metric, std::string cmp, std::optional<double> lower, std::optional<double> upper,
                          double value, std::string unit) {
  CriterionRecord c;
  c.metric = std::move(metric);
  c.comparison = std::move(cmp);
  c.lower = lower;
  c.upper = upper;
  c.value = value;
  c.unit = std::move(unit);
  c.pass = (!lower || value >= *lower) && (!upper || value <= *upper);
  return c;
}

double mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}
double var(const std::vector<double>& v) {
  const double m = mean(v);
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return s / static_cast<double>(v.size() - 1);
}

std::int64_t add_run(ResultsDb& db, const std::string& scenario, const std::string& content, const Streams& s,
                     double vr, RunStatus status, const std::string& reason, const std::string& float_format = "c3x",
                     bool rate = false) {
  const auto sc = db.upsert_scenario(scenario, "scenarios/" + scenario + ".toml", content);
  const auto board = db.upsert_board({0x33, (1u << 16) | 2u, float_format});
  RunInfo info;
  info.scenario_ref = sc;
  info.board_ref = board;
  info.operator_name = "tester";
  info.rig_version = "0.1.0+test";
  info.port = "emu";
  info.seed = 20070601;
  const auto id = db.begin_run(info);
  RunResult r;
  r.status = status;
  r.reason = reason;
  r.sample_count = static_cast<std::int64_t>(s.raw.size());
  r.signal_unit = "deg/s";
  auto& ms = r.metrics;
  ms.push_back(metric("variance_reduction", vr, "1", {{"ci", {vr * 0.9, vr * 1.1}}, {"confidence", 0.95}}));
  ms.push_back(metric("mean_shift_abs", 1.2e-5, "deg/s"));
  ms.push_back(metric("raw_mean", mean(s.raw), "deg/s"));
  ms.push_back(metric("raw_variance", var(s.raw), "(deg/s)^2"));
  ms.push_back(metric("raw_covariance", 3.1e-7, "(deg/s)^2"));
  ms.push_back(metric("filtered_mean", mean(s.board), "deg/s"));
  ms.push_back(metric("filtered_variance", var(s.board), "(deg/s)^2"));
  ms.push_back(metric("filtered_covariance", 1.7e-9, "(deg/s)^2"));
  ms.push_back(metric("model_loglik", std::nan(""), "nats"));
  r.criteria.push_back(criterion("variance_reduction", ">=", 10.0, std::nullopt, vr, "1"));
  r.criteria.push_back(criterion("mean_shift_abs", "<=", std::nullopt, 5e-5, 1.2e-5, "deg/s"));
  if (rate) {
    ms.push_back(metric("tracking_delay_s", 0.2, "s"));
    r.criteria.push_back(criterion("tracking_delay_s", "<=", std::nullopt, 0.5, 0.2, "s"));
  }
  r.streams = {Stream::from_doubles(StreamKind::kRaw, 100.0, s.raw),
               Stream::from_doubles(StreamKind::kBoard, 100.0, s.board, StreamEncoding::kF32),
               Stream::from_doubles(StreamKind::kReference, 100.0, s.ref)};
  r.link_stats = {{"frames_sent", 157}, {"crc_errors", 0}, {"note", "<i>from board</i>"}};
  db.finish_run(id, r);
  return id;
}

// A run judged only on a two-sided gain criterion (and the reference deviation).
std::int64_t add_gain_run(ResultsDb& db, double gain) {
  const auto sc = db.upsert_scenario("gain", "scenarios/gain.toml", "name = \"gain\"\n");
  RunInfo info;
  info.scenario_ref = sc;
  const auto id = db.begin_run(info);
  RunResult r;
  r.metrics = {metric("tracking_gain", gain, "1"), metric("max_reference_deviation", 2.4e-7, "deg/s")};
  r.criteria = {criterion("tracking_gain", "within", 0.995, 1.1, gain, "1"),
                criterion("max_reference_deviation", "<=", std::nullopt, 1e-5, 2.4e-7, "deg/s")};
  r.status = r.criteria[0].pass ? RunStatus::kPassed : RunStatus::kFailed;
  r.reason = r.criteria[0].pass ? "" : fmt::format("tracking_gain = {}, limit within [0.995, 1.1]", gain);
  db.finish_run(id, r);
  return id;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

struct Png {
  std::uint32_t width = 0, height = 0;
  std::size_t non_white = 0;
  bool ok = false;
};

// Minimal PNG reader for Chromium's screenshots (8-bit RGB/RGBA, not interlaced): IHDR, IDAT
// inflated with zlib, the five scanline filters undone, then pixels that are not white counted.
Png decode_png(const std::string& data) {
  Png png;
  if (data.size() < 8 || data.compare(0, 8, "\x89PNG\r\n\x1a\n") != 0) return png;
  auto be32 = [&](std::size_t p) {
    return (std::uint32_t(std::uint8_t(data[p])) << 24) | (std::uint32_t(std::uint8_t(data[p + 1])) << 16) |
           (std::uint32_t(std::uint8_t(data[p + 2])) << 8) | std::uint32_t(std::uint8_t(data[p + 3]));
  };
  std::string idat;
  int bit_depth = 0, color_type = 0, interlace = 0;
  for (std::size_t p = 8; p + 8 <= data.size();) {
    const std::uint32_t len = be32(p);
    const std::string type = data.substr(p + 4, 4);
    if (p + 12 + len > data.size()) return png;
    if (type == "IHDR") {
      png.width = be32(p + 8);
      png.height = be32(p + 12);
      bit_depth = std::uint8_t(data[p + 16]);
      color_type = std::uint8_t(data[p + 17]);
      interlace = std::uint8_t(data[p + 20]);
    } else if (type == "IDAT") {
      idat += data.substr(p + 8, len);
    }
    p += 12 + len;
  }
  if (bit_depth != 8 || interlace != 0 || (color_type != 2 && color_type != 6)) return png;
  const std::size_t bpp = color_type == 6 ? 4 : 3, stride = png.width * bpp;
  std::vector<unsigned char> raw(png.height * (stride + 1));
  uLongf raw_len = raw.size();
  if (uncompress(raw.data(), &raw_len, reinterpret_cast<const Bytef*>(idat.data()), idat.size()) != Z_OK ||
      raw_len != raw.size())
    return png;
  std::vector<unsigned char> prev(stride, 0), cur(stride);
  for (std::uint32_t y = 0; y < png.height; ++y) {
    const unsigned char filter = raw[y * (stride + 1)];
    const unsigned char* line = &raw[y * (stride + 1) + 1];
    for (std::size_t i = 0; i < stride; ++i) {
      const int a = i >= bpp ? cur[i - bpp] : 0, b = prev[i], c = i >= bpp ? prev[i - bpp] : 0;
      int pred = 0;
      switch (filter) {
        case 0: pred = 0; break;
        case 1: pred = a; break;
        case 2: pred = b; break;
        case 3: pred = (a + b) / 2; break;
        case 4: {
          const int p = a + b - c, pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
          pred = pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
          break;
        }
        default: return png;
      }
      cur[i] = static_cast<unsigned char>(line[i] + pred);
    }
    for (std::size_t x = 0; x < png.width; ++x)
      if (cur[x * bpp] < 240 || cur[x * bpp + 1] < 240 || cur[x * bpp + 2] < 240) ++png.non_white;
    std::swap(prev, cur);
  }
  png.ok = true;
  return png;
}

std::size_t count(const std::string& s, const std::string& what) {
  std::size_t n = 0;
  for (auto p = s.find(what); p != std::string::npos; p = s.find(what, p + 1)) ++n;
  return n;
}

// Every <svg> of the page draws: its largest polyline/polygon has more than `min_points` points.
void expect_every_plot_draws(const std::string& html, std::size_t min_points) {
  std::size_t plots = 0;
  for (auto p = html.find("<svg"); p != std::string::npos; p = html.find("<svg", p + 1)) {
    const auto end = html.find("</svg>", p);
    ASSERT_NE(end, std::string::npos);
    const auto counts = rig::reports::svg_point_counts(std::string_view(html).substr(p, end - p));
    std::size_t best = 0;
    for (auto c : counts) best = std::max(best, c);
    EXPECT_GT(best, min_points) << "plot " << plots << " draws too little";
    ++plots;
  }
  EXPECT_GT(plots, 0u);
}

// No requests: no scripts, stylesheets, images, fonts or frames from anywhere; the only URL is
// the SVG namespace name.
void expect_self_contained(const std::string& html) {
  EXPECT_EQ(html.find("<script"), std::string::npos);
  EXPECT_EQ(html.find("<link"), std::string::npos);
  EXPECT_EQ(html.find("<img"), std::string::npos);
  EXPECT_EQ(html.find("<iframe"), std::string::npos);
  EXPECT_EQ(html.find("url(http"), std::string::npos);
  EXPECT_EQ(html.find("@import"), std::string::npos);
  std::string stripped = html;
  const std::string ns = "http://www.w3.org/2000/svg";
  for (auto p = stripped.find(ns); p != std::string::npos; p = stripped.find(ns)) stripped.erase(p, ns.size());
  EXPECT_EQ(stripped.find("http://"), std::string::npos);
  EXPECT_EQ(stripped.find("https://"), std::string::npos);
}

class ReportTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(fs::temp_directory_path() / fmt::format("rig-reports-test-{}", ::getpid()));
    fs::create_directories(*dir_);
    auto db = ResultsDb::open((*dir_ / "results.sqlite").string());
    const Streams s = make_streams(20000, 1);
    pass_run_ = add_run(db, "paper", kPaperToml, s, 18.1, RunStatus::kPassed, "");
    evil_run_ = add_run(db, kEvilName, std::string(kPaperToml) + "# </pre><script>alert(2)</script>\n", make_streams(4000, 2),
                        6.0, RunStatus::kFailed, "variance_reduction = 6, limit >= 10 <img src=x onerror=alert(3)>",
                        "<b>c3x</b>");
    rate_run_ = add_run(db, "rate-fidelity", kRateToml, make_streams(20000, 3, 5000.0), 15.0, RunStatus::kPassed, "",
                        "c3x", true);
    // A nightly series: variance reduction drifts down and crosses its limit at the 4th run.
    const double vrs[] = {19.0, 16.0, 12.5, 9.5, 11.0, 8.0};
    for (int i = 0; i < 6; ++i)
      trend_runs_.push_back(add_run(db, "nightly-paper", kPaperToml, make_streams(2000, 10 + i), vrs[i],
                                    vrs[i] >= 10 ? RunStatus::kPassed : RunStatus::kFailed,
                                    vrs[i] >= 10 ? "" : "variance_reduction below 10"));
    gain_runs_.push_back(add_gain_run(db, 1.02));
    gain_runs_.push_back(add_gain_run(db, 0.988278));  // below the lower side only
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    fs::remove_all(*dir_, ec);
    delete dir_;
  }
  static std::string db_path() { return (*dir_ / "results.sqlite").string(); }
  static std::string write(const std::string& name, const std::string& text) {
    const auto p = *dir_ / name;
    std::ofstream(p, std::ios::binary) << text;
    return p.string();
  }

  static fs::path* dir_;
  static std::int64_t pass_run_, evil_run_, rate_run_;
  static std::vector<std::int64_t> trend_runs_, gain_runs_;
};
fs::path* ReportTest::dir_ = nullptr;
std::int64_t ReportTest::pass_run_ = 0, ReportTest::evil_run_ = 0, ReportTest::rate_run_ = 0;
std::vector<std::int64_t> ReportTest::trend_runs_, ReportTest::gain_runs_;

TEST_F(ReportTest, RunReportHasVerdictMetadataCriteriaTable2AndSignature) {
  auto db = ResultsDb::open(db_path());
  const std::string html = rig::reports::render_run_report(db, pass_run_);
  expect_self_contained(html);
  EXPECT_NE(html.find("<div class=\"verdict passed\"><div class=\"word\">PASSED</div>"), std::string::npos);
  // The verdict comes before any table.
  EXPECT_LT(html.find("PASSED"), html.find("<table"));
  for (const char* s : {"id 0x33 (51), firmware 1.2", "<code>c3x</code>", "0.1.0+test", "tester", "Duration",
                        "scenarios/paper.toml", "bias = 2.4899", "Tested by", "Signature", "Paper (Table 2)",
                        "3.6743e-05", "3.2716e-07", "1.6352e-09", "[16.29, 19.91] (95%)",
                        "<code>variance_reduction</code>", "&gt;= 10", "<code>raw_variance</code>", "frames_sent",
                        "&lt;i&gt;from board&lt;/i&gt;", "not measured"})
    EXPECT_NE(html.find(s), std::string::npos) << s;
  // Two criteria rows, both PASS.
  EXPECT_EQ(count(html, "<td class=\"pass\">PASS</td>"), 2u);
  EXPECT_EQ(count(html, "class=\"fail\">FAIL"), 0u);
  // Plots: overview, excerpt, 2 histograms, Allan, board - reference.
  EXPECT_EQ(count(html, "<svg "), 6u);
  expect_every_plot_draws(html, 12);  // the Allan curve has one point per octave
  // The excerpt draws 500 samples exactly, per series.
  EXPECT_NE(html.find("samples 9750 to 10249, every sample drawn"), std::string::npos);
  EXPECT_NE(html.find("raw ARW N = "), std::string::npos);
  // Bias instability is read at the first flat minimum (docs/allan.md): this filtered curve never
  // levels off, so it has none and the plot must not claim one.
  EXPECT_EQ(html.find("filtered BI = "), std::string::npos);
}

TEST_F(ReportTest, Table2CarriesThePublishedFigures) {
  auto db = ResultsDb::open(db_path());
  const std::string html = rig::reports::render_run_report(db, pass_run_);
  // Table 2 as published, formatted {:.5g}.
  for (const char* s : {">2.4899<", ">3.2716e-07<", ">0.00066358<", ">1.6352e-09<", ">3.6743e-05<"})
    EXPECT_NE(html.find(s), std::string::npos) << s;
  // 6.6358e-4 / 3.6743e-5 = 18.06
  EXPECT_NE(html.find(">18.06<"), std::string::npos);
}

TEST_F(ReportTest, EveryStringFromTheDatabaseIsEscaped) {
  auto db = ResultsDb::open(db_path());
  const std::string html = rig::reports::render_run_report(db, evil_run_);
  expect_self_contained(html);
  EXPECT_NE(html.find("&lt;script&gt;alert(1)&lt;/script&gt;"), std::string::npos);
  EXPECT_NE(html.find("&lt;/pre&gt;&lt;script&gt;alert(2)&lt;/script&gt;"), std::string::npos);
  EXPECT_NE(html.find("&lt;img src=x onerror=alert(3)&gt;"), std::string::npos);
  EXPECT_NE(html.find("&lt;b&gt;c3x&lt;/b&gt;"), std::string::npos);
  EXPECT_EQ(html.find("<b>"), std::string::npos);
  EXPECT_NE(html.find("<div class=\"word\">FAILED</div>"), std::string::npos);
  EXPECT_EQ(count(html, "<td class=\"fail\">FAIL</td>"), 1u);
  const std::string trend = rig::reports::render_trend_report(db, {});
  EXPECT_EQ(trend.find("<script"), std::string::npos);
  EXPECT_NE(trend.find("&lt;script&gt;alert(1)&lt;/script&gt;"), std::string::npos);
}

TEST_F(ReportTest, RateScenarioAddsInputAgainstOutput) {
  auto db = ResultsDb::open(db_path());
  const std::string html = rig::reports::render_run_report(db, rate_run_);
  EXPECT_NE(html.find("Input rate against board output"), std::string::npos);
  EXPECT_NE(html.find("the scenario's [source] bias 2.4899"), std::string::npos);
  EXPECT_EQ(count(html, "<svg "), 7u);
  expect_every_plot_draws(html, 12);  // the Allan curve has one point per octave
}

TEST_F(ReportTest, MillionSampleRunIsDecimatedToEnvelopes) {
  const auto path = (*dir_ / "big.sqlite").string();
  std::int64_t id = 0;
  std::vector<double> raw;
  {
    auto db = ResultsDb::open(path);
    Streams s = make_streams(1000000, 99);
    s.raw[777777] = 9.0;  // a single spike must survive decimation
    raw = s.raw;
    id = add_run(db, "soak", kPaperToml, s, 18.0, RunStatus::kPassed, "");
  }
  auto db = ResultsDb::open(path);
  const std::string html = rig::reports::render_run_report(db, id);
  EXPECT_LT(html.size(), 2u * 1024 * 1024);  // not a million points
  EXPECT_NE(html.find("1000000 samples drawn as min/max envelopes"), std::string::npos);
  // The overview plot's raw envelope: one bucket per pixel column, 2 vertices each.
  const auto first_svg_end = html.find("</svg>");
  const auto counts = rig::reports::svg_point_counts(std::string_view(html).substr(0, first_svg_end));
  const std::size_t px = 900 - rig::reports::Plot::kLeft - rig::reports::Plot::kRight;
  ASSERT_GE(counts.size(), 2u);
  EXPECT_EQ(counts[0], 2 * px);
  // The spike (the data maximum, 9) sits 0.05 / 1.1 of the data height below the top: the y range
  // is the data range padded by 5 % on each side.
  const double spike_px = rig::reports::Plot::kTop + (320.0 - rig::reports::Plot::kTop - rig::reports::Plot::kBottom) * 0.05 / 1.1;
  EXPECT_NE(html.substr(0, first_svg_end).find(fmt::format(",{:.1f} ", spike_px)), std::string::npos) << spike_px;
  (void)raw;
}

TEST_F(ReportTest, TrendReportNamesTheFirstCrossing) {
  auto db = ResultsDb::open(db_path());
  RunFilter f;
  f.scenario = "nightly-paper";
  const std::string html = rig::reports::render_trend_report(db, f);
  expect_self_contained(html);
  EXPECT_NE(html.find("6 runs of scenario <code>nightly-paper</code>"), std::string::npos);
  // The 4th run (variance reduction 9.5) is the first below the limit.
  const std::string row = fmt::format(
      "<tr class=\"fail-row\"><td><code>nightly-paper</code></td><td><code>variance_reduction</code></td>"
      "<td class=\"num\">&gt;= 10</td><td class=\"num\">{}</td><td class=\"num\">4</td>",
      trend_runs_[3]);
  EXPECT_NE(html.find(row), std::string::npos);
  EXPECT_NE(html.find(fmt::format("first failure: run {}", trend_runs_[3])), std::string::npos);
  // Two criteria -> two plots, markers coloured per verdict: 4 green, 2 red on the first.
  EXPECT_EQ(count(html, "<svg "), 2u);
  EXPECT_EQ(count(html, "fill=\"#d62728\" stroke=\"#ffffff\""), 2u);
  EXPECT_EQ(count(html, "fill=\"#2ca02c\" stroke=\"#ffffff\""), 4u + 6u);
  EXPECT_NE(html.find("limit &gt;= 10"), std::string::npos);
}

TEST_F(ReportTest, TwoSidedCriterionFailingOneSideFailsBannerTableAndTrend) {
  auto db = ResultsDb::open(db_path());
  const std::string html = rig::reports::render_run_report(db, gain_runs_[1]);
  EXPECT_NE(html.find("<div class=\"word\">FAILED</div>"), std::string::npos);
  EXPECT_NE(html.find("1 of 2 acceptance criteria passed"), std::string::npos);
  EXPECT_NE(html.find("<td class=\"num\">within [0.995, 1.1]</td><td class=\"num\"></td><td class=\"fail\">FAIL</td>"),
            std::string::npos);
  EXPECT_EQ(count(html, "<td class=\"pass\">PASS</td>"), 1u);
  RunFilter f;
  f.scenario = "gain";
  const std::string trend = rig::reports::render_trend_report(db, f);
  const std::string row = fmt::format(
      "<tr class=\"fail-row\"><td><code>gain</code></td><td><code>tracking_gain</code></td>"
      "<td class=\"num\">within [0.995, 1.1]</td><td class=\"num\">{}</td><td class=\"num\">2</td>",
      gain_runs_[1]);
  EXPECT_NE(trend.find(row), std::string::npos) << "no first crossing of the two-sided criterion";
  // The gain's plot draws both limits.
  EXPECT_NE(trend.find("limit &gt;= 0.995"), std::string::npos);
  EXPECT_NE(trend.find("limit &lt;= 1.1"), std::string::npos);
}

// ---- as a person sees it: headless Chromium ----

class BrowserTest : public ReportTest {
 protected:
  void SetUp() override {
    auto exe = find_chromium();
    if (!exe) GTEST_SKIP() << "chromium not installed (scripts/setup.sh installs it): browser checks skipped";
    exe_ = *exe;
  }
  // Loads the page, screenshots it, and checks the console and the pixels.
  void check_in_browser(const std::string& html_path, const std::string& png_name) {
    const auto png_path = (*dir_ / png_name).string();
    const std::string log = rig::reports::render_screenshot(html_path, png_path, 1200, 3000);
    EXPECT_EQ(log.find("Uncaught"), std::string::npos) << log;
    EXPECT_EQ(log.find("ERROR:CONSOLE"), std::string::npos) << log;
    EXPECT_EQ(log.find(":CONSOLE("), std::string::npos) << log;  // any console message at all
    const Png png = decode_png(slurp(png_path));
    ASSERT_TRUE(png.ok) << "screenshot is not a decodable PNG";
    EXPECT_EQ(png.width, 1200u);
    EXPECT_EQ(png.height, 3000u);
    // Text, tables, verdict banner and plots: well over 2 % of the page is not white.
    EXPECT_GT(static_cast<double>(png.non_white), 0.02 * png.width * png.height);
    // RIG_REPORT_ARTIFACTS=<dir> keeps the page and its screenshot (docs/img/report.png comes from here).
    if (const char* keep = std::getenv("RIG_REPORT_ARTIFACTS"); keep && *keep) {
      std::error_code ec;
      fs::create_directories(keep, ec);
      fs::copy_file(html_path, fs::path(keep) / fs::path(html_path).filename(), fs::copy_options::overwrite_existing, ec);
      fs::copy_file(png_path, fs::path(keep) / png_name, fs::copy_options::overwrite_existing, ec);
    }
  }
  std::string exe_;
};

TEST_F(BrowserTest, RunReportRendersWithoutConsoleErrorsAndWithPlots) {
  auto db = ResultsDb::open(db_path());
  check_in_browser(write("run.html", rig::reports::render_run_report(db, pass_run_)), "run.png");
  const auto html_path = write("evil.html", rig::reports::render_run_report(db, evil_run_));
  // The DOM after load: the escaped name is text, no script element appeared, every plot is there.
  const auto r = rig::reports::run_chromium(exe_, {"--dump-dom"}, rig::reports::file_url(html_path));
  ASSERT_FALSE(r.timed_out);
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  EXPECT_EQ(r.stdout_text.find("<script"), std::string::npos);
  EXPECT_NE(r.stdout_text.find("&lt;script&gt;alert(1)&lt;/script&gt;"), std::string::npos);
  EXPECT_EQ(count(r.stdout_text, "<svg "), 6u);
  EXPECT_NE(r.stdout_text.find("FAILED"), std::string::npos);
  EXPECT_NE(r.stdout_text.find("variance_reduction"), std::string::npos);
}

TEST_F(BrowserTest, TrendReportRenders) {
  auto db = ResultsDb::open(db_path());
  check_in_browser(write("trend.html", rig::reports::render_trend_report(db, {})), "trend.png");
}

int run_shell(const std::string& cmd) {
  const int st = std::system(cmd.c_str());
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

TEST_F(BrowserTest, PdfThroughTheRigCommand) {
  const auto html = (*dir_ / "cli.html").string(), pdf = (*dir_ / "cli.pdf").string();
  ASSERT_EQ(run_shell(fmt::format("'{}' report {} --db '{}' --out '{}' --pdf '{}' >/dev/null", RIG_EXE, pass_run_,
                                  db_path(), html, pdf)),
            0);
  const auto info_txt = (*dir_ / "pdfinfo.txt").string(), text_txt = (*dir_ / "pdf.txt").string();
  ASSERT_EQ(run_shell(fmt::format("pdfinfo '{}' > '{}'", pdf, info_txt)), 0);
  std::smatch m;
  const std::string info = slurp(info_txt);
  ASSERT_TRUE(std::regex_search(info, m, std::regex("Pages:\\s+([0-9]+)")));
  EXPECT_GE(std::stoi(m[1]), 2);
  EXPECT_LE(std::stoi(m[1]), 12);
  EXPECT_NE(info.find("(A4)"), std::string::npos) << "not A4: " << info;
  ASSERT_EQ(run_shell(fmt::format("pdftotext -layout '{}' '{}'", pdf, text_txt)), 0);
  const std::string text = slurp(text_txt);
  for (const char* s : {"PASSED", "variance_reduction", "Paper (Table 2)", "Tested by", "Signature", "Allan deviation"})
    EXPECT_NE(text.find(s), std::string::npos) << s;
}

// ---- the command's errors: exit 2, clear message, no database created ----

TEST_F(ReportTest, CommandErrors) {
  const auto err = (*dir_ / "err.txt").string();
  const auto missing = (*dir_ / "missing.sqlite").string();
  EXPECT_EQ(run_shell(fmt::format("'{}' report 1 --db '{}' --out '{}' 2>'{}'", RIG_EXE, missing,
                                  (*dir_ / "x.html").string(), err)),
            2);
  EXPECT_NE(slurp(err).find("no such results database"), std::string::npos) << slurp(err);
  EXPECT_FALSE(fs::exists(missing));
  EXPECT_EQ(run_shell(fmt::format("'{}' report 999 --db '{}' --out '{}' 2>'{}'", RIG_EXE, db_path(),
                                  (*dir_ / "x.html").string(), err)),
            2);
  EXPECT_NE(slurp(err).find("run 999: no such run"), std::string::npos) << slurp(err);
  EXPECT_FALSE(fs::exists(*dir_ / "x.html"));
  EXPECT_EQ(run_shell(fmt::format("'{}' report --trend --db '{}' --since yesterday --out '{}' 2>'{}'", RIG_EXE,
                                  db_path(), (*dir_ / "x.html").string(), err)),
            2);
  const auto trend = (*dir_ / "t.html").string();
  EXPECT_EQ(run_shell(fmt::format("'{}' report --trend --scenario nightly-paper --db '{}' --out '{}' >/dev/null",
                                  RIG_EXE, db_path(), trend)),
            0);
  EXPECT_NE(slurp(trend).find("First limit crossings"), std::string::npos);
}

}  // namespace
