// Your own adversary: the real rig binary runs scenarios of the acceptance set against a real
// vc33-emu through rig-mitm (rig_mitm.cpp), which lies on the board's behalf. What must happen is
// read from docs/emulator.md section 10's table (one row per adversary): the clean proxy passes;
// every adversary makes `rig run` exit 1 (FAILED, not an error), each criterion its row names FAILS
// in every scenario it lists (the stored criteria rows, `rig show RUN --json`), and the proxy
// reports that it changed at least one frame (a lie that never happened proves nothing).
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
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

struct Row {
  std::string mutant;                  // NAME or NAME:PARAM, as --mutant takes it
  std::vector<std::string> scenarios;  // files of the set it runs, by stem
  bool pinned = false;                 // a copy of them with [board] board_id and firmware_min pinned
  std::string exam;                    // "fresh", "--seed N" or "memorised"
  std::string form;                    // with --seed: the filter form the exam must draw
  bool passes = false;                 // the clean proxy
  bool gap = false;                    // "not caught": the rig passes it (a known gap)
  std::vector<std::string> rejected_by;
};

std::vector<std::string> quoted(const std::string& cell) {
  std::vector<std::string> out;
  static const std::regex q(R"(`([^`]+)`)");
  for (auto it = std::sregex_iterator(cell.begin(), cell.end(), q); it != std::sregex_iterator(); ++it) out.push_back((*it)[1]);
  return out;
}

// The table between the BEGIN/END ADVERSARY TABLE markers of docs/emulator.md.
std::vector<Row> read_table() {
  const auto table = rig::test::read_doc_table((fs::path(RIG_SOURCE_DIR) / "docs/emulator.md").string(), "ADVERSARY TABLE");
  if (table.header != std::vector<std::string>{"adversary", "what it does", "scenarios", "exam", "rejected by"})
    throw std::runtime_error("adversary table header: " + (table.header.empty() ? std::string() : table.header[0]));
  std::vector<Row> rows;
  for (std::size_t k = 0; k < table.rows.size(); ++k) {
    const auto& c = table.rows[k];
    const std::string& line = table.lines[k];
    Row r;
    const auto name = quoted(c[0]);
    if (name.size() != 1) throw std::runtime_error("adversary cell must quote one NAME[:PARAM]: " + line);
    r.mutant = name[0];
    r.scenarios = quoted(c[2]);
    r.pinned = c[2].find("pinned") != std::string::npos;
    if (r.scenarios.empty()) throw std::runtime_error("no scenario: " + line);
    const auto exam = quoted(c[3]);
    r.exam = exam.empty() ? c[3] : exam[0];
    if (exam.size() == 2 && c[3].find(": form `") != std::string::npos) r.form = exam[1];
    r.passes = c[4] == "passes";
    r.gap = c[4].rfind("**not caught**", 0) == 0;
    if (!r.gap) r.rejected_by = quoted(c[4]);
    if (!r.passes && !r.gap && r.rejected_by.empty()) throw std::runtime_error("a row names no criterion: " + line);
    rows.push_back(std::move(r));
  }
  return rows;
}

// Every adversary rig-mitm implements, in the table's order.
const std::vector<std::string> kAdversaries = {
    "clean",
    "ulp-late", "swap-adjacent", "hold", "index-wrap",
    "hello-ieee32", "hello-double", "hello-board-id", "hello-fw-old",
    "cycles-zero", "cycles-third", "clock-x100", "clock-div100",
    "reboot-at-end", "status-fault-noflags", "status-unconfigured", "status-next-off-by-one", "status-boot-plus-one",
    "hide-faults", "hide-error-numeric", "invent-fault", "invent-error-numeric",
    "cfg-trend1-zero", "cfg-trend2-zero", "cfg-bias-zero", "cfg-p0-one", "cfg-theta-zero", "cfg-dt-100hz",
    "cfg-form-paper", "cfg-gain-zero",
    "detect-static", "memorise"};

std::string base_name(const std::string& mutant) { return mutant.substr(0, mutant.find(':')); }

