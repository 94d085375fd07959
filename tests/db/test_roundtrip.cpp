// Runs, metrics, streams (bit-exact), boards, scenarios, filters and the run JSON shape.
#include <sqlite3.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <thread>

#include <gtest/gtest.h>

#include "rig/db/results_db.hpp"
#include "rig/db/run_json.hpp"
#include "temp_db.hpp"

using namespace rig::db;

namespace {
std::uint64_t bits(double v) {
  std::uint64_t b;
  std::memcpy(&b, &v, 8);
  return b;
}
std::vector<double> awkward_doubles() {
  std::vector<double> v = {0.0, -0.0, 1.0, -1.0, 2.4899, 1e-310 /* subnormal */, std::numeric_limits<double>::max(),
                           std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
                           std::numeric_limits<double>::quiet_NaN()};
  for (int i = 0; i < 5000; ++i) v.push_back(std::sin(i * 0.001) * 1e-3 + 2.4899);
  return v;
}
RunFilter by_scenario(const std::string& s) {
  RunFilter f;
  f.scenario = s;
  return f;
}
RunFilter since(const std::string& s) {
  RunFilter f;
  f.since = s;
  return f;
}
RunFilter limit(std::int64_t n) {
  RunFilter f;
  f.limit = n;
  return f;
}
}  // namespace

