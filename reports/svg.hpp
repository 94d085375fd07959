// A small SVG plot writer for the reports: line plots on linear, log or date axes, legends, min/max
// envelopes for long records, histogram bars, reference lines (limits, budgets, -3 dB) and
// labelled points. Output is a standalone <svg> element (no scripts, no external references)
// meant to be inlined into HTML. Why our own writer and not a library: docs/reports.md.
//
// Layout cannot collide: every text element (title, legend, tick labels, axis labels, line
// labels, annotations) is measured with the plot font's own advance widths (text_metrics.hpp)
// and placed in a box no other text box touches. Title and legend rows sit above the data area,
// tick labels are thinned until neighbours keep a gap, line labels and annotations search for a
// free place inside the data area and otherwise become a numbered note under the plot. Series
// differ by dash pattern and marker shape as well as colour. Layout rules: docs/reports.md.
#pragma once

#include <cstddef>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "rig/support/text.hpp"

namespace rig::reports {

// Text and attribute values (HTML and SVG alike): rig/support/text.hpp's, the one JUnit uses too.
using rig::xml_escape;

// Tick positions and their labels; every label of an axis has one format. When the values are
// very small or large, the labels are the values divided by 10^exponent and the axis label says
// "x 1e<exponent>" (`exponent` 0: none).
struct Ticks {
  std::vector<double> values;
  std::vector<std::string> labels;
  int exponent = 0;
};

// "Nice" linear ticks (Heckbert, Graphics Gems I, 1990): step = 1, 2 or 5 times a power of ten,
// chosen so that about `target` ticks fall inside [lo, hi]; every tick lies in [lo, hi]. Labels
// share one fixed number of decimals (the step's), scaled by 10^exponent when the largest tick
// is below 1e-3 or at least 1e5 in magnitude.
Ticks linear_ticks(double lo, double hi, int target = 6);
double nice_step(double range, int target);
// Log ticks: every power of ten in [lo, hi] (lo > 0); when the range spans less than two decades,
// also the 2x and 5x multiples. Labels plain ("0.01", "1", "1000") when every tick is in
// [1e-3, 1e5), otherwise all in the form "1e-5", "2e-5".
Ticks log_ticks(double lo, double hi);
// Date ticks for x = seconds since 1970 (UTC): steps of hours, days, weeks or months chosen for
// about `target` ticks; labels "MM-DD" (or "MM-DD hh:mm" for sub-day steps), the year in the
// axis label.
Ticks date_ticks(double lo, double hi, int target = 8);

// Per-bucket min/max of y over `buckets` equal index ranges: drawing the band between lo and hi
// shows every excursion of a long record (spikes survive, unlike plain subsampling).
// x[i] is the centre index of bucket i. With buckets >= y.size() every sample is its own bucket.
struct Envelope {
  std::vector<double> x;
  std::vector<double> lo;
  std::vector<double> hi;
};
Envelope min_max_envelope(std::span<const double> y, std::size_t buckets);

enum class Scale { kLinear, kLog, kDate };
enum class Dash { solid, dashed, dotted, dash_dot, long_dash };
enum class Marker { none, circle, square, triangle, diamond, cross, open_circle };

struct Series {
  std::string label;          // empty: not in the legend
  std::string color = "#1f77b4";
  std::vector<double> x, y;
  Dash dash = Dash::solid;
  Marker marker = Marker::none;
  bool line = true;
  double width = 1.5;
  // Per point (optional): overrides `color` / `marker` for that point's marker.
  std::vector<std::string> marker_colors = {};
  std::vector<Marker> point_markers = {};
};

struct Band {                 // filled region between lo(x) and hi(x), e.g. a min/max envelope
  std::string label;
  std::string color = "#1f77b4";
  std::vector<double> x, lo, hi;
  double opacity = 0.55;
  bool hatched = false;       // diagonal hatching instead of a flat fill (tells bands apart without colour)
};

struct Bars {                 // histogram: edges.size() == heights.size() + 1
  std::string label;
  std::string color = "#9ecae1";
  std::vector<double> edges, heights;
};

// A reference line across the whole data area: horizontal at y = `at` (a limit, a budget) or
// vertical at x = `at` (a -3 dB frequency). Its label sits beside the line where it is free.
struct Rule {
  bool horizontal = true;
  double at = 0.0;
  std::string label;          // drawn beside the line; empty: none
  std::string legend;         // in the legend; empty: not there
  std::string color = "#d62728";
  Dash dash = Dash::dashed;
  double width = 1.3;
};

struct Annotation {           // a ringed point with a text label
  double x = 0.0, y = 0.0;
  std::string text;
  std::string color = "#d62728";
};

class Plot {
 public:
  Plot(std::string title, std::string x_label, std::string y_label)
      : title_(std::move(title)), x_label_(std::move(x_label)), y_label_(std::move(y_label)) {}

  // The drawn size in px; the height grows when the title, legend or notes need more rows.
  Plot& size(int width_px, int height_px) { width_ = width_px; height_ = height_px; return *this; }
  Plot& scales(Scale x, Scale y) { x_scale_ = x; y_scale_ = y; return *this; }
  Plot& add(Series s) { series_.push_back(std::move(s)); return *this; }
  Plot& add(Band b) { bands_.push_back(std::move(b)); return *this; }
  Plot& add(Bars b) { bars_.push_back(std::move(b)); return *this; }
  Plot& add(Rule r) { rules_.push_back(std::move(r)); return *this; }
  Plot& add(Annotation a) { notes_.push_back(std::move(a)); return *this; }
  // Force a range (e.g. to include a limit line); data outside is clipped.
  Plot& y_range(double lo, double hi) { y_lo_ = lo; y_hi_ = hi; fixed_y_ = true; return *this; }
  Plot& x_range(double lo, double hi) { x_lo_ = lo; x_hi_ = hi; fixed_x_ = true; return *this; }
  // A category axis for y: ticks at 1, 2, ... n labelled with these names (bars drawn as Bands).
  Plot& y_categories(std::vector<std::string> names) { y_categories_ = std::move(names); return *this; }
  // A CSS class on the <svg>: "full" (the page's width) or "half" (two side by side).
  Plot& css_class(std::string c) { class_ = std::move(c); return *this; }

  // Width in pixels of the data area with the default margins: callers size envelopes to it
  // (one bucket per pixel column; a wider axis label column only makes buckets narrower).
  int data_width_px() const { return width_ - kDefaultLeft - kRight; }

  std::string svg() const;

  static constexpr int kDefaultLeft = 78, kRight = 18;
  static constexpr double kTitlePx = 13, kTickPx = 11, kLabelPx = 12, kLegendPx = 11, kNotePx = 11;

 private:
  std::string title_, x_label_, y_label_, class_ = "full";
  int width_ = 900, height_ = 320;
  Scale x_scale_ = Scale::kLinear, y_scale_ = Scale::kLinear;
  std::vector<Series> series_;
  std::vector<Band> bands_;
  std::vector<Bars> bars_;
  std::vector<Rule> rules_;
  std::vector<Annotation> notes_;
  std::vector<std::string> y_categories_;
  double y_lo_ = 0.0, y_hi_ = 0.0, x_lo_ = 0.0, x_hi_ = 0.0;
  bool fixed_y_ = false, fixed_x_ = false;
};

// Counts the coordinate pairs in every points="..." attribute of an SVG (polyline/polygon): a
// check that a plot actually draws something.
std::vector<std::size_t> svg_point_counts(std::string_view svg);

}  // namespace rig::reports
