// Schema creation, migrations and version refusal.
#include <sqlite3.h>

#include <filesystem>

#include <gtest/gtest.h>

#include "rig/db/results_db.hpp"
#include "rig/support/errors.hpp"
#include "temp_db.hpp"

using namespace rig::db;

namespace {
void raw_exec(const std::string& path, const std::string& sql) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, nullptr), SQLITE_OK) << sqlite3_errmsg(db);
  sqlite3_close(db);
}
}  // namespace

TEST(Schema, FreshFileGetsLatestVersion) {
  TempDir dir;
  const auto path = dir.file("r.sqlite");
  {
    auto db = ResultsDb::open(path);
    EXPECT_EQ(db.schema_version(), ResultsDb::latest_schema_version());
  }
  EXPECT_EQ(scalar(path, "PRAGMA user_version"), ResultsDb::latest_schema_version());
  EXPECT_EQ(scalar(path, "SELECT count(*) FROM schema_migrations"), ResultsDb::latest_schema_version());
  EXPECT_EQ(scalar(path, "SELECT count(*) FROM schema_migrations WHERE applied_at LIKE '____-__-__T__:__:__.___Z'"),
            ResultsDb::latest_schema_version());
  for (const char* t : {"boards", "scenarios", "runs", "metrics", "criteria", "streams"})
    EXPECT_EQ(scalar(path, std::string("SELECT count(*) FROM sqlite_master WHERE type='table' AND name='") + t + "'"), 1)
        << t;
  // WAL is a property of the file: a plain connection sees it.
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  sqlite3_prepare_v2(db, "PRAGMA journal_mode", -1, &st, nullptr);
  ASSERT_EQ(sqlite3_step(st), SQLITE_ROW);
  EXPECT_STREQ(reinterpret_cast<const char*>(sqlite3_column_text(st, 0)), "wal");
  sqlite3_finalize(st);
  sqlite3_close(db);
}

TEST(Schema, MigratesVersionZeroFile) {
  // An existing SQLite file at user_version 0 (no rig tables yet, some unrelated table).
  TempDir dir;
  const auto path = dir.file("v0.sqlite");
  raw_exec(path, "CREATE TABLE notes (x TEXT); INSERT INTO notes VALUES ('kept');");
  ASSERT_EQ(scalar(path, "PRAGMA user_version"), 0);
  { auto db = ResultsDb::open(path); }
  EXPECT_EQ(scalar(path, "PRAGMA user_version"), ResultsDb::latest_schema_version());
  EXPECT_EQ(scalar(path, "SELECT count(*) FROM notes"), 1);
  EXPECT_EQ(scalar(path, "SELECT min(version) FROM schema_migrations"), 1);
}

TEST(Schema, MigratesOlderVersionKeepingData) {
  ASSERT_GE(ResultsDb::latest_schema_version(), 3);
  TempDir dir;
  const auto path = dir.file("v1.sqlite");
  {
    OpenOptions o;
    o.target_version = 1;
    auto db = ResultsDb::open(path, o);
    EXPECT_EQ(db.schema_version(), 1);
  }
  // Rows as the version-1 code wrote them (its metrics table carried the limits).
  raw_exec(path,
           "INSERT INTO runs (id, started_at, ended_at, host, status, writer_pid, sample_count) "
           "VALUES (7, '2026-01-01T00:00:00.000Z', '2026-01-01T00:00:01.000Z', 'h', 'passed', 1, 10);"
           "INSERT INTO metrics (run_id, name, value, unit, limit_text, limit_value, comparison, pass) "
           "VALUES (7, 'var_ratio', 18.0, 'ratio', '>= 10', 10.0, '>=', 1), (7, 'raw_mean', 2.5, 'units', '', NULL, '', NULL);");
  EXPECT_EQ(scalar(path, "SELECT count(*) FROM sqlite_master WHERE type='index' AND name='runs_started_at'"), 0);
  auto db = ResultsDb::open(path);
  EXPECT_EQ(db.schema_version(), ResultsDb::latest_schema_version());
  EXPECT_EQ(scalar(path, "SELECT count(*) FROM sqlite_master WHERE type='index' AND name='runs_started_at'"), 1);
  EXPECT_EQ(scalar(path, "SELECT count(*) FROM schema_migrations"), ResultsDb::latest_schema_version());
  ASSERT_TRUE(db.get_run(7));
  EXPECT_EQ(db.get_run(7)->status, RunStatus::kPassed);
  EXPECT_EQ(db.get_run(7)->recorded_schema, 2);
  const auto metrics = db.get_metrics(7);
  ASSERT_EQ(metrics.size(), 2u);
  EXPECT_EQ(metrics.at(0).value, 18.0);
  const auto criteria = db.get_criteria(7);
  ASSERT_EQ(criteria.size(), 1u);  // only the limited metric is a criterion
  EXPECT_EQ(criteria[0].metric, "var_ratio");
  EXPECT_EQ(criteria[0].limit_text(), ">= 10");
  EXPECT_TRUE(criteria[0].pass);
  EXPECT_EQ(criteria[0].origin, "schema-2");
}

TEST(Schema, RefusesNewerVersionUntouched) {
  TempDir dir;
  const auto path = dir.file("future.sqlite");
  { auto db = ResultsDb::open(path); }
  const int future = ResultsDb::latest_schema_version() + 5;
  raw_exec(path, "PRAGMA user_version = " + std::to_string(future));
  try {
    auto db = ResultsDb::open(path);
    FAIL() << "opened a newer database";
  } catch (const DbError& e) {
    EXPECT_NE(std::string(e.what()).find("newer"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
  EXPECT_EQ(scalar(path, "PRAGMA user_version"), future);
}

TEST(Schema, ReadOnlyOpenDoesNotCreate) {
  TempDir dir;
  const auto path = dir.file("absent.sqlite");
  OpenOptions o;
  o.create = false;
  EXPECT_THROW(ResultsDb::open(path, o), rig::InputError);
  EXPECT_FALSE(std::filesystem::exists(path));
}

TEST(Schema, ForeignKeysEnforced) {
  TempDir dir;
  auto db = ResultsDb::open(dir.file("fk.sqlite"));
  RunInfo info;
  info.scenario_ref = 12345;  // no such scenario
  EXPECT_THROW(db.begin_run(info), DbError);
}
