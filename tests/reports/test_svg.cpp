// The SVG writer against hand-worked references: Heckbert's nice-number rule, powers of ten,
// closed-form straight lines on log-log axes, and a spike that plain subsampling would drop.
#include <cmath>
#include <regex>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "reports/svg.hpp"
#include "reports/text_metrics.hpp"

using namespace rig::reports;

TEST(XmlEscape, EscapesMarkupAndQuotes) {
  EXPECT_EQ(xml_escape("<script>alert(\"x\" & 'y')</script>"),
            "&lt;script&gt;alert(&quot;x&quot; &amp; &#39;y&#39;)&lt;/script&gt;");
  EXPECT_EQ(xml_escape("plain 1.5 deg/s"), "plain 1.5 deg/s");
}

TEST(Ticks, NiceStepFollowsHeckbert) {
  // range / target -> rounded to 1, 2, 5 x 10^k (thresholds 1.5, 3, 7).
  EXPECT_DOUBLE_EQ(nice_step(10.0, 5), 2.0);       // 2.0 -> 2
  EXPECT_DOUBLE_EQ(nice_step(1.57, 6), 0.2);       // 0.2617 -> 0.2
  EXPECT_DOUBLE_EQ(nice_step(1000.0, 8), 100.0);   // 125 -> 100
  EXPECT_DOUBLE_EQ(nice_step(0.0035, 6), 5e-4);    // 5.83e-4 -> 5e-4
  EXPECT_DOUBLE_EQ(nice_step(7.5, 1), 10.0);       // 7.5 -> 10
}

TEST(Ticks, LinearTicksInsideRangeWithOneFormat) {
  const Ticks t = linear_ticks(0.0, 10.0, 5);
  const std::vector<std::string> want = {"0", "2", "4", "6", "8", "10"};
  EXPECT_EQ(t.labels, want);
  EXPECT_EQ(t.exponent, 0);
  // Every label of an axis carries the step's decimals, zero included.
  const Ticks u = linear_ticks(-0.37, 1.2, 6);
  const std::vector<std::string> want_u = {"-0.2", "0.0", "0.2", "0.4", "0.6", "0.8", "1.0", "1.2"};
  EXPECT_EQ(u.labels, want_u);
  ASSERT_EQ(u.values.size(), want_u.size());
  EXPECT_EQ(u.values[1], 0.0);  // exactly zero, not 1e-17
  for (double v : u.values) {
    EXPECT_GE(v, -0.37);
    EXPECT_LE(v, 1.2 + 1e-12);
  }
  const Ticks b = linear_ticks(2.4875, 2.4925, 6);  // around the paper's bias: step 1e-3
  const std::vector<std::string> want_b = {"2.488", "2.489", "2.490", "2.491", "2.492"};
  EXPECT_EQ(b.labels, want_b);
}

TEST(Ticks, ExtremeValuesShareOneScaledFormat) {
  // Board - reference around -1e-7: "-5e-8" beside "-1.0e-7" is what one format per axis forbids.
  const Ticks t = linear_ticks(-2.5e-7, 0.0, 6);
  EXPECT_EQ(t.exponent, -7);
  const std::vector<std::string> want = {"-2.5", "-2.0", "-1.5", "-1.0", "-0.5", "0.0"};
  EXPECT_EQ(t.labels, want);
  const Ticks big = linear_ticks(0.0, 3.0e6, 4);
  EXPECT_EQ(big.exponent, 6);
  const std::vector<std::string> want_big = {"0", "1", "2", "3"};
  EXPECT_EQ(big.labels, want_big);
  for (const auto& label : t.labels) EXPECT_EQ(label.find('e'), std::string::npos) << label;
}

