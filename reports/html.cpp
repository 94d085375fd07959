#include "reports/html.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>

#include <fmt/core.h>

#include "reports/text_metrics.hpp"

namespace rig::reports::html {

std::string css_string(std::string_view s) {
  std::string out = "\"";
  for (char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (c < 0x20 || c == 0x7F || c == '"' || c == '\\' || c == '<' || c == '>' || c == '&')
      out += fmt::format("\\{:X} ", c);
    else
      out += ch;
  }
  return out + "\"";
}

std::string number(double v) { return std::isfinite(v) ? fmt::format("{:.6g}", v) : std::string("not measured"); }

std::string with_unit(double v, const std::string& unit) {
  if (!std::isfinite(v)) return "not measured";
  return unit.empty() ? number(v) : fmt::format("{} {}", number(v), unit);
}

std::string status_word(rig::db::RunStatus s) {
  switch (s) {
    case rig::db::RunStatus::kPassed: return "PASSED";
    case rig::db::RunStatus::kFailed: return "FAILED";
    case rig::db::RunStatus::kAborted: return "ABORTED";
    case rig::db::RunStatus::kRunning: return "RUNNING";
  }
  return "?";
}

std::size_t group_rank(const std::string& group) {
  static const char* const kOrder[] = {"conformance", "noise", "dynamics", "health", "link", "model"};
  return static_cast<std::size_t>(std::find(std::begin(kOrder), std::end(kOrder), group) - std::begin(kOrder));
}

double parse_utc(const std::string& iso) {
  int Y, M, D, hh, mm;
  double ss;
  if (std::sscanf(iso.c_str(), "%d-%d-%dT%d:%d:%lf", &Y, &M, &D, &hh, &mm, &ss) != 6) return std::nan("");
  std::tm tm{};
  tm.tm_year = Y - 1900;
  tm.tm_mon = M - 1;
  tm.tm_mday = D;
  tm.tm_hour = hh;
  tm.tm_min = mm;
  return static_cast<double>(::timegm(&tm)) + ss;
}

std::string utc_now() {
  const std::time_t t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

namespace {

// Screen and print share the plot sizing: a "full" plot is the text width (at most its drawn
// 900 px), a "half" plot half of it, so every plot of a page is scaled by the same factor and its
// text prints at one size (a plot is never stretched beyond its drawn size).
const char* kCss = R"CSS(
:root { color-scheme: light; }
* { box-sizing: border-box; }
body { font-family: %FONT%; color: #1a1a1a; background: #fff; margin: 20px auto; max-width: 964px; padding: 0 16px;
       font-size: 13.5px; line-height: 1.4; }
h1 { font-size: 21px; margin: 10px 0 2px; } h2 { font-size: 16.5px; margin: 22px 0 8px; border-bottom: 1px solid #bbb; padding-bottom: 3px; }
h3 { font-size: 14px; margin: 16px 0 6px; }
.runhead { display: flex; justify-content: space-between; gap: 12px; font-size: 11.5px; color: #444;
           border-bottom: 1px solid #999; padding-bottom: 4px; }
.purpose { margin: 0 0 10px; color: #333; }
.integrity { border: 3px solid #8b0000; background: #fff0f0; color: #5a0000; padding: 10px 16px; margin: 10px 0; }
.integrity .word { font-size: 22px; font-weight: 800; letter-spacing: 1px; }
.verdict { border-radius: 4px; padding: 12px 18px; color: #fff; margin: 10px 0 12px; }
.verdict .word { font-size: 36px; font-weight: 800; letter-spacing: 2px; }
.verdict .reason { font-size: 14.5px; margin-top: 4px; white-space: pre-wrap; }
.verdict.passed { background: #1b5e20; } .verdict.failed { background: #a31515; } .verdict.aborted { background: #8a4b00; }
.verdict.running { background: #455a64; }
table { border-collapse: collapse; width: 100%; margin: 6px 0 10px; }
th, td { border: 1px solid #c8c8c8; padding: 3px 7px; text-align: left; vertical-align: top; }
th { background: #f1f1f1; font-weight: 600; }
td.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
td.num small { display: block; white-space: normal; text-align: left; max-width: 28em; }
td.wrap { font-variant-numeric: tabular-nums; font-size: 12px; }
table.criteria td, table.criteria th { font-size: 12.5px; }
table.identity th { width: 17%; } table.identity td { width: 33%; }
tr.group th { background: #e4e8ee; font-size: 12.5px; text-transform: uppercase; letter-spacing: 0.5px; }
td.verdict-pass { color: #1b5e20; font-weight: 700; } td.verdict-fail { color: #a31515; font-weight: 700; }
td.verdict-marginal { color: #8a4b00; font-weight: 700; }
tr.fail-row td { background: #fdecea; } tr.marginal-row td { background: #fff6e0; }
code, pre { font-family: "DejaVu Sans Mono", ui-monospace, Menlo, Consolas, monospace; font-size: 11.5px; }
pre { background: #f7f7f7; border: 1px solid #ddd; padding: 8px; white-space: pre-wrap; word-break: break-word; }
svg.plot { display: block; height: auto; margin: 6px 0 4px; }
svg.plot.full { width: 100%; max-width: 900px; }
svg.plot.half { width: calc(50% - 6px); max-width: 444px; }
.pair { display: flex; gap: 12px; flex-wrap: nowrap; max-width: 900px; }
figure { margin: 0 0 14px; }
figcaption, .note { color: #333; font-size: 12px; margin: 2px 0 10px; max-width: 900px; }
.signoff { margin-top: 26px; border: 1px solid #777; padding: 10px 16px 14px; }
.signoff .line { display: flex; gap: 10px; margin: 20px 0 2px; align-items: flex-end; }
.signoff .line span { flex: 0 0 120px; font-weight: 600; }
.signoff .line div { flex: 1; border-bottom: 1px solid #222; min-height: 20px; padding-left: 4px; }
.signoff .line .printed { flex: 0 0 200px; }
footer { color: #666; font-size: 11px; margin-top: 20px; }
@page { size: %PAPER%; margin: 17mm 12mm 15mm 12mm;
  @top-left { content: %HL%; font-family: %FONT%; font-size: 8.5pt; color: #333; }
  @top-right { content: %HR%; font-family: %FONT%; font-size: 8.5pt; color: #333; }
  @bottom-left { content: %FL%; font-family: %FONT%; font-size: 8pt; color: #333; }
  @bottom-right { content: "page " counter(page) " of " counter(pages); font-family: %FONT%; font-size: 8.5pt; color: #333; }
}
@media print {
  body { margin: 0; max-width: none; padding: 0; font-size: 10.5px; }
  .runhead { display: none; }
  table.identity, tr, figure, .pair, svg.plot, .signoff, .verdict, .integrity { break-inside: avoid; page-break-inside: avoid; }
  h2, h3 { break-after: avoid; page-break-after: avoid; }
  pre { font-size: 9px; }
}
)CSS";

std::string replace_all(std::string s, std::string_view what, const std::string& with) {
  for (auto p = s.find(what); p != std::string::npos; p = s.find(what, p + with.size())) s.replace(p, what.size(), with);
  return s;
}

}  // namespace

std::string page(const PageSpec& spec) {
  std::string css = kCss;
  css = replace_all(css, "%FONT%", kPlotFontFamily);
  css = replace_all(css, "%PAPER%", spec.options.paper == Paper::letter ? "letter" : "A4");
  css = replace_all(css, "%HL%", css_string(spec.header_left));
  css = replace_all(css, "%HR%", css_string(spec.header_right));
  css = replace_all(css, "%FL%", css_string(spec.footer_left));
  const std::string generated = spec.options.generated_at.empty() ? utc_now() : spec.options.generated_at;
  return fmt::format(
      "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
      "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
      "<title>{}</title>\n<style>{}</style>\n</head>\n<body>\n"
      "<div class=\"runhead\"><span>{}</span><span>{}</span></div>\n{}\n"
      "<footer>{} &middot; generated by rig report at {} (UTC) &middot; self-contained: no scripts, no external "
      "resources.</footer>\n</body>\n</html>\n",
      h(spec.title), css, h(spec.header_left), h(spec.header_right), spec.body, h(spec.footer_left), h(generated));
}

}  // namespace rig::reports::html
