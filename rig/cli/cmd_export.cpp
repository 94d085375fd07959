// `rig export`: write a recorded stream of a run to CSV (never creates the database).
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
#include "rig/support/output_file.hpp"

// Named per command so the commands compile as one unity source (rig/cli/CMakeLists.txt).
namespace rig_cmd_export {
namespace {

using namespace rig::db;
using namespace rig::cli;

struct ExportOpts {
  std::string run;
  std::string db;  // empty: $RIG_DB, rig.toml, rig-results.sqlite (rig::core::resolve_database)
  std::string stream;
  std::string out;
};

const bool export_registered = rig::cli::register_command(
    {42, "export", "Write a recorded stream of a run to CSV", [](CLI::App& sub) -> rig::cli::Runner {
       auto o = std::make_shared<ExportOpts>();
       sub.add_option("run", o->run, "run id (see `rig runs`)")->required();
       sub.add_option("--stream", o->stream, "raw, board or reference")->required();
       sub.add_option("--db", o->db, "results database file (default: $RIG_DB, rig.toml's database, else rig-results.sqlite)");
       sub.add_option("--out", o->out, "CSV file to write (index,time_s,value)")->required();
       return [o] {
         o->db = rig::core::resolve_database(o->db).value;
         const auto id = parse_run_id(o->run);
         StreamKind kind;
         try {
           kind = stream_kind_from_string(o->stream);
         } catch (const std::invalid_argument& e) {
           throw rig::InputError("--stream", std::nullopt, o->stream, e.what());
         }
         rig::OutputCheck().database(o->db).output("--out", o->out).verify();
         auto db = open_existing(o->db);
         require_run(db, id);
         double rate_hz = 0.0;
         bool found = false;
         for (const auto& s : db.list_streams(id))
           if (s.kind == kind) {
             found = true;
             rate_hz = s.rate_hz;
           }
         if (!found)
           throw rig::InputError(db.path(), std::nullopt, fmt::format("run {}", id),
                                 fmt::format("no '{}' stream recorded", o->stream));
         const auto values = db.get_stream(id, kind);
         rig::AtomicOutput out("--out", o->out);  // the old file stays until the new one is complete
         std::FILE* f = out.file();
         fmt::print(f, "index,time_s,value\n");
         for (std::size_t i = 0; i < values.size(); ++i)
           fmt::print(f, "{},{},{}\n", i, rate_hz > 0.0 ? static_cast<double>(i) / rate_hz : 0.0, values[i]);
         out.commit();
         fmt::print(stderr, "rig export: {} samples of run {} '{}' -> {}\n", values.size(), id, o->stream, o->out);
         return rig::kExitOk;
       };
     }});

}  // namespace
}  // namespace rig_cmd_export
