// Several processes writing one database at once all succeed.
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <set>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "rig/db/results_db.hpp"
#include "temp_db.hpp"

using namespace rig::db;

TEST(Concurrent, FourWriterProcesses) {
  TempDir dir;
  const auto path = dir.file("conc.sqlite");  // not created beforehand: the writers race to create it
  constexpr int kWriters = 4, kRunsEach = 6, kMetrics = 5;
  std::vector<pid_t> pids;
  for (int w = 0; w < kWriters; ++w) {
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      try {
        auto db = ResultsDb::open(path);
        const auto scen = db.upsert_scenario("shared", "s.toml", "same content");
        const auto board = db.upsert_board({static_cast<std::uint32_t>(w), 1, "c3x"});
        for (int r = 0; r < kRunsEach; ++r) {
          RunInfo info;
          info.scenario_ref = scen;
          info.board_ref = board;
          info.seed = w * 100 + r;
          const auto id = db.begin_run(info);
          std::vector<double> v(3000);
          for (std::size_t i = 0; i < v.size(); ++i) v[i] = w + 0.001 * static_cast<double>(i);
          db.add_stream(id, Stream::from_doubles(StreamKind::kRaw, 100.0, v));
          RunResult result;
          result.status = RunStatus::kPassed;
          result.sample_count = static_cast<std::int64_t>(v.size());
          for (int k = 0; k < kMetrics; ++k) {
            result.metrics.push_back({fmt::format("m{}", k), w * 1000.0 + r * 10 + k, "", "", nullptr});
            CriterionRecord c;
            c.metric = fmt::format("m{}", k);
            c.comparison = ">=";
            c.lower = 0.0;
            c.value = result.metrics.back().value;
            c.pass = true;
            result.criteria.push_back(c);
          }
          result.streams = {Stream::from_doubles(StreamKind::kReference, 100.0, v)};
          db.finish_run(id, result);
        }
        ::_exit(0);
      } catch (const std::exception& e) {
        std::fprintf(stderr, "writer %d: %s\n", w, e.what());
        ::_exit(1);
      }
    }
    pids.push_back(pid);
  }
  for (pid_t pid : pids) {
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 0);
  }
  auto db = ResultsDb::open(path);
  const auto runs = db.list_runs();
  ASSERT_EQ(runs.size(), static_cast<std::size_t>(kWriters * kRunsEach));
  std::set<std::int64_t> seeds;
  for (const auto& r : runs) {
    EXPECT_EQ(r.status, RunStatus::kPassed);
    EXPECT_EQ(r.scenario, "shared");
    EXPECT_EQ(db.get_metrics(r.id).size(), static_cast<std::size_t>(kMetrics));
    EXPECT_EQ(db.get_criteria(r.id).size(), static_cast<std::size_t>(kMetrics));
    EXPECT_EQ(db.list_streams(r.id).size(), 2u);
    const auto v = db.get_stream(r.id, StreamKind::kRaw);
    ASSERT_EQ(v.size(), 3000u);
    EXPECT_EQ(v[0], static_cast<double>(r.board->board_id));
    seeds.insert(*r.seed);
  }
  EXPECT_EQ(seeds.size(), static_cast<std::size_t>(kWriters * kRunsEach));
}
