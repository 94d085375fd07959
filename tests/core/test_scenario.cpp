// Scenario loading: the shipped files are valid, and every kind of bad input names file, line, key.
#include <unistd.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>

#include "drivers/board_types.hpp"
#include "rig/core/metric_registry.hpp"
#include "rig/core/phases.hpp"
#include "rig/core/scenario.hpp"
#include "rig/support/errors.hpp"
#include "../common/shared_record.hpp"

namespace fs = std::filesystem;
using rig::core::parse_scenario;
using rig::core::Scenario;

namespace {

const char* kValid = R"(name = "t"
[source]
kind = "synth"
model = "paper"
samples = 1000
seed = 3
[filter]
form = "paper"
r_over_q = 10.0
[acceptance]
variance_reduction_min = 2.0
rate_fidelity_waiver = "a loader fixture: parsed, never run"
)";

// Expects parse_scenario(text) to fail with a message containing every fragment.
void expect_error(const std::string& text, std::initializer_list<const char*> fragments) {
  try {
    parse_scenario(text, "bad.toml");
    FAIL() << "accepted:\n" << text;
  } catch (const rig::InputError& e) {
    std::string what = e.what();
    for (const char* f : fragments) EXPECT_NE(what.find(f), std::string::npos) << "missing '" << f << "' in: " << what;
  }
}

// kValid with `before` replaced by `after`. Replacing its criterion (variance_reduction_min, line
// 11) drops the rate-fidelity waiver that goes with it (line 12): it would have nothing to waive.
std::string with(const std::string& before, const std::string& after) {
  std::string t = kValid;
  std::string what = before;
  const std::string criterion = "variance_reduction_min = 2.0", waiver = "\nrate_fidelity_waiver = \"a loader fixture: parsed, never run\"";
  if (what.rfind(criterion, 0) == 0) what.insert(criterion.size(), waiver);
  auto at = t.find(what);
  EXPECT_NE(at, std::string::npos) << before;
  return t.replace(at, what.size(), after);
}

}  // namespace

TEST(Scenario, ShippedScenariosAllLoad) {
  int count = 0;
  // $SHARED/ (replay-static's record) is ../shared from the checkout, as for `rig run` there
  // (tests/common/shared_record.hpp: a stand-in where a clone has none).
  const fs::path scratch = fs::temp_directory_path() / ("rig-shipped-" + std::to_string(::getpid()));
  const fs::path shared = test_common::shared_dir_for_loading(RIG_SHARED_DIR, scratch);
  for (const auto& e : fs::directory_iterator(fs::path(RIG_SOURCE_DIR) / "scenarios")) {
    if (e.path().extension() != ".toml") continue;
    Scenario s = rig::core::load_scenario(e.path(), shared);
    EXPECT_EQ(s.name, e.path().stem().string());
    EXPECT_FALSE(s.acceptance.empty());
    EXPECT_EQ(s.sha256.size(), 64u);
    ++count;
  }
  EXPECT_EQ(count, 7);
  // The board-acceptance set: together it judges noise, dynamics, conformance and health; every
  // file holds the board bit-exact, pins the C3x arithmetic and the clock, draws its seed per run
  // and checks the end state and the fault agreement.
  int acceptance = 0;
  std::set<std::string> groups;
  for (const auto& e : fs::directory_iterator(fs::path(RIG_SOURCE_DIR) / "scenarios/acceptance")) {
    if (e.path().extension() != ".toml") continue;
    Scenario s = rig::core::load_scenario(e.path());
    EXPECT_EQ(s.name, e.path().stem().string());
    for (const auto& c : s.acceptance) groups.insert(std::string(rig::core::to_string(rig::core::find_metric(c.metric)->group)));
    std::set<std::string> metrics;
    for (const auto& c : s.acceptance) metrics.insert(c.metric);
    bool bit_exact = false;
    for (const auto& c : s.acceptance) bit_exact |= c.metric == "modelled_mismatch" && c.upper == 0.0;
    EXPECT_TRUE(bit_exact) << s.name;
    ASSERT_TRUE(s.board.arithmetic.has_value()) << s.name;
    EXPECT_EQ(*s.board.arithmetic, drivers::FloatFormat::c3x) << s.name;
    EXPECT_TRUE(s.board.clock_hz.has_value()) << s.name;
    EXPECT_EQ(s.source.seed_rule, rig::core::SourceSpec::SeedRule::per_run) << s.name;
    for (const char* m : {"board_arithmetic_mismatch", "board_clock_error", "end_state_mismatch", "fault_flags_disagreement",
                          "cycles_below_floor", "board_resets", "numeric_fault_flags"})
      EXPECT_TRUE(metrics.count(m)) << s.name << ": " << m;
    ++acceptance;
  }
  for (const char* g : {"noise", "dynamics", "conformance", "health"}) EXPECT_TRUE(groups.count(g)) << g;
  EXPECT_EQ(acceptance, 6);
  // paper.toml reproduces the paper on the C3x too.
  Scenario paper = rig::core::load_scenario(fs::path(RIG_SOURCE_DIR) / "scenarios/paper.toml");
  ASSERT_TRUE(paper.board.arithmetic.has_value());
  EXPECT_EQ(*paper.board.arithmetic, drivers::FloatFormat::c3x);
  fs::remove_all(scratch);
}

