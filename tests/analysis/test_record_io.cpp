// Record reading: every layout the reader accepts and every bad input it must refuse, on small
// files written to a temporary directory; SHA-256 against the FIPS 180-2 example; the real
// ADIS16405 record when ../shared/data holds it.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "rig/analysis/record_io.hpp"
#include "rig/support/errors.hpp"

using namespace rig::analysis;
namespace fs = std::filesystem;

namespace {
class RecordIo : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("rig_record_io_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string write(const std::string& name, const std::string& content) {
    const auto path = (dir_ / name).string();
    std::ofstream(path, std::ios::binary) << content;
    return path;
  }
  // Reads and expects an InputError whose message contains every fragment.
  void expect_error(const std::string& path, const ReadOptions& options, std::vector<std::string> fragments) {
    try {
      (void)read_record(path, options);
      ADD_FAILURE() << "no error for " << path;
    } catch (const rig::InputError& e) {
      for (const auto& f : fragments) EXPECT_NE(std::string(e.what()).find(f), std::string::npos) << e.what() << "\n  lacks: " << f;
    }
  }
  fs::path dir_;
};
ReadOptions at_rate(double hz) {
  ReadOptions o;
  o.rate_hz = hz;
  return o;
}
}  // namespace

TEST_F(RecordIo, SingleColumnWithExplicitRate) {
  const auto path = write("one.csv", "2.5\n2.25\n-1e-3\n+4\n");
  const auto r = read_record(path, at_rate(100));
  EXPECT_EQ(r.values, (std::vector<double>{2.5, 2.25, -1e-3, 4}));
  EXPECT_EQ(r.rate_hz, 100.0);
  EXPECT_EQ(r.source, path);
  EXPECT_EQ(r.column, "#0");
  EXPECT_FALSE(r.time_s.has_value());
  EXPECT_EQ(r.sha256.size(), 64u);
}

TEST_F(RecordIo, TimeAndValueGiveTheRate) {
  const auto path = write("tv.csv", "time_s,rate\n0,1\n0.01,2\n0.02,3\n0.03,4\n");
  const auto r = read_record(path);
  EXPECT_EQ(r.values, (std::vector<double>{1, 2, 3, 4}));
  EXPECT_NEAR(r.rate_hz, 100.0, 1e-9);
  EXPECT_EQ(r.column, "rate");
  ASSERT_TRUE(r.time_s.has_value());
  EXPECT_EQ(r.time_s->size(), 4u);
}

TEST_F(RecordIo, TwoUnnamedColumnsAreTimeAndValue) {
  const auto r = read_record(write("tv.txt", "0 5\n0.5 6\n1.0 7\n"));
  EXPECT_EQ(r.values, (std::vector<double>{5, 6, 7}));
  EXPECT_NEAR(r.rate_hz, 2.0, 1e-12);
}

TEST_F(RecordIo, DelimitersAreDetected) {
  for (const auto& [name, text] : std::vector<std::pair<std::string, std::string>>{
           {"semi.csv", "a;b;c\n1;2;3\n4;5;6\n"},
           {"comma.csv", "a,b,c\n1,2,3\n4,5,6\n"},
           {"tab.tsv", "a\tb\tc\n1\t2\t3\n4\t5\t6\n"},
           {"space.txt", "a  b c\n 1 2   3\n4 5 6  \n"},
           {"crlf.csv", "a,b,c\r\n1,2,3\r\n4,5,6\r\n"}}) {
    ReadOptions o = at_rate(10);
    o.column = "b";
    const auto r = read_record(write(name, text), o);
    EXPECT_EQ(r.values, (std::vector<double>{2, 5})) << name;
    EXPECT_EQ(r.column, "b");
  }
}

TEST_F(RecordIo, ColumnByIndexOrNameDefaultFirst) {
  const auto path = write("xyz.csv", "# a comment\ngyro_x_dps,gyro_y_dps,gyro_z_dps\n1,2,3\n4,5,6\n");
  EXPECT_EQ(read_record(path, at_rate(1)).values, (std::vector<double>{1, 4}));
  ReadOptions o = at_rate(1);
  o.column = "2";
  EXPECT_EQ(read_record(path, o).values, (std::vector<double>{3, 6}));
  o.column = "GYRO_Y_DPS";  // case-insensitive fallback
  EXPECT_EQ(read_record(path, o).values, (std::vector<double>{2, 5}));
  o.column = "gyro_w";
  expect_error(path, o, {path + ":2", "column", "no column named 'gyro_w'", "gyro_x_dps"});
  o.column = "3";
  expect_error(path, o, {"out of range", "3 columns"});
}