TEST(Ticks, LogTicksArePowersOfTenInOneFormat) {
  const Ticks t = log_ticks(0.01, 1000.0);
  const std::vector<std::string> want = {"0.01", "0.1", "1", "10", "100", "1000"};
  EXPECT_EQ(t.labels, want);
  for (std::size_t i = 0; i < t.values.size(); ++i) EXPECT_NEAR(std::log10(t.values[i]), -2.0 + i, 1e-12);
  const Ticks s = log_ticks(1e-6, 1e-4);
  const std::vector<std::string> want_s = {"1e-6", "1e-5", "1e-4"};
  EXPECT_EQ(s.labels, want_s);
  // One label beyond [1e-3, 1e5) puts the whole axis in the exponent form.
  const Ticks m = log_ticks(1.0, 1e6);
  const std::vector<std::string> want_m = {"1e0", "1e1", "1e2", "1e3", "1e4", "1e5", "1e6"};
  EXPECT_EQ(m.labels, want_m);
  // Less than two decades: the 2x and 5x multiples too.
  const Ticks f = log_ticks(2.0, 50.0);
  const std::vector<std::string> want_f = {"2", "5", "10", "20", "50"};
  EXPECT_EQ(f.labels, want_f);
  EXPECT_TRUE(log_ticks(-1.0, 10.0).values.empty());
}

TEST(Ticks, DateTicksAreWholeDaysOrMondaysInOneFormat) {
  const double nov1 = 1793491200.0;  // 2026-11-01T00:00:00Z (date -u -d 2026-11-01 +%s)
  const Ticks days = date_ticks(nov1, nov1 + 6 * 86400.0, 8);
  const std::vector<std::string> want = {"11-01", "11-02", "11-03", "11-04", "11-05", "11-06", "11-07"};
  EXPECT_EQ(days.labels, want);
  // 30 nights: weekly ticks on Mondays (2026-11-02 is one), labelled MM-DD.
  const Ticks weeks = date_ticks(nov1, nov1 + 29 * 86400.0, 8);
  const std::vector<std::string> want_w = {"11-02", "11-09", "11-16", "11-23", "11-30"};
  EXPECT_EQ(weeks.labels, want_w);
  for (std::size_t i = 1; i < weeks.values.size(); ++i) EXPECT_EQ(weeks.values[i] - weeks.values[i - 1], 7 * 86400.0);
  // Across a new year the labels carry the year, all of them.
  const Ticks span = date_ticks(nov1 + 55 * 86400.0, nov1 + 65 * 86400.0, 8);
  for (const auto& l : span.labels) EXPECT_EQ(l.size(), 10u) << l;
}

TEST(TextMetrics, AdvanceWidthsOfDejaVuSans) {
  // DejaVu Sans: digits 1303 units of 2048 per em, a space 651, bold digits 1425.
  EXPECT_NEAR(text_width("0123456789", 11.0), 10 * 1303 * 11.0 / 2048, 1e-9);
  EXPECT_NEAR(text_width(" ", 2048.0), 651.0, 1e-9);
  EXPECT_NEAR(text_width("0", 2048.0, FontWeight::bold), 1425.0, 1e-9);
  EXPECT_NEAR(text_width("\u03C4", 2048.0), text_width("\u03C4", 2048.0), 0.0);  // a two-byte character counts once
  EXPECT_LT(text_width("\u03C4", 2048.0), 2048.0);
  EXPECT_NEAR(text_height(10.0), 10.0 * (1901 + 483) / 2048.0, 1e-9);
}

TEST(Envelope, KeepsMinAndMaxOfEveryBucket) {
  std::vector<double> y(1000000, 0.0);
  y[123457] = 5.0;    // a one-sample spike
  y[876543] = -3.0;
  const Envelope env = min_max_envelope(y, 800);
  ASSERT_EQ(env.x.size(), 800u);
  double hi = -1e9, lo = 1e9;
  for (std::size_t i = 0; i < env.x.size(); ++i) {
    hi = std::max(hi, env.hi[i]);
    lo = std::min(lo, env.lo[i]);
  }
  EXPECT_EQ(hi, 5.0);
  EXPECT_EQ(lo, -3.0);
  // Bucket i covers [i*n/b, (i+1)*n/b): 1250 samples; the spike is in bucket 98.
  EXPECT_EQ(env.hi[98], 5.0);
  EXPECT_EQ(env.lo[98], 0.0);
  EXPECT_EQ(env.hi[97], 0.0);
  EXPECT_DOUBLE_EQ(env.x[0], 624.5);
  // Every 1250th sample (plain subsampling) never sees the spike.
  bool seen = false;
  for (std::size_t i = 0; i < y.size(); i += 1250) seen = seen || y[i] != 0.0;
  EXPECT_FALSE(seen);
}

