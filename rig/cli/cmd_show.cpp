// `rig show RUN`: one recorded run, its criteria (value, unit, limit, verdict) and its metrics
// (never creates the database).
#include <cstdio>
#include <memory>
#include <string>

#include <CLI/CLI.hpp>
#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include "rig/cli/command.hpp"
#include "rig/cli/db_commands.hpp"
#include "rig/core/phases.hpp"
#include "rig/core/lab_config.hpp"
#include "rig/db/results_db.hpp"
#include "rig/db/run_json.hpp"
#include "rig/support/errors.hpp"

// Named per command so the commands compile as one unity source (rig/cli/CMakeLists.txt).
namespace rig_cmd_show {
namespace {

using namespace rig::db;
using namespace rig::cli;

struct ShowOpts {
  std::string run;
  std::string db;
  bool json = false;
};

std::string segments_text(const nlohmann::json& s) {
  if (!s.is_object() || !s.contains("calibration") || !s.contains("scored")) return "-";
  auto window = [](const nlohmann::json& w) {
    const auto first = w.value("first", std::size_t{0}), n = w.value("samples", std::size_t{0});
    return fmt::format("{}-{} ({:g} s)", first, n ? first + n - 1 : first, w.value("duration_s", 0.0));
  };
  return fmt::format("calibration {} [{}], scored {}, {} quiet", window(s["calibration"]), s.value("rule", std::string()),
                     window(s["scored"]), s.value("quiet_samples", std::size_t{0}));
}

int show(const ShowOpts& o) {
  const auto id = parse_run_id(o.run);
  auto db = open_existing(rig::core::resolve_database(o.db).value);
  const auto run = require_run(db, id);
  const auto metrics = db.get_metrics(id);
  const auto criteria = db.get_criteria(id);
  if (o.json) {
    auto j = run_to_json(run, metrics, criteria);
    j["streams"] = nlohmann::json::array();
    for (const auto& s : db.list_streams(id))
      j["streams"].push_back({{"kind", to_string(s.kind)}, {"encoding", to_string(s.encoding)},
                              {"sample_count", s.sample_count}, {"rate_hz", s.rate_hz}, {"stored_bytes", s.stored_bytes}});
    fmt::print("{}\n", j.dump(2));
    return rig::kExitOk;
  }
  fmt::print("run {}  {}{}\n", run.id, to_string(run.status), run.reason.empty() ? "" : "  (" + run.reason + ")");
  fmt::print("  scenario     {}\n", run.scenario.empty() ? "-" : run.scenario);
  fmt::print("  board        {}\n", board_text(run));
  fmt::print("  started_at   {}\n", run.started_at);
  fmt::print("  ended_at     {}\n", run.ended_at.empty() ? "-" : run.ended_at);
  fmt::print("  host / pid   {} / {}\n", run.host, run.writer_pid);
  fmt::print("  dut          {}\n", run.dut.empty() ? "-" : run.dut);
  fmt::print("  operator     {}{}\n", run.operator_name.empty() ? "-" : run.operator_name,
             run.operator_source.empty() ? "" : " (from " + run.operator_source + ")");
  fmt::print("  station      {}\n", run.station.empty() ? "-" : run.station);
  fmt::print("  rig version  {}\n", run.rig_version.empty() ? "-" : run.rig_version);
  fmt::print("  port         {}\n", run.port.empty() ? "-" : run.port);
  fmt::print("  seed         {}\n", run.seed ? std::to_string(*run.seed) : std::string("-"));
  fmt::print("  samples      {}\n", run.sample_count);
  fmt::print("  signal unit  {}\n", run.signal_unit.empty() ? "-" : run.signal_unit);
  fmt::print("  held out     {}\n", segments_text(run.segments));
  if (const std::string model = rig::core::model_summary(metrics); !model.empty()) fmt::print("  model        {}\n", model);
  if (!run.failed_phase.empty())
    fmt::print("  failed phase {}{}\n", run.failed_phase, run.error_kind.empty() ? "" : " (error kind " + run.error_kind + ")");
  if (run.recorded_schema > 0 && run.recorded_schema < 3)
    fmt::print("  recorded by  schema 2 (a metric limited twice kept only its last limit; a failure it overwrote is "
               "recovered from the reason)\n");

  const auto n = count_criteria(criteria);
  if (n.total)
    fmt::print("\ncriteria: {} of {} passed{}\n", n.passed, n.total,
               n.marginal ? fmt::format(" ({} marginal)", n.marginal) : std::string());
  else
    fmt::print("\ncriteria: none recorded\n");
  if (!criteria.empty()) {
    fmt::print("{:<28}  {:>14}  {:<12}  {:<22}  {:<8}  {}\n", "criterion", "value", "unit", "limit", "verdict", "keys");
    for (const auto& c : criteria) {
      std::string keys = c.keys;
      if (c.origin == "schema-2") keys = "(stored by schema 2)";
      if (c.origin == "schema-2-reason") keys = "(recovered from the reason)";
      fmt::print("{:<28}  {:>14}  {:<12}  {:<22}  {:<8}  {}\n", c.metric, value_text(c.value), c.unit.empty() ? "-" : c.unit,
                 c.limit_text(), c.pass ? (c.marginal ? "MARGINAL" : "PASS") : "FAIL", keys);
    }
  }
  if (!metrics.empty()) fmt::print("\n{:<28}  {:>14}  {:<12}  {}\n", "metric", "value", "unit", "group");
  for (const auto& m : metrics)
    fmt::print("{:<28}  {:>14}  {:<12}  {}\n", m.name, value_text(m.value), m.unit.empty() ? "-" : m.unit,
               m.group.empty() ? "-" : m.group);
  const auto streams = db.list_streams(id);
  if (!streams.empty()) {
    fmt::print("\nstreams\n");
    for (const auto& s : streams)
      fmt::print("  {:<10} {:>9} samples at {} Hz, {} ({} bytes stored)\n", to_string(s.kind), s.sample_count, s.rate_hz,
                 to_string(s.encoding), s.stored_bytes);
  }
  return rig::kExitOk;
}

const bool show_registered = rig::cli::register_command(
    {41, "show", "Show one recorded run: its criteria and metrics", [](CLI::App& sub) -> rig::cli::Runner {
       auto o = std::make_shared<ShowOpts>();
       sub.add_option("run", o->run, "run id (see `rig runs`)")->required();
       sub.add_option("--db", o->db, "results database file (default: $RIG_DB, rig.toml's database, else rig-results.sqlite)");
       sub.add_flag("--json", o->json, "print the run as JSON (one element of `rig runs --json`)");
       return [o] { return show(*o); };
     }});

}  // namespace
}  // namespace rig_cmd_show