TEST(Scenario, PaperScenarioStatesThePapersCriteria) {
  Scenario s = rig::core::load_scenario(fs::path(RIG_SOURCE_DIR) / "scenarios/paper.toml");
  EXPECT_EQ(s.source.kind, rig::core::SourceSpec::Kind::Synth);
  EXPECT_EQ(s.source.samples, 100000u);
  EXPECT_DOUBLE_EQ(s.source.bias, 2.4899);
  EXPECT_EQ(s.filter.form, rig::core::FilterSpec::Form::paper);
  EXPECT_EQ(s.reproduces, "paper-table2");  // only this scenario sets Table 2 in its report
  EXPECT_EQ(rig::core::load_scenario(fs::path(RIG_SOURCE_DIR) / "scenarios/soak.toml").reproduces, "");
  bool has_vr = false;
  for (const auto& c : s.acceptance)
    if (c.metric == "variance_reduction") {
      has_vr = true;
      EXPECT_EQ(c.comparator, rig::core::Comparator::at_least);
      EXPECT_DOUBLE_EQ(c.lower, 10.0);
    }
  EXPECT_TRUE(has_vr);
}

TEST(Scenario, LinkFaultsSharesPapersSourceAndFilter) {
  auto a = rig::core::load_scenario(fs::path(RIG_SOURCE_DIR) / "scenarios/paper.toml");
  auto b = rig::core::load_scenario(fs::path(RIG_SOURCE_DIR) / "scenarios/link-faults.toml");
  EXPECT_EQ(a.source.seed, b.source.seed);
  EXPECT_EQ(a.source.samples, b.source.samples);
  EXPECT_EQ(a.source.bias, b.source.bias);
  EXPECT_EQ(a.filter.r_over_q, b.filter.r_over_q);
  EXPECT_EQ(a.filter.form, b.filter.form);
  EXPECT_EQ(a.filter.model, b.filter.model);
  // the same test signal too: the capture must be paper's, bit for bit
  ASSERT_TRUE(a.dynamics && b.dynamics);
  EXPECT_EQ(a.dynamics->start_s, b.dynamics->start_s);
  EXPECT_EQ(a.dynamics->plan.constant_rate, b.dynamics->plan.constant_rate);
  EXPECT_EQ(a.dynamics->plan.step_rate, b.dynamics->plan.step_rate);
  EXPECT_EQ(a.dynamics->plan.sine_hz, b.dynamics->plan.sine_hz);
  ASSERT_TRUE(b.link.faults.has_value());
  EXPECT_DOUBLE_EQ(b.link.faults->line.corrupt_byte_p, 0.01);
}

TEST(Scenario, ValidMinimalParses) {
  Scenario s = parse_scenario(kValid, "t.toml");
  EXPECT_EQ(s.name, "t");
  EXPECT_EQ(s.link.port, "emulator");
  ASSERT_EQ(s.acceptance.size(), 1u);
  EXPECT_EQ(s.acceptance[0].line, 11);
}

TEST(Scenario, UnknownKeyNamesLineAndKey) {
  expect_error(with("seed = 3", "seed = 3\nsed = 4"), {"bad.toml:7", "source.sed", "unknown key"});
  expect_error(with("variance_reduction_min = 2.0", "variance_reducton_min = 2.0"),
               {"bad.toml:11", "acceptance.variance_reducton_min", "unknown key"});
}

TEST(Scenario, WrongTypeNamesExpectedType) {
  expect_error(with("samples = 1000", "samples = \"many\""), {"bad.toml:5", "source.samples", "expected an integer"});
  expect_error(with("r_over_q = 10.0", "r_over_q = \"ten\""), {"filter.r_over_q", "expected a number"});
}

TEST(Scenario, MissingFieldsAreNamed) {
  expect_error(with("name = \"t\"\n", ""), {"name", "required"});
  expect_error(with("r_over_q = 10.0\n", ""), {"filter.r_over_q", "R must be stated"});
}

TEST(Scenario, WrongSignLimitsAreRefused) {
  expect_error(with("variance_reduction_min = 2.0", "variance_reduction_min = -2.0"),
               {"bad.toml:11", "acceptance.variance_reduction_min", "must be >= 0"});
  expect_error(with("r_over_q = 10.0", "r_over_q = -1.0"), {"filter.r_over_q", "must be > 0"});
}

TEST(Scenario, BadEnumAndSyntax) {
  expect_error(with("form = \"paper\"", "form = \"magic\""), {"filter.form", "expected one of"});
  expect_error("name = \"x\"\n[source\n", {"bad.toml:2", "TOML syntax"});
  expect_error(with("name = \"t\"", "name = \"t\"\nreproduces = \"table-9\""),
               {"bad.toml:2", "reproduces", "expected one of \"paper-table2\""});
}