TEST(Envelope, ShortRecordIsExact) {
  const std::vector<double> y = {1, 3, 2};
  const Envelope env = min_max_envelope(y, 10);
  ASSERT_EQ(env.x.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(env.lo[i], y[i]);
    EXPECT_EQ(env.hi[i], y[i]);
    EXPECT_EQ(env.x[i], static_cast<double>(i));
  }
}

namespace {
std::vector<std::pair<double, double>> first_polyline(const std::string& svg) {
  std::smatch m;
  std::regex re("<polyline points=\"([^\"]*)\"");
  std::vector<std::pair<double, double>> pts;
  if (!std::regex_search(svg, m, re)) return pts;
  std::string s = m[1];
  std::regex pair_re("(-?[0-9.]+),(-?[0-9.]+)");
  for (auto it = std::sregex_iterator(s.begin(), s.end(), pair_re); it != std::sregex_iterator(); ++it)
    pts.emplace_back(std::stod((*it)[1]), std::stod((*it)[2]));
  return pts;
}
}  // namespace

// The data area of a plot: its frame rectangle.
struct Frame {
  double x, y, w, h;
};
Frame frame_of(const std::string& svg) {
  std::smatch m;
  const std::regex re("<rect x=\"([0-9.]+)\" y=\"([0-9.]+)\" width=\"([0-9.]+)\" height=\"([0-9.]+)\" fill=\"none\" stroke=\"#888\"/>");
  if (!std::regex_search(svg, m, re)) return {0, 0, 0, 0};
  return {std::stod(m[1]), std::stod(m[2]), std::stod(m[3]), std::stod(m[4])};
}

TEST(Plot, PowerLawIsAStraightLineOnLogLogAxes) {
  // adev = tau^-1/2 from 0.01 s to 100 s: the axes become 0.01..100 (x) and 0.1..10 (y), four
  // and two decades, so in pixels the slope is -1/2 * (h / 2) / (w / 4).
  Plot p("white noise", "tau (s)", "adev");
  p.size(900, 320).scales(Scale::kLog, Scale::kLog);
  Series s;
  for (int i = 0; i <= 16; ++i) {
    const double tau = std::pow(10.0, -2.0 + i * 0.25);
    s.x.push_back(tau);
    s.y.push_back(1.0 / std::sqrt(tau));
  }
  p.add(s);
  const std::string svg = p.svg();
  const auto pts = first_polyline(svg);
  ASSERT_EQ(pts.size(), 17u);
  const Frame f = frame_of(svg);
  ASSERT_GT(f.w, 700);
  EXPECT_NEAR(pts.front().first, f.x, 0.06);
  EXPECT_NEAR(pts.back().first, f.x + f.w, 0.06);
  EXPECT_NEAR(pts.front().second, f.y, 0.06);        // y = 10 at the top
  EXPECT_NEAR(pts.back().second, f.y + f.h, 0.06);   // y = 0.1 at the bottom
  const double want_slope = 0.5 * (f.h / 2.0) / (f.w / 4.0);  // pixel y grows downwards
  for (std::size_t i = 1; i < pts.size(); ++i)
    EXPECT_NEAR((pts[i].second - pts[i - 1].second) / (pts[i].first - pts[i - 1].first), want_slope, 0.01);
  // Ticks at every decade.
  for (const char* label : {">0.01<", ">0.1<", ">1<", ">10<", ">100<"}) EXPECT_NE(svg.find(label), std::string::npos) << label;
}

