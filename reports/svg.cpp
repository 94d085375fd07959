#include "reports/svg.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <ctime>
#include <limits>
#include <optional>

#include <fmt/core.h>

#include "reports/text_metrics.hpp"

namespace rig::reports {

double nice_step(double range, int target) {
  if (!(range > 0.0) || !std::isfinite(range)) return 1.0;
  const double raw = range / std::max(1, target);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double f = raw / mag;
  const double nice = f < 1.5 ? 1.0 : f < 3.0 ? 2.0 : f < 7.0 ? 5.0 : 10.0;
  return nice * mag;
}

namespace {

int floor_log10(double v) {
  int e = static_cast<int>(std::floor(std::log10(v)));
  // log10 of exact powers of ten can land a hair off the integer.
  if (std::pow(10.0, e + 1) <= v * (1 + 1e-12)) ++e;
  if (std::pow(10.0, e) > v * (1 + 1e-12)) --e;
  return e;
}

bool is_power_of_ten(double v) { return std::fabs(v / std::pow(10.0, floor_log10(v * (1 + 1e-12))) - 1.0) < 1e-6; }

}  // namespace

Ticks linear_ticks(double lo, double hi, int target) {
  Ticks t;
  if (!std::isfinite(lo) || !std::isfinite(hi)) return t;
  if (hi < lo) std::swap(lo, hi);
  const double step = nice_step(hi - lo, target);
  const double first = std::ceil(lo / step - 1e-9);
  double largest = 0;
  for (double k = first;; k += 1.0) {
    double v = k * step;
    if (v > hi + step * 1e-9) break;
    if (std::fabs(v) < step * 1e-9) v = 0.0;
    t.values.push_back(v);
    largest = std::max(largest, std::fabs(v));
    if (t.values.size() > 1000) break;
  }
  // One format for the axis: the step's decimals, of values scaled by 10^exponent when extreme.
  if (largest > 0 && (largest < 1e-3 || largest >= 1e5)) t.exponent = floor_log10(largest);
  const double scale = std::pow(10.0, -t.exponent);
  const int decimals = std::max(0, -floor_log10(step * scale * (1 + 1e-9)));
  for (double v : t.values) {
    std::string s = fmt::format("{:.{}f}", v * scale, decimals);
    if (s.find_first_not_of("-0.") == std::string::npos && s[0] == '-') s.erase(0, 1);  // no "-0.0"
    t.labels.push_back(std::move(s));
  }
  return t;
}

Ticks log_ticks(double lo, double hi) {
  Ticks t;
  if (!(lo > 0.0) || !(hi > 0.0) || !std::isfinite(lo) || !std::isfinite(hi)) return t;
  if (hi < lo) std::swap(lo, hi);
  const bool fine = hi / lo < 100.0;
  const int e0 = floor_log10(lo), e1 = floor_log10(hi);
  std::vector<std::pair<double, int>> ticks;  // value, mantissa
  for (int e = e0; e <= e1; ++e)
    for (int mult : {1, 2, 5}) {
      if (mult != 1 && !fine) continue;
      const double v = mult * std::pow(10.0, e);
      if (v < lo * (1 - 1e-9) || v > hi * (1 + 1e-9)) continue;
      ticks.emplace_back(v, mult);
    }
  const bool plain = std::all_of(ticks.begin(), ticks.end(), [](const auto& p) { return p.first >= 1e-3 * (1 - 1e-9) && p.first < 1e5; });
  for (const auto& [v, mult] : ticks) {
    t.values.push_back(v);
    t.labels.push_back(plain ? fmt::format("{:g}", v) : fmt::format("{}e{}", mult, floor_log10(v * (1 + 1e-12))));
  }
  return t;
}

namespace {
constexpr double kDay = 86400.0;

std::tm utc(double seconds) {
  const auto t = static_cast<std::time_t>(std::floor(seconds));
  std::tm tm{};
  gmtime_r(&t, &tm);
  return tm;
}
}  // namespace

Ticks date_ticks(double lo, double hi, int target) {
  Ticks t;
  if (!std::isfinite(lo) || !std::isfinite(hi)) return t;
  if (hi < lo) std::swap(lo, hi);
  const double span = std::max(hi - lo, 1.0);
  static const double kSteps[] = {3600, 2 * 3600, 3 * 3600, 6 * 3600, 12 * 3600, kDay, 2 * kDay, 7 * kDay, 14 * kDay};
  double step = 0;
  for (double s : kSteps)
    if (span / s <= target) {
      step = s;
      break;
    }
  const bool same_year = utc(lo).tm_year == utc(hi).tm_year;
  if (step > 0) {
    // Weeks start on Mondays (1970-01-01 was a Thursday: shift by 4 days); days and hours at UTC.
    const double origin = step >= 7 * kDay ? -3 * kDay : 0.0;
    for (double v = std::ceil((lo - origin) / step) * step + origin; v <= hi + 1e-6; v += step) {
      const std::tm tm = utc(v);
      char buf[32];
      if (step < kDay) std::strftime(buf, sizeof buf, same_year ? "%m-%d %H:%M" : "%Y-%m-%d %H:%M", &tm);
      else std::strftime(buf, sizeof buf, same_year ? "%m-%d" : "%Y-%m-%d", &tm);
      t.values.push_back(v);
      t.labels.emplace_back(buf);
    }
    return t;
  }
  // Months: the first of every k-th month.
  const std::tm a = utc(lo), b = utc(hi);
  const int months = (b.tm_year - a.tm_year) * 12 + (b.tm_mon - a.tm_mon) + 1;
  int every = 1;
  for (int k : {1, 2, 3, 6, 12, 24, 60})
    if (months / k <= target) {
      every = k;
      break;
    }
  for (int m = 0; m <= months; ++m) {
    std::tm tm{};
    tm.tm_year = a.tm_year + (a.tm_mon + m) / 12;
    tm.tm_mon = (a.tm_mon + m) % 12;
    tm.tm_mday = 1;
    if (tm.tm_mon % every != 0) continue;
    const double v = static_cast<double>(::timegm(&tm));
    if (v < lo || v > hi) continue;
    char buf[32];
    std::strftime(buf, sizeof buf, "%Y-%m", &tm);
    t.values.push_back(v);
    t.labels.emplace_back(buf);
  }
  return t;
}

Envelope min_max_envelope(std::span<const double> y, std::size_t buckets) {
  Envelope env;
  const std::size_t n = y.size();
  if (n == 0 || buckets == 0) return env;
  const std::size_t b = std::min(buckets, n);
  env.x.reserve(b);
  env.lo.reserve(b);
  env.hi.reserve(b);
  for (std::size_t i = 0; i < b; ++i) {
    const std::size_t start = i * n / b, end = (i + 1) * n / b;
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (std::size_t k = start; k < end; ++k) {
      if (!std::isfinite(y[k])) continue;
      lo = std::min(lo, y[k]);
      hi = std::max(hi, y[k]);
    }
    if (lo > hi) lo = hi = std::nan("");
    env.x.push_back(0.5 * static_cast<double>(start + end - 1));
    env.lo.push_back(lo);
    env.hi.push_back(hi);
  }
  return env;
}

namespace {

struct Range {
  double lo = std::numeric_limits<double>::infinity();
  double hi = -std::numeric_limits<double>::infinity();
  void add(double v, Scale s) {
    if (!std::isfinite(v) || (s == Scale::kLog && !(v > 0.0))) return;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  bool empty() const { return lo > hi; }
};

void finish_range(Range& r, Scale s, bool pad) {
  if (r.empty()) {
    r.lo = s == Scale::kLog ? 1.0 : 0.0;
    r.hi = s == Scale::kLog ? 10.0 : 1.0;
    return;
  }
  if (s == Scale::kLog) {
    r.lo = std::pow(10.0, std::floor(std::log10(r.lo) + 1e-9));
    r.hi = std::pow(10.0, std::ceil(std::log10(r.hi) - 1e-9));
    if (r.hi <= r.lo) r.hi = r.lo * 10.0;
    return;
  }
  if (s == Scale::kDate) {
    const double d = std::max((r.hi - r.lo) * 0.04, 6 * 3600.0);
    r.lo -= d;
    r.hi += d;
    return;
  }
  if (r.hi == r.lo) {
    const double d = r.lo == 0.0 ? 1.0 : std::fabs(r.lo) * 0.01;
    r.lo -= d;
    r.hi += d;
  } else if (pad) {
    const double d = (r.hi - r.lo) * 0.05;
    r.lo -= d;
    r.hi += d;
  }
}

struct Mapper {
  double lo, hi, p0, p1;
  Scale scale;
  double f(double v) const { return scale == Scale::kLog ? std::log10(v) : v; }
  bool ok(double v) const { return std::isfinite(v) && (scale != Scale::kLog || v > 0.0); }
  bool inside(double v) const { return ok(v) && v >= std::min(lo, hi) && v <= std::max(lo, hi); }
  double operator()(double v) const { return p0 + (f(v) - f(lo)) / (f(hi) - f(lo)) * (p1 - p0); }
};

std::string num(double v) { return fmt::format("{:.1f}", v); }

std::atomic<int> g_plot_counter{0};

// A text box: [x0, x1] x [y0, y1] in px.
struct Box {
  double x0, y0, x1, y1;
  bool overlaps(const Box& o, double gap) const {
    return x0 < o.x1 + gap && o.x0 < x1 + gap && y0 < o.y1 + gap && o.y0 < y1 + gap;
  }
  bool inside(const Box& o) const { return x0 >= o.x0 && x1 <= o.x1 && y0 >= o.y0 && y1 <= o.y1; }
};

enum class Anchor { start, middle, end };

// A text element placed by the layout: the box it occupies follows from the font metrics.
struct Text {
  double x, baseline, size;
  Anchor anchor;
  FontWeight weight;
  std::string text, fill = "#222";
  bool halo = false;     // a white outline keeps it legible over data
  Box box() const {
    const double w = text_width(text, size, weight);
    const double x0 = anchor == Anchor::start ? x : anchor == Anchor::middle ? x - w / 2 : x - w;
    return {x0, baseline - text_ascent(size), x0 + w, baseline + text_descent(size)};
  }
};

// Every placed text box; a new one must keep `kGap` px from all of them.
constexpr double kGap = 2.5;
struct Placed {
  std::vector<Box> boxes;
  bool free(const Box& b) const {
    return std::none_of(boxes.begin(), boxes.end(), [&](const Box& o) { return b.overlaps(o, kGap); });
  }
};

std::string text_svg(const Text& t) {
  const char* anchor = t.anchor == Anchor::start ? "start" : t.anchor == Anchor::middle ? "middle" : "end";
  return fmt::format("<text x=\"{}\" y=\"{}\" font-size=\"{}\"{}{} fill=\"{}\"{}>{}</text>\n", num(t.x), num(t.baseline),
                     t.size, t.anchor == Anchor::start ? "" : fmt::format(" text-anchor=\"{}\"", anchor),
                     t.weight == FontWeight::bold ? " font-weight=\"bold\"" : "", xml_escape(t.fill),
                     t.halo ? " paint-order=\"stroke\" stroke=\"#ffffff\" stroke-width=\"3\" stroke-linejoin=\"round\"" : "",
                     xml_escape(t.text));
}

const char* dash_array(Dash d) {
  switch (d) {
    case Dash::solid: return "";
    case Dash::dashed: return " stroke-dasharray=\"7 4\"";
    case Dash::dotted: return " stroke-dasharray=\"1.5 3\" stroke-linecap=\"round\"";
    case Dash::dash_dot: return " stroke-dasharray=\"8 3 2 3\"";
    case Dash::long_dash: return " stroke-dasharray=\"14 5\"";
  }
  return "";
}

std::string marker_svg(Marker m, double x, double y, const std::string& color, double r = 3.6) {
  const std::string c = xml_escape(color);
  switch (m) {
    case Marker::none: return {};
    case Marker::circle:
      return fmt::format("<circle cx=\"{}\" cy=\"{}\" r=\"{}\" fill=\"{}\" stroke=\"#ffffff\" stroke-width=\"0.8\"/>\n",
                         num(x), num(y), r, c);
    case Marker::open_circle:
      return fmt::format("<circle cx=\"{}\" cy=\"{}\" r=\"{}\" fill=\"#ffffff\" stroke=\"{}\" stroke-width=\"1.6\"/>\n",
                         num(x), num(y), r, c);
    case Marker::square:
      return fmt::format("<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"{}\" stroke=\"#ffffff\" stroke-width=\"0.8\"/>\n",
                         num(x - r), num(y - r), num(2 * r), num(2 * r), c);
    case Marker::triangle:
      return fmt::format("<polygon class=\"marker\" points=\"{},{} {},{} {},{}\" fill=\"{}\" stroke=\"#ffffff\" stroke-width=\"0.8\"/>\n",
                         num(x), num(y - 1.25 * r), num(x - 1.15 * r), num(y + 0.8 * r), num(x + 1.15 * r),
                         num(y + 0.8 * r), c);
    case Marker::diamond:
      return fmt::format("<polygon class=\"marker\" points=\"{},{} {},{} {},{} {},{}\" fill=\"{}\" stroke=\"#ffffff\" stroke-width=\"0.8\"/>\n",
                         num(x), num(y - 1.3 * r), num(x + 1.1 * r), num(y), num(x), num(y + 1.3 * r),
                         num(x - 1.1 * r), num(y), c);
    case Marker::cross:
      return fmt::format("<path d=\"M{0},{1}L{2},{3}M{0},{3}L{2},{1}\" stroke=\"{4}\" stroke-width=\"2.2\"/>\n",
                         num(x - r), num(y - r), num(x + r), num(y + r), c);
  }
  return {};
}

// Words of `text` broken into lines no wider than `width` px.
std::vector<std::string> wrap(const std::string& text, double width, double size, FontWeight weight) {
  std::vector<std::string> lines;
  std::string line;
  std::size_t pos = 0;
  while (pos <= text.size()) {
    std::size_t end = text.find(' ', pos);
    if (end == std::string::npos) end = text.size();
    const std::string word = text.substr(pos, end - pos);
    const std::string candidate = line.empty() ? word : line + " " + word;
    if (!line.empty() && text_width(candidate, size, weight) > width) {
      lines.push_back(line);
      line = word;
    } else {
      line = candidate;
    }
    pos = end + 1;
  }
  if (!line.empty()) lines.push_back(line);
  return lines;
}

// "rate (deg/s)" with exponent -7 -> "rate (× 1e-7 deg/s)"; without a unit: "value (× 1e-7)".
std::string with_exponent(const std::string& label, int exponent) {
  if (exponent == 0) return label;
  const std::string factor = fmt::format("\u00D7 1e{}", exponent);
  const auto open = label.rfind('(');
  if (open != std::string::npos && !label.empty() && label.back() == ')')
    return label.substr(0, open + 1) + factor + " " + label.substr(open + 1);
  return label + " (" + factor + ")";
}

struct LegendItem {
  enum class Kind { line, fill, note } kind;
  std::string label, color;
  Dash dash = Dash::solid;
  Marker marker = Marker::none;
  bool hatched = false;
  std::string pattern = {};  // hatch pattern id
};

}  // namespace

std::string Plot::svg() const {
  const int id = g_plot_counter.fetch_add(1);
  const std::string clip = fmt::format("rigclip{}", id);
  // ---- data ranges ----
  Range xr, yr;
  for (const auto& s : series_) {
    for (double v : s.x) xr.add(v, x_scale_);
    for (double v : s.y) yr.add(v, y_scale_);
  }
  for (const auto& b : bands_) {
    for (double v : b.x) xr.add(v, x_scale_);
    for (double v : b.lo) yr.add(v, y_scale_);
    for (double v : b.hi) yr.add(v, y_scale_);
  }
  for (const auto& b : bars_) {
    for (double v : b.edges) xr.add(v, x_scale_);
    for (double v : b.heights) yr.add(v, y_scale_);
    if (y_scale_ == Scale::kLinear) yr.add(0.0, y_scale_);
  }
  for (const auto& a : notes_) {
    xr.add(a.x, x_scale_);
    yr.add(a.y, y_scale_);
  }
  for (const auto& r : rules_) (r.horizontal ? yr : xr).add(r.at, r.horizontal ? y_scale_ : x_scale_);
  finish_range(xr, x_scale_, x_scale_ == Scale::kDate);
  finish_range(yr, y_scale_, true);
  if (!y_categories_.empty()) yr.lo = 0.4, yr.hi = static_cast<double>(y_categories_.size()) + 0.6;
  if (fixed_y_) yr.lo = y_lo_, yr.hi = y_hi_;
  if (fixed_x_) xr.lo = x_lo_, xr.hi = x_hi_;

  const double W = width_, pad = 8;
  Placed placed;
  std::vector<Text> texts;
  auto place = [&](Text t) {
    placed.boxes.push_back(t.box());
    texts.push_back(std::move(t));
  };

  // ---- title (wrapped) and legend rows, above the data area ----
  double y = pad;
  for (const auto& line : wrap(title_, W - 2 * pad, kTitlePx, FontWeight::bold)) {
    place({pad, y + text_ascent(kTitlePx), kTitlePx, Anchor::start, FontWeight::bold, line, "#111"});
    y += text_height(kTitlePx) + 2;
  }
  std::vector<LegendItem> items;
  int hatch_count = 0;
  std::vector<std::pair<std::string, std::string>> hatches;  // id, color
  auto hatch_for = [&](const std::string& color) {
    for (const auto& [hid, c] : hatches)
      if (c == color) return hid;
    hatches.emplace_back(fmt::format("righatch{}_{}", id, hatch_count++), color);
    return hatches.back().first;
  };
  for (const auto& b : bars_)
    if (!b.label.empty()) items.push_back({LegendItem::Kind::fill, b.label, b.color});
  for (const auto& b : bands_)
    if (!b.label.empty())
      items.push_back({LegendItem::Kind::fill, b.label, b.color, Dash::solid, Marker::none, b.hatched,
                       b.hatched ? hatch_for(b.color) : std::string()});
  for (const auto& s : series_)
    if (!s.label.empty())
      items.push_back({s.line ? LegendItem::Kind::line : LegendItem::Kind::note, s.label, s.color, s.dash, s.marker});
  for (const auto& r : rules_)
    if (!r.legend.empty()) items.push_back({LegendItem::Kind::line, r.legend, r.color, r.dash});
  constexpr double kSwatch = 26, kRowH = 17;
  struct LegendPos { double x, baseline; };
  std::vector<LegendPos> legend_pos;
  if (!items.empty()) {
    double x = pad, row_top = y + 3;
    for (const auto& it : items) {
      const double w = kSwatch + 5 + text_width(it.label, kLegendPx);
      if (x > pad && x + w > W - pad) {
        x = pad;
        row_top += kRowH;
      }
      const double baseline = row_top + (kRowH - text_height(kLegendPx)) / 2 + text_ascent(kLegendPx);
      legend_pos.push_back({x, baseline});
      place({x + kSwatch + 5, baseline, kLegendPx, Anchor::start, FontWeight::normal, it.label, "#333"});
      x += w + 16;
    }
    y = row_top + kRowH;
  }
  const double data_top = y + 12;

  // ---- vertical budget: x tick labels, x label, then notes that found no place inside ----
  const double tick_h = text_height(kTickPx), label_h = text_height(kLabelPx);
  // x tick labels start below the reach of the lowest y tick label (half a line plus the gap).
  constexpr double kXTickTop = 10;
  const double below = kXTickTop + tick_h + 5 + label_h + 6;
  double H = height_;
  const double min_data_h = std::max(120.0, 0.45 * height_);
  if (H - below - data_top < min_data_h) H = data_top + min_data_h + below;
  const double data_bottom = H - below;

  // ---- y ticks: as many as keep a gap between labels ----
  const double data_h = data_bottom - data_top;
  const Mapper my0{yr.lo, yr.hi, data_bottom, data_top, y_scale_};
  Ticks yt;
  std::vector<bool> y_labelled;
  if (!y_categories_.empty()) {
    for (std::size_t i = 0; i < y_categories_.size(); ++i) {
      yt.values.push_back(static_cast<double>(i + 1));
      yt.labels.push_back(y_categories_[i]);
    }
    y_labelled.assign(yt.values.size(), true);
  } else if (y_scale_ == Scale::kLog) {
    yt = log_ticks(yr.lo, yr.hi);
    // Label every k-th tick (decades first) so labels keep apart.
    for (int every = 1; every < 64; every *= 2) {
      y_labelled.assign(yt.values.size(), false);
      double last = std::numeric_limits<double>::infinity();
      std::size_t decade = 0;
      for (std::size_t i = 0; i < yt.values.size(); ++i) {
        const bool is_decade = is_power_of_ten(yt.values[i]);
        if (every > 1 && !is_decade) continue;
        if (is_decade && decade++ % static_cast<std::size_t>(every) != 0) continue;
        const double py = my0(yt.values[i]);
        if (last - py < tick_h + 4) continue;
        y_labelled[i] = true;
        last = py;
      }
      const auto labelled = std::count(y_labelled.begin(), y_labelled.end(), true);
      if (labelled >= 2 || every > 8) break;
    }
  } else {
    for (int target = std::clamp(static_cast<int>(data_h / 38), 3, 8); target >= 1; --target) {
      yt = linear_ticks(yr.lo, yr.hi, target);
      bool ok = true;
      for (std::size_t i = 1; i < yt.values.size(); ++i)
        if (std::fabs(my0(yt.values[i - 1]) - my0(yt.values[i])) < tick_h + 4) ok = false;
      if (ok) break;
    }
    y_labelled.assign(yt.values.size(), true);
  }
  double y_label_w = 0;
  for (std::size_t i = 0; i < yt.labels.size(); ++i)
    if (y_labelled[i]) y_label_w = std::max(y_label_w, text_width(yt.labels[i], kTickPx));
  const double left = std::max<double>(kDefaultLeft, pad + label_h + 8 + y_label_w + 6);
  const double right = W - kRight;
  const Mapper mx{xr.lo, xr.hi, left, right, x_scale_};
  const Mapper my{yr.lo, yr.hi, data_bottom, data_top, y_scale_};
  const Box data_box{left, data_top, right, data_bottom};
  const Box svg_box{0, 0, W, H};

  // y axis label, rotated, in its own column; shrunk if the data area is shorter than it.
  const std::string y_text = with_exponent(y_label_, yt.exponent);
  const double y_label_px = std::max(8.0, std::min(kLabelPx, kLabelPx * (data_h - 4) / std::max(1.0, text_width(y_text, kLabelPx))));
  std::string rotated_y_label;
  {
    const double w = text_width(y_text, y_label_px), cx = pad + text_ascent(y_label_px), cy = (data_top + data_bottom) / 2;
    placed.boxes.push_back({pad, cy - w / 2, pad + text_height(y_label_px), cy + w / 2});
    rotated_y_label = fmt::format(
        "<text transform=\"translate({} {}) rotate(-90)\" text-anchor=\"middle\" font-size=\"{}\" fill=\"#333\">{}</text>\n",
        num(cx), num(cy), y_label_px, xml_escape(y_text));
  }
  for (std::size_t i = 0; i < yt.values.size(); ++i) {
    if (!y_labelled[i]) continue;
    Text t{left - 5, my(yt.values[i]) + text_ascent(kTickPx) - tick_h / 2, kTickPx, Anchor::end, FontWeight::normal,
           yt.labels[i], "#333"};
    if (placed.free(t.box()) && t.box().inside(svg_box)) place(t);
  }

  // ---- x ticks: the most that keep a 10 px gap between labels ----
  const double x_tick_base = data_bottom + kXTickTop + text_ascent(kTickPx);
  Ticks xt;
  std::vector<bool> x_labelled;
  auto x_label_boxes_fit = [&](const Ticks& t, const std::vector<bool>& on) {
    double last_x1 = -std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < t.values.size(); ++i) {
      if (!on[i]) continue;
      const Box b = Text{mx(t.values[i]), x_tick_base, kTickPx, Anchor::middle, FontWeight::normal, t.labels[i]}.box();
      if (b.x0 < last_x1 + 10) return false;
      last_x1 = b.x1;
    }
    return true;
  };
  if (x_scale_ == Scale::kLog) {
    xt = log_ticks(xr.lo, xr.hi);
    for (int every = 1; every < 64; every *= 2) {
      x_labelled.assign(xt.values.size(), false);
      std::size_t decade = 0;
      for (std::size_t i = 0; i < xt.values.size(); ++i) {
        const bool is_decade = is_power_of_ten(xt.values[i]);
        if (every > 1 && !is_decade) continue;
        if (is_decade && decade++ % static_cast<std::size_t>(every) != 0) continue;
        x_labelled[i] = true;
      }
      if (x_label_boxes_fit(xt, x_labelled)) break;
    }
  } else {
    const double data_w = right - left;
    for (int target = std::clamp(static_cast<int>(data_w / 80), 2, 10); target >= 1; --target) {
      xt = x_scale_ == Scale::kDate ? date_ticks(xr.lo, xr.hi, target) : linear_ticks(xr.lo, xr.hi, target);
      x_labelled.assign(xt.values.size(), true);
      if (x_label_boxes_fit(xt, x_labelled)) break;
    }
  }
  for (std::size_t i = 0; i < xt.values.size(); ++i) {
    if (!x_labelled[i]) continue;
    Text t{mx(xt.values[i]), x_tick_base, kTickPx, Anchor::middle, FontWeight::normal, xt.labels[i], "#333"};
    if (placed.free(t.box()) && t.box().inside(svg_box)) place(t);
  }
  {
    std::string xl = with_exponent(x_label_, xt.exponent);
    double size = kLabelPx;
    while (size > 8 && text_width(xl, size) > W - 2 * pad) size -= 0.5;
    place({(left + right) / 2, data_bottom + kXTickTop + tick_h + 5 + text_ascent(size), size, Anchor::middle,
           FontWeight::normal, xl, "#333"});
  }

