// #12 items 6, 7, 8, 10 and 11 through the real binary: numbers that would wrap, inputs without a
// bound, values the board cannot hold, replay paths and their content in errors, unclear errors.
// Each test says what the rig before this work did.
#include <fcntl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "../common/rate_waiver.hpp"

// GCC says __SANITIZE_ADDRESS__, clang __has_feature(address_sanitizer).
#if defined(__SANITIZE_ADDRESS__)
#define RIG_UNDER_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define RIG_UNDER_ASAN 1
#endif
#endif
#ifndef RIG_UNDER_ASAN
#define RIG_UNDER_ASAN 0
#endif

using namespace robust;

namespace {

// tiny_scenario with `line` added to its [link] table (created) or [source] table.
std::string with_link(const std::string& line) { return tiny_scenario() + "[link]\n" + line + "\n"; }

void expect_check_fails(const Workdir& d, const std::string& text, const std::string& where, const std::string& why) {
  d.write("s.toml", text);
  const Cmd c = d.rig("scenario check s.toml");
  EXPECT_EQ(c.code, 2) << text << "\n" << c.all();
  EXPECT_NE(c.err.find(where), std::string::npos) << c.err;
  EXPECT_NE(c.err.find(why), std::string::npos) << c.err;
}

// A replay CSV of n samples at 100 Hz: a small deterministic wobble around 2.49.
std::string replay_csv(std::size_t n, std::size_t odd_index = static_cast<std::size_t>(-1), const char* odd = "") {
  std::string t = "time_s,rate\n";
  for (std::size_t i = 0; i < n; ++i)
    t += std::to_string(i * 0.01) + "," +
         (i == odd_index ? std::string(odd) : std::to_string(2.49 + 1e-3 * static_cast<double>((i * 7919) % 13) / 13.0)) +
         "\n";
  return t;
}

std::string replay_scenario(const std::string& file_line) {
  return "name = \"replayed\"\n[source]\nkind = \"replay\"\n" + file_line +
         "\n[filter]\nform = \"paper\"\nmodel = \"paper\"\nq = \"model\"\nr_over_q = 100.0\n"
         "[acceptance]\n" + test_common::with_rate_waiver("variance_reduction_min = 0.5\n");
}

}  // namespace

// ---- item 6: numbers wrap silently ----

TEST(Numbers, ScenarioIntegersAreCheckedForTheirRealType) {
  // Before: window = 4294967297 ran with window 1, timeout_ms = 2147483648 became negative, baud
  // 2^32 was accepted.
  Workdir d;
  expect_check_fails(d, with_link("window = 4294967297"), "s.toml:18: link.window", "must be 1 to 16, got 4294967297");
  expect_check_fails(d, with_link("batch = 4294967424"), "link.batch", "must be 1 to 128");
  expect_check_fails(d, with_link("timeout_ms = 2147483648"), "link.timeout_ms", "must be 1 to 600000, got 2147483648");
  expect_check_fails(d, with_link("baud = 4294967296"), "link.baud", "must be 0 to 12000000, got 4294967296");
  expect_check_fails(d, with_link("baud = 20"), "link.baud", "must be 0 (unpaced) or 50 to 12000000");
  expect_check_fails(d, with_link("run_timeout_s = 4294968"), "link.run_timeout_s", "must be 0 to 2000000");
  expect_check_fails(d, with_link("[link.faults]\nstall_at_frame = 10\nstall_ms = 4294967297"), "link.faults.stall_ms",
                     "must be 0 to 600000");
  expect_check_fails(d, tiny_scenario() + "[calibration]\nsamples = 4294967297\n", "calibration.samples",
                     "must be 1 to 20000000");
}

TEST(Numbers, ScenarioFloatsAreFiniteAndPositiveWhereTheyMustBe) {
  Workdir d;
  for (const char* rate : {"nan", "inf", "0.0", "-5.0", "1e300"}) {
    std::string t = tiny_scenario();
    t.replace(t.find("rate_hz = 100.0"), 15, std::string("rate_hz = ") + rate);
    expect_check_fails(d, t, "source.rate_hz", "");
  }
}

TEST(Numbers, ColumnAndPortNumbersBeyondTheirTypesAreRefusedByName) {
  // Before: --column 99999999999999999999999 failed with "stoul"; the port case already held.
  Workdir d;
  d.write("rec.csv", replay_csv(300));
  for (const std::string cmd : {"analyze rec.csv", "allan rec.csv"}) {
    const Cmd c = d.rig(cmd + " --column 99999999999999999999999");
    EXPECT_EQ(c.code, 2) << c.all();
    EXPECT_NE(c.err.find("--column: column index 99999999999999999999999 is out of range"), std::string::npos) << c.err;
    EXPECT_EQ(c.err.find("stoul"), std::string::npos) << c.err;
  }
  d.write("tiny.toml", tiny_scenario());
  const Cmd port = d.rig("run tiny.toml --db v.sqlite --port tcp://127.0.0.1:99999");
  EXPECT_EQ(port.code, 2) << port.all();
  EXPECT_NE(port.all().find("\"99999\" is not a TCP port number (1 to 65535)"), std::string::npos) << port.all();
}

