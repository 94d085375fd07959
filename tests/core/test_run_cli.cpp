// `rig run` as a user and a nightly job run it: the real binary, the real emulator process over a
// real pty, a real SQLite file. Scenario files are written to a temp folder so sizes stay small.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <set>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "../common/cli_support.hpp"
#include "rig/db/results_db.hpp"
#include "../common/rate_waiver.hpp"

namespace fs = std::filesystem;

namespace {

using rig::test::Cmd;
using rig::test::run;
using rig::test::slurp;

class RunCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / fs::path("rig-run-test-" + std::to_string(::getpid()) + "-" +
                                                 ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    db_ = (dir_ / "r.sqlite").string();
  }
  void TearDown() override { fs::remove_all(dir_); }

  fs::path scenario(const std::string& name, const std::string& extra_link, const std::string& acceptance,
                    int samples = 20000) {
    fs::path p = dir_ / (name + ".toml");
    std::ofstream f(p);
    f << "name = \"" << name << "\"\n[source]\nkind = \"synth\"\nmodel = \"paper\"\nsamples = " << samples
      << "\nseed = 42\nbias = 2.4899\n[filter]\nform = \"paper\"\nmodel = \"fit\"\nr_over_q = 100.0\n[link]\n"
      << extra_link << "\n[acceptance]\n" << test_common::with_rate_waiver(acceptance) << "\n";
    return p;
  }
  std::string rig(const std::string& args) const {
    return std::string(RIG_BINARY) + " " + args + " --emulator " + RIG_EMULATOR;
  }

  fs::path dir_;
  std::string db_;
};

const char* kPaperCriteria = "variance_reduction_min = 10.0\nmean_shift_max = 5e-5\nreference_deviation_max = 1e-5\n";

}  // namespace

TEST_F(RunCli, PaperScenarioPassesStoresAndPrintsJson) {
  Cmd r = run(rig(std::string("run ") + RIG_SOURCE_DIR + "/scenarios/paper.toml --db " + db_ + " --json 2>" +
                  (dir_ / "err").string()));
  ASSERT_EQ(r.code, 0) << r.out << slurp(dir_ / "err");
  auto doc = nlohmann::json::parse(r.out);
  ASSERT_EQ(doc["runs"].size(), 1u);
  const auto& run0 = doc["runs"][0];
  EXPECT_EQ(run0["scenario"], "paper");
  EXPECT_EQ(run0["status"], "passed");
  std::set<std::string> names;
  for (const auto& m : run0["metrics"]) names.insert(m["name"].get<std::string>());
  for (const char* needed : {"variance_reduction", "mean_shift", "max_reference_deviation", "raw_arw", "link_crc_errors"})
    EXPECT_TRUE(names.count(needed)) << needed;
  bool judged = false;
  for (const auto& c : run0["criteria"])
    if (c["metric"] == "variance_reduction") {
      judged = true;
      EXPECT_GE(c["value"].get<double>(), 10.0);
      EXPECT_EQ(c["pass"], true);
      EXPECT_EQ(c["limit"], ">= 10");
      EXPECT_EQ(c["unit"], "1");
    }
  EXPECT_TRUE(judged);
  for (const auto& m : run0["metrics"]) {
    const std::string name = m["name"];
    const std::string unit = m["unit"];
    const std::map<std::string, std::string> expected = {
        {"raw_variance", "(deg/s)^2"}, {"raw_arw", "deg/sqrt(h)"}, {"cycles_per_sample", "cycles"}};
    if (auto it = expected.find(name); it != expected.end()) {
      EXPECT_EQ(unit, it->second) << name;
    }
    EXPECT_NE(m["unit"], "units") << m["name"];
  }
  EXPECT_EQ(run0["signal_unit"], "deg/s");
  // The held-out split: the first 20 % calibrates, the rest is scored.
  EXPECT_EQ(run0["segments"]["calibration"]["samples"], 20000);
  EXPECT_EQ(run0["segments"]["scored"]["first"], 20000);
  EXPECT_EQ(run0["segments"]["scored"]["samples"], 80000);
  EXPECT_EQ(run0["phase_seconds"].size(), 7u) << run0["phase_seconds"].dump();
  // The verdict table with the paper's figures went to stderr (stdout is the JSON).
  std::string err = slurp(dir_ / "err");
  EXPECT_NE(err.find("PASSED  paper"), std::string::npos) << err;
  EXPECT_NE(err.find("6.6358e-04"), std::string::npos) << err;  // Table 2 beside the measurement
  EXPECT_NE(err.find("held out: calibration samples 0-19999"), std::string::npos) << err;

  // What was stored comes back out: 1e5 raw samples, the board's output.
  Cmd e = run(std::string(RIG_BINARY) + " export " + run0["id"].dump() + " --stream board --db " + db_ + " --out " +
              (dir_ / "board.csv").string());
  ASSERT_EQ(e.code, 0);
  std::ifstream csv(dir_ / "board.csv");
  std::size_t lines = 0;
  for (std::string l; std::getline(csv, l);) ++lines;
  EXPECT_EQ(lines, 100000u + 1u);  // + header
}