  // ---- line labels and annotations: a free spot inside the data area, else a note below ----
  std::vector<std::string> overflow;  // texts that found no place; listed under the plot
  auto find_spot = [&](double px, double py, const std::string& text, std::initializer_list<std::pair<double, double>> prefs)
      -> std::optional<Text> {
    const double w = text_width(text, kNotePx, FontWeight::bold), asc = text_ascent(kNotePx), h = text_height(kNotePx);
    auto try_at = [&](double x0, double top) -> std::optional<Text> {
      Text t{x0, top + asc, kNotePx, Anchor::start, FontWeight::bold, text};
      const Box b = t.box();
      const Box inner{data_box.x0 + 2, data_box.y0 + 2, data_box.x1 - 2, data_box.y1 - 2};
      if (b.inside(inner) && placed.free(b)) return t;
      return std::nullopt;
    };
    for (const auto& [dx, dy] : prefs)
      if (auto t = try_at(dx >= 0 ? px + dx : px + dx - w, dy >= 0 ? py + dy : py + dy - h)) return t;
    // Farther out: a ring of positions at growing distance.
    for (double dist = 14; dist <= 120; dist += 14)
      for (int k = 0; k < 16; ++k) {
        const double a = k * M_PI / 8;
        const double cx = px + dist * 1.8 * std::cos(a), cy = py - dist * std::sin(a);
        if (auto t = try_at(cx - w / 2, cy - h / 2)) return t;
      }
    return std::nullopt;
  };
  std::string rules_svg, notes_svg;
  for (const auto& r : rules_) {
    const Mapper& m = r.horizontal ? my : mx;
    if (!m.inside(r.at)) {
      if (!r.label.empty()) overflow.push_back(r.label + " (outside the plotted range)");
      continue;
    }
    const double p = m(r.at);
    rules_svg += r.horizontal
                     ? fmt::format("<line x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"{}\" stroke-width=\"{}\"{}/>\n",
                                   num(left), num(p), num(right), num(p), xml_escape(r.color), r.width, dash_array(r.dash))
                     : fmt::format("<line x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"{}\" stroke-width=\"{}\"{}/>\n",
                                   num(p), num(data_top), num(p), num(data_bottom), xml_escape(r.color), r.width,
                                   dash_array(r.dash));
    if (r.label.empty()) continue;
    const double w = text_width(r.label, kNotePx, FontWeight::bold);
    std::optional<Text> t =
        r.horizontal ? find_spot(right - 6 - w, p, r.label, {{0.0, -4.0}, {0.0, 4.0}, {left + 6 - (right - 6 - w), -4.0},
                                                              {left + 6 - (right - 6 - w), 4.0}})
                     : find_spot(p, data_top + 4, r.label, {{5.0, 0.0}, {-5.0, 0.0}});
    if (t) {
      t->fill = r.color;
      t->halo = true;
      place(*t);
    } else {
      overflow.push_back(r.label);
    }
  }
  for (const auto& a : notes_) {
    if (!mx.inside(a.x) || !my.inside(a.y)) {
      overflow.push_back(a.text + " (outside the plotted range)");
      continue;
    }
    const double px = mx(a.x), py = my(a.y);
    notes_svg += fmt::format("<circle cx=\"{}\" cy=\"{}\" r=\"7\" fill=\"none\" stroke=\"{}\" stroke-width=\"2\"/>\n",
                             num(px), num(py), xml_escape(a.color));
    // The ring itself is kept free of text.
    placed.boxes.push_back({px - 8, py - 8, px + 8, py + 8});
    if (a.text.empty()) continue;
    std::optional<Text> t = find_spot(px, py, a.text, {{10.0, -6.0}, {10.0, 6.0}, {-10.0, -6.0}, {-10.0, 6.0}});
    if (t) {
      t->fill = a.color;
      t->halo = true;
      place(*t);
    } else {
      overflow.push_back(a.text);
    }
  }
  // Notes under the x label, one per row, wrapped to the width.
  std::vector<Text> overflow_texts;
  double note_y = H - 2;
  for (const auto& text : overflow)
    for (const auto& line : wrap(text, W - 2 * pad, kNotePx, FontWeight::normal)) {
      overflow_texts.push_back({pad, note_y + text_ascent(kNotePx), kNotePx, Anchor::start, FontWeight::normal, line, "#333"});
      note_y += text_height(kNotePx) + 3;
    }
  if (!overflow_texts.empty()) H = note_y + 4;
  for (auto& t : overflow_texts) place(t);