TEST(Numbers, FlagsAreDecimalAndInRangeNotWrapped) {
  // Before (CLI11 2.1): --samples -1 became 18446744073709551615, --seed -1 was accepted as
  // 2^64 - 1, --samples 0x10 read as 16, --rate inf and --bins -1 went through.
  Workdir d;
  struct Case {
    std::string args, flag;
  };
  for (const Case& c : {Case{"synth --samples -1 --out x.csv", "--samples"}, Case{"synth --samples 0x10 --out x.csv", "--samples"},
                        Case{"synth --samples 10 --seed -1 --out x.csv", "--seed"},
                        Case{"synth --samples 10 --seed 99999999999999999999 --out x.csv", "--seed"},
                        Case{"synth --samples 10 --rate inf --out x.csv", "--rate"},
                        Case{"synth --samples 10 --noise nan --out x.csv", "--noise"},
                        Case{"synth --samples 100000000000 --out x.csv", "--samples"},
                        Case{"analyze x.csv --bins -1", "--bins"}, Case{"analyze x.csv --alpha 1.5", "--alpha"},
                        Case{"allan x.csv --rate nan", "--rate"}}) {
    const Cmd r = d.rig(c.args);
    EXPECT_EQ(r.code, 2) << c.args << "\n" << r.all();
    EXPECT_NE(r.err.find(c.flag), std::string::npos) << c.args << "\n" << r.err;
  }
  EXPECT_FALSE(fs::exists(d.file("x.csv")));
}

// ---- item 7: inputs are bounded ----

TEST(Limits, ADeviceOrAnOversizedRecordIsRefusedBeforeItIsRead) {
  // Before: `rig analyze /dev/zero --format f64 --rate 100` grew to 3.9 GB in 60 s and a 2 GB
  // sparse file to 4.2 GB. The shell bounds the old behaviour (2 GB of address space, 20 s).
  Workdir d;
#if RIG_UNDER_ASAN
  // ASan reserves terabytes of shadow address space at start-up: no `ulimit -v` under it. The
  // time bound stays, and so does every assertion on the refusal.
  const std::string bound = "timeout 20 ";
#else
  const std::string bound = "ulimit -v 2000000; timeout 20 ";
#endif
  const Cmd zero = d.rig("analyze /dev/zero --format f64 --rate 100", bound);
  EXPECT_EQ(zero.code, 2) << zero.all();
  EXPECT_NE(zero.err.find("/dev/zero: not a regular file"), std::string::npos) << zero.err;
  ASSERT_EQ(d.sh("truncate -s 2G sparse.f64").code, 0);
  const Cmd sparse = d.rig("analyze sparse.f64 --format f64 --rate 100", bound);
  EXPECT_EQ(sparse.code, 2) << sparse.all();
  EXPECT_NE(sparse.err.find("2147483648 bytes: more than the record file limit of 1073741824 bytes"), std::string::npos)
      << sparse.err;
  d.write("s.toml", replay_scenario("file = \"sparse.f64\"\nformat = \"f64\"\nrate_hz = 100.0"));
  const Cmd check = d.rig("scenario check s.toml", bound);
  EXPECT_EQ(check.code, 2) << check.all();
  EXPECT_NE(check.err.find("source.file"), std::string::npos) << check.err;
}

TEST(Limits, SamplesBeyondTheRunCapFailScenarioCheck) {
  // Before: samples = 1000000000000000 passed `rig scenario check` and `rig run` died of bad_alloc.
  Workdir d;
  std::string t = tiny_scenario();
  t.replace(t.find("samples = 2000"), 14, "samples = 1000000000000000");
  expect_check_fails(d, t, "source.samples", "must be 100 to 20000000, got 1000000000000000");
}

// Peak resident memory (KiB) of `rig ARGS` run in `d`, from wait4's rusage.
long peak_rss_kib(const Workdir& d, const std::vector<std::string>& args) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    if (::chdir(d.path().c_str()) != 0) ::_exit(126);
    const int null = ::open("/dev/null", O_WRONLY);
    ::dup2(null, 1);
    ::dup2(null, 2);
    std::vector<std::string> all{rig_exe()};
    all.insert(all.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& a : all) argv.push_back(a.data());
    argv.push_back(nullptr);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  int status = 0;
  struct rusage ru {};
  ::wait4(pid, &status, 0, &ru);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) <= 1) << "status " << status;
  return ru.ru_maxrss;
}

