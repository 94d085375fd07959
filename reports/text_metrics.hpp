// How long a line of text is in the report's plot font, so the SVG layout can keep labels apart.
// The plots name DejaVu Sans first (Debian's default sans, the one headless Chromium renders the
// reports and PDFs with here); the widths are its advance widths, read from the font files by
// scripts/font-metrics.py (reports/font_metrics.inc). Kerning is ignored: it only shortens text.
#pragma once

#include <cstdint>
#include <span>
#include <string_view>

namespace rig::reports {

// The font-family every plot and the page use; DejaVu Sans first (the metrics below are its own).
inline constexpr const char* kPlotFontFamily = "'DejaVu Sans', Verdana, Geneva, sans-serif";

enum class FontWeight { normal, bold };

struct GlyphWidth {
  char32_t code_point;
  std::uint16_t advance;  // font units
};
struct FontMetrics {
  int units_per_em;
  int ascender;   // above the baseline, font units (hhea)
  int descender;  // below the baseline, positive
  std::span<const GlyphWidth> widths;  // ascending code points
};

// Width in px of UTF-8 `text` at `font_px`; a character the table lacks counts one em.
double text_width(std::string_view text, double font_px, FontWeight weight = FontWeight::normal);
// The line box a browser gives a text element: ascent above and descent below the baseline.
double text_ascent(double font_px);
double text_descent(double font_px);
inline double text_height(double font_px) { return text_ascent(font_px) + text_descent(font_px); }

}  // namespace rig::reports