TEST(RoundTrip, RunMetricsStreams) {
  TempDir dir;
  auto db = ResultsDb::open(dir.file("r.sqlite"));
  const auto board = db.upsert_board({0xC33u, (1u << 16) | 4u, "c3x"});
  const auto scen = db.upsert_scenario("nightly-paper", "scenarios/nightly/paper.toml", "samples = 1000\n");
  RunInfo info{scen, board, "alice", "0.1.0+abc", "/dev/ttyUSB0", 42, "SN-0042", "bench-1", "--operator"};
  const auto id = db.begin_run(info);

  auto r = db.get_run(id);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, RunStatus::kRunning);
  EXPECT_EQ(r->writer_pid, ::getpid());
  EXPECT_EQ(r->host, this_host());
  EXPECT_TRUE(r->ended_at.empty());

  Metric ratio{"variance_ratio", 17.94, "1", "noise", {{"ci", {16.1, 19.9}}}};
  db.add_metric(id, ratio);
  const auto raw = awkward_doubles();
  db.add_stream(id, Stream::from_doubles(StreamKind::kRaw, 100.0, raw));

  const std::vector<std::uint32_t> words = {0x00000000u, 0xFF800000u, 0x80000000u, 0x01000000u, 0xFF000000u,
                                            0x00C00000u, 0x7F7FFFFFu, 0x81000000u};
  std::vector<double> ref(1000);
  for (std::size_t i = 0; i < ref.size(); ++i) ref[i] = 1.0 / (1.0 + static_cast<double>(i));
  const Metric nan_metric{"mean_shift", std::numeric_limits<double>::quiet_NaN(), "deg/s", "noise", nullptr};
  RunResult result;
  result.status = RunStatus::kPassed;
  result.reason = "all criteria met";
  result.sample_count = 5010;
  result.metrics = {nan_metric, {"variance_ratio", 18.5, "1", "noise", nullptr}};
  // The same metric limited twice: two rows, neither overwrites the other.
  result.criteria = {criterion("variance_ratio", ">=", 10.0, std::nullopt, 18.5, true),
                     criterion("variance_ratio", "<=", std::nullopt, 1e6, 18.5, true),
                     criterion("tracking_gain", "within", 0.9, 1.1, 1.05, true, true)};
  result.streams = {Stream::from_c3x_words(StreamKind::kBoard, 100.0, words),
                    Stream::from_doubles(StreamKind::kReference, 100.0, ref, StreamEncoding::kF32)};
  result.link_stats = {{"frames", 51}, {"naks", 0}};
  result.signal_unit = "deg/s";
  result.segments = {{"rule", "fraction 0.2"}};
  db.finish_run(id, result);

  r = db.get_run(id);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, RunStatus::kPassed);
  EXPECT_EQ(r->reason, "all criteria met");
  EXPECT_EQ(r->sample_count, 5010);
  EXPECT_EQ(r->scenario, "nightly-paper");
  EXPECT_EQ(r->operator_name, "alice");
  EXPECT_EQ(r->dut, "SN-0042");
  EXPECT_EQ(r->station, "bench-1");
  EXPECT_EQ(r->operator_source, "--operator");
  EXPECT_EQ(r->port, "/dev/ttyUSB0");
  EXPECT_EQ(r->seed, 42);
  ASSERT_TRUE(r->board);
  EXPECT_EQ(r->board->board_id, 0xC33u);
  EXPECT_EQ(r->link_stats["frames"], 51);
  EXPECT_EQ(r->signal_unit, "deg/s");
  EXPECT_EQ(r->segments["rule"], "fraction 0.2");
  EXPECT_EQ(r->recorded_schema, ResultsDb::latest_schema_version());
  EXPECT_TRUE(r->failed_phase.empty());
  EXPECT_FALSE(r->ended_at.empty());
  EXPECT_GE(r->ended_at, r->started_at);

  const auto metrics = db.get_metrics(id);
  ASSERT_EQ(metrics.size(), 2u);  // variance_ratio replaced, not duplicated
  EXPECT_EQ(metrics[0].name, "variance_ratio");
  EXPECT_EQ(metrics[0].value, 18.5);
  EXPECT_EQ(metrics[0].unit, "1");
  EXPECT_EQ(metrics[0].group, "noise");
  EXPECT_TRUE(std::isnan(metrics[1].value));
  EXPECT_EQ(metrics[1].unit, "deg/s");
  const auto criteria = db.get_criteria(id);
  ASSERT_EQ(criteria.size(), 3u);
  EXPECT_EQ(criteria[0].limit_text(), ">= 10");
  EXPECT_EQ(criteria[1].limit_text(), "<= 1e+06");
  EXPECT_EQ(criteria[2].limit_text(), "within [0.9, 1.1]");
  EXPECT_EQ(criteria[2].lower, 0.9);
  EXPECT_EQ(criteria[2].upper, 1.1);
  EXPECT_TRUE(criteria[2].marginal);
  EXPECT_EQ(criteria[2].verdict(), "marginal");
  EXPECT_EQ(criteria[0].origin, "run");

  const auto raw_back = db.get_stream(id, StreamKind::kRaw);
  ASSERT_EQ(raw_back.size(), raw.size());
  for (std::size_t i = 0; i < raw.size(); ++i) ASSERT_EQ(bits(raw_back[i]), bits(raw[i])) << i;

  const auto board_raw = db.get_stream_raw(id, StreamKind::kBoard);
  EXPECT_EQ(board_raw.encoding, StreamEncoding::kC3x32);
  EXPECT_EQ(board_raw.words, words);
  // SPRU031 ch. 5 examples: 1 = 0x00000000, -1 = 0xFF800000, 0 = 0x80000000, 2 = 0x01000000,
  // 0.5 = 0xFF000000, -1.5 = 0x00C00000, largest = (2 - 2^-23) 2^127, smallest exponent = 2^-127.
  const auto board_vals = db.get_stream(id, StreamKind::kBoard);
  const std::vector<double> expect = {1.0, -1.0, 0.0, 2.0, 0.5, -1.5, (2.0 - std::ldexp(1.0, -23)) * std::ldexp(1.0, 127),
                                      std::ldexp(1.0, -127)};
  EXPECT_EQ(board_vals, expect);

  const auto ref_back = db.get_stream(id, StreamKind::kReference);
  ASSERT_EQ(ref_back.size(), ref.size());
  for (std::size_t i = 0; i < ref.size(); ++i) ASSERT_EQ(ref_back[i], static_cast<double>(static_cast<float>(ref[i])));

  const auto infos = db.list_streams(id);
  ASSERT_EQ(infos.size(), 3u);
  EXPECT_EQ(infos[0].sample_count, static_cast<std::int64_t>(raw.size()));

  // A finished run takes no more data and cannot be finished twice.
  EXPECT_THROW(db.add_metric(id, ratio), DbError);
  RunResult again;
  again.status = RunStatus::kFailed;
  again.criteria = {criterion("variance_ratio", ">=", 10.0, std::nullopt, 1.0, false)};
  EXPECT_THROW(db.finish_run(id, again), DbError);
  EXPECT_THROW(db.abort_run(id, "late"), DbError);
  EXPECT_THROW(db.get_stream(id + 100, StreamKind::kRaw), DbError);
}