TEST(Limits, ALongRunHoldsEachSampleInUnder40Bytes) {
  // Before: a run held its samples as doubles and as words several times over, about 68 bytes
  // per sample at its peak (a 1e7-sample soak peaked at 676 MB; docs/performance.md "Memory").
#if RIG_UNDER_ASAN
  GTEST_SKIP() << "AddressSanitizer's shadow memory and quarantine make resident memory no measure of the rig's";
#endif
  Workdir d;
  for (const char* n : {"20000", "1000000"}) {
    std::string t = tiny_scenario(std::string("soak-") + n);
    t.replace(t.find("samples = 2000"), 14, std::string("samples = ") + n);
    d.write(std::string("s") + n + ".toml", t);
  }
  const std::vector<std::string> common{"--db", "v.sqlite", "--emulator", RIG_EMULATOR};
  auto args = [&](const std::string& n) {
    std::vector<std::string> a{"run", "s" + n + ".toml"};
    a.insert(a.end(), common.begin(), common.end());
    return a;
  };
  const long small = peak_rss_kib(d, args("20000")), large = peak_rss_kib(d, args("1000000"));
  const double bytes_per_sample = 1024.0 * static_cast<double>(large - small) / (1000000 - 20000);
  std::printf("peak RSS %ld KiB at 2e4 samples, %ld KiB at 1e6: %.1f bytes per sample\n", small, large, bytes_per_sample);
  EXPECT_LT(bytes_per_sample, 40.0);
}

// ---- item 8: values the board cannot hold ----

TEST(BoardRange, AReplaySampleBeyondC3xSinglePrecisionIsRefusedWithItsIndex) {
  // Before: 1e39 was saturated to 3.4e38, the stored raw stream was not the input, the run passed.
  Workdir d;
  d.write("rec.csv", replay_csv(3000, 1234, "1e39"));
  d.write("s.toml", replay_scenario("file = \"rec.csv\""));
  const Cmd c = d.rig("run s.toml --db v.sqlite --json" + emulator_flag());
  EXPECT_EQ(c.code, 2) << c.all();
  EXPECT_NE(c.err.find("sample 1234 is 1e+39 deg/s: outside the range of the board's C3x single precision"),
            std::string::npos) << c.err;
  const auto doc = nlohmann::json::parse(d.rig("runs --db v.sqlite --json").out);
  ASSERT_EQ(doc["runs"].size(), 1u);
  EXPECT_EQ(doc["runs"][0]["status"], "aborted");
  EXPECT_EQ(doc["runs"][0]["failed_phase"], "source");
}

TEST(BoardRange, AllanOverflowAndUnderflowAreErrorsNotInfOrZero) {
  // Before: `rig allan` printed inf (or 0) and exited 0.
  Workdir d;
  std::string big = "time_s,rate\n", tiny = big;
  for (int i = 0; i < 400; ++i) {
    big += std::to_string(i * 0.01) + "," + (i % 3 ? "1e200" : "-1e200") + "\n";
    tiny += std::to_string(i * 0.01) + "," + (i % 3 ? "1e-200" : "-1e-200") + "\n";
  }
  d.write("big.csv", big);
  d.write("tiny.csv", tiny);
  const Cmd over = d.rig("allan big.csv");
  EXPECT_EQ(over.code, 2) << over.all();
  EXPECT_NE(over.err.find("would overflow double precision"), std::string::npos) << over.err;
  const Cmd under = d.rig("allan tiny.csv --json");
  EXPECT_EQ(under.code, 2) << under.all();
  EXPECT_NE(under.err.find("would underflow double precision"), std::string::npos) << under.err;
  d.write("ok.csv", replay_csv(400));
  EXPECT_EQ(d.rig("allan ok.csv").code, 0);
}

// ---- item 10: replay paths ----

TEST(ReplayPaths, AMissingReplayFileFailsScenarioCheckAtItsKey) {
  // Before: `rig scenario check` said "ok" and the run failed later.
  Workdir d;
  d.write("s.toml", replay_scenario("file = \"nowhere.csv\""));
  const Cmd c = d.rig("scenario check s.toml");
  EXPECT_EQ(c.code, 2) << c.all();
  EXPECT_NE(c.err.find("s.toml:4: source.file: nowhere.csv: file not found"), std::string::npos) << c.err;
}

