// #12 item 1: no output path can destroy the results database, an input, or another output, and
// an output is replaced only by a complete file. Before: `rig export 1 --stream raw --db v.sqlite
// --out v.sqlite` printed "3000 samples ... -> v.sqlite", exit 0, and the next `rig runs` said
// "file is not a database"; `rig report --out/--pdf` and `rig run --junit` did the same;
// reports/chromium.cpp deleted the PDF before Chromium ran.
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "cli.hpp"

using namespace robust;

namespace {

void expect_refused(const Cmd& c, const std::string& flag, const std::string& what) {
  EXPECT_EQ(c.code, 2) << c.all();
  EXPECT_NE(c.err.find(flag), std::string::npos) << c.err;
  EXPECT_NE(c.err.find(what), std::string::npos) << c.err;
}

}  // namespace

TEST(Outputs, ExportOntoTheDatabaseUnderAnyNameIsRefusedAndTheDatabaseSurvives) {
  Workdir d;
  make_database(d);
  fs::create_directories(d.path() / "sub");
  fs::create_symlink("v.sqlite", d.file("link.csv"));
  fs::create_hard_link(d.file("v.sqlite"), d.file("hard.csv"));
  const Snapshot before = Snapshot::of(d.file("v.sqlite"));
  for (const std::string out : {"v.sqlite", "./sub/../v.sqlite", "link.csv", "hard.csv", "v.sqlite-wal", "v.sqlite-shm"}) {
    const Cmd c = d.rig("export 1 --stream raw --db v.sqlite --out " + out);
    expect_refused(c, "--out: " + out, "is the results database");
  }
  EXPECT_TRUE(Snapshot::of(d.file("v.sqlite")) == before);
  const Cmd runs = d.rig("runs --db v.sqlite");
  EXPECT_EQ(runs.code, 0) << runs.all();
  EXPECT_NE(runs.out.find("passed"), std::string::npos) << runs.out;
  // And a normal export still works, leaving only its file.
  const Cmd ok = d.rig("export 1 --stream raw --db v.sqlite --out raw.csv");
  ASSERT_EQ(ok.code, 0) << ok.all();
  EXPECT_EQ(slurp(d.file("raw.csv")).rfind("index,time_s,value\n0,0,", 0), 0u);
  for (const auto& e : fs::directory_iterator(d.path()))
    EXPECT_NE(e.path().filename().string().rfind(".tmp-", 0), 0u) << "temporary file left: " << e.path();
}

TEST(Outputs, ReportOutAndPdfCannotBeTheDatabaseOrEachOther) {
  Workdir d;
  make_database(d);
  const Snapshot before = Snapshot::of(d.file("v.sqlite"));
  expect_refused(d.rig("report 1 --db v.sqlite --out v.sqlite"), "--out: v.sqlite", "is the results database");
  expect_refused(d.rig("report 1 --db v.sqlite --out r.html --pdf v.sqlite"), "--pdf: v.sqlite", "is the results database");
  expect_refused(d.rig("report --trend --db v.sqlite --out v.sqlite-wal"), "--out", "write-ahead log");
  expect_refused(d.rig("report 1 --db v.sqlite --out r.html --pdf ./r.html"), "--pdf: ./r.html", "is the same file as --out");
  EXPECT_TRUE(Snapshot::of(d.file("v.sqlite")) == before);
  EXPECT_FALSE(fs::exists(d.file("r.html"))) << "nothing is written before every output is checked";
}

TEST(Outputs, RunJunitOntoTheDatabaseOrAScenarioIsRefusedBeforeAnyRun) {
  Workdir d;
  make_database(d);
  const Snapshot db = Snapshot::of(d.file("v.sqlite"));
  const Snapshot scenario = Snapshot::of(d.file("tiny.toml"));
  expect_refused(d.rig("run tiny.toml --db v.sqlite --junit v.sqlite" + emulator_flag()), "--junit: v.sqlite",
                 "is the results database");
  expect_refused(d.rig("run tiny.toml --db v.sqlite --junit tiny.toml" + emulator_flag()), "--junit: tiny.toml",
                 "is an input of this command");
  EXPECT_TRUE(Snapshot::of(d.file("v.sqlite")) == db) << "no run was stored";
  EXPECT_TRUE(Snapshot::of(d.file("tiny.toml")) == scenario);
}

TEST(Outputs, SynthAndAnalyzeDoNotOverwriteTheirInputs) {
  Workdir d;
  ASSERT_EQ(d.rig("synth --model paper --samples 3000 --seed 1 --out rec.csv").code, 0);
  const Cmd analyzed = d.rig("analyze rec.csv --models 'AR(1)' --model-out m.toml");
  ASSERT_EQ(analyzed.code, 0) << analyzed.all();
  const Snapshot rec = Snapshot::of(d.file("rec.csv")), model = Snapshot::of(d.file("m.toml"));
  expect_refused(d.rig("analyze rec.csv --models 'AR(1)' --model-out rec.csv"), "--model-out: rec.csv",
                 "is an input of this command");
  expect_refused(d.rig("synth --model m.toml --samples 100 --out m.toml"), "--out: m.toml", "is an input of this command");
  EXPECT_TRUE(Snapshot::of(d.file("rec.csv")) == rec);
  EXPECT_TRUE(Snapshot::of(d.file("m.toml")) == model);
}

TEST(Outputs, AFailedPdfRenderKeepsThePdfThatWasThere) {
  Workdir d;
  make_database(d);
  d.write("report.pdf", "%PDF-1.4 the signed one");
  // A Chromium that fails: the old code had already deleted report.pdf by then.
  const Cmd c = d.rig("report 1 --db v.sqlite --out r.html --pdf report.pdf", "RIG_CHROMIUM=/bin/false ");
  EXPECT_EQ(c.code, 2) << c.all();
  EXPECT_NE(c.err.find("--pdf"), std::string::npos) << c.err;
  EXPECT_EQ(slurp(d.file("report.pdf")), "%PDF-1.4 the signed one");
  for (const auto& e : fs::directory_iterator(d.path()))
    EXPECT_NE(e.path().filename().string().rfind(".tmp-", 0), 0u) << "temporary file left: " << e.path();
}
