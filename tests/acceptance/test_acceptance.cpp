// `rig run scenarios/acceptance/` as a signer runs it, against every defective board `vc33-emu
// --defect` models, an IEEE-754 board, a board that lies about its clock and both bad designs: the
// real rig binary, real emulator processes, a real SQLite file. What must happen is read from
// docs/emulator.md's acceptance matrix (one row per case, one column per scenario): the good board
// passes everything; every other case exits 1 (FAILED, not an error), and in each scenario every
// criterion its cell names FAILS and exactly N of M fail. The verdicts come from the stored criteria
// rows (`rig show RUN --json`), not from the console text. The set draws a fresh exam every run, so
// the matrix is stated for one seed (kMatrixSeed); FreshExam runs the good board on drawn seeds and
// checks that `--seed` reproduces a run word for word.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "../common/cli_support.hpp"
#include "../common/doc_table.hpp"

namespace fs = std::filesystem;

namespace {

using rig::test::Cmd;
using rig::test::run;
using rig::test::slurp;

const fs::path kSet = fs::path(RIG_SOURCE_DIR) / "scenarios/acceptance";
constexpr const char* kMatrixSeed = "20070601";  // docs/emulator.md: "the matrix is for --seed 20070601"

// One cell: what a scenario of the set says about one case.
struct Expectation {
  bool passes = false;
  std::vector<std::string> named;  // criteria that must fail (the ones that catch the case)
  int failing = 0, total = 0;      // exactly `failing` of its `total` criteria fail
};

struct Row {
  std::string name;  // "good board", "stale", "over-smoothing", ...
  std::string how;   // "--port '...'" or "r_over_q = 1e6"
  std::map<std::string, Expectation> by_scenario;
};

std::string unquote(std::string s) {
  s.erase(std::remove(s.begin(), s.end(), '`'), s.end());
  return s;
}

Expectation parse_cell(const std::string& cell) {
  Expectation e;
  std::smatch m;
  static const std::regex count(R"(\((\d+) of (\d+)( fail)?\)\s*$)");
  if (!std::regex_search(cell, m, count)) throw std::runtime_error("matrix cell without '(N of M ...)': " + cell);
  e.passes = cell.rfind("passes", 0) == 0;
  e.total = std::stoi(m[2]);
  e.failing = e.passes ? 0 : std::stoi(m[1]);
  if (e.passes && std::stoi(m[1]) != e.total) throw std::runtime_error("'passes' with a count short of all: " + cell);
  static const std::regex name(R"(`([a-z0-9_]+)`)");
  for (auto it = std::sregex_iterator(cell.begin(), cell.end(), name); it != std::sregex_iterator(); ++it)
    e.named.push_back((*it)[1]);
  if (!e.passes && e.named.empty()) throw std::runtime_error("a failing cell names no criterion: " + cell);
  return e;
}

// The table between the BEGIN/END ACCEPTANCE MATRIX markers of docs/emulator.md.
std::vector<Row> read_matrix() {
  const auto table = rig::test::read_doc_table((fs::path(RIG_SOURCE_DIR) / "docs/emulator.md").string(), "ACCEPTANCE MATRIX");
  std::vector<Row> rows;
  for (const auto& c : table.rows) {
    Row r;
    r.name = unquote(c[0]);
    r.how = unquote(c[1]);
    for (std::size_t i = 2; i < c.size(); ++i) r.by_scenario[table.header[i]] = parse_cell(c[i]);
    rows.push_back(std::move(r));
  }
  return rows;
}

std::vector<std::string> set_scenarios() {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(kSet))
    if (e.path().extension() == ".toml") names.push_back(e.path().stem().string());
  std::sort(names.begin(), names.end());
  return names;
}

// Every defect vc33-emu models (docs/emulator.md section 9), the good board and the two designs.
const std::vector<std::string> kCases = {"good board", "constant-output", "stale", "no-update", "coefficient-bitflip",
                                         "ieee-as-c3x", "slow", "resetting", "sporadic", "saturating", "slow:0.9",
                                         "resetting:30001", "sporadic:1e-5", "saturating:83", "IEEE-754 board",
                                         "clock lie", "over-smoothing", "no filtering"};