TEST(ReplayPaths, AReplayFileResolvesAgainstTheScenariosFolder) {
  Workdir d;
  fs::create_directories(d.path() / "bench" / "records");
  d.write("bench/records/rec.csv", replay_csv(3000));
  d.write("bench/s.toml", replay_scenario("file = \"records/rec.csv\""));
  fs::create_directories(d.path() / "elsewhere");
  const Cmd c = d.sh("cd elsewhere && " + quote(rig_exe()) + " scenario check ../bench/s.toml");
  EXPECT_EQ(c.code, 0) << c.all();
  d.write("s2.toml", replay_scenario("file = \"$SHARED/records/rec.csv\""));
  EXPECT_EQ(d.rig("scenario check s2.toml --shared bench").code, 0);
}

TEST(ReplayPaths, ErrorsQuoteOnlyAShortEscapedExcerptOfTheFile) {
  // Before: file = "../../../../etc/passwd" put that file's lines whole into the error, the stored
  // reason and the JUnit file.
  Workdir d;
  d.write("secret.txt",
          "root:x:0:0:TOKEN-abcdefghijklmnopqrstuvwxyz0123456789:/root:/bin/bash\n"
          "daemon:x:1:1:SECRET-zyxwvutsrqponmlkjihgfedcba9876543210:/usr/sbin:/usr/sbin/nologin\n");
  d.write("s.toml", replay_scenario("file = \"secret.txt\"\nrate_hz = 100.0"));
  const Cmd c = d.rig("run s.toml --db v.sqlite --junit j.xml" + emulator_flag());
  EXPECT_EQ(c.code, 2) << c.all();
  const std::string stored = d.rig("runs --db v.sqlite --json").out;
  const std::string junit = slurp(d.file("j.xml"));
  for (const std::string& where : {c.all(), stored, junit}) {
    EXPECT_EQ(where.find("abcdefghijklmnopqrstuvwxyz"), std::string::npos) << where;
    EXPECT_EQ(where.find("zyxwvutsrqponmlkjihgfedcba"), std::string::npos) << where;
    EXPECT_EQ(where.find("/usr/sbin/nologin"), std::string::npos) << where;
  }
  EXPECT_NE(c.all().find("secret.txt:2"), std::string::npos) << "the error still names the file and line: " << c.all();
  EXPECT_NE(c.all().find("...' ("), std::string::npos) << c.all();
}

// ---- item 11: unclear errors ----

TEST(Errors, AnInvalidSinceDateIsRefusedNotAnEmptyList) {
  // Before: `rig runs --since 2026-13-45` printed "no runs" and exited 0.
  Workdir d;
  make_database(d);
  for (const std::string since : {"2026-13-45", "2026-02-30", "2026-04-31", "2026-01-01T24:00", "2025-02-29"}) {
    for (const std::string cmd : {"runs --db v.sqlite", "report --trend --db v.sqlite --out t.html"}) {
      const Cmd c = d.rig(cmd + " --since " + since);
      EXPECT_EQ(c.code, 2) << cmd << " " << since << "\n" << c.all();
      EXPECT_NE(c.err.find("--since: " + since), std::string::npos) << c.err;
    }
  }
  EXPECT_FALSE(fs::exists(d.file("t.html")));
  const Cmd leap = d.rig("runs --db v.sqlite --since 2024-02-29 --json");
  EXPECT_EQ(leap.code, 0) << leap.all();
  EXPECT_EQ(nlohmann::json::parse(leap.out)["runs"].size(), 1u);
  // The run's own minute with a trailing Z: it started within that minute, so it is listed (a
  // plain text comparison put "...T10:00Z" after "...T10:00:07.123Z").
  const std::string started = nlohmann::json::parse(leap.out)["runs"][0]["started_at"];
  const Cmd zulu = d.rig("runs --db v.sqlite --json --since " + started.substr(0, 16) + "Z");
  ASSERT_EQ(zulu.code, 0) << zulu.all();
  EXPECT_EQ(nlohmann::json::parse(zulu.out)["runs"].size(), 1u) << started;
}

TEST(Errors, AnErrorBeforeTheStreamSaysNoSampleWasStreamed) {
  // Before: "ERROR  tiny  run 1  (2000 samples, ...)" for a run whose board never answered.
  Workdir d;
  d.write("tiny.toml", tiny_scenario());
  const Cmd c = d.rig("run tiny.toml --db v.sqlite --port tcp://127.0.0.1:1");
  EXPECT_EQ(c.code, 3) << c.all();  // infrastructure: nothing listens there
  EXPECT_NE(c.out.find("(0 of 2000 samples streamed"), std::string::npos) << c.out;
  d.write("ok.toml", tiny_scenario("ok"));
  const Cmd ok = d.rig("run ok.toml --db v.sqlite" + emulator_flag());
  EXPECT_NE(ok.out.find("(2000 samples,"), std::string::npos) << ok.out;
}
