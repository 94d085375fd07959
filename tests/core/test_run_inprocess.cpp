// A whole run in-process: the emulator's board code (firmware + filter core, vc33_board) over a
// loopback transport, the run's phases, and real sinks (a SQLite file, the console text). No
// process, pty or socket: a 6000-sample run takes a few tens of milliseconds.
#include <gtest/gtest.h>

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "board_in_process.hpp"
#include "kf_response.hpp"
#include "rig/support/paper_figures.hpp"
#include "rig/core/run_sinks.hpp"
#include "rig/core/runner.hpp"
#include "rig/db/results_db.hpp"
#include "../common/rate_waiver.hpp"

namespace fs = std::filesystem;
using rig::core::RunOutcome;

namespace {

std::string scenario_text(const std::string& acceptance, const std::string& extra = "") {
  return "name = \"inproc\"\n[source]\nkind = \"synth\"\nmodel = \"paper\"\nsamples = 6000\nseed = 11\nbias = 2.4899\n" +
         extra + "[filter]\nform = \"paper\"\nmodel = \"paper\"\nr_over_q = 100.0\n[acceptance]\n" +
         test_common::with_rate_waiver(acceptance);
}

const char* kCriteria =
    "variance_reduction_min = 10\nmean_shift_max = 5e-5\nreference_deviation_max = 1e-5\nmodelled_mismatch_max = 0\n"
    "board_resets_max = 0\nnumeric_fault_flags_equals = 0\ncpu_budget_fraction_worst_max = 0.5\n"
    "convergence_samples_max = 500\n";

// Records what the sinks were told, in order.
class Spy final : public rig::core::RunSink {
 public:
  void begin(const rig::core::Scenario&, const rig::core::RunStart& s) override {
    calls.push_back("begin");
    board = s.board;
  }
  void finish(const rig::core::Scenario&, RunOutcome& o, const rig::core::RunArtifacts& a) override {
    calls.push_back("finish");
    run_id_seen = o.run_id;
    streams = a.streams.size();
  }
  std::vector<std::string> calls;
  drivers::BoardInfo board;
  std::int64_t run_id_seen = 0;
  std::size_t streams = 0;
};

class InProcess : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("rig-inproc-" + std::to_string(::getpid()) + "-" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  RunOutcome run(const std::string& text, BoardInProcess& board, Spy* spy = nullptr) {
    const auto sc = rig::core::parse_scenario(text, dir_ / "inproc.toml");
    rig::core::DatabaseSink db((dir_ / "r.sqlite").string(), "tester", "test");
    rig::core::RunEnvironment env;
    env.open_transport = board.factory();
    env.sinks = {&db};
    if (spy) env.sinks.push_back(spy);
    return rig::core::run_scenario(sc, {}, env);
  }
  rig::db::ResultsDb db() { return rig::db::ResultsDb::open((dir_ / "r.sqlite").string()); }
  const rig::db::CriterionRecord* criterion(const RunOutcome& o, const std::string& metric) {
    for (const auto& c : o.criteria)
      if (c.metric == metric) return &c;
    return nullptr;
  }
  const rig::db::Metric* metric(const RunOutcome& o, const std::string& name) {
    for (const auto& m : o.metrics)
      if (m.name == name) return &m;
    return nullptr;
  }
  fs::path dir_;
};

}  // namespace

