// `rig runs`: list recorded runs from the results database (never creates it).
#include <cstdio>
#include <memory>
#include <string>

#include <CLI/CLI.hpp>
#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include "rig/cli/command.hpp"
#include "rig/cli/db_commands.hpp"
#include "rig/core/lab_config.hpp"
#include "rig/db/results_db.hpp"
#include "rig/db/run_json.hpp"
#include "rig/support/errors.hpp"

// Named per command so the commands compile as one unity source (rig/cli/CMakeLists.txt).
namespace rig_cmd_runs {
namespace {

using namespace rig::db;
using namespace rig::cli;

struct RunsOpts {
  std::string db;
  bool json = false;
  std::string scenario;
  std::string since;
  std::string dut;
};

const bool runs_registered = rig::cli::register_command(
    {40, "runs", "List recorded runs from the results database", [](CLI::App& sub) -> rig::cli::Runner {
       auto o = std::make_shared<RunsOpts>();
       sub.add_option("--db", o->db, "results database file (default: $RIG_DB, rig.toml's database, else rig-results.sqlite)");
       sub.add_flag("--json", o->json, "print {\"runs\": [...]} (the shape of `rig run --json`)");
       sub.add_option("--scenario", o->scenario, "only runs of this scenario (exact name)");
       sub.add_option("--dut", o->dut, "only runs of this unit under test (exact serial number, as given to rig run --dut)");
       sub.add_option("--since", o->since, "only runs started at or after this UTC date (YYYY-MM-DD[THH:MM[:SS]])");
       return [o] {
         RunFilter filter;
         if (!o->scenario.empty()) filter.scenario = o->scenario;
         if (!o->dut.empty()) filter.dut = o->dut;
         const std::string db_path = rig::core::resolve_database(o->db).value;
         if (!o->since.empty()) filter.since = parse_since(o->since);
         auto db = open_existing(db_path);
         const auto runs = db.list_runs(filter);
         if (o->json) {
           nlohmann::json out = {{"runs", nlohmann::json::array()}};
           for (const auto& r : runs) out["runs"].push_back(run_to_json(r, db.get_metrics(r.id), db.get_criteria(r.id)));
           fmt::print("{}\n", out.dump(2));
           return rig::kExitOk;
         }
         if (runs.empty()) {
           fmt::print("no runs in {}{}\n", db_path, o->dut.empty() ? "" : " of dut " + o->dut);
           return rig::kExitOk;
         }
         fmt::print("{:>5}  {:<24}  {:<8}  {:<20}  {:<22}  {:<16}  {:<15}  {}\n", "id", "started_at (UTC)", "status",
                    "scenario", "board", "dut", "criteria passed", "operator");
         for (const auto& r : runs) {
           const auto n = count_criteria(db.get_criteria(r.id));
           fmt::print("{:>5}  {:<24}  {:<8}  {:<20}  {:<22}  {:<16}  {:<15}  {}\n", r.id, r.started_at,
                      to_string(r.status), r.scenario.empty() ? "-" : r.scenario, board_text(r),
                      r.dut.empty() ? "-" : r.dut,
                      n.total ? fmt::format("{}/{}{}", n.passed, n.total,
                                            n.marginal ? fmt::format(" ({} marginal)", n.marginal) : std::string())
                              : std::string("-"),
                      r.operator_name.empty() ? "-" : r.operator_name);
         }
         return rig::kExitOk;
       };
     }});

}  // namespace
}  // namespace rig_cmd_runs