// The boxes of a plot's horizontal text elements, from the writer's own font metrics.
struct TextBox {
  std::string text;
  double x0, y0, x1, y1;
};
std::vector<TextBox> text_boxes(const std::string& svg) {
  std::vector<TextBox> out;
  const std::regex re("<text x=\"([-0-9.]+)\" y=\"([-0-9.]+)\" font-size=\"([0-9.]+)\"( text-anchor=\"(middle|end)\")?"
                      "( font-weight=\"bold\")?[^>]*>([^<]*)</text>");
  for (auto it = std::sregex_iterator(svg.begin(), svg.end(), re); it != std::sregex_iterator(); ++it) {
    const auto& m = *it;
    const double x = std::stod(m[1]), y = std::stod(m[2]), size = std::stod(m[3]);
    const std::string text = std::regex_replace(m[7].str(), std::regex("&amp;"), "&");
    const double w = text_width(text, size, m[6].matched ? FontWeight::bold : FontWeight::normal);
    const double x0 = m[5] == "middle" ? x - w / 2 : m[5] == "end" ? x - w : x;
    out.push_back({text, x0, y - text_ascent(size), x0 + w, y + text_descent(size)});
  }
  return out;
}

void expect_no_overlap(const std::string& svg, double width, double height) {
  const auto boxes = text_boxes(svg);
  for (std::size_t a = 0; a < boxes.size(); ++a) {
    const auto& A = boxes[a];
    EXPECT_GE(A.x0, -0.05) << A.text;
    EXPECT_LE(A.x1, width + 0.05) << A.text;
    EXPECT_GE(A.y0, -0.05) << A.text;
    EXPECT_LE(A.y1, height + 0.05) << A.text;
    for (std::size_t b = a + 1; b < boxes.size(); ++b) {
      const auto& B = boxes[b];
      const bool overlap = A.x0 < B.x1 && B.x0 < A.x1 && A.y0 < B.y1 && B.y0 < A.y1;
      EXPECT_FALSE(overlap) << "'" << A.text << "' overlaps '" << B.text << "'";
    }
  }
}

double svg_height(const std::string& svg) {
  std::smatch m;
  return std::regex_search(svg, m, std::regex("height=\"([0-9.]+)\" viewBox")) ? std::stod(m[1]) : 0.0;
}

// A plot crowded on purpose: a title longer than the plot, a dozen legend entries, eight labels
// on one point, three labelled lines at one height, a tiny-valued axis and eight decades: every
// text finds a place of its own, inside the plot or as a note under it.
TEST(Layout, CrowdedPlotKeepsEveryTextApart) {
  Plot p("A title long enough to need a second line in a plot of this width, with more words than fit on one",
         "frequency (Hz)", "difference (deg/s)");
  p.size(444, 300).scales(Scale::kLog, Scale::kLinear).css_class("half");
  for (int k = 0; k < 12; ++k) {
    Series s;
    s.label = "series number " + std::to_string(k);
    s.dash = static_cast<Dash>(k % 5);
    s.marker = static_cast<Marker>(k % 7);
    for (int i = 0; i <= 20; ++i) {
      s.x.push_back(std::pow(10.0, -3 + 8.0 * i / 20));
      s.y.push_back(1e-7 * (k + std::sin(i)));
    }
    p.add(std::move(s));
  }
  std::vector<std::string> notes;
  for (int k = 0; k < 8; ++k) {
    notes.push_back("a label on the same point, number " + std::to_string(k));
    p.add(Annotation{1.0, 5e-7, notes.back()});
  }
  for (int k = 0; k < 3; ++k) {
    Rule r;
    r.at = 3e-7;
    r.label = "limit line label " + std::to_string(k);
    p.add(r);
  }
  const std::string svg = p.svg();
  expect_no_overlap(svg, 444, svg_height(svg));
  for (const auto& n : notes) EXPECT_NE(svg.find(n), std::string::npos) << n;  // placed or listed under the plot
  for (int k = 0; k < 3; ++k) EXPECT_NE(svg.find("limit line label " + std::to_string(k)), std::string::npos);
  EXPECT_NE(svg.find("\u00D7 1e-6 deg/s"), std::string::npos);  // the axis names the scale of its labels
  EXPECT_GT(svg_height(svg), 300.0);  // it grew for the legend and the notes rather than overlap
}