TEST_F(InProcess, GoodBoardPassesAndIsRecorded) {
  BoardInProcess board;
  Spy spy;
  const auto t0 = std::chrono::steady_clock::now();
  const RunOutcome o = run(scenario_text(kCriteria), board, &spy);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(o.status, RunOutcome::Status::Passed) << o.reason;
  std::printf("in-process run of %zu samples: %.3f s\n", o.samples, seconds);
  EXPECT_EQ(o.samples, 6000u);
  EXPECT_EQ(o.criteria.size(), 8u);
  EXPECT_EQ(o.phase_times.size(), 7u);
  // The database sink ran first: the next sink saw the run id; begin came before finish.
  EXPECT_EQ(spy.calls, (std::vector<std::string>{"begin", "finish"}));
  EXPECT_EQ(spy.run_id_seen, o.run_id);
  EXPECT_EQ(spy.streams, 3u);
  EXPECT_EQ(spy.board.cpu_hz, 150'000'000u);
  // Health from the board itself: cycles from FILTERED.cycles, the budget from HELLO's cpu_hz.
  const auto* cycles = metric(o, "cycles_per_sample");
  const auto* budget = metric(o, "cpu_budget_fraction");
  ASSERT_TRUE(cycles && budget);
  EXPECT_GT(cycles->value, 10.0);
  EXPECT_DOUBLE_EQ(budget->value, cycles->value * 100.0 / 75e6);
  EXPECT_EQ(metric(o, "numeric_fault_flags")->value, 0.0);
  EXPECT_EQ(metric(o, "modelled_mismatch")->value, 0.0);
  EXPECT_EQ(metric(o, "board_resets")->value, 0.0);
  // The held-out split: 1200 calibration samples, 4800 scored.
  EXPECT_EQ(o.segments["calibration"]["samples"], 1200);
  EXPECT_EQ(o.segments["scored"]["samples"], 4800);

  auto d = db();
  const auto stored = d.get_run(o.run_id);
  ASSERT_TRUE(stored);
  EXPECT_EQ(stored->status, rig::db::RunStatus::kPassed);
  EXPECT_EQ(stored->signal_unit, "deg/s");
  EXPECT_EQ(stored->segments["scored"]["first"], 1200);
  EXPECT_EQ(d.get_criteria(o.run_id).size(), 8u);
  EXPECT_EQ(d.get_stream(o.run_id, rig::db::StreamKind::kBoard).size(), 6000u);
}

TEST_F(InProcess, ResettingBoardIsRepairedAndJudged) {
  vc33::BoardOptions opts;
  opts.reset_after_samples = 2500;  // one spontaneous reboot mid-run
  BoardInProcess board(opts);
  const RunOutcome o = run(scenario_text(kCriteria), board);
  ASSERT_EQ(o.status, RunOutcome::Status::Failed) << o.reason;
  const auto* resets = criterion(o, "board_resets");
  ASSERT_TRUE(resets);
  EXPECT_FALSE(resets->pass);
  EXPECT_EQ(resets->value, 1.0);
  EXPECT_EQ(o.reason, "board_resets = 1 resets, limit <= 0");
  // The restart from sample 0 reproduced a clean run's output exactly.
  EXPECT_TRUE(criterion(o, "modelled_mismatch")->pass);
  EXPECT_EQ(metric(o, "link_restarts")->value, 1.0);
}

TEST_F(InProcess, BoardThatKeepsResettingFailsOnBoardResets) {
  BoardInProcess board({}, 1500);  // reboots every 1500 samples: each restart from 0 dies again
  const RunOutcome o = run(scenario_text(kCriteria), board);
  ASSERT_EQ(o.status, RunOutcome::Status::Failed) << o.reason;  // a board defect (exit 1), not a link error
  const auto* resets = criterion(o, "board_resets");
  ASSERT_TRUE(resets);
  EXPECT_FALSE(resets->pass);
  EXPECT_EQ(resets->value, 3.0);  // the reset, two restarts, the reset that ended it
  EXPECT_NE(o.reason.find("board_resets = 3 resets, limit <= 0"), std::string::npos) << o.reason;
  EXPECT_NE(o.reason.find("variance_reduction was not measured (limit >= 10): the board's output stops at sample"),
            std::string::npos)
      << o.reason;
  auto d = db();
  EXPECT_EQ(d.get_run(o.run_id)->status, rig::db::RunStatus::kFailed);
  EXPECT_LT(d.get_stream(o.run_id, rig::db::StreamKind::kBoard).size(), 6000u);  // only the valid output

  // A scenario with no criterion the cut-short run can fail cannot pass: it is an error.
  BoardInProcess again({}, 1500);
  const RunOutcome e = run(scenario_text("samples_per_second_min = 1\n"), again);
  EXPECT_EQ(e.status, RunOutcome::Status::Error);
  EXPECT_EQ(e.error_kind, drivers::ErrorKind::board_reset);
}