class AcceptanceSet : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("rig-acceptance-" + std::to_string(::getpid()) + "-" + rig::test::param_name(GetParam()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // The set with only R/Q changed: each file states it once in [filter] (`r_over_q = VALUE`) and at
  // most once as an [exam] range (`r_over_q = [LO, HI]`), which becomes [VALUE, VALUE]. The drift
  // models the files name (../models) are copied beside the copy.
  fs::path modified_set(const std::string& assignment) {
    const fs::path out = dir_ / "set";
    fs::create_directories(out);
    fs::copy(kSet.parent_path() / "models", dir_ / "models", fs::copy_options::recursive);
    const std::string value = assignment.substr(assignment.find("= ") + 2);
    static const std::regex scalar(R"((^|\n)r_over_q = (?!\[)[^\n#]*)"), range(R"((^|\n)r_over_q = \[[^\n#]*)");
    for (const auto& e : fs::directory_iterator(kSet)) {
      if (e.path().extension() != ".toml") continue;
      std::string text = slurp(e.path());
      auto count = [&](const std::regex& re) {
        return std::distance(std::sregex_iterator(text.begin(), text.end(), re), std::sregex_iterator());
      };
      EXPECT_EQ(count(scalar), 1) << e.path() << " must state [filter] r_over_q exactly once";
      EXPECT_LE(count(range), 1) << e.path();
      text = std::regex_replace(text, scalar, "$1r_over_q = " + value + " ");
      text = std::regex_replace(text, range, "$1r_over_q = [" + value + ", " + value + "] ");
      std::ofstream(out / e.path().filename()) << text;
    }
    return out;
  }

  fs::path dir_;
};

TEST(AcceptanceMatrix, CoversEveryCaseAndEveryScenarioOfTheSet) {
  const auto rows = read_matrix();
  std::vector<std::string> names;
  for (const auto& r : rows) names.push_back(r.name);
  EXPECT_EQ(names, kCases);
  const auto scenarios = set_scenarios();
  ASSERT_FALSE(scenarios.empty());
  for (const auto& r : rows) {
    std::vector<std::string> columns;
    for (const auto& [s, e] : r.by_scenario) columns.push_back(s);
    EXPECT_EQ(columns, scenarios) << r.name;
  }
}

TEST_P(AcceptanceSet, RejectsByTheDocumentedCriterion) {
  const auto rows = read_matrix();
  const auto row = std::find_if(rows.begin(), rows.end(), [](const Row& r) { return r.name == GetParam(); });
  ASSERT_NE(row, rows.end()) << "docs/emulator.md's acceptance matrix has no row '" << GetParam() << "'";

  std::string set = kSet.string(), port;
  if (row->how.rfind("--port ", 0) == 0) port = " " + row->how;
  else if (row->how.rfind("r_over_q = ", 0) == 0) set = modified_set(row->how).string();
  else FAIL() << "matrix row '" << row->name << "': how = '" << row->how << "'";
  const std::string db = (dir_ / "r.sqlite").string();
  const Cmd r = run(fmt::format("{} run {} --db {} --json --seed {} --emulator {}{} 2>{}", RIG_BINARY, set, db, kMatrixSeed,
                                RIG_EMULATOR, port, (dir_ / "err").string()));
  bool passes = true;
  for (const auto& [s, e] : row->by_scenario) passes &= e.passes;
  ASSERT_EQ(r.code, passes ? 0 : 1) << r.out << slurp(dir_ / "err");

  const auto doc = nlohmann::json::parse(r.out);
  std::set<std::string> seen;
  for (const auto& run_doc : doc["runs"]) {
    const std::string scenario = run_doc["scenario"];
    seen.insert(scenario);
    ASSERT_TRUE(row->by_scenario.count(scenario)) << scenario;
    const Expectation& want = row->by_scenario.at(scenario);
    const Cmd show = run(fmt::format("{} show {} --db {} --json", RIG_BINARY, run_doc["id"].get<std::int64_t>(), db));
    ASSERT_EQ(show.code, 0) << show.out;
    const auto stored = nlohmann::json::parse(show.out);
    EXPECT_EQ(stored["status"], want.passes ? "passed" : "failed") << scenario << ": " << stored["reason"];
    std::set<std::string> failing;
    for (const auto& c : stored["criteria"])
      if (!c["pass"].get<bool>()) failing.insert(c["metric"].get<std::string>());
    std::string failing_text;
    for (const auto& f : failing) failing_text += " " + f;
    EXPECT_EQ(static_cast<int>(stored["criteria"].size()), want.total) << scenario;
    EXPECT_EQ(static_cast<int>(failing.size()), want.failing) << scenario << " fails:" << failing_text;
    for (const auto& name : want.named)
      EXPECT_TRUE(failing.count(name)) << scenario << ": " << name << " should fail; fails:" << failing_text;
  }
  EXPECT_EQ(seen.size(), row->by_scenario.size()) << "not every scenario of the set ran";
}

// The good board on exams it has never seen: two runs of the set without --seed draw other seeds
// and other configurations for every scenario (stored), both pass, and `--seed` of one run
// reproduces its input and output words exactly.
TEST(FreshExam, EveryRunDrawsItsOwnAndItsSeedReproducesItWordForWord) {
  const fs::path dir = fs::temp_directory_path() / ("rig-fresh-exam-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string db = (dir / "r.sqlite").string();
  std::map<std::string, std::vector<nlohmann::json>> runs;  // scenario -> its runs' JSON
  for (int i = 0; i < 2; ++i) {
    const Cmd r = run(fmt::format("{} run {} --db {} --json --emulator {} 2>{}", RIG_BINARY, kSet.string(), db, RIG_EMULATOR,
                                  (dir / "err").string()));
    ASSERT_EQ(r.code, 0) << r.out << slurp(dir / "err");
    const auto doc = nlohmann::json::parse(r.out);
    for (const auto& run_doc : doc["runs"]) runs[run_doc["scenario"].get<std::string>()].push_back(run_doc);
  }
  ASSERT_EQ(runs.size(), 6u);
  for (const auto& [scenario, pair] : runs) {
    ASSERT_EQ(pair.size(), 2u);
    EXPECT_EQ(pair[0]["seed_source"], "drawn") << scenario;
    EXPECT_NE(pair[0]["seed"], pair[1]["seed"]) << scenario;
    if (!pair[0]["exam"].empty()) {
      EXPECT_NE(pair[0]["exam"], pair[1]["exam"]) << scenario;
    }
    // The seed is stored with the run (metric exam_seed, detail exact) and in the stored scenario text.
    const Cmd show = run(fmt::format("{} show {} --db {} --json", RIG_BINARY, pair[0]["id"].get<std::int64_t>(), db));
    ASSERT_EQ(show.code, 0);
    bool stored = false;
    const auto shown = nlohmann::json::parse(show.out);
    for (const auto& m : shown["metrics"])
      if (m["name"] == "exam_seed") stored = m["detail"]["exact"] == pair[0]["seed"];
    EXPECT_TRUE(stored) << scenario;
  }
  // Reproduce filter-100hz's first run and order4-arma's second from their seeds.
  for (const auto& [scenario, which] : {std::pair<std::string, int>{"filter-100hz", 0}, {"order4-arma", 1}}) {
    const auto& original = runs[scenario][static_cast<std::size_t>(which)];
    const std::string seed = std::to_string(original["seed"].get<std::uint64_t>());
    const Cmd r = run(fmt::format("{} run {} --db {} --json --seed {} --emulator {} 2>{}", RIG_BINARY,
                                  (kSet / (scenario + ".toml")).string(), db, seed, RIG_EMULATOR, (dir / "err").string()));
    ASSERT_EQ(r.code, 0) << r.out << slurp(dir / "err");
    const auto again = nlohmann::json::parse(r.out)["runs"][0];
    EXPECT_EQ(again["seed_source"], "--seed");
    EXPECT_EQ(again["exam"], original["exam"]) << scenario;
    for (const char* stream : {"raw", "board"}) {
      std::string csv[2];
      for (int k = 0; k < 2; ++k) {
        const auto id = (k == 0 ? original : again)["id"].get<std::int64_t>();
        const fs::path out = dir / fmt::format("{}-{}-{}.csv", scenario, stream, k);
        ASSERT_EQ(run(fmt::format("{} export {} --db {} --stream {} --out {}", RIG_BINARY, id, db, stream, out.string())).code, 0);
        csv[k] = slurp(out);
      }
      EXPECT_GT(csv[0].size(), 1000u);
      EXPECT_TRUE(csv[0] == csv[1]) << scenario << " " << stream << ": --seed " << seed << " did not reproduce the words";
    }
  }
  fs::remove_all(dir);
}

// --seed takes what a scenario's seed takes, 0 .. 2^63 - 1 (the database's signed 64-bit column):
// one more is refused before any run, not wrapped.
TEST(FreshExam, ASeedBeyondWhatIsStoredIsRefused) {
  const fs::path db = fs::temp_directory_path() / ("rig-seed-range-" + std::to_string(::getpid()) + ".sqlite");
  const Cmd r = run(fmt::format("{} run {} --db {} --seed 9223372036854775808 --emulator {} 2>&1", RIG_BINARY,
                                (kSet / "numeric-fault.toml").string(), db.string(), RIG_EMULATOR));
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("--seed"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(db));
  const Cmd ok = run(fmt::format("{} run {} --db {} --seed 9223372036854775807 --json --emulator {} 2>/dev/null", RIG_BINARY,
                                 (kSet / "numeric-fault.toml").string(), db.string(), RIG_EMULATOR));
  EXPECT_EQ(ok.code, 0) << ok.out;
  EXPECT_EQ(nlohmann::json::parse(ok.out)["runs"][0]["seed"].get<std::uint64_t>(), 9223372036854775807ull);
  fs::remove(db);
}

INSTANTIATE_TEST_SUITE_P(Cases, AcceptanceSet, ::testing::ValuesIn(kCases),
                         [](const ::testing::TestParamInfo<std::string>& i) { return rig::test::param_name(i.param); });

}  // namespace
