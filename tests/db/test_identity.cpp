// Schema 4: who and what was tested (dut, station, operator_source). Old databases stay
// readable: the schema-2 fixture (tests/db/fixtures/schema2) and a schema-3 file written by
// this rig stopped at version 3 migrate in place, keep every run, and show the new fields empty.
#include <sqlite3.h>

#include <filesystem>

#include <gtest/gtest.h>

#include "rig/db/results_db.hpp"
#include "rig/db/run_json.hpp"
#include "temp_db.hpp"

using namespace rig::db;
namespace fs = std::filesystem;

namespace {
const fs::path kFixture = fs::path(RIG_SOURCE_DIR) / "tests/db/fixtures/schema2/schema2.sqlite";
}

TEST(Identity, LatestSchemaIsFiveWithTheIdentityColumns) {
  TempDir dir;
  auto db = ResultsDb::open(dir.file("r.sqlite"));
  EXPECT_EQ(ResultsDb::latest_schema_version(), 5);
  RunInfo info;
  info.operator_name = "alice";
  info.operator_source = "rig.toml:3";
  info.dut = "SN-0042";
  info.station = "lab-a/bench-3";
  const auto a = db.begin_run(info);
  info.dut = "SN-0043";
  const auto b = db.begin_run(info);
  RunFilter only;
  only.dut = "SN-0042";
  const auto runs = db.list_runs(only);
  ASSERT_EQ(runs.size(), 1u);
  EXPECT_EQ(runs[0].id, a);
  EXPECT_EQ(runs[0].station, "lab-a/bench-3");
  EXPECT_EQ(runs[0].operator_source, "rig.toml:3");
  EXPECT_EQ(runs[0].recorded_schema, 5);
  EXPECT_EQ(db.list_runs().size(), 2u);
  const auto j = run_to_json(*db.get_run(b), {}, {});
  EXPECT_EQ(j["dut"], "SN-0043");
  EXPECT_EQ(j["station"], "lab-a/bench-3");
  EXPECT_EQ(j["operator_source"], "rig.toml:3");
  EXPECT_EQ(scalar(dir.file("r.sqlite"), "SELECT count(*) FROM sqlite_master WHERE name = 'runs_dut'"), 1);
}

TEST(Identity, SchemaTwoFixtureMigratesToFiveAndReadsBack) {
  ASSERT_TRUE(fs::exists(kFixture)) << kFixture;
  TempDir dir;
  const std::string path = dir.file("schema2.sqlite");
  fs::copy_file(kFixture, path);
  ASSERT_EQ(scalar(path, "PRAGMA user_version"), 2);
  const auto before = scalar(path, "SELECT count(*) FROM runs");
  auto db = ResultsDb::open(path);
  EXPECT_EQ(db.schema_version(), 5);
  const auto runs = db.list_runs();
  ASSERT_EQ(static_cast<std::int64_t>(runs.size()), before);
  for (const auto& r : runs) {
    EXPECT_EQ(r.recorded_schema, 2);
    EXPECT_TRUE(r.dut.empty());
    EXPECT_TRUE(r.station.empty());
    EXPECT_TRUE(r.operator_source.empty());
    const auto j = run_to_json(r, db.get_metrics(r.id), db.get_criteria(r.id));
    EXPECT_TRUE(j["dut"].is_null()) << "not recorded, rather than an empty serial number";
    EXPECT_TRUE(j["operator_source"].is_null());
  }
  EXPECT_EQ(scalar(path, "SELECT count(*) FROM schema_migrations"), 5);
}

TEST(Identity, SchemaThreeDatabaseMigratesInPlace) {
  TempDir dir;
  const std::string path = dir.file("schema3.sqlite");
  std::int64_t id = 0;
  {
    OpenOptions three;
    three.target_version = 3;
    auto db = ResultsDb::open(path, three);
    ASSERT_EQ(db.schema_version(), 3);
    // A run as the schema-3 rig wrote it (its INSERT knew no identity columns).
    ASSERT_EQ(sqlite3_exec(db.handle(),
                           "INSERT INTO runs (started_at, ended_at, host, operator, rig_version, port, status, reason, "
                           "writer_pid, recorded_schema, failed_phase, error_kind) VALUES ('2026-12-01T00:00:00.000Z', "
                           "'2026-12-01T00:00:01.000Z', 'h', 'old', '0.1.0', 'emulator', 'aborted', 'link lost', 1, 3, "
                           "'stream', 'closed')",
                           nullptr, nullptr, nullptr),
              SQLITE_OK);
    id = sqlite3_last_insert_rowid(db.handle());
  }
  EXPECT_EQ(scalar(path, "SELECT count(*) FROM pragma_table_info('runs') WHERE name = 'dut'"), 0);
  auto db = ResultsDb::open(path);
  EXPECT_EQ(db.schema_version(), 5);
  const auto r = db.get_run(id);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->operator_name, "old");
  EXPECT_EQ(r->status, RunStatus::kAborted);
  EXPECT_EQ(r->failed_phase, "stream");
  EXPECT_EQ(r->error_kind, "closed");
  EXPECT_TRUE(r->dut.empty());
  RunFilter none;
  none.dut = "SN-1";
  EXPECT_TRUE(db.list_runs(none).empty());
}