TEST(Scenario, NoCriteriaIsAnError) {
  expect_error(with("variance_reduction_min = 2.0\n", ""), {"acceptance", "no criterion"});
}

TEST(Scenario, FaultProbabilitiesMustBeProbabilities) {
  expect_error(std::string(kValid) + "[link.faults]\ncorrupt = 1.5\n", {"link.faults.corrupt", "probability"});
}

TEST(Scenario, SharedPrefixResolvesReplayPath) {
  // The loader checks that the replay file exists: a real one under a temporary $SHARED.
  const fs::path shared = fs::temp_directory_path() / ("rig-shared-" + std::to_string(::getpid()));
  fs::create_directories(shared / "data");
  { std::ofstream(shared / "data" / "x.csv") << "time_s,rate\n"; }
  std::string t = with("kind = \"synth\"\nmodel = \"paper\"\nsamples = 1000\nseed = 3",
                       "kind = \"replay\"\nfile = \"$SHARED/data/x.csv\"");
  Scenario s = parse_scenario(t, "/a/b/t.toml", shared);
  EXPECT_EQ(s.source.file, shared / "data" / "x.csv");
  fs::remove_all(shared);
}

TEST(Scenario, TwoSidedLimitsAreOneWithinCriterion) {
  const std::string dynamics = "[dynamics]\nstart_s = 70\nconstant_rate = 30.0\n";  // what dc_gain is measured on
  Scenario s = parse_scenario(with("variance_reduction_min = 2.0", "dc_gain_max = 1.1\ndc_gain_min = 0.995") + dynamics,
                              "t.toml");
  ASSERT_EQ(s.acceptance.size(), 1u);
  const auto& c = s.acceptance[0];
  EXPECT_EQ(c.metric, "dc_gain");
  EXPECT_EQ(c.comparator, rig::core::Comparator::within);
  EXPECT_DOUBLE_EQ(c.lower, 0.995);
  EXPECT_DOUBLE_EQ(c.upper, 1.1);
  EXPECT_EQ(c.keys, (std::vector<std::string>{"dc_gain_min", "dc_gain_max"}));
  EXPECT_EQ(rig::core::limit_text(c), "within [0.995, 1.1]");
  expect_error(with("variance_reduction_min = 2.0", "dc_gain_min = 1.2\ndc_gain_max = 1.1") + dynamics,
               {"acceptance.dc_gain_max", "below the lower limit 1.2"});
}

// The tracking figures are gone (their delay read 0 on every run): a scenario that relied on them
// must say what it wants now, not lose the criterion behind a note.
TEST(Scenario, RetiredTrackingKeysAreLoadErrorsNamingTheReplacements) {
  for (const char* key : {"tracking_error_max", "tracking_delay_max_s", "tracking_gain_min", "tracking_gain_max"})
    expect_error(std::string(kValid) + key + " = 1.0\n",
                 {(std::string("bad.toml:13: acceptance.") + key).c_str(), "retired", "[dynamics]", "dc_gain_min",
                  "group_delay_error_max_s"});
}

