// HTML reports of stored runs: one run (`rig report RUN`) and the trend of every criterion over
// many runs (`rig report --trend`). Each renders a plain view rig/db built (rig/db/run_view.hpp)
// into ONE self-contained HTML page: inline CSS, inline SVG plots, no scripts, no external
// requests. Every string from the database is escaped. Nothing here reads the database, parses a
// scenario or recomputes a figure the run stored; what is computed here is presentation only
// (histogram bins, envelopes of the stored streams, unit conversions of stored limits). Layout,
// figures and their sources: docs/reports.md.
#pragma once

#include <string>

#include "reports/html.hpp"
#include "rig/db/run_view.hpp"
#include "rig/support/paper_figures.hpp"

namespace rig::reports {

// The paper's tables (Ma Xing et al. 2007), set beside the measured figures of the paper
// reproduction (a scenario with `reproduces = "paper-table2"`).
// The figures themselves: rig/support/paper_figures.hpp.
struct PaperTable2 : rig::paper::Table2 {
  static constexpr double kTable1RawVariance = rig::paper::kTable1SeriesVariance;  // the same original series
};

std::string render_run_report(const rig::db::RunView& run, const ReportOptions& options = {});
// Whether the run report draws the noise figures (time series, histograms, Allan deviation of the
// quiet scored samples): when the scenario judges noise, or when the record has no motion.
bool shows_noise_figures(const rig::db::RunView& run);
std::string render_trend_report(const rig::db::TrendView& trend, const ReportOptions& options = {});

}  // namespace rig::reports
