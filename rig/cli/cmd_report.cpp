// `rig report RUN --out report.html [--pdf report.pdf]` and `rig report --trend --out trend.html`:
// self-contained HTML reports from the results database (never creates it). See docs/reports.md.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <memory>
#include <regex>
#include <stdexcept>
#include <string>

#include <CLI/CLI.hpp>
#include <fmt/core.h>

#include "reports/chromium.hpp"
#include "reports/report.hpp"
#include "rig/cli/command.hpp"
#include "rig/core/lab_config.hpp"
#include "rig/db/results_db.hpp"
#include "rig/support/errors.hpp"

namespace {

struct ReportOpts {
  std::string run;
  std::string db;  // empty: $RIG_DB, rig.toml, rig-results.sqlite (rig::core::resolve_database)
  std::string out;
  std::string pdf;
  bool trend = false;
  std::string scenario;
  std::string since;
};

void write_file(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  if (!f) throw rig::InputError("--out", std::nullopt, path, "cannot open for writing");
  f << text;
  f.close();
  if (!f) throw rig::InputError("--out", std::nullopt, path, "write failed");
}

const bool registered = rig::cli::register_command(
    {45, "report", "Write a self-contained HTML (and PDF) report of a run, or a trend report",
     [](CLI::App& sub) -> rig::cli::Runner {
       auto o = std::make_shared<ReportOpts>();
       sub.add_option("RUN", o->run, "run id (see `rig runs`), or `latest`; omit with --trend");
       sub.add_option("--db", o->db, "results database file (default: $RIG_DB, rig.toml's database, else rig-results.sqlite)");
       sub.add_option("--out", o->out, "HTML file to write")->required();
       sub.add_option("--pdf", o->pdf, "also render the report to this PDF (headless Chromium)");
       sub.add_flag("--trend", o->trend, "trend of every criterion over the runs instead of one run");
       sub.add_option("--scenario", o->scenario, "--trend: only runs of this scenario (exact name)");
       sub.add_option("--since", o->since, "--trend: only runs started at or after this UTC date (YYYY-MM-DD[THH:MM[:SS]])");
       return [o] {
         o->db = rig::core::resolve_database(o->db).value;
         if (o->trend && !o->run.empty())
           throw rig::InputError("RUN", std::nullopt, o->run, "give either a run id or --trend, not both");
         if (!o->trend && o->run.empty()) throw rig::InputError("RUN", "a run id is required (or --trend)");
         if (!o->trend && (!o->scenario.empty() || !o->since.empty()))
           throw rig::InputError("--scenario/--since", "only with --trend");
         std::int64_t run_id = 0;
         const bool latest = o->run == "latest";
         if (!o->trend && !latest) {
           static const std::regex kId("[0-9]{1,18}");
           if (!std::regex_match(o->run, kId))
             throw rig::InputError("RUN", std::nullopt, o->run, "not a run id (a positive integer, or \"latest\")");
           run_id = std::stoll(o->run);
         }
         rig::db::RunFilter filter;
         if (!o->scenario.empty()) filter.scenario = o->scenario;
         if (!o->since.empty()) {
           static const std::regex kDate(R"([0-9]{4}-[0-9]{2}-[0-9]{2}(T[0-9]{2}:[0-9]{2}(:[0-9]{2}(\.[0-9]+)?)?Z?)?)");
           if (!std::regex_match(o->since, kDate))
             throw rig::InputError("--since", std::nullopt, o->since, "expected YYYY-MM-DD or YYYY-MM-DDTHH:MM[:SS] (UTC)");
           filter.since = o->since;
         }
         if (!std::filesystem::exists(o->db)) throw rig::InputError("--db", std::nullopt, o->db, "no such results database");
         rig::db::OpenOptions oo;
         oo.create = false;
         oo.recover = false;  // a report reads; it does not change run states
         auto db = rig::db::ResultsDb::open(o->db, oo);
         std::string html;
         if (o->trend) {
           html = rig::reports::render_trend_report(db, filter);
         } else {
           if (latest) {
             for (const auto& r : db.list_runs()) run_id = std::max(run_id, r.id);
             if (run_id == 0) throw rig::InputError(o->db, "the database holds no run");
           }
           if (!db.get_run(run_id)) throw rig::InputError(o->db, std::nullopt, fmt::format("run {}", run_id), "no such run");
           html = rig::reports::render_run_report(db, run_id);
         }
         write_file(o->out, html);
         fmt::print("wrote {}\n", o->out);
         if (!o->pdf.empty()) {
           try {
             rig::reports::render_pdf(o->out, o->pdf);
           } catch (const std::runtime_error& e) {
             throw rig::InputError("--pdf", std::nullopt, o->pdf, e.what());
           }
           fmt::print("wrote {}\n", o->pdf);
         }
         return rig::kExitOk;
       };
     }});

}  // namespace