TEST(Scenario, DynamicsTestSignalInPhysicalUnits) {
  const std::string dyn = std::string(kValid) +
                          "[dynamics]\nstart_s = 70\nconstant_rate = 30.0\nstep_rate = 80\nstep_s = 5\n"
                          "sine_amplitude = 10\nsine_hz = [0.5, 1, 2.52]\n";
  Scenario s = parse_scenario(dyn, "t.toml");
  ASSERT_TRUE(s.dynamics.has_value());
  EXPECT_DOUBLE_EQ(s.dynamics->start_s, 70.0);
  EXPECT_EQ(s.dynamics->line, 14);
  const auto& p = s.dynamics->plan;
  EXPECT_DOUBLE_EQ(p.constant_rate, 30.0);
  EXPECT_DOUBLE_EQ(p.step_rate, 80.0);
  EXPECT_DOUBLE_EQ(p.step_s, 5.0);
  EXPECT_EQ(p.sine_hz, (std::vector<double>{0.5, 1.0, 2.52}));
  // the documented defaults (docs/scenarios.md)
  EXPECT_DOUBLE_EQ(p.lead_in_s, 1.0);
  EXPECT_DOUBLE_EQ(p.constant_s, 5.0);
  EXPECT_DOUBLE_EQ(p.constant_settle_s, 2.0);
  EXPECT_DOUBLE_EQ(p.sine_settle_s, 1.0);
  EXPECT_DOUBLE_EQ(p.sine_periods, 4.0);
  EXPECT_DOUBLE_EQ(p.sine_measure_s, 1.0);
  EXPECT_FALSE(parse_scenario(kValid, "t.toml").dynamics.has_value());

  const std::string base = std::string(kValid) + "[dynamics]\n";
  expect_error(base + "constant_rate = 30\n", {"dynamics.start_s", "required"});
  expect_error(base + "start_s = 70\n", {"dynamics.constant_rate", "required, non-zero"});
  expect_error(base + "start_s = 70\nconstant_rate = 0\n", {"bad.toml:15: dynamics.constant_rate", "non-zero"});
  expect_error(base + "start_s = -1\nconstant_rate = 30\n", {"dynamics.start_s", ">= 0"});
  expect_error(base + "start_s = 70\nconstant_rate = 30\nstep_s = 5\n", {"dynamics.step_rate", "step_s > 0 needs"});
  expect_error(base + "start_s = 70\nconstant_rate = 30\nstep_rate = 5\n", {"dynamics.step_rate", "needs step_s > 0"});
  expect_error(base + "start_s = 70\nconstant_rate = 30\nsine_hz = [1, 2]\n", {"dynamics.sine_amplitude", "sine_hz needs"});
  expect_error(base + "start_s = 70\nconstant_rate = 30\nsine_amplitude = 10\nsine_hz = [2, 1]\n",
               {"dynamics.sine_hz", "ascend"});
  expect_error(base + "start_s = 70\nconstant_rate = 30\nsine_amplitude = 10\nsine_hz = [1, \"2\"]\n",
               {"dynamics.sine_hz", "array of frequencies"});
  expect_error(base + "start_s = 70\nconstant_rate = 30\nsine_amplitude = 10\nsine_hz = [0, 1]\n",
               {"dynamics.sine_hz", "> 0 Hz"});
  expect_error(base + "start_s = 70\nconstant_rate = 30\nconstant_s = 0\n", {"dynamics.constant_s", "> 0"});
  expect_error(base + "start_s = 70\nconstant_rate = 30\nsine_periods = 0\n", {"dynamics.sine_periods", "> 0"});
  expect_error(base + "start_s = 70\nconstant_rate = 30\nconstnat_s = 4\n", {"dynamics.constnat_s", "unknown key"});
}

TEST(Scenario, PacedLinkAndItsDeadline) {
  Scenario s = parse_scenario(std::string(kValid) + "[link]\npaced = true\noverrun_deadline_ms = 50\n", "t.toml");
  EXPECT_TRUE(s.link.paced);
  EXPECT_DOUBLE_EQ(s.link.overrun_deadline_ms, 50.0);
  Scenario d = parse_scenario(kValid, "t.toml");
  EXPECT_FALSE(d.link.paced);
  EXPECT_DOUBLE_EQ(d.link.overrun_deadline_ms, 0.0);  // the drivers' default: the window's span
  expect_error(std::string(kValid) + "[link]\noverrun_deadline_ms = 50\n",
               {"link.overrun_deadline_ms", "only used with paced = true"});
  expect_error(std::string(kValid) + "[link]\npaced = true\noverrun_deadline_ms = 0\n",
               {"link.overrun_deadline_ms", "> 0"});
  expect_error(std::string(kValid) + "[link]\npaced = 1\n", {"link.paced", "true or false"});
}

TEST(Scenario, EqualityCriterionStandsAlone) {
  Scenario s = parse_scenario(with("variance_reduction_min = 2.0", "numeric_fault_flags_equals = 0"), "t.toml");
  ASSERT_EQ(s.acceptance.size(), 1u);
  EXPECT_EQ(s.acceptance[0].comparator, rig::core::Comparator::equal);
  EXPECT_EQ(rig::core::limit_text(s.acceptance[0]), "== 0");
}

TEST(Scenario, EveryRegistryKeyLoadsAndNoOtherDoes) {
  for (const auto& m : rig::core::metric_registry())
    for (const auto& k : m.keys) {
      const std::string signal = m.group == rig::core::MetricGroup::dynamics  // measured on the test signal
                                     ? "[dynamics]\nstart_s = 70\nconstant_rate = 30.0\n"
                                     : "";
      const auto& guarded = rig::core::rate_fidelity_rule().guarded;  // these need a rate bound or a waiver
      const std::string waiver = std::find(guarded.begin(), guarded.end(), m.name) != guarded.end()
                                     ? "\nrate_fidelity_waiver = \"not a run\""
                                     : "";
      Scenario s = parse_scenario(with("variance_reduction_min = 2.0", std::string(k.key) + " = 1" + waiver) + signal,
                                  "t.toml");
      ASSERT_EQ(s.acceptance.size(), 1u) << k.key;
      EXPECT_EQ(s.acceptance[0].metric, m.name) << k.key;
    }
  expect_error(with("variance_reduction_min = 2.0", "link_unrecovered_errors_max = 0"),
               {"acceptance.link_unrecovered_errors_max", "unknown key"});
}