  // ---- output ----
  std::string o;
  o += fmt::format(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"plot {0}\" width=\"{1}\" height=\"{2}\" viewBox=\"0 0 {1} {2}\" "
      "font-family=\"{3}\" font-size=\"12\" text-rendering=\"geometricPrecision\">\n",
      xml_escape(class_), width_, num(H), xml_escape(kPlotFontFamily));
  o += fmt::format("<title>{}</title>\n", xml_escape(title_));
  o += fmt::format("<defs><clipPath id=\"{}\"><rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\"/></clipPath>\n", clip,
                   num(left), num(data_top), num(right - left), num(data_bottom - data_top));
  for (const auto& [hid, color] : hatches)
    o += fmt::format("<pattern id=\"{}\" patternUnits=\"userSpaceOnUse\" width=\"6\" height=\"6\" "
                     "patternTransform=\"rotate(45)\"><rect width=\"6\" height=\"6\" fill=\"{}\" fill-opacity=\"0.18\"/>"
                     "<line x1=\"0\" y1=\"0\" x2=\"0\" y2=\"6\" stroke=\"{}\" stroke-width=\"2.2\"/></pattern>\n",
                     hid, xml_escape(color), xml_escape(color));
  o += "</defs>\n";
  o += fmt::format("<rect x=\"0\" y=\"0\" width=\"{}\" height=\"{}\" fill=\"#ffffff\"/>\n", width_, num(H));
  // Grid.
  o += "<g stroke=\"#e6e6e6\" stroke-width=\"1\">\n";
  for (double v : xt.values)
    o += fmt::format("<line x1=\"{0}\" y1=\"{1}\" x2=\"{0}\" y2=\"{2}\"/>\n", num(mx(v)), num(data_top), num(data_bottom));
  for (double v : yt.values)
    o += fmt::format("<line x1=\"{1}\" y1=\"{0}\" x2=\"{2}\" y2=\"{0}\"/>\n", num(my(v)), num(left), num(right));
  o += "</g>\n<g stroke=\"#888\" stroke-width=\"1\">\n";
  for (double v : xt.values)
    o += fmt::format("<line x1=\"{0}\" y1=\"{1}\" x2=\"{0}\" y2=\"{2}\"/>\n", num(mx(v)), num(data_bottom), num(data_bottom + 4));
  for (double v : yt.values)
    o += fmt::format("<line x1=\"{1}\" y1=\"{0}\" x2=\"{2}\" y2=\"{0}\"/>\n", num(my(v)), num(left - 4), num(left));
  o += "</g>\n";

