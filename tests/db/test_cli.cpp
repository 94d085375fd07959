// `rig runs`, `rig show`, `rig export` run as a user would: the real binary through popen.
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "rig/db/results_db.hpp"
#include "../common/cli_support.hpp"
#include "temp_db.hpp"

using namespace rig::db;

namespace {
struct Result {
  int exit_code = -1;
  std::string out;  // stdout; stderr is merged when merge_stderr
};

Result run_rig(const std::string& args, bool merge_stderr = false) {
  const auto c = rig::test::run(std::string(RIG_EXE) + " " + args + (merge_stderr ? " 2>&1" : " 2>/dev/null"));
  return {c.code, c.out};
}

// A database with three runs: a passed one with streams, a running one, and a failed one whose
// two-sided criterion fails on its lower side.
std::int64_t populate(const std::string& path) {
  auto db = ResultsDb::open(path);
  const auto scen = db.upsert_scenario("paper-replay", "scenarios/paper.toml", "x");
  const auto board = db.upsert_board({0xBEEF, 0x10002, "c3x"});
  RunInfo info;
  info.scenario_ref = scen;
  info.board_ref = board;
  const auto id = db.begin_run(info);
  const std::vector<double> raw = {0.1, -0.25, 1.0 / 3.0, 2.4899};
  const std::vector<std::uint32_t> board_words = {0x00000000u, 0xFF800000u, 0x01400000u};  // 1, -1, 3
  RunResult result;
  result.status = RunStatus::kPassed;
  result.sample_count = 4;
  result.metrics = {{"variance_ratio", 18.0, "1", "noise", nullptr}, {"mean_shift", 1e-5, "deg/s", "noise", nullptr}};
  result.criteria = {criterion("variance_ratio", ">=", 10.0, std::nullopt, 18.0, true, false, "1"),
                     criterion("mean_shift", "<=", std::nullopt, 1e-4, 1e-5, true, false, "deg/s")};
  result.streams = {Stream::from_doubles(StreamKind::kRaw, 100.0, raw),
                    Stream::from_c3x_words(StreamKind::kBoard, 100.0, board_words)};
  result.signal_unit = "deg/s";
  db.finish_run(id, result);
  db.begin_run({});
  RunInfo gain_info;
  gain_info.scenario_ref = db.upsert_scenario("rate-fidelity", "scenarios/rate-fidelity.toml", "y");
  const auto gain_run = db.begin_run(gain_info);
  RunResult failed;
  failed.status = RunStatus::kFailed;
  failed.reason = "tracking_gain = 0.988278, limit within [0.995, 1.1]";
  failed.metrics = {{"tracking_gain", 0.988278, "1", "dynamics", nullptr}};
  failed.criteria = {criterion("tracking_gain", "within", 0.995, 1.1, 0.988278, false, false, "1"),
                     criterion("max_reference_deviation", "<=", std::nullopt, 1e-5, 2.4e-7, true, false, "deg/s")};
  db.finish_run(gain_run, failed);
  return id;
}

using rig::test::slurp;
}  // namespace

TEST(Cli, RunsJsonShape) {
  TempDir dir;
  const auto path = dir.file("r.sqlite");
  const auto id = populate(path);
  const auto r = run_rig("runs --db " + path + " --json");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["runs"].size(), 3u);
  const auto& first = j["runs"][0];
  EXPECT_EQ(first["id"], id);
  EXPECT_EQ(first["scenario"], "paper-replay");
  EXPECT_EQ(first["status"], "passed");
  EXPECT_EQ(first["board"]["board_id"], 0xBEEF);
  EXPECT_EQ(first["signal_unit"], "deg/s");
  ASSERT_EQ(first["metrics"].size(), 2u);
  EXPECT_EQ(first["metrics"][0]["name"], "variance_ratio");
  EXPECT_EQ(first["metrics"][0]["value"], 18.0);
  EXPECT_EQ(first["metrics"][0]["unit"], "1");
  EXPECT_EQ(first["metrics"][0]["group"], "noise");
  ASSERT_EQ(first["criteria"].size(), 2u);
  EXPECT_EQ(first["criteria"][0]["metric"], "variance_ratio");
  EXPECT_EQ(first["criteria"][0]["limit"], ">= 10");
  EXPECT_EQ(first["criteria"][0]["lower"], 10.0);
  EXPECT_TRUE(first["criteria"][0]["upper"].is_null());
  EXPECT_EQ(first["criteria"][0]["verdict"], "pass");
  EXPECT_EQ(first["criteria_passed"], 2);
  EXPECT_EQ(j["runs"][1]["status"], "running");
  const auto& failed = j["runs"][2];
  EXPECT_EQ(failed["status"], "failed");
  EXPECT_EQ(failed["criteria"][0]["limit"], "within [0.995, 1.1]");
  EXPECT_EQ(failed["criteria"][0]["verdict"], "fail");
  EXPECT_EQ(failed["criteria"][0]["pass"], false);
  EXPECT_EQ(failed["criteria_passed"], 1);
  EXPECT_EQ(failed["criteria_total"], 2);

  const auto filtered = nlohmann::json::parse(run_rig("runs --db " + path + " --json --scenario paper-replay").out);
  EXPECT_EQ(filtered["runs"].size(), 1u);
  const auto future = nlohmann::json::parse(run_rig("runs --db " + path + " --json --since 2999-01-01").out);
  EXPECT_EQ(future["runs"].size(), 0u);
  EXPECT_EQ(run_rig("runs --db " + path + " --since yesterday").exit_code, 2);
}

