// `rig c3x encode|decode`, run as a process: exact output lines and exit codes. Expected words
// come from the format definition (SPRU031 5.3.3/5.3.4), not from the command's own output.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <string>

#include "../common/cli_support.hpp"

#ifndef RIG_BINARY
#error "RIG_BINARY (path of the rig executable) must be defined by the build"
#endif

namespace {

struct Result {
  int exit_code = -1;
  std::string out;  // stdout (stderr too when merge_stderr)
};

Result run(const std::string& args, bool merge_stderr = false) {
  const std::string cmd = std::string("'") + RIG_BINARY + "' " + args + (merge_stderr ? " 2>&1" : " 2>/dev/null");
  const auto c = rig::test::run(cmd);
  return {c.code, c.out};
}

}  // namespace

TEST(C3xCli, EncodePrintsOneWordPerValue) {
  // 1.0 = 01.0*2^0; -1.0 = 10.0b*2^-1; 0 = e -128; -2.0 = 10.0b*2^0; 0.5 = 01.0*2^-1;
  // 1.5 = 01.1b*2^0; -1.5 = 10.1b*2^0; most positive; most negative (-2^128)
  const Result r = run("c3x encode 1 -1 0 -2 0.5 1.5 -1.5 3.4028234663852886e38 -3.4028236692093846e38");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_EQ(r.out,
            "0x00000000\n0xFF800000\n0x80000000\n0x00800000\n0xFF000000\n0x00400000\n0x00C00000\n0x7F7FFFFF\n"
            "0x7F800000\n");
}

TEST(C3xCli, EncodeRoundsToNearest) {
  // 1 + 2^-24 + 2^-30 is nearer to 1 + 2^-23 than to 1
  const Result r = run("c3x encode 1.0000000605359673 0.1");
  EXPECT_EQ(r.exit_code, 0);
  // 0.1 = 1.6 * 2^-4: fraction 0.6 * 2^23 = 5033164.8 -> 5033165 = 0x4CCCCD
  EXPECT_EQ(r.out, "0x00000001\n0xFC4CCCCD\n");
}

TEST(C3xCli, DecodePrintsOneValuePerWord) {
  const Result r = run("c3x decode 0x00000000 FF800000 0x7F7FFFFF 0x80000000 0x81000000 0x7F800000 0xFC4CCCCD");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_EQ(r.out, "1\n-1\n3.40282347e+38\n0\n5.87747175e-39\n-3.40282367e+38\n0.100000001\n");
}

TEST(C3xCli, ExtendedWordsCarryTheExponentByteThenTheMantissa) {
  Result r = run("c3x encode --extended 1 -1 0 1.0000000004656613");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_EQ(r.out, "0x0000000000\n0xFF80000000\n0x8000000000\n0x0000000001\n");
  r = run("c3x decode --extended 0x0000000001 0xFF80000000 0x7F80000000");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_EQ(r.out, "1.0000000005\n-1\n-3.4028236692e+38\n");
}

TEST(C3xCli, BadInputIsRefusedWithExitCode2) {
  const char* cases[] = {
      "c3x encode abc",        "c3x encode 1.5x",       "c3x encode nan",      "c3x encode inf",
      "c3x encode 1e39",       "c3x encode -1e39",      "c3x encode 1e-40",    "c3x encode 1e999",
      "c3x decode xyz",        "c3x decode 0x",         "c3x decode 123456789", "c3x decode 0x12G45678",
      "c3x decode --extended 0x12345678901",            "c3x encode",          "c3x decode",
  };
  for (const char* args : cases) {
    const Result r = run(args, true);
    EXPECT_EQ(r.exit_code, 2) << args;
    EXPECT_EQ(r.out.rfind("rig: error: c3x ", 0), 0u) << args << " -> " << r.out;
  }
}

TEST(C3xCli, ErrorMessagesSayWhatHappened) {
  EXPECT_EQ(run("c3x encode 1e39", true).out,
            "rig: error: c3x encode: '1e39': out of the C3x range (most positive 3.40282347e+38, most negative "
            "-3.40282367e+38); refused, not saturated\n");
  EXPECT_EQ(run("c3x decode 123456789", true).out,
            "rig: error: c3x decode: '123456789': too many hex digits (at most 8)\n");
  EXPECT_EQ(run("c3x encode nan", true).out,
            "rig: error: c3x encode: 'nan': NaN and infinities have no C3x encoding (refused, not saturated)\n");
  // nothing is printed for the good values before a bad one
  const Result r = run("c3x encode 1 bad");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.out, "");
}