TEST_F(RecordIo, TrailingBlankLinesAllowed) {
  EXPECT_EQ(read_record(write("t.csv", "1\n2\n\n\n"), at_rate(1)).values.size(), 2u);
}

TEST_F(RecordIo, RefusesMissingAndEmptyFiles) {
  expect_error((dir_ / "nope.csv").string(), at_rate(1), {"nope.csv", "file not found"});
  expect_error(write("empty.csv", ""), at_rate(1), {"empty.csv", "empty file"});
  expect_error(write("blank.csv", "\n\n  \n"), at_rate(1), {"empty file"});
  expect_error(write("header_only.csv", "time,rate\n"), {}, {"no data rows"});
}

TEST_F(RecordIo, RefusesNonNumericFieldNamingLineAndColumn) {
  const auto path = write("bad.csv", "time,gyro\n0,1\n1,abc\n2,3\n");
  expect_error(path, {}, {path + ":3", "column 1 'gyro'", "not a number: 'abc'"});
  const auto p2 = write("bad2.csv", "0,1\n1x,2\n");
  expect_error(p2, {}, {p2 + ":2", "column 0", "not a number: '1x'"});
}

TEST_F(RecordIo, RefusesNanAndInf) {
  const auto p1 = write("nan.csv", "1\n2\nnan\n");
  expect_error(p1, at_rate(1), {p1 + ":3", "NaN or Inf"});
  const auto p2 = write("inf.csv", "1\n-inf\n");
  expect_error(p2, at_rate(1), {p2 + ":2", "NaN or Inf"});
  const auto p3 = write("huge.csv", "1\n1e999\n");
  expect_error(p3, at_rate(1), {p3 + ":2", "NaN or Inf"});
}

TEST_F(RecordIo, RefusesNonMonotonicOrIrregularTime) {
  const auto p1 = write("back.csv", "t,v\n0,1\n0.1,1\n0.1,1\n");
  expect_error(p1, {}, {p1 + ":4", "column 0 't'", "increase strictly"});
  const auto p2 = write("gap.csv", "t,v\n0,1\n0.1,1\n0.2,1\n0.4,1\n0.5,1\n");
  expect_error(p2, {}, {p2 + ":5", "irregular sampling"});
  const auto p3 = write("disagree.csv", "t,v\n0,1\n0.1,1\n0.2,1\n");
  expect_error(p3, at_rate(100), {"disagrees", "10 Hz"});
}

TEST_F(RecordIo, RefusesRaggedRowsAndBlankLinesInside) {
  const auto p1 = write("ragged.csv", "a,b\n1,2\n3\n");
  expect_error(p1, at_rate(1), {p1 + ":3", "expected 2 fields", "found 1"});
  const auto p2 = write("gap.csv", "1\n\n2\n");
  expect_error(p2, at_rate(1), {p2 + ":2", "blank line"});
}

TEST_F(RecordIo, RefusesTooFewSamplesAndNoRate) {
  ReadOptions o = at_rate(1);
  o.min_samples = 5;
  expect_error(write("short.csv", "1\n2\n3\n"), o, {"too few samples: 3, need at least 5"});
  expect_error(write("norate.csv", "1\n2\n3\n"), {}, {"no sample rate"});
  expect_error(write("neg.csv", "1\n2\n"), at_rate(-5), {"rate_hz", "positive"});
}

TEST_F(RecordIo, RawFloat32AndFloat64RoundTrip) {
  const std::vector<double> v{2.4899, -1e-7, 3.0, 1.0 / 3.0};
  const auto p64 = (dir_ / "x.f64").string();
  const auto p32 = (dir_ / "x.bin").string();
  write_raw_record(p64, v, RecordFormat::kF64);
  write_raw_record(p32, v, RecordFormat::kF32);
  EXPECT_EQ(fs::file_size(p64), 32u);
  EXPECT_EQ(fs::file_size(p32), 16u);
  EXPECT_EQ(read_record(p64, at_rate(50)).values, v);
  ReadOptions o = at_rate(50);
  o.format = RecordFormat::kF32;
  const auto r32 = read_record(p32, o);
  for (std::size_t i = 0; i < v.size(); ++i) EXPECT_EQ(r32.values[i], static_cast<double>(static_cast<float>(v[i])));
  // Little-endian layout, checked byte by byte: 1.0f is 00 00 80 3f.
  write_raw_record(p32, {1.0}, RecordFormat::kF32);
  std::ifstream in(p32, std::ios::binary);
  unsigned char b[4] = {};
  in.read(reinterpret_cast<char*>(b), 4);
  EXPECT_EQ(b[0], 0x00);
  EXPECT_EQ(b[2], 0x80);
  EXPECT_EQ(b[3], 0x3f);
}