TEST_F(InProcess, CpuBudgetFollowsTheBoardsClock) {
  vc33::BoardOptions opts;
  opts.cpu_hz = 2000;  // 1000 instruction cycles/s: far too slow for 100 samples/s
  BoardInProcess board(opts);
  const RunOutcome o = run(scenario_text(kCriteria), board);
  ASSERT_EQ(o.status, RunOutcome::Status::Failed) << o.reason;
  const auto* budget = criterion(o, "cpu_budget_fraction_worst");
  ASSERT_TRUE(budget);
  EXPECT_FALSE(budget->pass);
  EXPECT_DOUBLE_EQ(budget->value, metric(o, "cycles_per_sample_worst")->value * 100.0 / 1000.0);

  opts.cpu_hz = 0;  // a board that does not say: not measured, so the criterion fails
  BoardInProcess silent(opts);
  const RunOutcome s = run(scenario_text(kCriteria), silent);
  ASSERT_EQ(s.status, RunOutcome::Status::Failed);
  EXPECT_NE(s.reason.find("cpu_budget_fraction_worst was not measured (limit <= 0.5): the board's HELLO reports no CPU clock"),
            std::string::npos)
      << s.reason;
}

TEST_F(InProcess, SteadyFormConvergesAtOnce) {
  BoardInProcess board;
  std::string text = scenario_text(kCriteria);
  text.replace(text.find("form = \"paper\""), 14, "form = \"steady\"");
  const RunOutcome o = run(text, board);
  ASSERT_EQ(o.status, RunOutcome::Status::Passed) << o.reason;
  // The steady form is configured with the steady-state gain: converged from the first sample.
  EXPECT_EQ(metric(o, "convergence_samples")->value, 0.0);
}

TEST_F(InProcess, IeeeBoardIsJudgedAgainstItsOwnModel) {
  vc33::BoardOptions opts;
  opts.arith = vc33::Arith::ieee32;
  BoardInProcess board(opts);
  const RunOutcome o = run(scenario_text(kCriteria), board);
  ASSERT_EQ(o.status, RunOutcome::Status::Passed) << o.reason;
  EXPECT_NE(o.board.find("ieee32"), std::string::npos) << o.board;
  EXPECT_EQ(metric(o, "modelled_mismatch")->value, 0.0);
}

TEST_F(InProcess, LinkFailureRecordsPhaseAndErrorKind) {
  const auto sc = rig::core::parse_scenario(scenario_text(kCriteria), dir_ / "inproc.toml");
  rig::core::DatabaseSink dbsink((dir_ / "r.sqlite").string(), "tester", "test");
  Spy spy;
  rig::core::RunEnvironment env;
  env.open_transport = [](const std::string& port, const drivers::PortOptions&)
      -> drivers::Expected<std::unique_ptr<drivers::Transport>, drivers::Error> {
    return drivers::unexpected(drivers::make_error(drivers::ErrorKind::busy, port + ": held by another process"));
  };
  env.sinks = {&dbsink, &spy};
  rig::core::RunOptions ro;
  ro.port = "/dev/ttyTEST";
  const RunOutcome o = rig::core::run_scenario(sc, ro, env);
  ASSERT_EQ(o.status, RunOutcome::Status::Error);
  EXPECT_EQ(o.failed_phase, rig::core::Phase::connect);
  EXPECT_EQ(o.error_kind, drivers::ErrorKind::busy);
  EXPECT_EQ(o.reason, "connect: open port /dev/ttyTEST: /dev/ttyTEST: held by another process");
  EXPECT_EQ(spy.calls, (std::vector<std::string>{"finish"}));  // never began: no board answered
  auto d = db();
  const auto stored = d.get_run(o.run_id);
  ASSERT_TRUE(stored);
  EXPECT_EQ(stored->status, rig::db::RunStatus::kAborted);
  EXPECT_EQ(stored->failed_phase, "connect");
  EXPECT_EQ(stored->error_kind, "busy");
  EXPECT_EQ(stored->port, "/dev/ttyTEST");
}

// A test signal of a gyro's size through the paper's published filter (model = "paper": phi =
// (1.023, -0.042), R/Q = 100), 8000 samples. Its closed form is checked against scipy in
// docs/filter.md ("Dynamic response": DC gain 0.82127, rise 0.20472 s, settling 0.35446 s, LF group
// delay 0.08826 s, bandwidth 1.7108 Hz).
std::string dynamics_text(const std::string& acceptance) {
  return "name = \"dyn\"\nreproduces = \"paper-table2\"\n[source]\nkind = \"synth\"\nmodel = \"paper\"\nsamples = 8000\nseed = 11\nbias = 2.4899\n"
         "[dynamics]\nstart_s = 17.0\nconstant_rate = 30.0\nconstant_s = 5.0\nconstant_settle_s = 2.0\n"
         "step_rate = 80.0\nstep_s = 5.0\nsine_amplitude = 10.0\nsine_hz = [0.5, 1.0, 1.59, 2.0, 2.52, 4.0]\n"
         "sine_settle_s = 2.0\n[filter]\nform = \"paper\"\nmodel = \"paper\"\nr_over_q = 100.0\n[acceptance]\n" +
         test_common::with_rate_waiver(acceptance);
}

