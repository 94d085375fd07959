// The everyday replay (issue #11 item 2): scenarios/replay-static.toml on the real ADIS16405
// record, through the real `rig` binary, a spawned vc33-emu and a real SQLite file, on all three
// axes; and the fit_fallback path on a segment of the same record where the fitter really does not
// converge (statsmodels does not either: tests/core/oracles/fallback_segment_statsmodels.*).
// Skipped with a message where ../shared (RIG_SHARED_DIR) does not hold the record: its licence
// (CC BY-NC-SA) keeps it out of the repository.
//
// Wall time: each axis replays the first 1e5 samples (--samples 100000; the source phase still
// parses the whole 1e6-line file, the rest scales with the samples), about 1 s each in a release
// build; the whole record takes about 5 s per axis.
#include <gtest/gtest.h>

#include <unistd.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <sqlite3.h>

#include "rig/analysis/arma.hpp"
#include "rig/analysis/detrend.hpp"
#include "rig/db/results_db.hpp"

#include "../common/cli_support.hpp"
#include "../common/rate_waiver.hpp"

namespace fs = std::filesystem;

namespace {

using rig::test::Cmd;
using rig::test::run;
using rig::test::slurp;

const nlohmann::json* metric(const nlohmann::json& run, const std::string& name) {
  for (const auto& m : run["metrics"])
    if (m["name"] == name) return &m;
  return nullptr;
}

// The first `rows` values of column `col` of the ADIS CSV (header line, then x,y,z per line).
std::vector<double> read_column(const std::string& path, int col, std::size_t rows) {
  std::ifstream f(path);
  std::string line;
  std::getline(f, line);  // header
  std::vector<double> v;
  while (v.size() < rows && std::getline(f, line)) {
    const char* p = line.c_str();
    for (int c = 0; c < col; ++c) p = std::strchr(p, ',') + 1;
    v.push_back(std::strtod(p, nullptr));
  }
  return v;
}

struct OracleRow {
  bool converged = false;
  double loglik = 0, bic = 0;
  std::vector<double> params;  // ar..., ma..., sigma2
};

// tests/core/oracles/fallback_segment_statsmodels.txt: "ORDER converged loglik bic params...".
std::map<std::string, OracleRow> read_oracle() {
  std::ifstream f(fs::path(RIG_SOURCE_DIR) / "tests/core/oracles/fallback_segment_statsmodels.txt");
  std::map<std::string, OracleRow> rows;
  for (std::string line; std::getline(f, line);) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream in(line);
    std::string order, converged;
    OracleRow r;
    in >> order >> converged >> r.loglik >> r.bic;
    r.converged = converged == "true";
    for (double v; in >> v;) r.params.push_back(v);
    rows[order] = r;
  }
  return rows;
}

