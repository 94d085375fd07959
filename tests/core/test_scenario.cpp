// Scenario loading: the shipped files are valid, and every kind of bad input names file, line, key.
#include <unistd.h>

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "rig/core/metric_registry.hpp"
#include "rig/core/scenario.hpp"
#include "rig/support/errors.hpp"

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

std::string with(const std::string& before, const std::string& after) {
  std::string t = kValid;
  auto at = t.find(before);
  EXPECT_NE(at, std::string::npos) << before;
  return t.replace(at, before.size(), after);
}

}  // namespace

TEST(Scenario, ShippedScenariosAllLoad) {
  int count = 0;
  for (const auto& e : fs::directory_iterator(fs::path(RIG_SOURCE_DIR) / "scenarios")) {
    if (e.path().extension() != ".toml") continue;
    Scenario s = rig::core::load_scenario(e.path());
    EXPECT_EQ(s.name, e.path().stem().string());
    EXPECT_FALSE(s.acceptance.empty());
    EXPECT_EQ(s.sha256.size(), 64u);
    ++count;
  }
  EXPECT_EQ(count, 5);
}

TEST(Scenario, PaperScenarioStatesThePapersCriteria) {
  Scenario s = rig::core::load_scenario(fs::path(RIG_SOURCE_DIR) / "scenarios/paper.toml");
  EXPECT_EQ(s.source.kind, rig::core::SourceSpec::Kind::Synth);
  EXPECT_EQ(s.source.samples, 100000u);
  EXPECT_DOUBLE_EQ(s.source.bias, 2.4899);
  EXPECT_EQ(s.filter.form, rig::core::FilterSpec::Form::Paper);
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
  ASSERT_TRUE(b.link.faults.has_value());
  EXPECT_DOUBLE_EQ(b.link.faults->corrupt, 0.01);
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
  expect_error(with("seed = 3\n", ""), {"source.seed", "required"});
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
  Scenario s = parse_scenario(with("variance_reduction_min = 2.0", "tracking_gain_max = 1.1\ntracking_gain_min = 0.995"),
                              "t.toml");
  ASSERT_EQ(s.acceptance.size(), 1u);
  const auto& c = s.acceptance[0];
  EXPECT_EQ(c.metric, "tracking_gain");
  EXPECT_EQ(c.comparator, rig::core::Comparator::within);
  EXPECT_DOUBLE_EQ(c.lower, 0.995);
  EXPECT_DOUBLE_EQ(c.upper, 1.1);
  EXPECT_EQ(c.keys, (std::vector<std::string>{"tracking_gain_min", "tracking_gain_max"}));
  EXPECT_EQ(rig::core::limit_text(c), "within [0.995, 1.1]");
  expect_error(with("variance_reduction_min = 2.0", "tracking_gain_min = 1.2\ntracking_gain_max = 1.1"),
               {"acceptance.tracking_gain_max", "below the lower limit 1.2"});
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
      Scenario s = parse_scenario(with("variance_reduction_min = 2.0", std::string(k.key) + " = 1"), "t.toml");
      ASSERT_EQ(s.acceptance.size(), 1u) << k.key;
      EXPECT_EQ(s.acceptance[0].metric, m.name) << k.key;
    }
  expect_error(with("variance_reduction_min = 2.0", "link_unrecovered_errors_max = 0"),
               {"acceptance.link_unrecovered_errors_max", "unknown key"});
}

TEST(Scenario, RetiredLinkErrorsKeyLoadsWithANote) {
  Scenario s = parse_scenario(std::string(kValid) + "link_errors_max = 0\n", "t.toml");
  ASSERT_EQ(s.acceptance.size(), 1u);  // it states no criterion
  ASSERT_EQ(s.notes.size(), 1u);
  EXPECT_NE(s.notes[0].find("t.toml:12: acceptance.link_errors_max: retired"), std::string::npos) << s.notes[0];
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
