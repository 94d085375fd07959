#include "reports/text_metrics.hpp"

#include <algorithm>

namespace rig::reports {

namespace {
#include "reports/font_metrics.inc"

const FontMetrics& font(FontWeight w) { return w == FontWeight::bold ? kDejaVuSansBold : kDejaVuSans; }

// The next code point of UTF-8 text (invalid bytes count as one character each).
char32_t next_code_point(std::string_view s, std::size_t& i) {
  const auto b = static_cast<unsigned char>(s[i]);
  int extra = b >= 0xF0 ? 3 : b >= 0xE0 ? 2 : b >= 0xC0 ? 1 : 0;
  char32_t cp = extra == 3 ? b & 0x07u : extra == 2 ? b & 0x0Fu : extra == 1 ? b & 0x1Fu : b;
  ++i;
  for (; extra > 0 && i < s.size() && (static_cast<unsigned char>(s[i]) & 0xC0) == 0x80; --extra, ++i)
    cp = (cp << 6) | (static_cast<unsigned char>(s[i]) & 0x3Fu);
  return cp;
}
}  // namespace

double text_width(std::string_view text, double font_px, FontWeight weight) {
  const FontMetrics& f = font(weight);
  double units = 0;
  for (std::size_t i = 0; i < text.size();) {
    const char32_t cp = next_code_point(text, i);
    const auto it = std::lower_bound(f.widths.begin(), f.widths.end(), cp,
                                     [](const GlyphWidth& g, char32_t c) { return g.code_point < c; });
    units += it != f.widths.end() && it->code_point == cp ? it->advance : f.units_per_em;
  }
  return units * font_px / f.units_per_em;
}

double text_ascent(double font_px) { return font_px * kDejaVuSans.ascender / kDejaVuSans.units_per_em; }
double text_descent(double font_px) { return font_px * kDejaVuSans.descender / kDejaVuSans.units_per_em; }

}  // namespace rig::reports
