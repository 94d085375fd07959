// The page around a report: one self-contained HTML document (inline CSS with the plot font,
// no scripts, no external requests), print rules for A4 or Letter with a running header and a
// "page X of Y" footer on every page (CSS @page margin boxes), and the small formatting helpers
// both reports share. docs/reports.md.
#pragma once

#include <string>
#include <string_view>

#include "reports/svg.hpp"
#include "rig/db/results_db.hpp"

namespace rig::reports {

enum class Paper { a4, letter };

struct ReportOptions {
  Paper paper = Paper::a4;
  // Stamped in the footer; empty: now (UTC). The gallery script fixes it so its images are stable.
  std::string generated_at;
};

namespace html {

inline std::string h(std::string_view s) { return xml_escape(s); }

// A CSS string literal (with its quotes) that no text can break out of: quotes, backslashes,
// control characters and < > & are written as CSS hex escapes.
std::string css_string(std::string_view s);

// "29.5809", or "not measured" for NaN.
std::string number(double v);
// A value with its unit: "1.2e-07 deg/s"; the dimensionless unit "1" is written as "1" too,
// because that is what the measurement model calls it.
std::string with_unit(double v, const std::string& unit);

// "PASSED", "FAILED", "ABORTED", "RUNNING".
std::string status_word(rig::db::RunStatus s);
// Where a criterion group sits in the reports' fixed order: conformance, noise, dynamics, health,
// link, model; anything else after them.
std::size_t group_rank(const std::string& group);

// Seconds since 1970 of a stored UTC ISO-8601 stamp ("2026-12-14T05:01:02.345Z"); NaN when unreadable.
double parse_utc(const std::string& iso);
std::string utc_now();

struct PageSpec {
  std::string title;        // the document's <title>
  std::string body;         // escaped HTML
  // Running header and footer text (plain text, escaped here), printed on every page.
  std::string header_left, header_right, footer_left;
  ReportOptions options;
};
std::string page(const PageSpec& spec);

}  // namespace html
}  // namespace rig::reports