TEST(Scenario, RetiredLinkErrorsKeyLoadsWithANote) {
  Scenario s = parse_scenario(std::string(kValid) + "link_errors_max = 0\n", "t.toml");
  ASSERT_EQ(s.acceptance.size(), 1u);  // it states no criterion
  ASSERT_EQ(s.notes.size(), 2u);  // and the fixture's rate-fidelity waiver
  EXPECT_NE(s.notes[0].find("t.toml:13: acceptance.link_errors_max: retired"), std::string::npos) << s.notes[0];
  EXPECT_NE(s.notes[0].find("board_resets_max"), std::string::npos) << s.notes[0];
  // Alone it leaves the scenario without a criterion.
  expect_error(with("variance_reduction_min = 2.0", "link_errors_max = 0"), {"acceptance", "no criterion"});
}

TEST(Scenario, SignalUnitAndCalibrationSplit) {
  Scenario d = parse_scenario(kValid, "t.toml");
  EXPECT_EQ(d.source.unit, "deg/s");
  EXPECT_EQ(d.calibration.rule, rig::core::CalibrationSpec::Rule::Fraction);
  EXPECT_DOUBLE_EQ(d.calibration.value, 0.2);
  Scenario s = parse_scenario(with("seed = 3", "seed = 3\nunit = \"rad/s\"") + "[calibration]\nseconds = 90\n", "t.toml");
  EXPECT_EQ(s.source.unit, "rad/s");
  EXPECT_EQ(s.calibration.rule, rig::core::CalibrationSpec::Rule::Seconds);
  EXPECT_DOUBLE_EQ(s.calibration.value, 90.0);
  expect_error(std::string(kValid) + "[calibration]\nfraction = 1.5\n", {"calibration.fraction", "(0, 1)"});
  expect_error(std::string(kValid) + "[calibration]\nfraction = 0.2\nsamples = 100\n",
               {"calibration.samples", "one of fraction, seconds or samples"});
  expect_error(std::string(kValid) + "[calibration]\nsamples = 1.5\n", {"calibration.samples", "integer"});
  expect_error(with("seed = 3", "seed = 3\nunit = \"deg per s\""), {"source.unit", "letters, digits"});
  expect_error(std::string(kValid) + "[scoring]\nsettle_s = -1\n", {"scoring.settle_s", ">= 0"});
}

// ---- [board]: what the acceptance is for ----

TEST(ScenarioBoard, EachStatedKeyIsACriterionBeforeTheAcceptanceTable) {
  Scenario s = parse_scenario(std::string(kValid) + "[board]\narithmetic = \"c3x\"\nboard_id = 7\nfirmware_min = \"1.2\"\n"
                                                    "clock_hz = 150e6\nclock_tolerance = 0.01\n", "b.toml");
  ASSERT_TRUE(s.board.arithmetic.has_value());
  EXPECT_EQ(*s.board.arithmetic, drivers::FloatFormat::c3x);
  EXPECT_EQ(s.board.board_id, 7u);
  EXPECT_EQ(s.board.firmware_min, (1u << 16) | 2u);
  EXPECT_EQ(s.board.clock_hz, 150e6);
  EXPECT_EQ(s.board.clock_source, "b.toml:17");
  ASSERT_EQ(s.acceptance.size(), 5u);
  const std::vector<std::pair<std::string, std::string>> want = {{"board_arithmetic_mismatch", "board.arithmetic"},
                                                                 {"board_id_mismatch", "board.board_id"},
                                                                 {"firmware_below_minimum", "board.firmware_min"},
                                                                 {"board_clock_error", "board.clock_hz"},
                                                                 {"variance_reduction", "variance_reduction_min"}};
  for (std::size_t i = 0; i < want.size(); ++i) {
    EXPECT_EQ(s.acceptance[i].metric, want[i].first);
    EXPECT_EQ(s.acceptance[i].keys.front(), want[i].second);
  }
  EXPECT_EQ(s.acceptance[0].comparator, rig::core::Comparator::equal);
  EXPECT_EQ(s.acceptance[0].upper, 0.0);
  EXPECT_EQ(s.acceptance[0].line, 14);
  EXPECT_EQ(s.acceptance[3].comparator, rig::core::Comparator::at_most);
  EXPECT_EQ(s.acceptance[3].upper, 0.01);
}

TEST(ScenarioBoard, BadValuesAreNamed) {
  const std::string base = std::string(kValid) + "[board]\n";
  expect_error(base + "arithmetic = \"ieee\"\n", {"bad.toml:14", "board.arithmetic", "expected one of \"c3x\", \"ieee32\", \"double\""});
  expect_error(base + "arithmetic = 1\n", {"board.arithmetic", "expected a string"});
  expect_error(base + "firmware_min = \"1\"\n", {"board.firmware_min", "MAJOR.MINOR"});
  expect_error(base + "firmware_min = \"70000.1\"\n", {"board.firmware_min", "0..65535"});
  expect_error(base + "board_id = 4294967296\n", {"bad.toml:14", "board.board_id"});
  expect_error(base + "clock_hz = 0\n", {"board.clock_hz", "> 0"});
  expect_error(base + "clock_tolerance = 0.01\n", {"board.clock_tolerance", "needs clock_hz"});
  expect_error(base + "arith = \"c3x\"\n", {"board.arith", "unknown key"});
}