TEST(RoundTrip, MissingStreamAndCorruption) {
  TempDir dir;
  const auto path = dir.file("c.sqlite");
  auto db = ResultsDb::open(path);
  const auto id = db.begin_run({});
  std::vector<double> v(2000, 1.25);
  RunResult result;
  result.status = RunStatus::kFailed;
  result.reason = "variance ratio 3 < 10";
  result.sample_count = 2000;
  result.criteria = {criterion("variance_ratio", ">=", 10.0, std::nullopt, 3.0, false)};
  result.streams = {Stream::from_doubles(StreamKind::kRaw, 50.0, v)};
  db.finish_run(id, result);
  EXPECT_THROW(db.get_stream(id, StreamKind::kBoard), DbError);
  EXPECT_EQ(db.get_stream(id, StreamKind::kRaw), v);
  // Flip the stored checksum, then a byte of the compressed data: both are detected.
  ASSERT_EQ(sqlite3_exec(db.handle(), "UPDATE streams SET crc32 = (crc32 | 1) - (crc32 & 1)", nullptr, nullptr, nullptr), SQLITE_OK);
  EXPECT_THROW(db.get_stream(id, StreamKind::kRaw), DbError);
  ASSERT_EQ(sqlite3_exec(db.handle(), "UPDATE streams SET crc32 = (crc32 | 1) - (crc32 & 1)", nullptr, nullptr, nullptr), SQLITE_OK);
  EXPECT_EQ(db.get_stream(id, StreamKind::kRaw), v);
  ASSERT_EQ(sqlite3_exec(db.handle(),
                         "UPDATE streams SET data = substr(data, 1, 10) || X'00' || substr(data, 12)", nullptr,
                         nullptr, nullptr),
            SQLITE_OK);
  try {
    db.get_stream(id, StreamKind::kRaw);
    FAIL() << "corruption not detected";
  } catch (const DbError& e) {
    EXPECT_NE(std::string(e.what()).find("corrupt"), std::string::npos) << e.what();
  }
}

TEST(RoundTrip, BoardsAndScenariosDeduplicate) {
  TempDir dir;
  auto db = ResultsDb::open(dir.file("d.sqlite"));
  const auto a = db.upsert_board({7, 0x10002, "c3x"});
  const auto b = db.upsert_board({7, 0x10002, "c3x"});
  const auto c = db.upsert_board({7, 0x10003, "c3x"});  // new firmware: a new row
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
  const auto s1 = db.upsert_scenario("s", "a.toml", "x = 1\n");
  const auto s2 = db.upsert_scenario("s", "elsewhere/a.toml", "x = 1\n");
  const auto s3 = db.upsert_scenario("s", "a.toml", "x = 2\n");
  EXPECT_EQ(s1, s2);
  EXPECT_NE(s1, s3);
}

TEST(RoundTrip, ListFilters) {
  TempDir dir;
  auto db = ResultsDb::open(dir.file("f.sqlite"));
  const auto sa = db.upsert_scenario("alpha", "a.toml", "a");
  const auto sb = db.upsert_scenario("beta", "b.toml", "b");
  RunInfo ia;
  ia.scenario_ref = sa;
  RunInfo ib;
  ib.scenario_ref = sb;
  const auto r1 = db.begin_run(ia);
  const auto r2 = db.begin_run(ib);
  const auto r3 = db.begin_run(ia);
  EXPECT_EQ(db.list_runs().size(), 3u);
  const auto alpha = db.list_runs(by_scenario("alpha"));
  ASSERT_EQ(alpha.size(), 2u);
  EXPECT_EQ(alpha[0].id, r1);
  EXPECT_EQ(alpha[1].id, r3);
  EXPECT_EQ(db.list_runs(since("2000-01-01")).size(), 3u);
  EXPECT_EQ(db.list_runs(since("2999-01-01")).size(), 0u);
  EXPECT_EQ(db.list_runs(limit(1)).size(), 1u);
  (void)r2;
}

TEST(RunJson, Shape) {
  TempDir dir;
  auto db = ResultsDb::open(dir.file("j.sqlite"));
  const auto scen = db.upsert_scenario("paper", "p.toml", "p");
  const auto board = db.upsert_board({0x33, (2u << 16) | 1u, "c3x"});
  RunInfo info;
  info.scenario_ref = scen;
  info.board_ref = board;
  const auto id = db.begin_run(info);
  RunResult result;
  result.status = RunStatus::kFailed;
  result.reason = "ratio below limit";
  result.sample_count = 100;
  result.metrics = {{"variance_ratio", 3.5, "1", "noise", nullptr}, {"mean_shift", std::nan(""), "deg/s", "noise", nullptr}};
  result.criteria = {criterion("variance_ratio", ">=", 10.0, std::nullopt, 3.5, false),
                     criterion("mean_shift", "<=", std::nullopt, 1e-4, std::nan(""), false)};
  db.finish_run(id, result);
  const auto run = db.get_run(id);
  ASSERT_TRUE(run);
  const auto j = run_to_json(*run, db.get_metrics(id), db.get_criteria(id));
  EXPECT_EQ(j["id"], id);
  EXPECT_EQ(j["scenario"], "paper");
  EXPECT_EQ(j["status"], "failed");
  EXPECT_EQ(j["reason"], "ratio below limit");
  EXPECT_TRUE(j["started_at"].is_string());
  EXPECT_TRUE(j["ended_at"].is_string());
  EXPECT_EQ(j["board"]["board_id"], 0x33);
  EXPECT_EQ(j["board"]["fw_version"], "2.1");
  EXPECT_EQ(j["board"]["float_format"], "c3x");
  ASSERT_TRUE(j["metrics"].is_array());
  ASSERT_EQ(j["metrics"].size(), 2u);
  EXPECT_EQ(j["metrics"][0]["name"], "variance_ratio");
  EXPECT_EQ(j["metrics"][0]["value"], 3.5);
  EXPECT_EQ(j["metrics"][0]["unit"], "1");
  EXPECT_TRUE(j["metrics"][1]["value"].is_null());
  ASSERT_EQ(j["criteria"].size(), 2u);
  EXPECT_EQ(j["criteria"][0]["limit"], ">= 10");
  EXPECT_EQ(j["criteria"][0]["pass"], false);
  EXPECT_EQ(j["criteria"][0]["verdict"], "fail");
  EXPECT_TRUE(j["criteria"][1]["value"].is_null());  // not measured
  EXPECT_EQ(j["criteria_passed"], 0);
  EXPECT_EQ(j["criteria_total"], 2);
  EXPECT_TRUE(j["failed_phase"].is_null());
  // A running run has ended_at null and no board when none was recorded.
  const auto open_id = db.begin_run({});
  const auto jr = run_to_json(*db.get_run(open_id), {}, {});
  EXPECT_TRUE(jr["ended_at"].is_null());
  EXPECT_TRUE(jr["board"].is_null());
  EXPECT_EQ(jr["status"], "running");
  EXPECT_TRUE(jr["metrics"].empty());
}

