// `rig synth` and `rig analyze` end to end, through the real binary: the command-line contract
// (options, CSV header, JSON fields, exit codes) that later issues and nightly scripts rely on.
#include <sys/wait.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "rig/analysis/record_io.hpp"

#include "../common/cli_support.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {
struct Result {
  int exit_code = -1;
  std::string out;
};
// Runs `rig ARGS` with stdout captured (stderr to ERR_FILE when given, else discarded).
Result run_rig(const std::string& args, const std::string& err_file = "/dev/null") {
  const std::string cmd = std::string(RIG_CLI_PATH) + " " + args + " 2>" + err_file;
  const auto c = rig::test::run(cmd);
  return {c.code, c.out};
}
using rig::test::slurp;

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("rig_cli_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  fs::path dir_;
};
}  // namespace

TEST_F(Cli, SynthWritesTheDocumentedCsvAndIsReproducible) {
  ASSERT_EQ(run_rig("synth --model paper --samples 500 --seed 11 --out " + path("a.csv")).exit_code, 0);
  ASSERT_EQ(run_rig("synth --model paper --samples 500 --seed 11 --out " + path("b.csv")).exit_code, 0);
  ASSERT_EQ(run_rig("synth --model paper --samples 500 --seed 11 --format f64 --out " + path("c.f64")).exit_code, 0);
  const std::string a = slurp(path("a.csv"));
  EXPECT_EQ(a, slurp(path("b.csv")));
  EXPECT_EQ(a.substr(0, 12), "time_s,rate\n");
  const auto csv = rig::analysis::read_record(path("a.csv"));
  rig::analysis::ReadOptions o;
  o.rate_hz = 100;
  const auto raw = rig::analysis::read_record(path("c.f64"), o);
  EXPECT_EQ(csv.values, raw.values);  // shortest round-trip decimals read back exactly
  EXPECT_EQ(csv.rate_hz, 100.0);
  ASSERT_EQ(run_rig("synth --model paper --samples 500 --seed 12 --out " + path("d.csv")).exit_code, 0);
  EXPECT_NE(a, slurp(path("d.csv")));
}