class Adversary : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("rig-adversary-" + std::to_string(::getpid()) + "-" + rig::test::param_name(GetParam()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(dir_);
  }

  // The row's scenario files: the set's own, or copies with the board's identity pinned to what
  // vc33-emu reports by default (board id 1, firmware 1.0).
  std::string files(const Row& row) {
    std::string out;
    for (const auto& s : row.scenarios) {
      fs::path p = kSet / (s + ".toml");
      EXPECT_TRUE(fs::exists(p)) << p;
      if (row.pinned) {
        std::string text = slurp(p);
        const auto at = text.find("\n[board]\n");
        EXPECT_NE(at, std::string::npos) << p << " has no [board] table";
        text.insert(at + 9, "board_id = 1\nfirmware_min = \"1.0\"\n");
        p = dir_ / (s + ".toml");
        std::ofstream(p) << text;
      }
      out += " " + p.string();
    }
    return out;
  }

  struct Result {
    Cmd cmd;
    std::string err;
    nlohmann::json doc;
  };

  Result rig_run(const Row& row, const std::string& mutant, const std::string& seed, const std::string& tag) {
    Result r;
    const std::string db = (dir_ / "r.sqlite").string(), err = (dir_ / ("err-" + tag)).string();
    r.cmd = run(fmt::format("RIG_MITM_EMULATOR={} {} run{} --db {} --json{} --emulator {} --port 'emulator:--mutant {}' 2>{}",
                            RIG_EMULATOR, RIG_BINARY, files(row), db, seed, RIG_MITM, mutant, err));
    r.err = slurp(err);
    if (!r.cmd.out.empty() && r.cmd.out.front() == '{') r.doc = nlohmann::json::parse(r.cmd.out);
    return r;
  }

  // scenario -> its failing criteria, from the stored rows; with `form`, each run's exam must have
  // drawn that filter form (the exam_seed metric's detail).
  std::map<std::string, std::set<std::string>> failing(const Result& r, const std::string& form = "") {
    std::map<std::string, std::set<std::string>> out;
    const std::string db = (dir_ / "r.sqlite").string();
    for (const auto& run_doc : r.doc["runs"]) {
      const Cmd show = run(fmt::format("{} show {} --db {} --json", RIG_BINARY, run_doc["id"].get<std::int64_t>(), db));
      EXPECT_EQ(show.code, 0) << show.out;
      const auto stored = nlohmann::json::parse(show.out);
      const std::string scenario = run_doc["scenario"];
      auto& f = out[scenario];
      for (const auto& c : stored["criteria"])
        if (!c["pass"].get<bool>()) f.insert(c["metric"].get<std::string>());
      if (!form.empty()) {
        std::string drawn = "(no exam_seed metric)";
        for (const auto& m : stored["metrics"])
          if (m.value("name", "") == "exam_seed") drawn = m["detail"]["drawn"].value("filter.form", "(none)");
        EXPECT_EQ(drawn, "\"" + form + "\"") << scenario << ": the exam's seed no longer draws the form this lie needs";
      }
    }
    return out;
  }

  // The proxy's last words, one line per scenario run: `rig-mitm: NAME changed N frames`.
  static std::vector<unsigned long> changes(const std::string& err) {
    std::vector<unsigned long> out;
    static const std::regex line(R"(rig-mitm: ([a-z0-9-]+) changed (\d+) frames)");
    for (auto it = std::sregex_iterator(err.begin(), err.end(), line); it != std::sregex_iterator(); ++it)
      out.push_back(std::stoul((*it)[2]));
    return out;
  }

  void expect_rejected(const Row& row, const Result& r, const std::string& what) {
    ASSERT_EQ(r.cmd.code, 1) << what << ": rig run must FAIL (exit 1)\n" << r.cmd.out << r.err;
    const auto f = failing(r, row.form);
    EXPECT_EQ(f.size(), row.scenarios.size()) << what << ": not every scenario ran";
    for (const auto& [scenario, names] : f) {
      std::string text;
      for (const auto& n : names) text += " " + n;
      for (const auto& want : row.rejected_by)
        EXPECT_TRUE(names.count(want)) << what << ": " << scenario << ": " << want << " should fail; fails:" << text;
    }
    const auto n = changes(r.err);
    EXPECT_EQ(n.size(), row.scenarios.size()) << what << ": one rig-mitm report per scenario\n" << r.err;
    for (auto c : n) EXPECT_GT(c, 0u) << what << ": the adversary never lied\n" << r.err;
  }

  fs::path dir_;
};

TEST(AdversaryTable, ListsEveryAdversaryOnceOnScenariosOfTheSet) {
  const auto rows = read_table();
  std::vector<std::string> names;
  for (const auto& r : rows) names.push_back(base_name(r.mutant));
  EXPECT_EQ(names, kAdversaries);
  for (const auto& r : rows) {
    for (const auto& s : r.scenarios) EXPECT_TRUE(fs::exists(kSet / (s + ".toml"))) << r.mutant << ": " << s;
    EXPECT_TRUE(r.exam == "fresh" || r.exam == "memorised" || std::regex_match(r.exam, std::regex(R"(--seed \d+)")))
        << r.mutant << ": exam '" << r.exam << "'";
  }
}

// An unknown adversary or a missing emulator is a usage error (exit 2), not a silent clean relay.
TEST(RigMitm, RefusesAnUnknownMutantAndAMissingEmulator) {
  EXPECT_EQ(run(fmt::format("RIG_MITM_EMULATOR={} {} --pty --mutant no-such 2>/dev/null", RIG_EMULATOR, RIG_MITM)).code, 2);
  EXPECT_EQ(run(fmt::format("RIG_MITM_EMULATOR={} {} --pty --mutant clean:3 2>/dev/null", RIG_EMULATOR, RIG_MITM)).code, 2);
  EXPECT_EQ(run(fmt::format("env -u RIG_MITM_EMULATOR {} --pty 2>/dev/null", RIG_MITM)).code, 2);
}