TEST(ScenarioBoard, TheBenchsClockReplacesTheScenariosAndAddsTheCriterionOnce) {
  Scenario s = parse_scenario(kValid, "b.toml");
  rig::core::pin_board_clock(s, 60e6, "rig.toml:4");
  ASSERT_EQ(s.acceptance.size(), 2u);
  EXPECT_EQ(s.acceptance[0].metric, "board_clock_error");
  EXPECT_EQ(s.acceptance[0].keys.front(), "board.clock_hz (rig.toml:4)");
  EXPECT_EQ(s.board.clock_hz, 60e6);
  rig::core::pin_board_clock(s, 75e6, "rig.toml:5");
  EXPECT_EQ(s.acceptance.size(), 2u);
  EXPECT_EQ(s.board.clock_hz, 75e6);
}

// ---- the seed and [exam]: a fresh exam every run ----

const char* kExam = "[exam]\nforms = [\"arma\", \"steady\"]\nr_over_q = [2.0, 50.0]\np0 = [0.5, 2.0]\n"
                    "bias = [-1.0, 1.0]\ntrend = [-1e-3, 1e-3]\ntrend2 = [0.0, 0.0]\n";

TEST(ScenarioExam, AFixedSeedStaysAndNoSeedIsDrawnPerRun) {
  Scenario fixed = parse_scenario(kValid, "b.toml");
  EXPECT_EQ(fixed.source.seed_rule, rig::core::SourceSpec::SeedRule::fixed);
  rig::core::draw_exam(fixed, std::nullopt);
  EXPECT_EQ(fixed.source.seed, 3u);
  EXPECT_EQ(fixed.drawn->seed_source, "scenario");
  EXPECT_NE(fixed.content.find("# source.seed = 3  # scenario"), std::string::npos) << fixed.content;

  const std::string open = with("seed = 3\n", "");
  std::set<std::uint64_t> seeds;
  for (int i = 0; i < 8; ++i) {
    Scenario s = parse_scenario(open, "b.toml");
    EXPECT_EQ(s.source.seed_rule, rig::core::SourceSpec::SeedRule::per_run);
    rig::core::draw_exam(s, std::nullopt);
    EXPECT_EQ(s.drawn->seed_source, "drawn");
    EXPECT_GT(s.source.seed, 0u);
    EXPECT_LT(s.source.seed, 1ull << 53);  // exact as a stored double
    seeds.insert(s.source.seed);
  }
  EXPECT_EQ(seeds.size(), 8u);  // 53 random bits: a repeat has probability ~3e-15
  Scenario given = parse_scenario(open, "b.toml");
  rig::core::draw_exam(given, 42);
  EXPECT_EQ(given.source.seed, 42u);
  EXPECT_EQ(given.drawn->seed_source, "--seed");
}

TEST(ScenarioExam, TheSameSeedDrawsTheSameExamWithinItsRanges) {
  const std::string text = std::string(kValid) + kExam;
  std::set<std::string> forms;
  for (std::uint64_t seed = 1; seed <= 64; ++seed) {
    Scenario a = parse_scenario(text, "e.toml"), b = parse_scenario(text, "e.toml");
    rig::core::draw_exam(a, seed);
    rig::core::draw_exam(b, seed);
    EXPECT_EQ(a.content, b.content);
    EXPECT_EQ(a.sha256, b.sha256);
    EXPECT_EQ(a.filter.form, b.filter.form);
    EXPECT_EQ(a.filter.r_over_q, b.filter.r_over_q);
    forms.insert(std::string(drivers::name(a.filter.form)));
    EXPECT_GE(a.filter.r_over_q, 2.0);
    EXPECT_LE(a.filter.r_over_q, 50.0);
    EXPECT_GE(a.filter.p0, 0.5);
    EXPECT_LE(a.filter.p0, 2.0);
    EXPECT_GE(a.source.bias, -1.0);
    EXPECT_LE(a.source.bias, 1.0);
    EXPECT_EQ(a.source.trend2, 0.0);
    EXPECT_EQ(a.drawn->values.size(), 6u);
    // The stored text names every drawn value as TOML that reads back to the same double.
    for (const auto& [key, value] : a.drawn->values)
      EXPECT_NE(a.content.find("# " + key + " = " + value + "  # [exam]"), std::string::npos) << key;
  }
  EXPECT_EQ(forms, (std::set<std::string>{"arma", "steady"}));
  Scenario c = parse_scenario(text, "e.toml"), d = parse_scenario(text, "e.toml");
  rig::core::draw_exam(c, 1);
  rig::core::draw_exam(d, 2);
  EXPECT_NE(c.filter.r_over_q, d.filter.r_over_q);
}