TEST(RoundTrip, StatusMustAgreeWithCriteria) {
  TempDir dir;
  auto db = ResultsDb::open(dir.file("v.sqlite"));
  const auto id = db.begin_run({});
  RunResult r;
  r.status = RunStatus::kPassed;
  r.criteria = {criterion("tracking_gain", "within", 0.995, 1.1, 0.988, false)};
  EXPECT_THROW(db.finish_run(id, r), std::invalid_argument);  // 'passed' with a failing criterion
  r.criteria.clear();
  EXPECT_THROW(db.finish_run(id, r), std::invalid_argument);  // 'passed' with no criterion at all
  r.status = RunStatus::kFailed;
  r.criteria = {criterion("tracking_gain", "within", 0.9, 1.1, 0.988, true)};
  EXPECT_THROW(db.finish_run(id, r), std::invalid_argument);  // 'failed' with every criterion passing
  r.criteria = {criterion("tracking_gain", "between", 0.9, 1.1, 0.988, false)};
  EXPECT_THROW(db.finish_run(id, r), std::invalid_argument);  // not a comparison
  EXPECT_EQ(db.get_run(id)->status, RunStatus::kRunning);   // nothing was written
  EXPECT_TRUE(db.get_criteria(id).empty());
  db.abort_run(id, "stream: link lost", "stream", "timeout");
  const auto run = db.get_run(id);
  EXPECT_EQ(run->status, RunStatus::kAborted);
  EXPECT_EQ(run->failed_phase, "stream");
  EXPECT_EQ(run->error_kind, "timeout");
}

// Schema 4: the console's wall time on the run (finished and aborted), the marginal band on the
// criterion; both absent (NULL, 0) when not given.
TEST(RoundTrip, DurationAndMarginalBand) {
  TempDir dir;
  auto db = ResultsDb::open(dir.file("d.sqlite"));
  const auto id = db.begin_run({});
  EXPECT_FALSE(db.get_run(id)->duration_s);
  RunResult r;
  r.status = RunStatus::kPassed;
  r.criteria = {criterion("variance_reduction", ">=", 10.0, std::nullopt, 10.5, true, true),
                criterion("board_resets", "<=", std::nullopt, 0.0, 0.0, true)};
  r.criteria[0].marginal_band = 0.1;
  r.duration_s = 1.125;
  db.finish_run(id, r);
  EXPECT_EQ(db.get_run(id)->duration_s, 1.125);
  const auto cs = db.get_criteria(id);
  ASSERT_EQ(cs.size(), 2u);
  EXPECT_EQ(cs[0].marginal_band, 0.1);
  EXPECT_EQ(cs[1].marginal_band, 0.0);
  EXPECT_EQ(criterion_to_json(cs[0])["marginal_band"], 0.1);
  EXPECT_EQ(run_to_json(*db.get_run(id), {}, cs)["duration_s"], 1.125);

  const auto aborted = db.begin_run({});
  db.abort_run(aborted, "stopped", "stream", "timeout", 0.75);
  EXPECT_EQ(db.get_run(aborted)->duration_s, 0.75);
  const auto unknown = db.begin_run({});
  db.abort_run(unknown, "stopped");
  EXPECT_FALSE(db.get_run(unknown)->duration_s);
  EXPECT_TRUE(run_to_json(*db.get_run(unknown), {}, {})["duration_s"].is_null());
}