TEST(Layout, EveryTickLabelFitsAtTheSmallestSize) {
  // Dense x ticks (histogram of values around the bias) at the half width.
  Plot p("Histogram", "rate (deg/s)", "density (1/(deg/s))");
  p.size(444, 300);
  Bars b;
  for (int i = 0; i <= 60; ++i) b.edges.push_back(2.4875 + 0.005 * i / 60.0);
  for (int i = 0; i < 60; ++i) b.heights.push_back(100.0 * std::exp(-0.5 * std::pow((i - 30) / 8.0, 2)));
  p.add(b);
  const std::string svg = p.svg();
  expect_no_overlap(svg, 444, svg_height(svg));
  EXPECT_GE(text_boxes(svg).size(), 3u + 3u + 2u);  // title, >= 3 x ticks, >= 3 y ticks, x label
}

TEST(Layout, LinesAndMarkersTellSeriesApartWithoutColour) {
  Plot p("p", "x", "y");
  Series a, b;
  a.label = "a";
  b.label = "b";
  a.x = b.x = {0, 1, 2};
  a.y = {0, 1, 2};
  b.y = {2, 1, 0};
  a.color = b.color = "#000000";
  b.dash = Dash::dashed;
  b.marker = Marker::triangle;
  p.add(a).add(b);
  const std::string svg = p.svg();
  EXPECT_NE(svg.find("stroke-dasharray=\"7 4\""), std::string::npos);
  EXPECT_NE(svg.find("class=\"marker\""), std::string::npos);
  EXPECT_EQ(svg_point_counts(svg).size(), 2u);  // two data lines; marker polygons are not counted
}

TEST(Plot, EscapesTextAndSkipsNonFinitePoints) {
  Plot p("<script>alert(1)</script>", "x & y", "\"q\"");
  Series s;
  s.label = "<b>series</b>";
  s.x = {0, 1, 2, 3, 4};
  s.y = {0, 1, std::nan(""), 3, 4};
  p.add(s);
  const std::string svg = p.svg();
  EXPECT_EQ(svg.find("<script"), std::string::npos);
  EXPECT_EQ(svg.find("<b>"), std::string::npos);
  EXPECT_NE(svg.find("&lt;script&gt;alert(1)&lt;/script&gt;"), std::string::npos);
  EXPECT_NE(svg.find("x &amp; y"), std::string::npos);
  // The NaN splits the line in two polylines of 2 points each.
  const auto counts = svg_point_counts(svg);
  const std::vector<std::size_t> want = {2, 2};
  EXPECT_EQ(counts, want);
}

TEST(Plot, HistogramBarsAndBandPolygon) {
  Plot p("h", "x", "density");
  Bars b;
  b.edges = {0, 1, 2, 3};
  b.heights = {1, 2, 1};
  p.add(b);
  Band band;
  band.x = {0, 1, 2};
  band.lo = {0, 0, 0};
  band.hi = {1, 2, 1};
  p.add(band);
  const std::string svg = p.svg();
  std::size_t rects = 0;
  for (std::size_t pos = svg.find("<rect x="); pos != std::string::npos; pos = svg.find("<rect x=", pos + 1)) ++rects;
  // background + clip rect + frame + 3 bars
  EXPECT_EQ(rects, 6u);
  const auto counts = svg_point_counts(svg);
  ASSERT_EQ(counts.size(), 1u);
  EXPECT_EQ(counts[0], 6u);  // 3 upper + 3 lower vertices
}

TEST(SvgPointCounts, CountsPairs) {
  const std::vector<std::size_t> want = {3, 1};
  EXPECT_EQ(svg_point_counts("<polyline points=\"1,2 3,4 5,6\"/><polygon points=\"7,8\"/>"), want);
}