class ReplayStatic : public ::testing::Test {
 protected:
  void SetUp() override {
    record_ = std::string(RIG_SHARED_DIR) + "/data/adis16405-static-100hz.csv";
    if (!fs::exists(record_))
      GTEST_SKIP() << "real record not present (" << record_ << "): the replay scenario's test needs ../shared/data "
                   << "(RIG_SHARED_DIR); skipped";
    dir_ = fs::temp_directory_path() / ("rig-replay-test-" + std::to_string(::getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    db_ = (dir_ / "r.sqlite").string();
  }
  void TearDown() override {
    if (!dir_.empty()) fs::remove_all(dir_);
  }
  std::string rig(const std::string& args) const {
    return std::string(RIG_BINARY) + " " + args + " --db " + db_ + " --emulator " + RIG_EMULATOR;
  }
  // `rig show ID --json`: the run as stored.
  nlohmann::json stored(std::int64_t id) const {
    Cmd s = run(std::string(RIG_BINARY) + " show " + std::to_string(id) + " --db " + db_ + " --json");
    EXPECT_EQ(s.code, 0) << s.out;
    return nlohmann::json::parse(s.out);
  }
  std::string stored_content(std::int64_t id) const {
    auto db = rig::db::ResultsDb::open(db_);
    sqlite3_stmt* st = nullptr;
    sqlite3_prepare_v2(db.handle(), "SELECT s.content FROM runs r JOIN scenarios s ON s.id = r.scenario_id WHERE r.id = ?",
                       -1, &st, nullptr);
    sqlite3_bind_int64(st, 1, id);
    std::string content;
    if (sqlite3_step(st) == SQLITE_ROW) content = reinterpret_cast<const char*>(sqlite3_column_text(st, 0));
    sqlite3_finalize(st);
    return content;
  }
  fs::path fallback_scenario(const std::string& rule) const {
    fs::path p = dir_ / ("fallback-" + rule + ".toml");
    std::ofstream f(p);
    // gyro_z, samples 40000..41999: the first 400 calibrate, on which ARMA(4,2) does not converge.
    f << "name = \"fallback-" << rule << "\"\n[source]\nkind = \"replay\"\nfile = \"" << record_
      << "\"\ncolumn = \"gyro_z_dps\"\nrate_hz = 100.0\noffset = 40000\nsamples = 2000\n"
      << "[calibration]\nsamples = 400\ntrend_degree = 0\n"
      << "[filter]\nform = \"paper\"\nmodel = \"fit\"\nfit = \"ARMA(4,2)\"\nfit_fallback = \"" << rule
      << "\"\nr_over_q = 100.0\n[acceptance]\n"
      << test_common::with_rate_waiver("variance_reduction_min = 10.0\nmodelled_mismatch_max = 0\n");
    return p;
  }

  std::string record_;
  fs::path dir_;
  std::string db_;
};

}  // namespace

// Each axis to a verdict (passed or failed, never an error), judged on every criterion of the
// scenario (all measurable on a real record), with the stated ARMA(2,1) fitted on the calibration
// segment recorded and shown.
TEST_F(ReplayStatic, AllThreeAxesReachAVerdictWithTheRecordedModel) {
  const std::string scenario = std::string(RIG_SOURCE_DIR) + "/scenarios/replay-static.toml";
  const char* axes[] = {"gyro_x_dps", "gyro_y_dps", "gyro_z_dps"};
  for (int axis = 0; axis < 3; ++axis) {
    SCOPED_TRACE(axes[axis]);
    const fs::path err = dir_ / (std::string(axes[axis]) + ".err");
    Cmd r = run(rig("run " + scenario + " --record " + record_ + " --column " + axes[axis] +
                    " --samples 100000 --json 2>" + err.string()));
    ASSERT_TRUE(r.code == 0 || r.code == 1) << "exit " << r.code << "\n" << r.out << slurp(err);
    const auto doc = nlohmann::json::parse(r.out);
    const auto& out = doc["runs"][0];
    EXPECT_EQ(out["status"], r.code == 0 ? "passed" : "failed") << out.dump(1);

    const auto run0 = stored(out["id"].get<std::int64_t>());
    EXPECT_EQ(run0["status"], out["status"]);
    EXPECT_EQ(run0["sample_count"], 100000);
    EXPECT_EQ(run0["segments"]["calibration"]["samples"], 20000);
    EXPECT_EQ(run0["segments"]["scored"]["samples"], 80000);
    // Every criterion of the scenario judged on a measured value: none is bound to fail on a real record.
    // (gyro_z's filter never falls 3 dB below its DC gain of 0.01 up to Nyquist: its bandwidth is
    // not a number, and fails as not measured beside its DC gain.)
    EXPECT_EQ(run0["criteria_total"], 13);
    for (const auto& c : run0["criteria"])
      if (!(axis == 2 && c["metric"] == "bandwidth_3db_expected_hz")) {
        EXPECT_TRUE(c["value"].is_number()) << c.dump();
      }
    for (const char* absent : {"truth_mean_error", "calibration_bias_error", "tracking_error_rms"})
      EXPECT_EQ(metric(run0, absent), nullptr) << absent;

    // The model: the stated ARMA(2,1), no fallback, fitted on the first 20 % with the mean removed.
    const auto* fb = metric(run0, "fit_fallback");
    const auto* ll = metric(run0, "model_loglik");
    ASSERT_TRUE(fb && ll);
    EXPECT_EQ((*fb)["value"], 0.0);
    EXPECT_EQ((*fb)["detail"]["stated"], "ARMA(2,1)");
    EXPECT_EQ((*fb)["detail"]["used"], "ARMA(2,1)");
    EXPECT_EQ((*fb)["detail"]["rule"], "bic");
    EXPECT_EQ((*fb)["detail"]["fallback"], false);
    EXPECT_EQ((*fb)["detail"]["reason"], "");
    EXPECT_EQ((*ll)["detail"]["name"], "ARMA(2,1)");
    EXPECT_EQ((*ll)["detail"]["converged"], true);
    EXPECT_EQ((*ll)["detail"]["n"], 20000);
    const std::vector<double> calib = read_column(record_, axis, 20000);
    rig::analysis::DetrendOptions mean_only;
    mean_only.degree = 0;
    const auto fit = rig::analysis::fit_arma(rig::analysis::detrend(calib, 100.0, mean_only).residual, {2, 1});
    ASSERT_EQ((*ll)["detail"]["ar"].size(), 2u);
    for (int i = 0; i < 2; ++i) EXPECT_NEAR((*ll)["detail"]["ar"][i].get<double>(), fit.ar[i], 1e-12);
    EXPECT_NEAR((*ll)["detail"]["ma"][0].get<double>(), fit.ma[0], 1e-12);
    EXPECT_NEAR((*ll)["value"].get<double>(), fit.loglik, 1e-6);

    // Shown: the console's verdict and `rig show`; stored: which record, column and length ran.
    const std::string console = slurp(err);
    EXPECT_NE(console.find("  model:   ARMA(2,1) fitted, phi = ("), std::string::npos) << console;
    EXPECT_NE(console.find("(the stated order)"), std::string::npos) << console;
    Cmd show = run(std::string(RIG_BINARY) + " show " + out["id"].dump() + " --db " + db_);
    EXPECT_NE(show.out.find("  model        ARMA(2,1) fitted, phi = ("), std::string::npos) << show.out;
    const std::string content = stored_content(out["id"].get<std::int64_t>());
    EXPECT_NE(content.find("# file = \"" + fs::path(record_).lexically_normal().string() + "\"  # --record\n"),
              std::string::npos) << content;
    EXPECT_NE(content.find("# column = \"" + std::string(axes[axis]) + "\"  # --column\n"), std::string::npos) << content;
    EXPECT_NE(content.find("# samples = 100000  # --samples\n"), std::string::npos) << content;
  }
}

// Issue #19: on gyro_z the fitted filter passes 1 % of any rate (closed-form DC gain 0.0098 on the
// first 200000 samples, 0.0105 on the whole record) while its variance falls 3777x and its mean
// is kept: the scenario fails it, exit 1, on the DC gain of the filter it designs. On gyro_x the
// same filter passes the rate (0.9985) and the console shows what the variance reduction does to
// the integrated angle: the ARW and bias-instability ratios. Both ratios are, by the closed form
// of any linear filter, about its DC gain where the Allan terms are read (tau far beyond the
// filter's time constant; tests/core/test_run_inprocess.cpp derives the ARW read-off's
// correction): gyro_z's bias-instability ratio equals its DC gain within 2 %.
TEST_F(ReplayStatic, GyroZFailsOnTheDcGainOfTheFilterItDesigns) {
  const std::string scenario = std::string(RIG_SOURCE_DIR) + "/scenarios/replay-static.toml";
  const fs::path err = dir_ / "z.err";
  Cmd z = run(rig("run " + scenario + " --record " + record_ + " --column gyro_z_dps --samples 200000 --json 2>" +
                  err.string()));
  ASSERT_EQ(z.code, 1) << z.out << slurp(err);
  const auto out = nlohmann::json::parse(z.out)["runs"][0];
  EXPECT_EQ(out["status"], "failed");
  // The verdict table's row of a criterion, its words separated by single spaces.
  const auto row = [](const std::string& text, const std::string& name) {
    std::istringstream in(text);
    for (std::string line; std::getline(in, line);) {
      std::istringstream words(line);
      std::string w, joined;
      while (words >> w) joined += (joined.empty() ? "" : " ") + w;
      if (joined.rfind(name + " ", 0) == 0) return joined;
    }
    return std::string();
  };
  const std::string console = slurp(err);
  EXPECT_NE(console.find("FAILED  replay-static"), std::string::npos) << console;
  EXPECT_EQ(row(console, "dc_gain_expected"), "dc_gain_expected 0.00977701 1 >= 0.93 FAIL") << console;
  EXPECT_NE(console.find("reason: dc_gain_expected = 0.00977701, limit >= 0.93"), std::string::npos) << console;
  EXPECT_EQ(row(console, "variance_reduction").rfind("variance_reduction 3777.03 1 ", 0), 0u) << console;  // it passes
  const auto run0 = stored(out["id"].get<std::int64_t>());
  const auto* dc = metric(run0, "dc_gain_expected");
  const auto* bi = metric(run0, "bias_instability_ratio");
  ASSERT_TRUE(dc && bi);
  EXPECT_NEAR((*bi)["value"].get<double>() / (*dc)["value"].get<double>(), 1.0, 0.02);

  const fs::path err_x = dir_ / "x.err";
  Cmd x = run(rig("run " + scenario + " --record " + record_ + " --column gyro_x_dps --samples 200000 2>" +
                  err_x.string()));
  EXPECT_EQ(x.code, 0) << slurp(err_x);
  const std::string cx = x.out + slurp(err_x);  // without --json the verdict is on stdout
  EXPECT_EQ(row(cx, "dc_gain_expected"), "dc_gain_expected 0.998526 1 >= 0.93 pass") << cx;
  EXPECT_EQ(row(cx, "bandwidth_3db_expected_hz"), "bandwidth_3db_expected_hz 1.92092 Hz >= 1 pass") << cx;
  EXPECT_EQ(row(cx, "arw_ratio"), "arw_ratio 0.964139 1 <= 1.1 pass") << cx;
  EXPECT_EQ(row(cx, "bias_instability_ratio"), "bias_instability_ratio 0.997971 1 <= 1.1 pass") << cx;
}

// ARMA(4,2) on gyro_z's samples 40000..40399 does not converge (the rig's verdict: Newton
// decrement 5.7e-4 nats against 1e-6; statsmodels stops with "failed to converge" too). The
// scenario's fit_fallback decides: BIC picks AR(2), the paper's rule AR(3), "error" ends the run.
// Found by fitting AR(1..4), MA(1..2) and ARMA(p<=4, q<=2) to 200-, 400- and 1000-sample pieces
// of each axis (`rig analyze PIECE --rate 100 --detrend 0 --models ... --json`, converged false);
// should a better fitter converge here one day, this test says so and another piece is needed.
TEST_F(ReplayStatic, FitFallbackOnARealSegmentThatDoesNotConverge) {
  const auto oracle = read_oracle();
  ASSERT_EQ(oracle.size(), 6u);
  ASSERT_FALSE(oracle.at("ARMA(4,2)").converged);  // the oracle agrees it is not a usable fit

  for (const std::string rule : {"bic", "paper_rule"}) {
    SCOPED_TRACE(rule);
    const fs::path err = dir_ / (rule + ".err");
    Cmd r = run(rig("run " + fallback_scenario(rule).string() + " --json 2>" + err.string()));
    ASSERT_TRUE(r.code == 0 || r.code == 1) << "exit " << r.code << "\n" << r.out << slurp(err);
    const auto out = nlohmann::json::parse(r.out)["runs"][0];
    const auto run0 = stored(out["id"].get<std::int64_t>());
    const auto* fb = metric(run0, "fit_fallback");
    const auto* ll = metric(run0, "model_loglik");
    ASSERT_TRUE(fb && ll) << run0.dump(1);
    const auto& d = (*fb)["detail"];
    EXPECT_EQ((*fb)["value"], 1.0);
    EXPECT_EQ(d["fallback"], true);
    EXPECT_EQ(d["stated"], "ARMA(4,2)");
    EXPECT_EQ(d["rule"], rule);
    EXPECT_EQ(d["stated_fit"]["converged"], false);
    EXPECT_NE(d["reason"].get<std::string>().find("ARMA(4,2) did not converge on the 400 calibration samples (Newton decrement"),
              std::string::npos) << d["reason"];
    // Every candidate as statsmodels has it: converged, log-likelihood and BIC.
    ASSERT_EQ(d["candidates"].size(), 5u);
    for (const auto& c : d["candidates"]) {
      const auto& o = oracle.at(c["order"].get<std::string>());
      EXPECT_EQ(c["converged"], o.converged) << c.dump();
      EXPECT_NEAR(c["loglik"].get<double>(), o.loglik, 0.01) << c.dump();
      EXPECT_NEAR(c["bic"].get<double>(), o.bic, 0.02) << c.dump();
    }
    // BIC: AR(2) (386.99 against AR(3)'s 392.74); the paper's rule: the smallest residual variance, AR(3).
    const std::string used = rule == "bic" ? "AR(2)" : "AR(3)";
    EXPECT_EQ(d["used"], used);
    EXPECT_EQ((*ll)["detail"]["name"], used);
    const auto& o = oracle.at(used);
    ASSERT_EQ((*ll)["detail"]["ar"].size(), o.params.size() - 1);
    for (std::size_t i = 0; i + 1 < o.params.size(); ++i)
      EXPECT_NEAR((*ll)["detail"]["ar"][i].get<double>(), o.params[i], 1e-4) << i;
    EXPECT_NEAR((*ll)["detail"]["sigma2"].get<double>(), o.params.back(), 1e-4);
    // Shown on the console and by `rig show`.
    const std::string console = slurp(err);
    EXPECT_NE(console.find("  model:   " + used + " fitted, phi = ("), std::string::npos) << console;
    EXPECT_NE(console.find("; fallback (" + rule + "): ARMA(4,2) did not converge"), std::string::npos) << console;
    Cmd show = run(std::string(RIG_BINARY) + " show " + out["id"].dump() + " --db " + db_);
    EXPECT_NE(show.out.find("  model        " + used + " fitted"), std::string::npos) << show.out;
    EXPECT_NE(show.out.find("fallback (" + rule + ")"), std::string::npos) << show.out;
  }

  // "error": the run errors in its calibrate phase, as before the fallback existed.
  Cmd r = run(rig("run " + fallback_scenario("error").string() + " --json 2>/dev/null"));
  EXPECT_EQ(r.code, 2) << r.out;
  const auto out = nlohmann::json::parse(r.out)["runs"][0];
  const auto run0 = stored(out["id"].get<std::int64_t>());
  EXPECT_EQ(run0["status"], "aborted");
  EXPECT_EQ(run0["failed_phase"], "calibrate");
  EXPECT_NE(run0["reason"].get<std::string>().find("ARMA(4,2) did not converge on the 400 calibration samples"),
            std::string::npos) << run0["reason"];
  EXPECT_NE(run0["reason"].get<std::string>().find("filter.fit_fallback = \"error\""), std::string::npos);
}

// --record is relative to the current directory (not the scenario's folder); the flags are refused
// for a synthesized scenario.
TEST_F(ReplayStatic, RecordFlagIsRelativeToTheCurrentDirectoryAndRefusedForSynth) {
  fs::create_directories(dir_ / "bench");
  fs::create_symlink(record_, dir_ / "bench" / "today.csv");  // a link, not a copy of the record
  const fs::path err = dir_ / "rel.err";
  Cmd r = run("cd " + (dir_ / "bench").string() + " && " +
              rig(std::string("run ") + RIG_SOURCE_DIR + "/scenarios/replay-static.toml --record today.csv --column 2 "
                  "--samples 5000 --json 2>" + err.string()));
  ASSERT_TRUE(r.code == 0 || r.code == 1) << "exit " << r.code << "\n" << r.out << slurp(err);
  const auto id = nlohmann::json::parse(r.out)["runs"][0]["id"].get<std::int64_t>();
  const std::string content = stored_content(id);
  EXPECT_NE(content.find("# file = \"" + (dir_ / "bench" / "today.csv").string() + "\"  # --record\n"), std::string::npos)
      << content;
  EXPECT_EQ(stored(id)["sample_count"], 5000);

  Cmd synth = run(rig(std::string("run ") + RIG_SOURCE_DIR + "/scenarios/paper.toml --record " + record_ + " 2>&1"));
  EXPECT_EQ(synth.code, 2) << synth.out;
  EXPECT_NE(synth.out.find("paper.toml: --record"), std::string::npos) << synth.out;
  EXPECT_NE(synth.out.find("synthesizes its source"), std::string::npos) << synth.out;
}
