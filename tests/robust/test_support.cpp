// rig/support's boundary helpers: UTF-8 validation (cases from RFC 3629 and the Unicode standard's
// table 3-7 of well-formed byte sequences), excerpts, checked numbers, output-path checks and
// atomic output files, on real files.
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "rig/support/checked_number.hpp"
#include "rig/support/errors.hpp"
#include "rig/support/output_file.hpp"
#include "rig/support/text.hpp"

namespace fs = std::filesystem;

namespace {

class Dir {
 public:
  Dir() : path_(fs::temp_directory_path() / ("rig-support-" + std::to_string(::getpid()) + "-" + name())) {
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~Dir() { fs::remove_all(path_); }
  std::string file(const std::string& n) const { return (path_ / n).string(); }
  const fs::path& path() const { return path_; }

 private:
  static std::string name() { return ::testing::UnitTest::GetInstance()->current_test_info()->name(); }
  fs::path path_;
};

void put(const std::string& path, const std::string& text) { std::ofstream(path, std::ios::binary) << text; }
std::string get(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// The message of the InputError `f` throws ("" when it throws none).
template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const rig::InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

// ---- UTF-8 ----

TEST(Utf8, WellFormedSequencesPass) {
  for (const char* s : {"", "plain ASCII", "\xC2\xA9 2026", "\xE2\x82\xAC", "\xF0\x9F\x98\x80", "\xF4\x8F\xBF\xBF",
                        "\xED\x9F\xBF", "\xEE\x80\x80", "\xE0\xA0\x80", "\xF0\x90\x80\x80"})
    EXPECT_TRUE(rig::is_valid_utf8(s)) << s;
}

TEST(Utf8, IllFormedSequencesAreFoundAtTheirOffset) {
  struct Case {
    std::string text;
    std::size_t offset;
  };
  const Case cases[] = {
      {"bad\xFF", 3},              // 0xFF never appears in UTF-8
      {"\xC0\xAF", 0},             // overlong '/'
      {"\xC1\xBF", 0},             // overlong
      {"\xE0\x80\xAF", 0},         // overlong 3-byte '/'
      {"\xED\xA0\x80", 0},         // UTF-16 surrogate U+D800
      {"ab\xED\xBF\xBF", 2},       // surrogate U+DFFF
      {"\xF4\x90\x80\x80", 0},     // U+110000, beyond Unicode
      {"\xF5\x80\x80\x80", 0},     // lead byte beyond F4
      {"\xF0\x80\x80\xAF", 0},     // overlong 4-byte
      {"a\xE2\x82", 1},            // truncated euro sign
      {"\x80", 0},                 // lone continuation byte
      {"\xC2\x41", 0},             // lead byte without its continuation
      {"ok \xC2\xA9 \xFE", 6},     // the first bad byte after good multi-byte text
  };
  for (const auto& c : cases) EXPECT_EQ(rig::first_invalid_utf8(c.text), c.offset) << rig::escape_bytes(c.text);
}

TEST(Utf8, RequireNamesTheFieldTheByteAndTheOffset) {
  const std::string msg = error_of([] { rig::require_utf8("bad\xFF", "--operator", ""); });
  EXPECT_NE(msg.find("--operator"), std::string::npos) << msg;
  EXPECT_NE(msg.find("byte 0xFF at offset 3"), std::string::npos) << msg;
  EXPECT_TRUE(rig::is_valid_utf8(msg)) << "the message itself must be printable";
}

TEST(Utf8, ReplacementAndEscapesKeepTheTextReadable) {
  EXPECT_EQ(rig::utf8_replacing_invalid("bad\xFF!"), "bad\xEF\xBF\xBD!");
  EXPECT_EQ(rig::utf8_replacing_invalid("\xC2\xA9"), "\xC2\xA9");
  EXPECT_EQ(rig::escape_bytes("a\x01" "b\xFF" "c\n\t\xC2\xA9"), "a\\x01b\\xFFc\n\t\xC2\xA9");
}

TEST(Utf8, JsonWithInvalidStringsDumpsAfterRepair) {
  nlohmann::json j = {{"operator", "bad\xFF"}, {"list", {"ok", "\xC0\xAF"}}, {"nested", {{"k\xFF", 1}}}};
  EXPECT_THROW((void)j.dump(), nlohmann::json::type_error);  // what `rig runs --json` hit
  rig::make_strings_valid_utf8(j);
  const auto back = nlohmann::json::parse(j.dump());
  EXPECT_EQ(back["operator"], "bad\xEF\xBF\xBD");
  EXPECT_EQ(back["list"][1], "\xEF\xBF\xBD\xEF\xBF\xBD");
  EXPECT_EQ(back["nested"]["k\xEF\xBF\xBD"], 1);
}

TEST(Excerpt, IsShortEscapedAndSaysWhenCut) {
  EXPECT_EQ(rig::excerpt("1.25"), "'1.25'");
  EXPECT_EQ(rig::excerpt("a\nb\xFF"), "'a\\nb\\xFF'");
  const std::string line = "daemon:x:1:1:daemon:/usr/sbin:/usr/sbin/nologin";
  EXPECT_EQ(rig::excerpt(line), "'daemon:x:1:1:daemon:/usr...' (47 bytes)");
  // Never cuts inside a character or an escape.
  EXPECT_EQ(rig::excerpt(std::string(23, 'x') + "\xC2\xA9\xC2\xA9"), "'" + std::string(23, 'x') + "\xC2\xA9...' (27 bytes)");
  EXPECT_EQ(rig::excerpt(std::string(22, 'x') + "\xFF"), "'" + std::string(22, 'x') + "...' (23 bytes)");
}

// ---- checked numbers ----

TEST(CheckedNumber, WideIntegersNeverWrapIntoNarrowTypes) {
  const rig::NumberSource where{"s.toml", 12, "link.window"};
  EXPECT_EQ(rig::checked_integer<int>(16, where, 1, 16), 16);
  // 4294967297 = 2^32 + 1: as an int it would be 1.
  const std::string msg = error_of([&] { (void)rig::checked_integer<int>(4294967297LL, where, 1, 16); });
  EXPECT_NE(msg.find("s.toml:12: link.window: must be 1 to 16, got 4294967297"), std::string::npos) << msg;
  EXPECT_NE(error_of([&] { (void)rig::checked_integer<int>(2147483648LL, where); }), "");
  EXPECT_NE(error_of([&] { (void)rig::checked_integer<std::size_t>(-1, where); }), "");
  EXPECT_EQ(rig::checked_integer<std::uint64_t>(std::numeric_limits<std::int64_t>::max(), where),
            static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max()));
}

TEST(CheckedNumber, TextIsDecimalDigitsInRange) {
  const rig::NumberSource where{"--port", {}, ""};
  EXPECT_EQ(rig::parse_integer<std::uint16_t>("65535", where), 65535);
  for (const char* bad : {"65536", "99999", "-1", "0x10", " 5", "5 ", "+5", "", "1e3"})
    EXPECT_NE(error_of([&] { (void)rig::parse_integer<std::uint16_t>(bad, where); }), "") << bad;
  EXPECT_EQ(rig::parse_integer<int>("-5", where, -10, 10), -5);
}

TEST(CheckedNumber, FloatsAreFiniteAndInRange) {
  const rig::NumberSource where{"--rate", {}, ""};
  EXPECT_EQ(rig::checked_positive(100.0, where), 100.0);
  for (double bad : {0.0, -1.0, std::nan(""), HUGE_VAL, -HUGE_VAL})
    EXPECT_NE(error_of([&] { (void)rig::checked_positive(bad, where); }), "") << bad;
  EXPECT_NE(error_of([&] { (void)rig::checked_finite(std::nan(""), where); }), "");
  EXPECT_NE(error_of([&] { (void)rig::checked_finite(-1.0, where, 0.0); }), "");
}

TEST(CheckedNumber, ColumnIndexBeyondSizeTIsAnInputErrorNotStoul) {
  const rig::NumberSource where{"--column", {}, ""};
  const std::string msg = error_of([&] { rig::check_column_text("99999999999999999999999", where); });
  EXPECT_NE(msg.find("--column: column index 99999999999999999999999 is out of range"), std::string::npos) << msg;
  EXPECT_EQ(error_of([&] { rig::check_column_text("3", where); }), "");
  EXPECT_EQ(error_of([&] { rig::check_column_text("rate_dps", where); }), "");
}

// ---- output paths ----

TEST(OutputCheck, TheDatabaseAndItsSideFilesCannotBeOutputsUnderAnyName) {
  Dir d;
  const std::string db = d.file("v.sqlite");
  put(db, "SQLite format 3");
  fs::create_directories(d.path() / "sub");
  fs::create_symlink(db, d.file("link.csv"));
  fs::create_hard_link(db, d.file("hard.csv"));
  fs::create_symlink(db + "-wal", d.file("dangling.csv"));  // the -wal exists only while a writer runs
  for (const std::string& out : {db, d.file("sub/../v.sqlite"), d.file("link.csv"), d.file("hard.csv"),
                                 db + "-wal", db + "-shm", d.file("dangling.csv")}) {
    const std::string msg = error_of([&] { rig::OutputCheck().database(db).output("--out", out).verify(); });
    EXPECT_NE(msg.find("--out: " + out + ": is the results database"), std::string::npos) << out << "\n" << msg;
    EXPECT_NE(msg.find("refusing to overwrite"), std::string::npos) << msg;
  }
  EXPECT_EQ(get(db), "SQLite format 3");
  EXPECT_EQ(error_of([&] { rig::OutputCheck().database(db).output("--out", d.file("other.csv")).verify(); }), "");
}

TEST(OutputCheck, InputsAndOtherOutputsAreProtectedToo) {
  Dir d;
  put(d.file("model.toml"), "x");
  fs::create_symlink(d.file("model.toml"), d.file("alias.csv"));
  std::string msg = error_of([&] { rig::OutputCheck().input("--model", d.file("model.toml")).output("--out", d.file("alias.csv")).verify(); });
  EXPECT_NE(msg.find("is an input of this command (--model"), std::string::npos) << msg;
  msg = error_of([&] {
    rig::OutputCheck().output("--out", d.file("r.html")).output("--pdf", d.path().string() + "/./r.html").verify();
  });
  EXPECT_NE(msg.find("is the same file as --out"), std::string::npos) << msg;
  EXPECT_NE(error_of([&] { rig::OutputCheck().output("--out", d.path().string()).verify(); }), "");        // a directory
  EXPECT_NE(error_of([&] { rig::OutputCheck().output("--out", d.file("no/such/dir.csv")).verify(); }), "");  // no folder
  EXPECT_EQ(error_of([&] { rig::OutputCheck().output("--out", "-").verify(); }), "");  // stdout
}

TEST(AtomicOutput, TheOldFileStaysWholeUntilTheNewOneIsComplete) {
  Dir d;
  const std::string path = d.file("report.html");
  put(path, "old report");
  {
    rig::AtomicOutput out("--out", path);
    out.write("new ");
    EXPECT_EQ(get(path), "old report");  // nothing truncated while writing
    EXPECT_EQ(fs::path(out.temp_path()).parent_path(), d.path());
    out.write("report");
    out.commit();
  }
  EXPECT_EQ(get(path), "new report");
  {
    rig::AtomicOutput abandoned("--out", path);
    abandoned.write("half");
  }  // never committed: as if the writer failed
  EXPECT_EQ(get(path), "new report");
  std::size_t files = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(d.path())) ++files;
  EXPECT_EQ(files, 1u) << "no temporary file left behind";
}

TEST(AtomicOutput, ASymlinkedDestinationKeepsItsLinkAndGetsANewTarget) {
  Dir d;
  fs::create_directories(d.path() / "real");
  put(d.file("real/out.csv"), "old");
  fs::create_symlink(d.file("real/out.csv"), d.file("out.csv"));
  rig::write_output_file("--out", d.file("out.csv"), "new");
  EXPECT_TRUE(fs::is_symlink(d.file("out.csv")));
  EXPECT_EQ(get(d.file("real/out.csv")), "new");
}