const char* kDynamicsCriteria =
    "dc_gain_error_max = 1e-3\nrise_time_error_max_s = 0.005\nsettling_time_error_max_s = 0.005\n"
    "group_delay_error_max_s = 0.005\nsine_gain_error_max = 1e-3\nsine_phase_error_max_deg = 0.5\n"
    "variance_reduction_min = 10\n";

TEST_F(InProcess, ConsoleShowsUnitsSplitVerdictsAndTheFilterDynamics) {
  BoardInProcess board;
  RunOutcome o = run(dynamics_text("dc_gain_min = 0.9\ndc_gain_max = 1.1\nvariance_reduction_min = 10\n"), board);
  // R/Q = 100 under-reads a constant rate (DC gain 0.82): the gain criterion says so.
  ASSERT_EQ(o.status, RunOutcome::Status::Failed) << o.reason;
  EXPECT_NEAR(criterion(o, "dc_gain")->value, 0.82127, 1e-4);
  const std::string text = rig::core::verdict_text(o);
  EXPECT_NE(text.find("FAILED  dyn"), std::string::npos) << text;
  EXPECT_NE(text.find("held out: calibration samples 0-1599 (16 s, fraction 0.2 (default))"), std::string::npos) << text;
  EXPECT_NE(text.find("within [0.9, 1.1]"), std::string::npos) << text;
  EXPECT_NE(text.find("1 of 2 criteria passed"), std::string::npos) << text;
  EXPECT_NE(text.find("(deg/s)^2"), std::string::npos) << "Table 2 or criteria without units";
  EXPECT_NE(text.find("paper original"), std::string::npos) << text;
  // The paper's columns only where the scenario reproduces the paper (`reproduces`): beside any
  // other design they would read as its target.
  RunOutcome other = o;
  other.shows_table2 = false;
  EXPECT_EQ(rig::core::verdict_text(other).find("paper original"), std::string::npos);
  EXPECT_EQ(text.find("units"), std::string::npos) << text;
  // The dynamics beside Table 2, and the finding of issue #9 in numbers.
  EXPECT_NE(text.find("DC gain           0.821"), std::string::npos) << text;
  EXPECT_NE(text.find("finding: this filter passes a constant rate at 0.8213 of its value: it under-reads it by 17.9 %"),
            std::string::npos)
      << text;
}

// Issue #9 item 4 through the whole run: the board's output against the closed form of the
// design it was sent, every figure within the stated tolerances, and the closed form itself equal
// to scipy's figures for the same design.
TEST_F(InProcess, DynamicFiguresAgreeWithTheClosedFormOfTheConfiguredFilter) {
  BoardInProcess board;
  RunOutcome o = run(dynamics_text(kDynamicsCriteria), board);
  ASSERT_EQ(o.status, RunOutcome::Status::Passed) << o.reason;
  auto value = [&](const char* name) {
    const auto* m = metric(o, name);
    EXPECT_TRUE(m) << name;
    return m ? m->value : NAN;
  };
  EXPECT_NEAR(value("dc_gain_expected"), 0.82127, 1e-5);
  EXPECT_NEAR(value("rise_time_expected_s"), 0.20472, 1e-5);
  EXPECT_NEAR(value("settling_time_expected_s"), 0.35446, 1e-5);
  EXPECT_EQ(value("overshoot_expected"), 0.0);
  EXPECT_NEAR(value("group_delay_expected_s"), 0.08826, 1e-5);
  EXPECT_NEAR(value("bandwidth_3db_expected_hz"), 1.7108, 1e-4);
  EXPECT_LT(value("dc_gain_error"), 1e-3);
  EXPECT_LT(value("dc_gain_error"), 1e-5);  // measured: a few 1e-7 (drift 6.6e-4 deg/s against 30 deg/s)
  for (const char* t : {"rise_time_error_s", "settling_time_error_s", "group_delay_error_s"})
    EXPECT_LT(value(t), 0.001 * 0.01) << t;  // a thousandth of a sample
  EXPECT_LT(value("sine_gain_error"), 1e-4);
  EXPECT_LT(value("sine_phase_error_deg"), 0.01);
  // The grid's bandwidth against the same interpolation of the closed form's gains: only the
  // board's noise between them; against the exact value, the third-octave grid's 0.7 %.
  const auto* bw = metric(o, "bandwidth_3db_hz");
  ASSERT_TRUE(bw);
  EXPECT_NEAR(bw->value, bw->detail["grid_expected_hz"].get<double>(), 1e-4);
  EXPECT_NEAR(bw->value / value("bandwidth_3db_expected_hz"), 1.0, 0.03);
  // Per-frequency detail and the step response, for reports.
  const auto& f = metric(o, "sine_gain_error")->detail["frequencies"];
  ASSERT_EQ(f.size(), 6u);
  EXPECT_DOUBLE_EQ(f[3]["f_hz"].get<double>(), 2.0);
  EXPECT_LT(f[3]["gain"].get<double>(), f[0]["gain"].get<double>());
  const auto& step = metric(o, "rise_time_s")->detail["step_response"];
  ASSERT_EQ(step["t_s"].size(), step["measured"].size());
  EXPECT_DOUBLE_EQ(step["t_s"][0].get<double>(), -0.01);
  EXPECT_NEAR(step["measured"][1].get<double>(), step["expected"][1].get<double>(), 1e-4);
  EXPECT_EQ(metric(o, "dc_gain")->detail["allowance_covers_transient"], true);
}

