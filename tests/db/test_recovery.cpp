// A writer killed mid-run leaves a consistent file; the next open marks its run aborted.
#include <signal.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "rig/db/results_db.hpp"
#include "temp_db.hpp"

using namespace rig::db;

namespace {
// Child: opens its own connection, begins a run, writes some data, reports the run id through
// the pipe, then keeps writing metrics and streams (in their own transactions) until killed.
[[noreturn]] void child_writer(const std::string& path, int fd, bool keep_writing) {
  try {
    OpenOptions o;
    o.recover = false;
    auto db = ResultsDb::open(path, o);
    const auto id = db.begin_run({});
    db.add_metric(id, {"first", 1.0, "", "", nullptr});
    std::vector<double> v(20000, 0.5);
    db.add_stream(id, Stream::from_doubles(StreamKind::kRaw, 100.0, v));
    const std::int64_t msg = id;
    if (::write(fd, &msg, sizeof msg) != sizeof msg) ::_exit(3);
    for (long i = 0;; ++i) {
      if (keep_writing) {
        db.add_metric(id, {fmt::format("m{}", i % 50), static_cast<double>(i), "", "", nullptr});
        v[static_cast<std::size_t>(i) % v.size()] = static_cast<double>(i);
        db.add_stream(id, Stream::from_doubles(StreamKind::kBoard, 100.0, v));
      } else {
        ::pause();
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "child: %s\n", e.what());
    ::_exit(2);
  }
}

std::pair<pid_t, std::int64_t> start_child(const std::string& path, bool keep_writing) {
  int fds[2];
  EXPECT_EQ(::pipe(fds), 0);
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::close(fds[0]);
    child_writer(path, fds[1], keep_writing);
  }
  ::close(fds[1]);
  std::int64_t id = -1;
  EXPECT_EQ(::read(fds[0], &id, sizeof id), static_cast<ssize_t>(sizeof id));
  ::close(fds[0]);
  return {pid, id};
}

void kill_and_reap(pid_t pid) {
  ASSERT_EQ(::kill(pid, SIGKILL), 0);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFSIGNALED(status));
  ASSERT_EQ(WTERMSIG(status), SIGKILL);
}

std::string integrity(ResultsDb& db) {
  sqlite3_stmt* st = nullptr;
  sqlite3_prepare_v2(db.handle(), "PRAGMA integrity_check", -1, &st, nullptr);
  std::string out = sqlite3_step(st) == SQLITE_ROW ? reinterpret_cast<const char*>(sqlite3_column_text(st, 0)) : "";
  sqlite3_finalize(st);
  return out;
}
}  // namespace

TEST(Recovery, KilledIdleWriterIsAborted) {
  TempDir dir;
  const auto path = dir.file("k.sqlite");
  { auto db = ResultsDb::open(path); }
  const auto [pid, id] = start_child(path, false);
  ASSERT_GT(id, 0);
  {
    // While the writer lives, opening (with recovery) leaves its run alone.
    auto db = ResultsDb::open(path);
    EXPECT_EQ(db.get_run(id)->status, RunStatus::kRunning);
  }
  kill_and_reap(pid);
  auto db = ResultsDb::open(path);
  const auto run = db.get_run(id);
  ASSERT_TRUE(run);
  EXPECT_EQ(run->status, RunStatus::kAborted);
  EXPECT_EQ(run->reason, "recovered: writer process " + std::to_string(pid) + " died");
  EXPECT_FALSE(run->ended_at.empty());
  EXPECT_EQ(db.get_metrics(id).size(), 1u);
  EXPECT_EQ(db.get_stream(id, StreamKind::kRaw).size(), 20000u);
}

TEST(Recovery, KilledBusyWriterLeavesConsistentFile) {
  TempDir dir;
  const auto path = dir.file("b.sqlite");
  { auto db = ResultsDb::open(path); }
  const auto [pid, id] = start_child(path, true);
  ASSERT_GT(id, 0);
  ::usleep(150 * 1000);  // let it get well into its write loop, likely mid-transaction
  kill_and_reap(pid);
  auto db = ResultsDb::open(path);
  EXPECT_EQ(integrity(db), "ok");
  const auto run = db.get_run(id);
  ASSERT_TRUE(run);
  EXPECT_EQ(run->status, RunStatus::kAborted);
  // Whatever committed is whole: every stored stream decodes (checksum verified).
  for (const auto& s : db.list_streams(id))
    EXPECT_EQ(db.get_stream(id, s.kind).size(), static_cast<std::size_t>(s.sample_count));
  EXPECT_GE(db.get_metrics(id).size(), 1u);
}

TEST(Recovery, OtherHostsAndLiveWritersUntouched) {
  TempDir dir;
  const auto path = dir.file("h.sqlite");
  auto db = ResultsDb::open(path);
  const auto mine = db.begin_run({});  // this process: alive
  ASSERT_EQ(sqlite3_exec(db.handle(),
                         "INSERT INTO runs (started_at, host, status, writer_pid) VALUES "
                         "(strftime('%Y-%m-%dT%H:%M:%fZ','now'), 'other-host', 'running', 999999),"
                         "('2001-01-01T00:00:00.000Z', 'other-host', 'running', 999999)",
                         nullptr, nullptr, nullptr),
            SQLITE_OK);
  const auto touched = db.recover();
  ASSERT_EQ(touched.size(), 1u);  // only the stale one
  EXPECT_EQ(db.get_run(mine)->status, RunStatus::kRunning);
  EXPECT_EQ(db.get_run(mine + 1)->status, RunStatus::kRunning);
  EXPECT_EQ(db.get_run(mine + 2)->status, RunStatus::kAborted);
  EXPECT_NE(db.get_run(mine + 2)->reason.find("stale"), std::string::npos);
}