TEST_F(RunCli, FailedCriterionExitsOneAndSaysWhich) {
  auto s = scenario("strict", "", "variance_reduction_min = 1.0e9\n");
  Cmd r = run(rig("run " + s.string() + " --db " + db_ + " --junit " + (dir_ / "j.xml").string() + " 2>&1"));
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("FAILED  strict"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("variance_reduction = "), std::string::npos) << r.out;
  std::string xml = slurp(dir_ / "j.xml");
  EXPECT_NE(xml.find("<testcase classname=\"strict\" name=\"variance_reduction\""), std::string::npos) << xml;
  EXPECT_NE(xml.find("<failure type=\"acceptance\" message=\"variance_reduction = "), std::string::npos) << xml;
}

// Issue #9's acceptance bug: a criterion limited on two sides, failing on one. Every view of the
// stored run must say what the CLI says: the row (pass = 0), `rig show`, `rig runs`, the report
// banner and the trend report.
TEST_F(RunCli, TwoSidedCriterionFailingOneSideFailsEverywhere) {
  fs::path p = dir_ / "gain.toml";
  std::ofstream(p) << "name = \"gain\"\n[source]\nkind = \"synth\"\nmodel = \"paper\"\nsamples = 4000\nseed = 7\n"
                      "bias = 2.4899\n[dynamics]\nstart_s = 10.0\nconstant_rate = 30.0\n"
                      "[filter]\nform = \"paper\"\nmodel = \"paper\"\nr_over_q = 1.0\n"
                      "[acceptance]\ndc_gain_min = 0.995\ndc_gain_max = 1.1\nmodelled_mismatch_max = 0\n";
  Cmd r = run(rig("run " + p.string() + " --db " + db_ + " 2>&1"));
  ASSERT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("FAILED  gain"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("within [0.995, 1.1]"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("1 of 2 criteria passed"), std::string::npos) << r.out;

  {
    auto db = rig::db::ResultsDb::open(db_);
    const auto criteria = db.get_criteria(1);
    ASSERT_EQ(criteria.size(), 2u);
    const auto& gain = criteria[0].metric == "dc_gain" ? criteria[0] : criteria[1];
    EXPECT_EQ(gain.comparison, "within");
    EXPECT_FALSE(gain.pass);
    EXPECT_NEAR(gain.value, 0.98828, 1e-4);  // the paper form at R/Q = 1 (docs/filter.md)
    EXPECT_EQ(gain.keys, "dc_gain_min, dc_gain_max");
    EXPECT_EQ(db.get_run(1)->status, rig::db::RunStatus::kFailed);
  }
  Cmd show = run(std::string(RIG_BINARY) + " show 1 --db " + db_);
  EXPECT_NE(show.out.find("criteria: 1 of 2 passed"), std::string::npos) << show.out;
  EXPECT_NE(show.out.find("FAIL"), std::string::npos) << show.out;
  Cmd runs = run(std::string(RIG_BINARY) + " runs --db " + db_);
  EXPECT_NE(runs.out.find("failed"), std::string::npos) << runs.out;
  EXPECT_NE(runs.out.find("1/2"), std::string::npos) << runs.out;
  ASSERT_EQ(run(std::string(RIG_BINARY) + " report 1 --db " + db_ + " --out " + (dir_ / "r.html").string()).code, 0);
  const std::string page = slurp(dir_ / "r.html");
  EXPECT_NE(page.find("<div class=\"word\">FAILED</div>"), std::string::npos);
  EXPECT_NE(page.find("1 of 2 acceptance criteria passed"), std::string::npos);
  ASSERT_EQ(run(std::string(RIG_BINARY) + " report --trend --db " + db_ + " --out " + (dir_ / "t.html").string()).code, 0);
  const std::string trend = slurp(dir_ / "t.html");
  EXPECT_NE(trend.find("<td class=\"num\">within [0.995, 1.1]</td>"), std::string::npos)
      << "the trend's first-crossings table misses the failing two-sided criterion";
}

TEST_F(RunCli, SignalInsideTheCalibrationSegmentIsAnError) {
  fs::path p = dir_ / "early.toml";
  std::ofstream(p) << "name = \"early\"\n[source]\nkind = \"synth\"\nsamples = 4000\nseed = 7\n"
                      "[[signals]]\nkind = \"step\"\nstart_s = 5.0\namplitude = 0.05\n"
                      "[filter]\nform = \"paper\"\nmodel = \"paper\"\nr_over_q = 1.0\n"
                      "[acceptance]\n" + test_common::with_rate_waiver("variance_reduction_min = 1.5\n");
  Cmd r = run(rig("run " + p.string() + " --db " + db_ + " 2>&1"));
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("calibrate: "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("signals[0] starts at 5 s, inside the calibration segment [0, 8 s)"), std::string::npos) << r.out;
  auto db = rig::db::ResultsDb::open(db_);
  EXPECT_EQ(db.get_run(1)->status, rig::db::RunStatus::kAborted);
  EXPECT_EQ(db.get_run(1)->failed_phase, "calibrate");
}

TEST_F(RunCli, BadScenarioExitsTwoNamingFileLineKey) {
  fs::path p = dir_ / "bad.toml";
  std::ofstream(p) << "name = \"b\"\n[source]\nkind = \"synth\"\nsamples = 1000\nseed = 1\nbais = 2.0\n";
  Cmd r = run(rig("run " + p.string() + " --db " + db_ + " 2>&1"));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("bad.toml:6: source.bais: unknown key"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(db_)) << "nothing should be stored for an invalid scenario";
}

TEST_F(RunCli, MissingPortExitsThreeAndRecordsAbortedRun) {
  auto s = scenario("noport", "", kPaperCriteria, 1000);
  Cmd r = run(rig("run " + s.string() + " --db " + db_ + " --port pty:/dev/does-not-exist 2>&1"));
  EXPECT_EQ(r.code, 3) << r.out;  // infrastructure: the board is not there
  EXPECT_NE(r.out.find("/dev/does-not-exist"), std::string::npos) << r.out;
  Cmd l = run(std::string(RIG_BINARY) + " runs --db " + db_ + " --json");
  ASSERT_EQ(l.code, 0);
  auto doc = nlohmann::json::parse(l.out);
  ASSERT_EQ(doc["runs"].size(), 1u);
  EXPECT_EQ(doc["runs"][0]["status"], "aborted");
  EXPECT_EQ(doc["runs"][0]["failed_phase"], "connect");
  EXPECT_EQ(doc["runs"][0]["error_kind"], "not_found");
}

// The link-faults guarantee on a reduced length: 1 % corrupted bytes, 1 % dropped frames and a
// stall; the captured output equals a clean run of the same input, bit for bit.
TEST_F(RunCli, FaultyLinkCapturesExactlyWhatACleanLinkCaptures) {
  auto clean = scenario("clean", "batch = 8\ntimeout_ms = 200", kPaperCriteria, 8000);
  auto faulty = scenario("faulty",
                         "batch = 8\ntimeout_ms = 200\n[link.faults]\ncorrupt = 0.01\ndrop_frames = 0.01\n"
                         "stall_at_frame = 200\nstall_ms = 300\nseed = 9",
                         std::string(kPaperCriteria) + "modelled_mismatch_max = 0\n", 8000);
  Cmd r = run(rig("run " + clean.string() + " " + faulty.string() + " --db " + db_ + " --json 2>/dev/null"));
  ASSERT_EQ(r.code, 0) << r.out;
  auto doc = nlohmann::json::parse(r.out);
  ASSERT_EQ(doc["runs"].size(), 2u);
  std::vector<std::string> exports;
  for (int i = 0; i < 2; ++i) {
    fs::path out = dir_ / fmt::format("b{}.csv", i);
    ASSERT_EQ(run(std::string(RIG_BINARY) + " export " + doc["runs"][i]["id"].dump() + " --stream board --db " + db_ +
                  " --out " + out.string()).code, 0);
    exports.push_back(slurp(out));
  }
  EXPECT_EQ(exports[0], exports[1]);
  // ... and the statistics show the repairs.
  const auto& stats = doc["runs"][1]["link_stats"];
  EXPECT_GT(stats["crc_errors"].get<double>(), 0) << stats.dump();
  EXPECT_GT(stats["retransmits"].get<double>(), 0) << stats.dump();
}

TEST_F(RunCli, ConcurrentRunsOnOneDatabaseAllSucceed) {
  auto s = scenario("par", "", kPaperCriteria, 5000);
  std::vector<std::thread> threads;
  std::vector<int> codes(3, -1);
  for (int i = 0; i < 3; ++i)
    threads.emplace_back([&, i] { codes[i] = run(rig("run " + s.string() + " --db " + db_ + " >/dev/null 2>&1")).code; });
  for (auto& t : threads) t.join();
  for (int c : codes) EXPECT_EQ(c, 0);
  // and --jobs runs a directory in parallel, each scenario on its own emulator
  scenario("par2", "", kPaperCriteria, 5000);
  EXPECT_EQ(run(rig("run " + dir_.string() + " --jobs 2 --db " + db_ + " >/dev/null 2>&1")).code, 0);
  auto doc = nlohmann::json::parse(run(std::string(RIG_BINARY) + " runs --db " + db_ + " --json").out);
  EXPECT_EQ(doc["runs"].size(), 5u);
  for (const auto& r : doc["runs"]) EXPECT_EQ(r["status"], "passed");
}

TEST_F(RunCli, KilledRunIsRecoveredAsAbortedNeverPassed) {
  auto s = scenario("victim", "baud = 115200", kPaperCriteria, 20000);  // paced: takes ~7 s
  pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    std::string cmd = rig("run " + s.string() + " --db " + db_ + " >/dev/null 2>&1");
    ::execl("/bin/sh", "sh", "-c", ("exec " + cmd).c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  // Wait until the run is recorded as running, then kill the rig hard.
  bool running = false;
  for (int i = 0; i < 100 && !running; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    Cmd l = run(std::string(RIG_BINARY) + " runs --db " + db_ + " --json 2>/dev/null");
    if (l.code == 0 && l.out.find("\"running\"") != std::string::npos) running = true;
  }
  ASSERT_TRUE(running);
  ::kill(pid, SIGKILL);
  int st = 0;
  ::waitpid(pid, &st, 0);
  auto doc = nlohmann::json::parse(run(std::string(RIG_BINARY) + " runs --db " + db_ + " --json").out);
  ASSERT_EQ(doc["runs"].size(), 1u);
  EXPECT_EQ(doc["runs"][0]["status"], "aborted");
  EXPECT_NE(doc["runs"][0]["reason"].get<std::string>().find("recovered"), std::string::npos) << doc.dump();
}

// `rig --log-level` (or RIG_LOG_LEVEL) sets the drivers' logging facade: at trace every frame on
// the board link is on stderr; at the default level the link logs nothing; bad levels exit 2.
TEST_F(RunCli, LogLevelTraceShowsEveryLinkFrame) {
  auto s = scenario("traced", "batch = 64", kPaperCriteria, 5000);
  const std::string err = (dir_ / "err.txt").string();
  Cmd traced = run(rig("--log-level trace run " + s.string() + " --db " + db_) + " >/dev/null 2>" + err);
  ASSERT_EQ(traced.code, 0) << slurp(err);
  const std::string log = slurp(err);
  EXPECT_NE(log.find("[link] [trace] tx HELLO seq 1"), std::string::npos) << log.substr(0, 2000);
  EXPECT_NE(log.find("[link] [trace] tx SAMPLES seq "), std::string::npos);
  EXPECT_NE(log.find(" first_index 4992 count 8"), std::string::npos);  // the last, short batch
  EXPECT_NE(log.find("[link] [trace] rx FILTERED seq "), std::string::npos);

  Cmd quiet = run("RIG_LOG_LEVEL= RIG_LINK_TRACE= " + rig("run " + s.string() + " --db " + db_) + " >/dev/null 2>" + err);
  ASSERT_EQ(quiet.code, 0) << slurp(err);
  EXPECT_EQ(slurp(err).find("[link]"), std::string::npos) << slurp(err);

  Cmd from_env = run("RIG_LOG_LEVEL=trace " + rig("run " + s.string() + " --db " + db_) + " >/dev/null 2>" + err);
  ASSERT_EQ(from_env.code, 0);
  EXPECT_NE(slurp(err).find("[link] [trace] rx FILTERED seq "), std::string::npos);

  EXPECT_EQ(run(std::string(RIG_BINARY) + " --log-level loud ports >/dev/null 2>" + err).code, 2);
  EXPECT_NE(slurp(err).find("--log-level: loud not in {trace,debug,info,warn,error,critical,off}"), std::string::npos)
      << slurp(err);
  EXPECT_EQ(run("RIG_LOG_LEVEL=loud " + std::string(RIG_BINARY) + " ports >/dev/null 2>" + err).code, 2);
  EXPECT_NE(slurp(err).find("RIG_LOG_LEVEL=loud is no log level (expected one of trace, debug, info, warn, error, "
                            "critical, off)"),
            std::string::npos)
      << slurp(err);
  EXPECT_NE(run(std::string(RIG_BINARY) + " --help").out.find("--log-level"), std::string::npos);
}

// Blame where it belongs (docs/link.md "Pacing", "What rig run sets"): the acceptance set's paced
// 1 kHz scenario on a good board behind a link corrupting 1 % of the bytes. The lateness the
// retransmissions cause is the link's: the run either passes with no overrun of the board's, or
// ends as an infrastructure error saying the link cannot carry the pace. Never a board failure.
TEST_F(RunCli, PacedRunThroughACorruptingLinkNeverBlamesAGoodBoard) {
  const std::string base = slurp(fs::path(RIG_SOURCE_DIR) / "scenarios/acceptance/paced-1khz.toml");
  for (int seed : {1, 2, 3}) {
    SCOPED_TRACE(fmt::format("seed {}", seed));
    const fs::path file = dir_ / fmt::format("paced-corrupt-{}.toml", seed);
    std::ofstream(file) << base << fmt::format("\n[link.faults]\ncorrupt = 0.01\nseed = {}\n", seed);
    Cmd r = run(rig("run " + file.string() + " --db " + db_ + " --json 2>" + (dir_ / "err").string()));
    ASSERT_TRUE(r.code == 0 || r.code == 3) << "exit " << r.code << "\n" << r.out << slurp(dir_ / "err");
    const auto doc = nlohmann::json::parse(r.out);
    ASSERT_EQ(doc["runs"].size(), 1u);
    const auto& run0 = doc["runs"][0];
    if (r.code == 3) {
      EXPECT_EQ(run0["error_class"], "infrastructure");
      EXPECT_EQ(run0["failed_phase"], "stream");
      EXPECT_NE(run0["error"].get<std::string>().find("the link cannot carry the pace"), std::string::npos) << run0.dump();
      EXPECT_NE(run0["error"].get<std::string>().find("the board's own overruns: 0"), std::string::npos) << run0.dump();
      continue;
    }
    std::map<std::string, double> m;
    for (const auto& x : run0["metrics"])
      if (x["value"].is_number()) m[x["name"].get<std::string>()] = x["value"].get<double>();
    EXPECT_EQ(m.at("paced_overruns"), 0) << run0.dump();
    EXPECT_GT(m.at("link_retransmits"), 0) << run0.dump();
    EXPECT_TRUE(m.count("link_overruns")) << run0.dump();
  }
}

// No fixed total for the stream: a vc33-emu started on its own at 19200 baud behind tcp:// (a
// real-speed line the rig knows nothing of: it assumes 9600 for its bounds) takes longer than
// every bound the rig sets, ~7 s, and the run ends with its verdict. (The old fixed total, 60 s +
// 0.05 ms a sample, stopped soak.toml over 115200 baud at sample 302720: docs/link.md.)
TEST_F(RunCli, SlowLineTheRigKnowsNothingOfStillEndsWithAVerdict) {
  const fs::path addr = dir_ / "emu.out";
  Cmd started = run(fmt::format("{} --tcp 127.0.0.1:0 --baud 19200 --log-level error >{} 2>&1 & echo $!", RIG_EMULATOR,
                                addr.string()));
  ASSERT_EQ(started.code, 0);
  const pid_t pid = static_cast<pid_t>(std::stol(started.out));
  std::string url;
  for (int i = 0; i < 500 && url.empty(); ++i) {  // its first stdout line: tcp://127.0.0.1:PORT
    const std::string text = slurp(addr);
    if (text.find('\n') != std::string::npos) url = text.substr(0, text.find('\n'));
    else std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_EQ(url.rfind("tcp://", 0), 0u) << slurp(addr);
  auto s = scenario("slow-line", "batch = 8\nwindow = 2\ntimeout_ms = 200", kPaperCriteria, 2000);
  Cmd r = run(rig("run " + s.string() + " --port " + url + " --db " + db_ + " --json 2>" + (dir_ / "err").string()));
  ::kill(pid, SIGTERM);
  ASSERT_EQ(r.code, 0) << r.out << slurp(dir_ / "err");
  const auto run0 = nlohmann::json::parse(r.out)["runs"][0];
  EXPECT_EQ(run0["status"], "passed");
  // Bounds (tests/core/test_phases.cpp): link 3000 + 2 x 66.7 + 80 ms, progress that + 3 x 213 ms.
  EXPECT_GT(run0["phase_seconds"]["stream"].get<double>(), 3.853) << run0["phase_seconds"].dump();
}

// Issue #19: a noise criterion without a rate bound is refused at load, exit 2, naming the line
// and what is missing; with a stated waiver it loads, and `rig scenario check` and `rig run`
// print the reason.
TEST_F(RunCli, RateFidelityWaiverIsRequiredAndPrinted) {
  const auto bare = scenario("bare", "", "variance_reduction_min = 1.0\nrate_fidelity_waiver = \"\"\n", 4000);
  Cmd e = run(std::string(RIG_BINARY) + " scenario check " + bare.string() + " 2>&1");
  EXPECT_EQ(e.code, 2) << e.out;
  EXPECT_NE(e.out.find(bare.string() + ":16: acceptance.rate_fidelity_waiver: expected the reason"), std::string::npos)
      << e.out;
  const auto none = scenario("none", "", "variance_reduction_min = 1.0\ndc_gain_expected_min = 0\n", 4000);
  Cmd z = run(std::string(RIG_BINARY) + " scenario check " + none.string() + " 2>&1");
  EXPECT_EQ(z.code, 2) << z.out;
  EXPECT_NE(z.out.find(none.string() + ":16: acceptance.dc_gain_expected_min: a lower limit of 0 bounds nothing"),
            std::string::npos) << z.out;

  const auto waived = scenario("waived", "", "variance_reduction_min = 1.0\nrate_fidelity_waiver = \"a CLI test\"\n", 4000);
  const std::string note = waived.string() + ":16: acceptance.rate_fidelity_waiver: rate fidelity not judged "
                           "(acceptance.variance_reduction_min without dc_gain_expected_min): a CLI test";
  Cmd c = run(std::string(RIG_BINARY) + " scenario check " + waived.string() + " 2>&1");
  EXPECT_EQ(c.code, 0) << c.out;
  EXPECT_NE(c.out.find("  note: " + note), std::string::npos) << c.out;
  Cmd r = run(rig("run " + waived.string() + " --db " + db_ + " 2>&1"));
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("  note: " + note), std::string::npos) << r.out;
}