TEST_F(Cli, AnalyzeJsonHasTheContractFields) {
  ASSERT_EQ(run_rig("synth --samples 20000 --seed 3 --trend 2e-6 --out " + path("r.csv")).exit_code, 0);
  const auto r = run_rig("analyze " + path("r.csv") + " --json --models \"AR(1),ARMA(2,1)\" --model-out " + path("m.toml"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const json d = json::parse(r.out);
  EXPECT_EQ(d["record"]["samples"], 20000);
  EXPECT_EQ(d["record"]["rate_hz"], 100.0);
  for (const char* which : {"checks", "checks_raw"})
    for (const char* check : {"zero_mean", "runs", "chi_square"}) {
      ASSERT_TRUE(d[which].contains(check)) << which << "." << check;
      EXPECT_TRUE(d[which][check]["statistic"].is_number());
      EXPECT_TRUE(d[which][check]["pass"].is_boolean());
    }
  EXPECT_TRUE(d["checks"]["runs"]["acceptance"]["lower_exclusive"].is_number());
  EXPECT_TRUE(d["checks"]["chi_square"]["p_value"].is_number());
  // Raw series: mean 2.49, not zero; after pre-processing the mean is removed.
  EXPECT_FALSE(d["checks_raw"]["zero_mean"]["pass"]);
  EXPECT_TRUE(d["checks"]["zero_mean"]["pass"]);
  // The trend 2e-6 units/s over 200 s (0.4 mV-scale, 0.6 sd of the drift) is found: degree >= 1.
  EXPECT_GE(d["trend"]["degree"], 1);
  const double c1 = d["trend"]["coefficients"][1];
  EXPECT_NEAR(c1, 2e-6, 5 * std::sqrt(4.3452e-7 * 12 / 20000) / 200.0);
  ASSERT_EQ(d["models"].size(), 2u);
  EXPECT_EQ(d["models"][0]["name"], "AR(1)");
  const json& arma = d["models"][1];
  EXPECT_EQ(arma["name"], "ARMA(2,1)");
  EXPECT_EQ(arma["p"], 2);
  EXPECT_EQ(arma["q"], 1);
  for (const char* f : {"sigma2", "loglik", "aic", "bic", "residual_variance"}) EXPECT_TRUE(arma[f].is_number()) << f;
  EXPECT_TRUE(arma["converged"].is_boolean());
  EXPECT_TRUE(arma["warnings"].is_array());
  EXPECT_NEAR(double(arma["ma"][0]), -0.997, 0.02);  // the paper's MA coefficient is recovered
  EXPECT_EQ(d["selected"]["rule"], "paper");
  EXPECT_TRUE(d["selected"]["paper_rule"].is_string());
  EXPECT_TRUE(d["selected"]["bic"].is_string());
  EXPECT_TRUE(d["selected"]["used"].is_string());
  // The model file written is readable by synth.
  EXPECT_EQ(run_rig("synth --model " + path("m.toml") + " --samples 100 --out " + path("s.csv")).exit_code, 0);
  EXPECT_NE(slurp(path("m.toml")).find("rig-drift-model/1"), std::string::npos);
}

TEST_F(Cli, BadInputExitsTwoWithAMessage) {
  const auto r = run_rig("analyze " + path("missing.csv"), path("err.txt"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(slurp(path("err.txt")).find("rig: error: " + path("missing.csv") + ": file not found"), std::string::npos);
  std::ofstream(path("bad.csv")) << "1\n2\nx\n";
  EXPECT_EQ(run_rig("analyze " + path("bad.csv") + " --rate 1", path("err2.txt")).exit_code, 2);
  EXPECT_NE(slurp(path("err2.txt")).find(":3: column 0: not a number: 'x'"), std::string::npos) << slurp(path("err2.txt"));
  EXPECT_EQ(run_rig("analyze " + path("bad.csv") + " --select magic").exit_code, 2);
  EXPECT_EQ(run_rig("synth --samples 10 --model " + path("nope.toml") + " --out " + path("o.csv")).exit_code, 2);
  EXPECT_EQ(run_rig("synth --out " + path("o.csv")).exit_code, 2);  // --samples missing
}

// The README's commands on the real record run as written (issue #11 item 5), and without
// --rate the message names the flag to add.
TEST_F(Cli, ReadmeCommandsOnTheAdisRecordRunAsWritten) {
  const std::string rec = std::string(RIG_SHARED_DIR) + "/data/adis16405-static-100hz.csv";
  if (!fs::exists(rec)) GTEST_SKIP() << "real record not present (" << rec << "): skipped";
  const auto no_rate = run_rig("analyze " + rec, path("err.txt"));
  EXPECT_EQ(no_rate.exit_code, 2);
  EXPECT_NE(slurp(path("err.txt")).find("add --rate HZ"), std::string::npos) << slurp(path("err.txt"));

  const auto r = run_rig("analyze " + rec + " --rate 100 --column gyro_y_dps --json");
  ASSERT_EQ(r.exit_code, 0);
  const json doc = json::parse(r.out);
  EXPECT_EQ(doc["record"]["samples"], 1000000);
  EXPECT_EQ(doc["record"]["column"], "gyro_y_dps");
  const auto& q = doc["checks_raw"]["quantization"];
  EXPECT_TRUE(q["quantized"].get<bool>());
  EXPECT_NEAR(q["lsb"].get<double>(), 0.05, 1e-12);
  ASSERT_TRUE(doc["checks_raw"]["chi_square"]["quantization_levels"].is_object());
  bool saw_arma21 = false;
  for (const auto& m : doc["models"]) {
    EXPECT_TRUE(m["converged"].get<bool>()) << m["name"];
    ASSERT_TRUE(m["ljung_box"].is_object()) << m["name"];
    EXPECT_EQ(m["ljung_box"]["dof"].get<double>(), 20.0 - m["p"].get<double>() - m["q"].get<double>());
    if (m["name"] == "ARMA(2,1)") {
      saw_arma21 = true;
      EXPECT_TRUE(m["ridge"].is_string());  // gyro_y sits on the near-cancellation ridge
    }
  }
  EXPECT_TRUE(saw_arma21);
  EXPECT_NEAR(doc["table1"]["paper"]["ratio"].get<double>(), 37.73, 0.01);

  const auto a = run_rig("allan " + rec + " --rate 100 --json");
  ASSERT_EQ(a.exit_code, 0);
  const json al = json::parse(a.out);
  const auto& b = al["terms"]["bias_instability_minimum_adev"];
  ASSERT_TRUE(b.is_object());
  EXPECT_NEAR(b["value"].get<double>(), 0.00706, 0.00001);  // the first flat minimum, 81.92 s
  EXPECT_NEAR(b["edf"].get<double>(), 148.9, 0.1);           // flicker FM EDF there
  EXPECT_LT(b["lo"].get<double>(), b["value"].get<double>());
  EXPECT_GT(b["hi"].get<double>(), b["value"].get<double>());
  EXPECT_TRUE(al["terms"]["bias_instability_global"].is_object());
}