TEST_F(RecordIo, RawRefusesBadSizeNanAndMissingRate) {
  const auto p = write("odd.f64", std::string(12, '\0'));
  expect_error(p, at_rate(1), {"12 bytes", "not a multiple of 8"});
  const auto q = (dir_ / "nan.f64").string();
  write_raw_record(q, {1.0, std::nan("")}, RecordFormat::kF64);
  expect_error(q, at_rate(1), {"sample 1", "NaN or Inf"});
  expect_error(write("ok.f32", std::string(8, '\0')), {}, {"no sample rate", "f32"});
}

TEST_F(RecordIo, Sha256OfFips180Example) {
  EXPECT_EQ(sha256_file(write("abc.txt", "abc")),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

TEST(RecordIoFormat, ParseFormatNames) {
  EXPECT_EQ(parse_record_format("F32"), RecordFormat::kF32);
  EXPECT_EQ(parse_record_format("csv"), RecordFormat::kCsv);
  EXPECT_THROW(parse_record_format("wav"), rig::InputError);
}

TEST(RecordIoRealData, Adis16405StaticRecord) {
  const std::string path = std::string(RIG_SHARED_DIR) + "/data/adis16405-static-100hz.csv";
  if (!fs::exists(path)) GTEST_SKIP() << "real record not present (" << path << "): skipped";
  ReadOptions o;
  o.rate_hz = 100.0;
  o.column = "gyro_z_dps";
  const auto r = read_record(path, o);
  EXPECT_EQ(r.values.size(), 1000000u);
  EXPECT_EQ(r.column, "gyro_z_dps");
  EXPECT_EQ(r.rate_hz, 100.0);
  // The sensor's LSB is 0.05 deg/s: every value is a multiple of it.
  for (std::size_t i = 0; i < 1000; ++i) EXPECT_NEAR(std::remainder(r.values[i], 0.05), 0.0, 1e-9);
}

// ---- the record-reading cases of issue #11 (each failed before the RFC 4180 reader) ----

TEST_F(RecordIo, Utf8ByteOrderMarkIsNotPartOfTheTimeColumnName) {
  // Excel's "CSV UTF-8": with the BOM kept, "time_s" was not recognised and the time column
  // became the signal (a replay then streamed 0, 0.01, 0.02, ...).
  const auto path = write("bom.csv", "\xEF\xBB\xBFtime_s,gyro_x_dps\n0,0.25\n0.01,-0.05\n0.02,0.1\n");
  const auto r = read_record(path);
  EXPECT_EQ(r.values, (std::vector<double>{0.25, -0.05, 0.1}));
  EXPECT_EQ(r.column, "gyro_x_dps");
  EXPECT_EQ(r.time_column, "time_s");
  EXPECT_NEAR(r.rate_hz, 100.0, 1e-9);
}

TEST_F(RecordIo, QuotedHeaderFieldWithDelimiterAndUnit) {
  const auto path = write("quoted.csv", "\"time, s\",\"gyro \"\"x\"\", deg/s\"\n0,1.5\n0.5,2.5\n1.0,3.5\n");
  const auto r = read_record(path);
  EXPECT_EQ(r.values, (std::vector<double>{1.5, 2.5, 3.5}));
  EXPECT_EQ(r.time_column, "time, s");
  EXPECT_EQ(r.time_rule, "name");
  EXPECT_EQ(r.column, "gyro \"x\", deg/s");
  EXPECT_NEAR(r.rate_hz, 2.0, 1e-12);
}

TEST_F(RecordIo, CrOnlyLfAndCrlfLineEnds) {
  for (const auto& [name, eol] : std::vector<std::pair<std::string, std::string>>{{"cr.csv", "\r"}, {"lf.csv", "\n"}, {"crlf.csv", "\r\n"}}) {
    const std::string text = "t,v" + eol + "0,4" + eol + "0.1,5" + eol + "0.2,6" + eol;
    const auto r = read_record(write(name, text));
    EXPECT_EQ(r.values, (std::vector<double>{4, 5, 6})) << name;
    EXPECT_NEAR(r.rate_hz, 10.0, 1e-9) << name;
  }
  // Line numbers count CR-only ends too.
  const auto bad = write("cr_bad.csv", "t,v\r0,4\r0.1,x\r");
  expect_error(bad, {}, {bad + ":3", "column 1 'v'", "not a number: 'x'"});
}

TEST_F(RecordIo, QuotedFieldsHoldLineEndsAndLineNumbersStayTrue) {
  // A note column with a quoted line break; the error after it names the physical line.
  const auto path = write("notes.csv", "t,note,v\n0,\"first\nsecond\",1\n0.1,plain,2\n0.2,\"a, b\",zz\n");
  ReadOptions v;
  v.column = "v";
  expect_error(path, v, {path + ":5", "column 2 'v'", "not a number: 'zz'"});
  const auto ok = write("notes_ok.csv", "t,note,v\n0,\"first\r\nsecond\",1\n0.1,plain,2\n0.2,\"a, b\",3\n");
  EXPECT_EQ(read_record(ok).values, (std::vector<double>{1, 2, 3}));  // default: the first numeric non-time column
  expect_error(write("open.csv", "t,v\n0,\"1\n0.1,2\n"), {}, {"quoted field is not closed"});
}

TEST_F(RecordIo, TimeColumnRecognisedByBeingMonotonic) {
  const auto r = read_record(write("elapsed.csv", "elapsed,gyro\n10.00,1\n10.25,2\n10.50,3\n10.75,4\n"));
  EXPECT_EQ(r.time_column, "elapsed");
  EXPECT_EQ(r.time_rule, "strictly increasing at a regular step");
  EXPECT_EQ(r.values, (std::vector<double>{1, 2, 3, 4}));
  EXPECT_NEAR(r.rate_hz, 4.0, 1e-12);
  // Three unnamed columns, time in the middle.
  const auto r3 = read_record(write("three.txt", "5 0.0 7\n6 0.1 8\n4 0.2 9\n"));
  EXPECT_EQ(r3.time_column, "#1");
  EXPECT_EQ(r3.values, (std::vector<double>{5, 6, 4}));
  // A sample counter is not time, and neither is a column an explicit rate contradicts.
  expect_error(write("counter.csv", "sample,gyro\n0,1\n1,3\n2,2\n"), {}, {"no sample rate", "--rate HZ"});
  const auto c = read_record(write("counter2.txt", "0 1 5\n1 3 6\n2 2 4\n"), at_rate(100));
  EXPECT_FALSE(c.time_s.has_value());
  EXPECT_EQ(c.values, (std::vector<double>{0, 1, 2}));  // column 0: a counter at 1 Hz, not 100
}

TEST_F(RecordIo, NoTimeColumnSaysWhichFlagToAdd) {
  const auto path = write("xyz.csv", "gyro_x_dps,gyro_y_dps\n0.05,0.1\n-0.05,0.15\n0.0,0.1\n");
  expect_error(path, {}, {path, "no sample rate", "no time column", "columns 'gyro_x_dps', 'gyro_y_dps'", "add --rate HZ",
                          "--column NAME"});
}

TEST_F(RecordIo, ColumnsNotNeededAreSkippedButReadAgainWhenTheyAre) {
  // Column a looks like the signal until a text field at the last row; b, skipped meanwhile as
  // neither signal nor time, is then the first numeric column: the file is read again.
  const auto r = read_record(write("late.csv", "a,b\n1,9\n0,8\n2,7\nx,6\n"), at_rate(10));
  EXPECT_EQ(r.column, "b");
  EXPECT_EQ(r.values, (std::vector<double>{9, 8, 7, 6}));
  // Asked for by name, a later column is read whatever the ones before it do.
  ReadOptions o = at_rate(10);
  o.column = "c";
  EXPECT_EQ(read_record(write("c.csv", "a,b,c\n1,9,4\n0,8,5\n2,7,3\n"), o).values, (std::vector<double>{4, 5, 3}));
}
