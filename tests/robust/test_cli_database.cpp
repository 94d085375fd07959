// #12 items 2 and 3: an unusable --db is refused; the read-only commands need no write permission
// and never create or change a file. Before: `rig run --db ""` printed PASSED and "results in ",
// exit 0 (SQLite's private temporary database); `rig runs` as another user on a root-owned
// database failed with "attempt to write a readonly database"; `rig runs` on a 0-byte file wrote
// a schema into it; a read-only open left -wal and -shm files behind; `rig runs` migrated an old
// schema in place.
#include <signal.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "rig/db/results_db.hpp"

using namespace robust;

namespace {

// The first column of `sql`'s first row, read through the plain SQLite API (with the write-ahead
// log when one exists; its -wal and -shm must exist already, or SQLite would create them).
std::int64_t scalar(const std::string& path, const std::string& sql) {
  sqlite3* db = nullptr;
  const bool wal = fs::exists(path + "-wal");
  sqlite3_open_v2(("file:" + path + (wal ? "?mode=ro" : "?mode=ro&immutable=1")).c_str(), &db,
                  SQLITE_OPEN_READONLY | SQLITE_OPEN_URI, nullptr);
  sqlite3_stmt* st = nullptr;
  std::int64_t v = -1;
  if (sqlite3_prepare_v2(db, sql.c_str(), -1, &st, nullptr) == SQLITE_OK && sqlite3_step(st) == SQLITE_ROW)
    v = sqlite3_column_int64(st, 0);
  sqlite3_finalize(st);
  sqlite3_close(db);
  return v;
}

// Runs `rig ARGS` as a user without write permission on the database and its folder: `nobody`
// when this test runs as root (which chmod cannot stop), else the caller after chmod.
std::string unprivileged() { return ::geteuid() == 0 ? "setpriv --reuid=nobody --regid=nogroup --clear-groups " : ""; }

}  // namespace

TEST(Database, AnUnusableDbIsRefusedBeforeAnyRun) {
  Workdir d;
  d.write("tiny.toml", tiny_scenario());
  d.write("notes.txt", "not a database, and it stays as it is\n");
  fs::create_directories(d.path() / "folder");
  struct Case {
    std::string db, why;
  };
  for (const Case& c : {Case{"''", "an empty path"}, Case{"folder", "is a directory"}, Case{":memory:", "in-memory"},
                        Case{"notes.txt", "not an SQLite database"}, Case{"no/such/folder/r.sqlite", "does not exist"}}) {
    const Cmd r = d.rig("run tiny.toml --db " + c.db + emulator_flag());
    EXPECT_EQ(r.code, 2) << c.db << "\n" << r.all();
    EXPECT_NE(r.err.find("--db"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(c.why), std::string::npos) << r.err;
    EXPECT_EQ(r.out.find("PASSED"), std::string::npos) << "no run may start: " << r.out;
  }
  EXPECT_EQ(slurp(d.file("notes.txt")), "not a database, and it stays as it is\n");
}

TEST(Database, ReadOnlyCommandsWorkWithoutWritePermissionAndChangeNothing) {
  Workdir d;
  make_database(d);
  fs::create_directories(d.path() / "out");
  fs::permissions(d.path() / "out", fs::perms::all);  // where the unprivileged user writes its outputs
  fs::permissions(d.file("v.sqlite"), fs::perms::owner_read | fs::perms::group_read | fs::perms::others_read);
  if (::geteuid() != 0) fs::permissions(d.path(), fs::perms::owner_read | fs::perms::owner_exec | fs::perms::group_read |
                                                      fs::perms::group_exec | fs::perms::others_read | fs::perms::others_exec);
  const Snapshot before = Snapshot::of(d.file("v.sqlite"));
  const std::string as = unprivileged();
  for (const std::string args : {"runs --db v.sqlite", "runs --db v.sqlite --json", "show 1 --db v.sqlite",
                                 "show 1 --db v.sqlite --json", "export 1 --stream board --db v.sqlite --out out/b.csv",
                                 "report 1 --db v.sqlite --out out/r.html", "report --trend --db v.sqlite --out out/t.html"}) {
    const Cmd c = d.rig(args, as);
    EXPECT_EQ(c.code, 0) << args << "\n" << c.all();
    EXPECT_EQ(c.err.find("readonly"), std::string::npos) << c.err;
    EXPECT_FALSE(fs::exists(d.file("v.sqlite-wal"))) << args;
    EXPECT_FALSE(fs::exists(d.file("v.sqlite-shm"))) << args;
  }
  EXPECT_TRUE(Snapshot::of(d.file("v.sqlite")) == before);
  EXPECT_NE(slurp(d.file("out/b.csv")).find("index,time_s,value"), std::string::npos);
}

TEST(Database, ReadOnlyCommandsLeaveNoSideFilesEvenWithWritePermission) {
  Workdir d;
  make_database(d);
  const Snapshot before = Snapshot::of(d.file("v.sqlite"));
  ASSERT_EQ(d.rig("runs --db v.sqlite").code, 0);
  ASSERT_EQ(d.rig("show 1 --db v.sqlite --json").code, 0);
  EXPECT_FALSE(fs::exists(d.file("v.sqlite-wal")));
  EXPECT_FALSE(fs::exists(d.file("v.sqlite-shm")));
  EXPECT_TRUE(Snapshot::of(d.file("v.sqlite")) == before);
}

TEST(Database, AnEmptyFileStaysEmptyAndAMissingOneIsNotCreated) {
  Workdir d;
  d.write("empty.sqlite", "");
  for (const std::string cmd : {"runs", "show 1", "export 1 --stream raw --out x.csv", "report 1 --out r.html"}) {
    const Cmd c = d.rig(cmd + " --db empty.sqlite");
    EXPECT_EQ(c.code, 2) << cmd << "\n" << c.all();
    EXPECT_NE(c.err.find("empty file (0 bytes)"), std::string::npos) << c.err;
    EXPECT_EQ(fs::file_size(d.file("empty.sqlite")), 0u) << cmd;
    const Cmd m = d.rig(cmd + " --db missing.sqlite");
    EXPECT_EQ(m.code, 2) << m.all();
    EXPECT_NE(m.err.find("no such results database"), std::string::npos) << m.err;
    EXPECT_FALSE(fs::exists(d.file("missing.sqlite")));
  }
  EXPECT_FALSE(fs::exists(d.file("empty.sqlite-wal")));
  EXPECT_FALSE(fs::exists(d.file("empty.sqlite-shm")));
}

TEST(Database, ReadingWhileAWriterHasTheDatabaseOpenSeesItsCommittedRun) {
  Workdir d;
  const std::string path = d.file("v.sqlite");
  int ready[2], release[2];
  ASSERT_EQ(::pipe(ready), 0);
  ASSERT_EQ(::pipe(release), 0);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    auto db = rig::db::ResultsDb::open(path);
    rig::db::RunInfo info;
    info.operator_name = "writer";
    db.begin_run(info);
    char c = 1;
    (void)!::write(ready[1], &c, 1);
    (void)!::read(release[0], &c, 1);
    ::_exit(0);
  }
  char c = 0;
  ASSERT_EQ(::read(ready[0], &c, 1), 1);
  ASSERT_TRUE(fs::exists(path + "-wal"));  // the writer's log: the read must use it, not ignore it
  const Cmd runs = d.rig("runs --db v.sqlite --json", unprivileged());
  (void)!::write(release[1], &c, 1);
  int status = 0;
  ::waitpid(child, &status, 0);
  ASSERT_EQ(runs.code, 0) << runs.all();
  const auto doc = nlohmann::json::parse(runs.out);
  ASSERT_EQ(doc["runs"].size(), 1u);
  EXPECT_EQ(doc["runs"][0]["status"], "running");  // its writer was alive
  EXPECT_EQ(doc["runs"][0]["operator"], "writer");
}

