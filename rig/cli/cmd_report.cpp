// `rig report RUN --out report.html [--pdf report.pdf]` and `rig report --trend --out trend.html`:
// self-contained HTML reports from the results database (never creates it). See docs/reports.md.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <memory>
#include <stdexcept>
#include <string>

#include <CLI/CLI.hpp>
#include <fmt/core.h>

#include "reports/chromium.hpp"
#include "reports/report.hpp"
#include "rig/cli/command.hpp"
#include "rig/cli/db_commands.hpp"
#include "rig/core/lab_config.hpp"
#include "rig/db/results_db.hpp"
#include "rig/db/run_view.hpp"
#include "rig/support/errors.hpp"
#include "rig/support/output_file.hpp"

// Named per command so the commands compile as one unity source (rig/cli/CMakeLists.txt).
namespace rig_cmd_report {
namespace {

struct ReportOpts {
  std::string run;
  std::string db;  // empty: $RIG_DB, rig.toml, rig-results.sqlite (rig::core::resolve_database)
  std::string out;
  std::string pdf;
  bool trend = false;
  std::string scenario;
  std::string since;
  std::string paper = "a4";
};

void write_file(const std::string& path, const std::string& text) { rig::write_output_file("--out", path, text); }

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
       sub.add_option("--paper", o->paper, "page size of the print layout and the PDF: a4 or letter")
           ->check(CLI::IsMember({"a4", "letter"}))
           ->capture_default_str();
       sub.footer("Exit codes: 0 written; 2 bad input, no such run or database, a PDF that could not be made; 3 infrastructure "
                  "(database busy or unreadable); 4 written, but the run's stored data is damaged (a stream fails its "
                  "CRC-32 or is missing): the report says so. (rig run: 129/130/143 interrupted by SIGHUP/SIGINT/SIGTERM.)");
       return [o] {
         o->db = rig::core::resolve_database(o->db).value;
         if (o->trend && !o->run.empty())
           throw rig::InputError("RUN", std::nullopt, o->run, "give either a run id or --trend, not both");
         if (!o->trend && o->run.empty()) throw rig::InputError("RUN", "a run id is required (or --trend)");
         if (!o->trend && (!o->scenario.empty() || !o->since.empty()))
           throw rig::InputError("--scenario/--since", "only with --trend");
         std::int64_t run_id = 0;
         const bool latest = o->run == "latest";
         if (!o->trend && !latest) run_id = rig::cli::parse_run_id(o->run, "a positive integer, or \"latest\"");
         rig::db::RunFilter filter;
         if (!o->scenario.empty()) filter.scenario = o->scenario;
         if (!o->since.empty()) filter.since = rig::cli::parse_since(o->since);
         rig::OutputCheck().database(o->db).output("--out", o->out).output("--pdf", o->pdf).verify();
         auto db = rig::cli::open_existing(o->db);  // read-only: a report changes nothing
         rig::reports::ReportOptions ro;
         ro.paper = o->paper == "letter" ? rig::reports::Paper::letter : rig::reports::Paper::a4;
         std::string html;
         std::vector<std::string> damage;
         if (o->trend) {
           html = rig::reports::render_trend_report(rig::db::build_trend_view(db, filter), ro);
         } else {
           if (latest) {
             for (const auto& r : db.list_runs()) run_id = std::max(run_id, r.id);
             if (run_id == 0) throw rig::InputError(o->db, "the database holds no run");
           }
           if (!db.get_run(run_id)) throw rig::InputError(o->db, std::nullopt, fmt::format("run {}", run_id), "no such run");
           const rig::db::RunView view = rig::db::build_run_view(db, run_id);
           damage = view.integrity_problems;
           html = rig::reports::render_run_report(view, ro);
         }
         write_file(o->out, html);
         fmt::print("wrote {}\n", o->out);
         if (!o->pdf.empty()) {
           try {
             rig::reports::render_pdf(o->out, o->pdf);
           } catch (const rig::InputError&) {
             throw;  // names --pdf already
           } catch (const std::runtime_error& e) {
             throw rig::InputError("--pdf", std::nullopt, o->pdf, e.what());
           }
           fmt::print("wrote {}\n", o->pdf);
         }
         if (!damage.empty()) {
           for (const auto& d : damage) fmt::print(stderr, "rig: error: run {}: {}\n", run_id, d);
           fmt::print(stderr, "rig: error: run {}: the report is written but incomplete: it says so on its first page\n",
                      run_id);
           return rig::kExitDamaged;
         }
         return rig::kExitOk;
       };
     }});

}  // namespace
}  // namespace rig_cmd_report