TEST(ScenarioExam, LogRangesAreDrawnLogUniformly) {
  // r_over_q in [1, 10000]: log-uniform puts half the draws below 100 (uniform: 1 %).
  const std::string text = std::string(kValid) + "[exam]\nr_over_q = [1.0, 10000.0]\n";
  int below = 0;
  for (std::uint64_t seed = 1; seed <= 400; ++seed) {
    Scenario s = parse_scenario(text, "e.toml");
    rig::core::draw_exam(s, seed);
    below += s.filter.r_over_q < 100.0;
  }
  EXPECT_GT(below, 150);  // binomial(400, 0.5): 200 +- 10; 150 is 5 sigma out
  EXPECT_LT(below, 250);
}

TEST(ScenarioExam, BadEnvelopesAreNamed) {
  expect_error(std::string(kValid) + "[exam]\nforms = [\"kalman\"]\n", {"bad.toml:14", "exam.forms", "filter forms (\"paper\", \"arma\" or \"steady\")"});
  expect_error(std::string(kValid) + "[exam]\nforms = []\n", {"exam.forms", "states no form"});
  expect_error(std::string(kValid) + "[exam]\nr_over_q = [5.0, 1.0]\n", {"exam.r_over_q", "0 < lo <= hi"});
  expect_error(std::string(kValid) + "[exam]\np0 = [0.0, 1.0]\n", {"exam.p0", "0 < lo <= hi"});
  expect_error(std::string(kValid) + "[exam]\nbias = [1.0]\n", {"exam.bias", "[lo, hi]"});
  expect_error(std::string(kValid) + "[exam]\nseed = 3\n", {"exam.seed", "unknown key"});
  expect_error(with("r_over_q = 10.0\n", "r = 1e-6\n") + "[exam]\nr_over_q = [1.0, 2.0]\n",
               {"exam.r_over_q", "r_rule is \"value\""});
}

TEST(ScenarioBoard, FullScaleRefusesARecordThatLeavesIt) {
  // The paper's 2.49 deg/s bias beyond a +-2 deg/s front end: the source phase refuses the run.
  Scenario s = parse_scenario(std::string(kValid) + "[board]\nfull_scale = 2.0\n", "b.toml");
  rig::core::draw_exam(s, std::nullopt);
  s.source.bias = 2.4899;
  try {
    (void)rig::core::source_phase(s);
    FAIL() << "a record beyond the full scale was accepted";
  } catch (const rig::core::PhaseError& e) {
    EXPECT_NE(std::string(e.what()).find("beyond the board's full scale ([board] full_scale = +-2 deg/s)"), std::string::npos)
        << e.what();
  }
  s.board.full_scale = 300.0;
  EXPECT_NO_THROW((void)rig::core::source_phase(s));
  expect_error(std::string(kValid) + "[board]\nfull_scale = -1\n", {"board.full_scale", "> 0"});
}

// Rate fidelity (issue #19): a filter that blocks the rate passes a noise criterion too, so one
// needs its companion, a lower bound on the DC gain (and the bandwidth where a [dynamics] test
// signal measures it), or a stated waiver.
TEST(Scenario, NoiseCriterionWithoutARateBoundIsRefusedNamingWhatIsMissing) {
  const std::string bare = with("variance_reduction_min = 2.0", "variance_reduction_min = 2.0");  // no waiver
  try {
    parse_scenario(bare, "bad.toml");
    FAIL() << "accepted:\n" << bare;
  } catch (const rig::InputError& e) {
    EXPECT_EQ(std::string(e.what()),
              "bad.toml:11: acceptance.variance_reduction_min: variance_reduction is passed as well by a filter that "
              "blocks the rate (a DC gain of 0.01 lowers the variance and keeps the mean): the scenario has no "
              "[dynamics] test signal, so it must also state dc_gain_expected_min (the closed-form DC gain of the "
              "configured filter); or give the reason it does not judge rate fidelity, rate_fidelity_waiver = \"...\" "
              "(docs/scenarios.md \"Rate fidelity\")");
  }
  // The line of the first noise criterion the file states, whichever it is.
  expect_error(with("variance_reduction_min = 2.0", "modelled_mismatch_max = 0\nmean_shift_sigma_max = 0.1"),
               {"bad.toml:12: acceptance.mean_shift_sigma_max: mean_shift_sigma is passed as well",
                "dc_gain_expected_min"});
  for (const char* key : {"mean_shift_max", "truth_mean_error_max", "arw_ratio_max", "bias_instability_ratio_max"})
    expect_error(with("variance_reduction_min = 2.0", std::string(key) + " = 1"),
                 {(std::string("bad.toml:11: acceptance.") + key).c_str(), "must also state dc_gain_expected_min"});
  // With a test signal: the measured DC gain and bandwidth, each named when missing.
  const std::string dynamics = "[dynamics]\nstart_s = 70\nconstant_rate = 30.0\nsine_amplitude = 10\nsine_hz = [1, 2]\n";
  expect_error(bare + dynamics,
               {"bad.toml:11: acceptance.variance_reduction_min", "the scenario has a [dynamics] test signal, so it must "
                "also state dc_gain_min (the DC gain measured on the board's output) and bandwidth_3db_min_hz (the -3 dB "
                "bandwidth measured on the board's output);"});
  expect_error(with("variance_reduction_min = 2.0", "variance_reduction_min = 2.0\ndc_gain_min = 0.9") + dynamics,
               {"must also state bandwidth_3db_min_hz (the -3 dB"});
  // The closed form does not stand in for a measurement the scenario can make.
  expect_error(with("variance_reduction_min = 2.0", "variance_reduction_min = 2.0\ndc_gain_expected_min = 0.9") + dynamics,
               {"must also state dc_gain_min"});
  // A lower limit of 0 bounds nothing.
  expect_error(with("variance_reduction_min = 2.0", "variance_reduction_min = 2.0\ndc_gain_expected_min = 0"),
               {"bad.toml:12: acceptance.dc_gain_expected_min", "a lower limit of 0 bounds nothing", "dc_gain_expected"});
}