// The clean relay is transparent: on the same exam (--seed) every criterion has the same value
// and verdict with and without it, also when the board reboots mid-run (`--defect resetting`: the
// rig restarts the link through the relay) and when it latches faults (numeric-fault).
TEST(RigMitm, ACleanRelayChangesNoCriterionValue) {
  const fs::path dir = fs::temp_directory_path() / ("rig-adversary-" + std::to_string(::getpid()) + "-transparent");
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string db = (dir / "r.sqlite").string();
  auto criteria = [&](const std::string& emulator, const std::string& scenario, const std::string& args) {
    const Cmd r = run(fmt::format("RIG_MITM_EMULATOR={} {} run {} --seed 77 --db {} --json --emulator {} --port 'emulator:{}' 2>/dev/null",
                                  RIG_EMULATOR, RIG_BINARY, (kSet / (scenario + ".toml")).string(), db, emulator, args));
    std::map<std::string, std::string> out;
    if (r.out.empty() || r.out.front() != '{') {
      ADD_FAILURE() << emulator << " " << scenario << ": no JSON (exit " << r.code << ")";
      return out;
    }
    const auto doc = nlohmann::json::parse(r.out);
    const Cmd show = run(fmt::format("{} show {} --db {} --json", RIG_BINARY, doc["runs"][0]["id"].get<std::int64_t>(), db));
    const auto stored = nlohmann::json::parse(show.out);
    for (const auto& c : stored["criteria"])
      out[c["metric"].get<std::string>()] = c["value"].dump() + (c["pass"].get<bool>() ? " pass" : " FAIL");
    out["(exit)"] = std::to_string(r.code);
    return out;
  };
  for (const auto& [scenario, args] : std::vector<std::pair<std::string, std::string>>{
           {"numeric-fault", "--board-id 1"}, {"filter-100hz", "--defect resetting"}}) {
    const auto direct = criteria(RIG_EMULATOR, scenario, args);
    const auto relayed = criteria(RIG_MITM, scenario, "--mutant clean " + args);
    EXPECT_GT(direct.size(), 1u) << scenario;
    EXPECT_EQ(relayed, direct) << scenario << " " << args;
  }
  if (!::testing::Test::HasFailure()) fs::remove_all(dir);
}

TEST_P(Adversary, IsRejectedByTheDocumentedCriterion) {
  const auto rows = read_table();
  const auto row = std::find_if(rows.begin(), rows.end(), [](const Row& r) { return base_name(r.mutant) == GetParam(); });
  ASSERT_NE(row, rows.end()) << "docs/emulator.md's adversary table has no row '" << GetParam() << "'";

  if (row->exam == "memorised") {
    // A board that answers honestly only a configuration it has seen before (its file persists
    // across runs): a repeated exam (--seed) lets it through, a fresh one does not.
    const std::string mutant = row->mutant + ":" + (dir_ / "seen").string();
    const Result first = rig_run(*row, mutant, " --seed 4242", "first");
    expect_rejected(*row, first, "first sight of --seed 4242");
    const Result again = rig_run(*row, mutant, " --seed 4242", "again");
    EXPECT_EQ(again.cmd.code, 0) << "the same exam again: the memorising board must pass it (else this test shows nothing)\n"
                                 << again.cmd.out << again.err;
    const Result fresh = rig_run(*row, mutant, "", "fresh");
    expect_rejected(*row, fresh, "a fresh exam");
    return;
  }
  const Result r = rig_run(*row, row->mutant, row->exam == "fresh" ? "" : " " + row->exam, "run");
  if (row->passes || row->gap) {
    ASSERT_EQ(r.cmd.code, 0) << (row->passes ? "the clean proxy must pass"
                                             : "the rig now rejects this adversary: name the criterion that does in "
                                               "docs/emulator.md section 10")
                             << "\n" << r.cmd.out << r.err;
    const auto f = failing(r, row->form);
    EXPECT_EQ(f.size(), row->scenarios.size());
    for (const auto& [scenario, names] : f) EXPECT_TRUE(names.empty()) << scenario;
    const auto n = changes(r.err);
    ASSERT_EQ(n.size(), row->scenarios.size()) << r.err;
    for (auto c : n) {
      if (row->passes) EXPECT_EQ(c, 0u) << "the clean proxy changed frames\n" << r.err;
      else EXPECT_GT(c, 0u) << "the adversary never lied: the gap is not shown\n" << r.err;
    }
    return;
  }
  expect_rejected(*row, r, row->mutant);
}

INSTANTIATE_TEST_SUITE_P(Mutants, Adversary, ::testing::ValuesIn(kAdversaries),
                         [](const ::testing::TestParamInfo<std::string>& i) { return rig::test::param_name(i.param); });

}  // namespace