  o += fmt::format("<g class=\"data\" clip-path=\"url(#{})\">\n", clip);
  for (const auto& b : bars_) {
    o += fmt::format("<g fill=\"{}\" stroke=\"#ffffff\" stroke-width=\"0.5\">\n", xml_escape(b.color));
    const double base = y_scale_ == Scale::kLog ? yr.lo : std::max(0.0, yr.lo);
    for (std::size_t i = 0; i < b.heights.size() && i + 1 < b.edges.size(); ++i) {
      if (!my.ok(b.heights[i]) || !mx.ok(b.edges[i]) || !mx.ok(b.edges[i + 1]) || b.heights[i] <= 0) continue;
      const double x0 = mx(b.edges[i]), x1 = mx(b.edges[i + 1]), y0 = my(b.heights[i]), y1 = my(base);
      o += fmt::format("<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\"/>\n", num(x0), num(std::min(y0, y1)),
                       num(std::max(0.5, x1 - x0)), num(std::fabs(y1 - y0)));
    }
    o += "</g>\n";
  }
  for (const auto& b : bands_) {
    std::string pts;
    std::size_t count = 0;
    for (std::size_t i = 0; i < b.x.size(); ++i)
      if (mx.ok(b.x[i]) && my.ok(b.hi[i])) pts += fmt::format("{},{} ", num(mx(b.x[i])), num(my(b.hi[i]))), ++count;
    for (std::size_t i = b.x.size(); i-- > 0;)
      if (mx.ok(b.x[i]) && my.ok(b.lo[i])) pts += fmt::format("{},{} ", num(mx(b.x[i])), num(my(b.lo[i]))), ++count;
    if (count == 0) continue;
    pts.pop_back();
    // The stroke keeps a band visible where lo == hi.
    const std::string fill = b.hatched ? fmt::format("url(#{})", hatch_for(b.color)) : xml_escape(b.color);
    o += fmt::format(
        "<polygon points=\"{}\" fill=\"{}\" fill-opacity=\"{}\" stroke=\"{}\" stroke-width=\"0.8\" "
        "stroke-linejoin=\"round\"/>\n",
        pts, fill, b.hatched ? 1.0 : b.opacity, xml_escape(b.color));
  }
  for (const auto& s : series_) {
    if (s.line) {
      // Non-finite points break the line into segments.
      std::vector<std::string> segments(1);
      for (std::size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
        if (mx.ok(s.x[i]) && my.ok(s.y[i])) {
          segments.back() += fmt::format("{},{} ", num(mx(s.x[i])), num(my(s.y[i])));
        } else if (!segments.back().empty()) {
          segments.emplace_back();
        }
      }
      for (auto& pts : segments) {
        if (pts.empty()) continue;
        pts.pop_back();
        o += fmt::format("<polyline points=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"{}\"{} "
                         "stroke-linejoin=\"round\"/>\n",
                         pts, xml_escape(s.color), s.width, dash_array(s.dash));
      }
    }
    for (std::size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      const Marker m = i < s.point_markers.size() ? s.point_markers[i] : s.marker;
      if (m == Marker::none || !mx.ok(s.x[i]) || !my.ok(s.y[i])) continue;
      o += marker_svg(m, mx(s.x[i]), my(s.y[i]), i < s.marker_colors.size() ? s.marker_colors[i] : s.color);
    }
  }
  o += rules_svg + notes_svg;
  o += "</g>\n";
  o += fmt::format("<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"#888\"/>\n", num(left),
                   num(data_top), num(right - left), num(data_bottom - data_top));
  // Legend swatches (their labels are in `texts`).
  for (std::size_t i = 0; i < items.size(); ++i) {
    const auto& it = items[i];
    const double x = legend_pos[i].x, cy = legend_pos[i].baseline - text_ascent(kLegendPx) + text_height(kLegendPx) / 2;
    o += "<g class=\"swatch\">";
    if (it.kind == LegendItem::Kind::fill) {
      o += fmt::format("<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"10\" fill=\"{}\" fill-opacity=\"{}\" stroke=\"{}\"/>\n",
                       num(x), num(cy - 5), kSwatch, it.hatched ? fmt::format("url(#{})", it.pattern) : xml_escape(it.color),
                       it.hatched ? 1.0 : 0.6, xml_escape(it.color));
    } else {
      if (it.kind == LegendItem::Kind::line)
        o += fmt::format("<line x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"{}\" stroke-width=\"2.2\"{}/>\n", num(x),
                         num(cy), num(x + kSwatch), num(cy), xml_escape(it.color), dash_array(it.dash));
      o += marker_svg(it.marker, x + kSwatch / 2, cy, it.color);
    }
    o += "</g>\n";
  }
  o += "<g class=\"labels\">\n";
  for (const auto& t : texts) o += text_svg(t);
  o += rotated_y_label;
  o += "</g>\n</svg>\n";
  return o;
}

std::vector<std::size_t> svg_point_counts(std::string_view svg) {
  std::vector<std::size_t> counts;
  const std::string_view key = " points=\"";
  for (std::size_t pos = svg.find(key); pos != std::string_view::npos; pos = svg.find(key, pos)) {
    // Marker polygons (triangles, diamonds) are not data lines.
    const std::size_t tag = svg.rfind('<', pos);
    const bool marker = tag != std::string_view::npos && svg.substr(tag, pos - tag).find("class=\"marker\"") != std::string_view::npos;
    pos += key.size();
    const std::size_t end = svg.find('"', pos);
    if (end == std::string_view::npos) break;
    std::size_t pairs = 0;
    bool in_token = false;
    for (std::size_t i = pos; i < end; ++i) {
      const bool space = svg[i] == ' ';
      if (!space && !in_token) ++pairs;
      in_token = !space;
    }
    if (!marker) counts.push_back(pairs);
    pos = end;
  }
  return counts;
}

}  // namespace rig::reports