TEST(Scenario, NoiseCriterionLoadsWithItsCompanionOrAStatedWaiver) {
  Scenario closed = parse_scenario(
      with("variance_reduction_min = 2.0", "variance_reduction_min = 2.0\ndc_gain_expected_min = 0.9\n"
                                           "bandwidth_3db_expected_min_hz = 1.0"),
      "t.toml");
  ASSERT_EQ(closed.acceptance.size(), 3u);
  EXPECT_EQ(closed.acceptance[1].metric, "dc_gain_expected");  // a closed-form figure needs no [dynamics]
  EXPECT_EQ(closed.acceptance[2].metric, "bandwidth_3db_expected_hz");
  EXPECT_TRUE(closed.notes.empty());
  EXPECT_TRUE(closed.rate_fidelity_waiver.empty());
  // dc_gain_min with dc_gain_max is one `within` criterion: its lower side bounds the rate.
  const std::string dynamics = "[dynamics]\nstart_s = 70\nconstant_rate = 30.0\nsine_amplitude = 10\nsine_hz = [1, 2]\n";
  Scenario measured = parse_scenario(with("variance_reduction_min = 2.0", "variance_reduction_min = 2.0\n"
                                          "dc_gain_min = 0.9\ndc_gain_max = 1.1\nbandwidth_3db_min_hz = 1.0") + dynamics,
                                     "t.toml");
  EXPECT_EQ(measured.acceptance.size(), 3u);
  // The waiver: loads, its reason kept and printed as a note (rig scenario check, rig run).
  Scenario waived = parse_scenario(kValid, "t.toml");
  EXPECT_EQ(waived.rate_fidelity_waiver, "a loader fixture: parsed, never run");
  ASSERT_EQ(waived.notes.size(), 1u);
  EXPECT_EQ(waived.notes[0], "t.toml:12: acceptance.rate_fidelity_waiver: rate fidelity not judged "
                             "(acceptance.variance_reduction_min without dc_gain_expected_min): a loader fixture: "
                             "parsed, never run");
  // A waiver must say why, and must waive something.
  expect_error(with("a loader fixture: parsed, never run", "  "),
               {"bad.toml:12: acceptance.rate_fidelity_waiver", "expected the reason"});
  expect_error(with("a loader fixture: parsed, never run\"", "x\"\ndc_gain_expected_min = 0.9"),
               {"bad.toml:12: acceptance.rate_fidelity_waiver", "nothing to waive: the scenario already bounds the rate"});
  expect_error(with("variance_reduction_min = 2.0", "modelled_mismatch_max = 0\nrate_fidelity_waiver = \"x\""),
               {"bad.toml:12: acceptance.rate_fidelity_waiver", "nothing to waive: the scenario states no noise criterion"});
  expect_error(with("\"a loader fixture: parsed, never run\"", "1"), {"acceptance.rate_fidelity_waiver", "expected a string"});
}

// The rule is data in the registry: every noise criterion is guarded, and each companion is a
// lower-bound key of a registered metric.
TEST(Scenario, RateFidelityRuleCoversEveryNoiseCriterion) {
  const auto& rule = rig::core::rate_fidelity_rule();
  for (const auto& m : rig::core::metric_registry())
    if (m.group == rig::core::MetricGroup::noise && m.judged()) {
      EXPECT_NE(std::find(rule.guarded.begin(), rule.guarded.end(), m.name), rule.guarded.end()) << m.name;
    }
  for (const auto& g : rule.guarded) EXPECT_NE(rig::core::find_metric(g), nullptr) << g;
  for (const auto& c : rule.companions) {
    const auto ref = rig::core::find_acceptance_key(c.key);
    ASSERT_TRUE(ref.has_value()) << c.key;
    EXPECT_EQ(ref->bound, rig::core::Bound::lower) << c.key;
  }
}
