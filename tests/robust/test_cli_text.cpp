// #12 item 4: text is valid UTF-8 at every boundary. Before: after `rig run ... --operator
// $'bad\xff'`, `rig runs --json` and `rig show --json` failed for every run
// ("[json.exception.type_error.316]"), and `rig analyze --json` failed the same way on a CSV
// header that is not UTF-8.
#include <sqlite3.h>

#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "rig/support/text.hpp"

using namespace robust;

namespace {

void exec_sql(const std::string& path, const std::string& sql) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  char* err = nullptr;
  EXPECT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &err), SQLITE_OK) << (err ? err : "");
  sqlite3_free(err);
  sqlite3_close(db);
}

}  // namespace

TEST(Text, AnOperatorOrPortThatIsNotUtf8IsRefusedBeforeAnyRun) {
  Workdir d;
  d.write("tiny.toml", tiny_scenario());
  const Cmd op = d.rig("run tiny.toml --db v.sqlite --operator \"$(printf 'bad\\377')\"" + emulator_flag());
  EXPECT_EQ(op.code, 2) << op.all();
  EXPECT_NE(op.err.find("--operator: not valid UTF-8: byte 0xFF at offset 3"), std::string::npos) << op.err;
  EXPECT_FALSE(fs::exists(d.file("v.sqlite")));
  const Cmd port = d.rig("run tiny.toml --db v.sqlite --port \"$(printf 'pty:/dev/\\351')\"" + emulator_flag());
  EXPECT_EQ(port.code, 2) << port.all();
  EXPECT_NE(port.err.find("--port: not valid UTF-8"), std::string::npos) << port.err;
}

TEST(Text, ADatabaseAlreadyHoldingBadBytesStaysReadable) {
  Workdir d;
  make_database(d);
  ASSERT_EQ(d.rig("run tiny.toml --db v.sqlite" + emulator_flag()).code, 0);  // a second, clean run
  // As a database written before the checks could hold them: in one run's text and JSON columns.
  exec_sql(d.file("v.sqlite"),
           "UPDATE runs SET operator = X'626164FF', reason = X'6F6B20C0AF' WHERE id = 1;"
           "UPDATE metrics SET detail = '{\"why\": \"' || X'E9' || '\"}' WHERE run_id = 1 AND name = 'raw_mean';");
  const Cmd runs = d.rig("runs --db v.sqlite --json");
  ASSERT_EQ(runs.code, 0) << runs.all();
  const auto doc = nlohmann::json::parse(runs.out);
  ASSERT_EQ(doc["runs"].size(), 2u);
  EXPECT_EQ(doc["runs"][0]["operator"], "bad\xEF\xBF\xBD");  // U+FFFD in place of the byte
  EXPECT_EQ(doc["runs"][0]["reason"], "ok \xEF\xBF\xBD\xEF\xBF\xBD");
  EXPECT_EQ(doc["runs"][1]["status"], "passed");  // the other run is untouched
  const Cmd show = d.rig("show 1 --db v.sqlite --json");
  ASSERT_EQ(show.code, 0) << show.all();
  const auto run = nlohmann::json::parse(show.out);
  bool found = false;
  for (const auto& m : run["metrics"])
    if (m["name"] == "raw_mean") {
      found = true;
      EXPECT_EQ(m["detail"]["unparsed"], "{\"why\": \"\xEF\xBF\xBD\"}") << m.dump();
    }
  EXPECT_TRUE(found);
  EXPECT_EQ(d.rig("show 1 --db v.sqlite").code, 0);
  EXPECT_EQ(d.rig("report 1 --db v.sqlite --out r.html").code, 0);
}

TEST(Text, AnalyzeJsonOnAHeaderThatIsNotUtf8) {
  Workdir d;
  ASSERT_EQ(d.rig("synth --model paper --samples 400 --seed 3 --out rec.csv").code, 0);
  std::string text = slurp(d.file("rec.csv"));
  text.replace(0, text.find('\n'), "time_s,rate \xB0/s");  // a Latin-1 degree sign, as old loggers write it
  d.write("latin1.csv", text);
  const Cmd c = d.rig("analyze latin1.csv --models 'AR(1)' --json");
  ASSERT_EQ(c.code, 0) << c.all();
  const auto doc = nlohmann::json::parse(c.out);
  EXPECT_EQ(doc["record"]["column"], "rate \xEF\xBF\xBD/s");
  EXPECT_EQ(doc["record"]["samples"], 400);
}

TEST(Text, AScenarioThatIsNotUtf8IsRefusedWithItsLine) {
  Workdir d;
  std::string text = tiny_scenario();
  text.replace(text.find("\"tiny\""), 6, "\"t\xFFny\"");
  d.write("bad.toml", text);
  const Cmd c = d.rig("scenario check bad.toml");
  EXPECT_EQ(c.code, 2) << c.all();
  EXPECT_NE(c.err.find("bad.toml:1"), std::string::npos) << c.err;
  EXPECT_EQ(c.err.find('\xFF'), std::string::npos) << "the message shows the bad byte escaped, not raw";
}

TEST(Text, InputsThatHitKnownTomlPlusPlusFaultsEndInASyntaxError) {
  // toml++ 3.3.0 (Debian) breaks a precondition on "[[[1]]]" (upstream PR #301) and reaches an
  // unreachable branch on most non-ASCII code points where it looks for whitespace (issue #295):
  // the rig must still say "TOML syntax" at the line, exit 2 (tests/fuzz/CMakeLists.txt).
  // The last case is valid TOML (a line-ending backslash, then U+00A7): the string is read as
  // written and the scenario is refused for what it lacks.
  Workdir d;
  struct Case {
    std::string text, why;
  };
  for (const Case& c : {Case{"[[[1]]]\n", "t.toml:1: TOML syntax"}, Case{"name = \"x\"\n[\n[source]\n", "TOML syntax"},
                        Case{tiny_scenario() + "bias2 = 2.5\xC2\xB0\n", "t.toml:17: TOML syntax"},
                        Case{"a = 1 \xD0\x96\n", "t.toml:1: TOML syntax"},
                        Case{"s = \"\"\"\\\n\xC2\xA7\"\"\"\n", "name: required string is missing"}}) {
    d.write("t.toml", c.text);
    const Cmd r = d.rig("scenario check t.toml");
    EXPECT_EQ(r.code, 2) << rig::escape_bytes(c.text) << "\n" << r.all();
    EXPECT_NE(r.err.find(c.why), std::string::npos) << r.err;
  }
}