// The `stale` defect (each output the previous sample's) through the same run: exactly one sample
// period more group delay and settling, the rise unchanged, a phase lag of 360 f T_s degrees more.
TEST_F(InProcess, StaleBoardReadsOneSampleLater) {
  vc33::BoardOptions options;
  vc33::add_defect(options.defects, "stale");
  BoardInProcess board(options);
  RunOutcome o = run(dynamics_text(kDynamicsCriteria), board);
  ASSERT_EQ(o.status, RunOutcome::Status::Failed) << o.reason;
  auto signed_error = [&](const char* name) { return metric(o, name)->detail["signed"].get<double>(); };
  EXPECT_NEAR(signed_error("group_delay_error_s"), 0.01, 1e-4);
  EXPECT_NEAR(signed_error("settling_time_error_s"), 0.01, 1e-4);
  EXPECT_NEAR(signed_error("rise_time_error_s"), 0.0, 1e-4);
  EXPECT_FALSE(criterion(o, "group_delay_error_s")->pass);
  EXPECT_FALSE(criterion(o, "settling_time_error_s")->pass);
  EXPECT_TRUE(criterion(o, "rise_time_error_s")->pass);
  EXPECT_TRUE(criterion(o, "dc_gain_error")->pass);  // a delay does not change a constant
  EXPECT_NEAR(metric(o, "sine_phase_error_deg")->value, 360.0 * 4.0 * 0.01, 0.01);  // worst at 4 Hz
}
// Issue #19: the Allan ratios (arw_ratio, bias_instability_ratio) against what a linear filter must
// give. The board's output is y_f = sum_k h_k y(t - k) around the bias it adds back; its phase is
// the input's phase smoothed the same way, and for white input noise (sd s) the second difference
// of the phase over m samples has, for m longer than the impulse response,
//   Var = sum_jk h_j h_k (2 m - 3 |j - k|) s^2  =  2 m s^2 H0^2 (1 - 1.5 D / m),
//   H0 = sum h_k (the DC gain), D = sum_jk h_j h_k |j - k| / H0^2 (samples),
// so adev_out(m) = H0 sqrt(1 - 1.5 D / m) adev_in(m): the ratio tends to the DC gain, from below,
// by the smoothing's 1.5 D / m. A slow random walk under the white noise (innovation sd a) adds
// a^2 m / 3 to both avar(m) (the output's times H0^2: the walk is far below the bandwidth), which
// bounds the -1/2 region at m* = sqrt(3) s / a and so keeps the read-off away from the last, noisy
// octaves. The input's ARW is read where its slope is nearest -1/2, at small m where the walk is
// nothing (adev sqrt(tau) = s / sqrt(rate) at every such m); the output's at some m_f. So
//   arw_ratio = H0 sqrt(1 - 1.5 D / m_f + (m_f / m*)^2)
// within the two read points' chi-square spread: 3 sigma of sqrt(1/(2 edf_in) + 1/(2 edf_out)),
// with each point's EDF as stored (docs/allan.md). h_k, H0 and D come from the closed loop of the
// design the board was sent (its transition and steady-state gain, kf_response.hpp), not from the
// run's Allan figures. Input: white noise of sd 0.1 on an AR(1) with phi = 0.99999 (a random walk
// over 4096 samples) of innovation sd 4.23e-5, m* = 4096; the filter: the paper's, R/Q = 100
// (H0 = 0.82127, scipy-checked in docs/filter.md).
TEST_F(InProcess, ArwRatioIsTheDcGainLessTheSmoothingOfItsReadPoint) {
  BoardInProcess board;
  const double walk_sd = 4.23e-5, white_sd = 0.1, m_star = std::sqrt(3.0) * white_sd / walk_sd;
  std::ofstream(dir_ / "walk.toml") << "format = \"rig-drift-model/1\"\nname = \"AR(1)\"\nrate_hz = 100.0\n[arma]\np = 1\n"
                                       "q = 0\nar = [0.99999]\nma = []\nsigma2 = " << walk_sd * walk_sd << "\n";
  const std::string text =
      "name = \"allan\"\n[source]\nkind = \"synth\"\nmodel = \"walk.toml\"\nsamples = 400000\nseed = 19\nbias = 2.4899\n"
      "noise = 0.1\n[calibration]\ntrend_degree = 0\n[filter]\nform = \"paper\"\nmodel = \"paper\"\nr_over_q = 100.0\n"
      "[acceptance]\narw_ratio_max = 1.0\ndc_gain_expected_min = 0.5\n";
  const RunOutcome o = run(text, board);
  ASSERT_EQ(o.status, RunOutcome::Status::Passed) << o.reason;
  const auto* h0m = metric(o, "dc_gain_expected");
  const auto* ratio = metric(o, "arw_ratio");
  const auto* raw = metric(o, "raw_arw");
  const auto* filtered = metric(o, "filtered_arw");
  ASSERT_TRUE(h0m && ratio && raw && filtered);
  EXPECT_DOUBLE_EQ(ratio->value, filtered->value / raw->value);  // the definition

  // The closed loop of the design: T of the paper form from its coefficients, K as the board's.
  dsp::filter::StateMatrix t, q;
  const std::vector<double> phi(rig::paper::kAr.begin(), rig::paper::kAr.end());
  const std::vector<double> theta(rig::paper::kMa.begin(), rig::paper::kMa.end());
  dsp::filter::state_space(dsp::filter::Form::paper, phi, theta, 1.0, t, q);
  const auto& kj = h0m->detail["steady_state_gain"];
  dsp::filter::StateVector k(static_cast<Eigen::Index>(kj.size()));
  for (std::size_t i = 0; i < kj.size(); ++i) k(static_cast<Eigen::Index>(i)) = kj[i].get<double>();
  const auto loop = dsp::filter::closed_loop(t, k, 0.01);
  const std::vector<double> h = dsp::filter::impulse_response(loop, 2000);
  double h0 = 0, d = 0;
  for (double v : h) h0 += v;
  for (std::size_t j = 0; j < h.size(); ++j)
    for (std::size_t i = 0; i < h.size(); ++i) d += h[j] * h[i] * std::abs(static_cast<double>(j) - static_cast<double>(i));
  d /= h0 * h0;
  EXPECT_NEAR(h0, h0m->value, 1e-6);  // the same filter as the run's closed form
  EXPECT_NEAR(h0, 0.82127, 1e-5);

  const auto read_m = [](const rig::db::Metric* m) {  // the averaging factor the -1/2 line went through
    const auto point = m->detail["read_off"]["arw"]["point"].get<std::size_t>();
    return m->detail["tau"][point].get<double>() * 100.0;
  };
  const double m_f = read_m(filtered);
  const double expected = h0 * std::sqrt(1.0 - 1.5 * d / m_f + (m_f / m_star) * (m_f / m_star));
  const double sigma = std::sqrt(0.5 / raw->detail["edf"].get<double>() + 0.5 / filtered->detail["edf"].get<double>());
  std::printf("arw_ratio %.5f, expected %.5f (H0 %.5f, D %.3f samples, read at m = %g, input at m = %g), 3 sigma %.4f\n",
              ratio->value, expected, h0, d, m_f, read_m(raw), 3 * sigma);
  EXPECT_NEAR(ratio->value, expected, 3 * sigma);
  EXPECT_LT(ratio->value, 0.9);  // far from 1: the ratio follows the DC gain, not the variance
  EXPECT_TRUE(criterion(o, "arw_ratio")->pass);
}
