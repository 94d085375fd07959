// The schema-3 migration on a database written by the rig before issue #9 (schema 2, made by
// main's binary: tests/db/fixtures/schema2/README.md). Every run stays readable, its criteria
// visible, and the failure schema 2 overwrote (tracking_gain >= 0.995) comes back from the reason:
// the database rows, `rig runs`, `rig show` and the reports all say the run failed one criterion.
#include <sqlite3.h>
#include <sys/wait.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "rig/db/results_db.hpp"
#include "temp_db.hpp"
#include "../common/cli_support.hpp"

using namespace rig::db;
namespace fs = std::filesystem;

namespace {

const fs::path kFixture = fs::path(RIG_SOURCE_DIR) / "tests/db/fixtures/schema2/schema2.sqlite";

using rig::test::slurp;

rig::test::Cmd run_rig(const std::string& args) { return rig::test::run(std::string(RIG_EXE) + " " + args + " 2>&1"); }

class Migration : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(fs::exists(kFixture)) << kFixture;
    fixture_bytes_ = slurp(kFixture);
    path_ = dir_.file("schema2.sqlite");
    fs::copy_file(kFixture, path_);
    ASSERT_EQ(scalar(path_, "PRAGMA user_version"), 2);
    old_metrics_ = scalar(path_, "SELECT count(*) FROM metrics");
  }
  void TearDown() override { EXPECT_EQ(slurp(kFixture), fixture_bytes_) << "the committed fixture was modified"; }

  TempDir dir_;
  std::string path_;
  std::string fixture_bytes_;
  std::int64_t old_metrics_ = 0;
};

const CriterionRecord* find(const std::vector<CriterionRecord>& cs, const std::string& metric, const std::string& cmp) {
  for (const auto& c : cs)
    if (c.metric == metric && c.comparison == cmp) return &c;
  return nullptr;
}

}  // namespace

TEST_F(Migration, EveryRunStaysReadableWithItsCriteria) {
  auto db = ResultsDb::open(path_);
  EXPECT_EQ(db.schema_version(), ResultsDb::latest_schema_version());
  const auto runs = db.list_runs();
  ASSERT_EQ(runs.size(), 3u);
  EXPECT_EQ(runs[0].status, RunStatus::kPassed);
  EXPECT_EQ(runs[1].status, RunStatus::kFailed);
  EXPECT_EQ(runs[1].reason, "tracking_gain = 0.988038, limit >= 0.995");
  EXPECT_EQ(runs[2].status, RunStatus::kAborted);
  for (const auto& r : runs) {
    EXPECT_EQ(r.recorded_schema, 2);
    EXPECT_TRUE(r.signal_unit.empty());
  }
  EXPECT_EQ(scalar(path_, "SELECT count(*) FROM metrics"), old_metrics_);  // every measurement kept

  const auto c1 = db.get_criteria(runs[0].id);
  ASSERT_EQ(c1.size(), 4u);
  for (const auto& c : c1) {
    EXPECT_TRUE(c.pass) << c.metric;
    EXPECT_EQ(c.origin, "schema-2");
  }
  ASSERT_TRUE(find(c1, "variance_reduction", ">="));
  EXPECT_EQ(find(c1, "variance_reduction", ">=")->limit_text(), ">= 10");
  EXPECT_NEAR(find(c1, "variance_reduction", ">=")->value, 29.3796, 1e-4);

  // The run schema 2 stored as 2/2 passed: the overwritten lower limit is back, failing.
  const auto c2 = db.get_criteria(runs[1].id);
  ASSERT_EQ(c2.size(), 3u);
  const auto* upper = find(c2, "tracking_gain", "<=");
  const auto* lower = find(c2, "tracking_gain", ">=");
  ASSERT_TRUE(upper && lower);
  EXPECT_TRUE(upper->pass);
  EXPECT_EQ(upper->limit_text(), "<= 1.1");
  EXPECT_FALSE(lower->pass);
  EXPECT_EQ(lower->limit_text(), ">= 0.995");
  EXPECT_EQ(lower->origin, "schema-2-reason");
  EXPECT_DOUBLE_EQ(lower->value, 0.988038);
  EXPECT_EQ(lower->unit, "ratio");  // the unit schema 2 stored for the metric
  EXPECT_EQ(scalar(path_, "SELECT count(*) FROM criteria WHERE pass = 0"), 1);  // the documented query finds it

  EXPECT_TRUE(db.get_criteria(runs[2].id).empty());
  // Streams decode as stored.
  EXPECT_EQ(db.get_stream(runs[0].id, StreamKind::kRaw).size(), 3000u);
  EXPECT_EQ(db.get_stream(runs[1].id, StreamKind::kBoard).size(), 3000u);
}

TEST_F(Migration, ReopeningDoesNotRecoverTwice) {
  { auto db = ResultsDb::open(path_); }
  { auto db = ResultsDb::open(path_); }
  EXPECT_EQ(scalar(path_, "SELECT count(*) FROM criteria WHERE origin = 'schema-2-reason'"), 1);
  EXPECT_EQ(scalar(path_, "SELECT count(*) FROM criteria"), 7);
  EXPECT_EQ(scalar(path_, "SELECT count(*) FROM schema_migrations"), ResultsDb::latest_schema_version());
}

TEST_F(Migration, CommandsAndReportsAgreeWithTheRows) {
  // `rig runs` migrates on open (a read-only command still brings the schema up to date).
  const auto runs = run_rig("runs --db " + path_);
  ASSERT_EQ(runs.code, 0) << runs.out;
  EXPECT_NE(runs.out.find("4/4"), std::string::npos) << runs.out;
  EXPECT_NE(runs.out.find("2/3"), std::string::npos) << runs.out;

  const auto show = run_rig("show 2 --db " + path_);
  ASSERT_EQ(show.code, 0) << show.out;
  EXPECT_NE(show.out.find("criteria: 2 of 3 passed"), std::string::npos) << show.out;
  EXPECT_NE(show.out.find(">= 0.995"), std::string::npos) << show.out;
  EXPECT_NE(show.out.find("FAIL"), std::string::npos) << show.out;
  EXPECT_NE(show.out.find("recorded by  schema 2"), std::string::npos) << show.out;

  const auto json = nlohmann::json::parse(run_rig("show 2 --json --db " + path_).out);
  EXPECT_EQ(json["criteria_passed"], 2);
  EXPECT_EQ(json["criteria_total"], 3);

  const std::string html = dir_.file("run2.html");
  const auto report = run_rig("report 2 --db " + path_ + " --out " + html);
  ASSERT_EQ(report.code, 0) << report.out;
  const std::string page = slurp(html);
  EXPECT_NE(page.find("<div class=\"word\">FAILED</div>"), std::string::npos);
  EXPECT_NE(page.find("2 of 3 acceptance criteria passed"), std::string::npos);
  EXPECT_NE(page.find("recovered from the run's reason"), std::string::npos);

  const std::string trend = dir_.file("trend.html");
  ASSERT_EQ(run_rig("report --trend --db " + path_ + " --out " + trend).code, 0);
  const std::string tpage = slurp(trend);
  // The first-crossings table names the failing lower limit of fixture-gain.
  const auto crossings = tpage.find("First limit crossings");
  ASSERT_NE(crossings, std::string::npos);
  const auto row = tpage.find("<td class=\"num\">&gt;= 0.995</td>", crossings);
  EXPECT_NE(row, std::string::npos) << "no crossing row for tracking_gain >= 0.995";
}