TEST(Database, AnOlderSchemaIsReadThroughAPrivateCopyAndTheFileIsUntouched) {
  Workdir d;
  fs::copy_file(std::string(RIG_SOURCE_DIR) + "/tests/db/fixtures/schema2/schema2.sqlite", d.file("old.sqlite"));
  const Snapshot before = Snapshot::of(d.file("old.sqlite"));
  const Cmd runs = d.rig("runs --db old.sqlite");
  ASSERT_EQ(runs.code, 0) << runs.all();
  EXPECT_NE(runs.out.find("2/3"), std::string::npos) << runs.out;  // the recovered schema-2 failure is counted
  const Cmd show = d.rig("show 2 --db old.sqlite --json");
  ASSERT_EQ(show.code, 0) << show.all();
  EXPECT_EQ(nlohmann::json::parse(show.out)["criteria_total"], 3);
  EXPECT_TRUE(Snapshot::of(d.file("old.sqlite")) == before) << "a read-only command migrated the file in place";
  EXPECT_EQ(scalar(d.file("old.sqlite"), "PRAGMA user_version"), 2);
  EXPECT_FALSE(fs::exists(d.file("old.sqlite-wal")));
}

TEST(Database, ADeadWritersRunReadsAsAbortedWithoutBeingWritten) {
  Workdir d;
  const std::string path = d.file("v.sqlite");
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    auto db = rig::db::ResultsDb::open(path);
    db.begin_run({});
    ::_exit(0);  // dies with its run 'running'
  }
  int status = 0;
  ::waitpid(child, &status, 0);
  ASSERT_EQ(scalar(path, "SELECT count(*) FROM runs WHERE status = 'running'"), 1);
  const Snapshot before = Snapshot::of(path);
  const Cmd runs = d.rig("runs --db v.sqlite --json");
  ASSERT_EQ(runs.code, 0) << runs.all();
  const auto run = nlohmann::json::parse(runs.out)["runs"][0];
  EXPECT_EQ(run["status"], "aborted");
  EXPECT_NE(run["reason"].get<std::string>().find("recovered: writer process " + std::to_string(child) + " died"),
            std::string::npos) << run.dump();
  EXPECT_TRUE(Snapshot::of(path) == before);
  EXPECT_EQ(scalar(path, "SELECT count(*) FROM runs WHERE status = 'running'"), 1) << "stored by the next writing open";
}