TEST(Cli, RunsTableAndShow) {
  TempDir dir;
  const auto path = dir.file("r.sqlite");
  const auto id = populate(path);
  const auto table = run_rig("runs --db " + path);
  ASSERT_EQ(table.exit_code, 0);
  EXPECT_NE(table.out.find("paper-replay"), std::string::npos) << table.out;
  EXPECT_NE(table.out.find("2/2"), std::string::npos) << table.out;
  EXPECT_NE(table.out.find("1/2"), std::string::npos) << table.out;  // the failed two-sided criterion counts
  const auto show = run_rig("show " + std::to_string(id) + " --db " + path);
  ASSERT_EQ(show.exit_code, 0);
  EXPECT_NE(show.out.find("variance_ratio"), std::string::npos) << show.out;
  EXPECT_NE(show.out.find("PASS"), std::string::npos) << show.out;
  EXPECT_NE(show.out.find("fw 1.2"), std::string::npos) << show.out;
  const auto js = nlohmann::json::parse(run_rig("show " + std::to_string(id) + " --db " + path + " --json").out);
  EXPECT_EQ(js["id"], id);
  EXPECT_EQ(js["streams"].size(), 2u);
  const auto failed = run_rig("show " + std::to_string(id + 2) + " --db " + path);
  ASSERT_EQ(failed.exit_code, 0);
  EXPECT_NE(failed.out.find("criteria: 1 of 2 passed"), std::string::npos) << failed.out;
  EXPECT_NE(failed.out.find("within [0.995, 1.1]"), std::string::npos) << failed.out;
  EXPECT_NE(failed.out.find("FAIL"), std::string::npos) << failed.out;
}

TEST(Cli, ExportWritesSamples) {
  TempDir dir;
  const auto path = dir.file("r.sqlite");
  const auto id = populate(path);
  const auto csv = dir.file("raw.csv");
  ASSERT_EQ(run_rig("export " + std::to_string(id) + " --stream raw --db " + path + " --out " + csv).exit_code, 0);
  // Shortest round-trip decimal forms of the stored doubles; time = index / 100 Hz.
  EXPECT_EQ(slurp(csv), "index,time_s,value\n0,0,0.1\n1,0.01,-0.25\n2,0.02,0.3333333333333333\n3,0.03,2.4899\n");
  const auto bcsv = dir.file("board.csv");
  ASSERT_EQ(run_rig("export " + std::to_string(id) + " --stream board --db " + path + " --out " + bcsv).exit_code, 0);
  EXPECT_EQ(slurp(bcsv), "index,time_s,value\n0,0,1\n1,0.01,-1\n2,0.02,3\n");
}

TEST(Cli, ClearErrors) {
  TempDir dir;
  const auto missing = dir.file("none.sqlite");
  auto r = run_rig("runs --db " + missing, true);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("no such results database"), std::string::npos) << r.out;
  EXPECT_FALSE(std::filesystem::exists(missing));  // read-only commands never create one
  EXPECT_EQ(run_rig("show 1 --db " + missing).exit_code, 2);
  EXPECT_FALSE(std::filesystem::exists(missing));

  const auto path = dir.file("r.sqlite");
  const auto id = populate(path);
  r = run_rig("show 999 --db " + path, true);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("no such run"), std::string::npos) << r.out;
  EXPECT_EQ(run_rig("show abc --db " + path).exit_code, 2);
  r = run_rig("export " + std::to_string(id) + " --stream reference --db " + path + " --out " + dir.file("x.csv"), true);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("no 'reference' stream"), std::string::npos) << r.out;
  r = run_rig("export " + std::to_string(id) + " --stream bogus --db " + path + " --out " + dir.file("x.csv"), true);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_FALSE(std::filesystem::exists(dir.file("x.csv")));
}
