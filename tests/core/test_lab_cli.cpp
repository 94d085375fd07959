// `rig run` as a lab and its CI use it (issue #13 items 4-6, 8-11; #12 item 9): exit codes,
// JUnit checked against our XSD by xmllint, interrupts by real signals to the real process,
// identity, the lab configuration, selecting runs. The real binary, the real emulator process,
// a real SQLite file; scenarios are small and written to a temp folder.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "../common/cli_support.hpp"
#include "../common/shared_record.hpp"
#include "drivers/port_lock.hpp"
#include "rig/db/results_db.hpp"
#include "../common/rate_waiver.hpp"

namespace fs = std::filesystem;

namespace {

using rig::test::Cmd;
using rig::test::run;
using rig::test::slurp;

std::size_t count_of(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (auto pos = text.find(what); pos != std::string::npos; pos = text.find(what, pos + 1)) ++n;
  return n;
}

const fs::path kXsd = fs::path(RIG_SOURCE_DIR) / "tests/lab/junit/rig-junit.xsd";
const char* kXmllint = "/usr/bin/xmllint";

// xmllint's verdict on `file` against our JUnit XSD: "" when valid, else its message.
std::string junit_schema_errors(const fs::path& file) {
  Cmd c = run(fmt::format("{} --noout --schema {} {} 2>&1", kXmllint, kXsd.string(), file.string()));
  return c.code == 0 ? std::string() : c.out;
}

class LabCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / fs::path("rig-lab-test-" + std::to_string(::getpid()) + "-" +
                                                 ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    db_ = (dir_ / "r.sqlite").string();
  }
  void TearDown() override { fs::remove_all(dir_); }

  // A scenario; `where` is a folder below dir_ (created).
  fs::path scenario(const std::string& name, const std::string& acceptance, int samples = 4000,
                    const std::string& link = "", const std::string& where = "", const std::string& extra = "") {
    fs::path folder = dir_ / where;
    fs::create_directories(folder);
    fs::path p = folder / (name + ".toml");
    std::ofstream(p) << "name = \"" << name << "\"\n[source]\nkind = \"synth\"\nmodel = \"paper\"\nsamples = " << samples
                     << "\nseed = 42\nbias = 2.4899\n" << extra << "[filter]\nform = \"paper\"\nmodel = \"fit\"\n"
                     << "r_over_q = 100.0\n[link]\n" << link << "\n[acceptance]\n" << test_common::with_rate_waiver(acceptance) << "\n";
    return p;
  }
  fs::path passing(const std::string& name, const std::string& where = "") {
    return scenario(name, "variance_reduction_min = 10.0\nmean_shift_max = 5e-5\n", 4000, "", where);
  }
  fs::path failing(const std::string& name, const std::string& where = "") {
    return scenario(name, "variance_reduction_min = 1.0e9\nmean_shift_max = 5e-5\n", 4000, "", where);
  }
  fs::path invalid(const std::string& name, const std::string& where = "") {
    fs::path folder = dir_ / where;
    fs::create_directories(folder);
    fs::path p = folder / (name + ".toml");
    std::ofstream(p) << "name = \"" << name << "\"\n[source]\nkind = \"synth\"\nsamples = 1000\nseed = 1\nbais = 2.0\n";
    return p;
  }
  // rig with the test's emulator and no lab configuration of the machine's.
  std::string rig(const std::string& args) const {
    return fmt::format("RIG_CONFIG= XDG_CONFIG_HOME={} RIG_DB= RIG_PORT= {} {} --emulator {}", dir_.string(), RIG_BINARY,
                       args, RIG_EMULATOR);
  }
  std::string rig_plain(const std::string& args) const {
    return fmt::format("RIG_CONFIG= XDG_CONFIG_HOME={} RIG_DB= RIG_PORT= {} {}", dir_.string(), RIG_BINARY, args);
  }
  nlohmann::json runs_json(const std::string& extra = "") const {
    Cmd c = run(rig_plain("runs --db " + db_ + " --json " + extra));
    return c.code == 0 ? nlohmann::json::parse(c.out) : nlohmann::json();
  }

  fs::path dir_;
  std::string db_;
};

}  // namespace

// ---- exit codes (#13 item 5) ----

TEST_F(LabCli, ExitCodesZeroOneTwoThreeThroughTheRealBinary) {
  const auto ok = passing("ok"), bad = failing("bad"), broken = invalid("broken");
  EXPECT_EQ(run(rig("run " + ok.string() + " --db " + db_ + " >/dev/null 2>&1")).code, 0);
  EXPECT_EQ(run(rig("run " + bad.string() + " --db " + db_ + " >/dev/null 2>&1")).code, 1);
  // 2: usage and bad input
  Cmd r = run(rig("run " + broken.string() + " --db " + db_ + " 2>&1"));
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_EQ(run(rig("run " + ok.string() + " --no-such-flag 2>/dev/null")).code, 2);
  EXPECT_EQ(run(rig("run " + ok.string() + " --db " + (dir_ / "no/such/folder/r.sqlite").string() + " 2>/dev/null")).code, 2);
  r = run(rig("run " + ok.string() + " --jobs 2 --port tcp://127.0.0.1:9 --db " + db_ + " 2>&1"));
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("--jobs 2 with one fixed port would drive one board from 2 runs at once"), std::string::npos) << r.out;
  EXPECT_EQ(run(rig("run " + ok.string() + " --jobs 2 --port emulator --db " + db_ + " >/dev/null 2>&1")).code, 0)
      << "each job spawns its own emulator: not one fixed board";
  // 3: infrastructure. A device that is not there, an emulator that cannot start, a port another
  // rig holds (this test process holds the lock; the child reports our PID).
  r = run(rig("run " + ok.string() + " --db " + db_ + " --port pty:/dev/does-not-exist 2>&1"));
  EXPECT_EQ(r.code, 3) << r.out;
  r = run(fmt::format("{} run {} --db {} --emulator {} 2>&1", RIG_BINARY, ok.string(), db_, (dir_ / "no-emu").string()));
  EXPECT_EQ(r.code, 3) << r.out;
  ::setenv("RIG_LOCK_DIR", dir_.c_str(), 1);
  auto lock = drivers::PortLock::acquire(drivers::network_lock_key("127.0.0.1", "9"), "tcp://127.0.0.1:9");
  ASSERT_TRUE(lock) << lock.error().message;
  r = run(rig("run " + ok.string() + " --db " + db_ + " --port tcp://127.0.0.1:9 2>&1"));
  ::unsetenv("RIG_LOCK_DIR");
  EXPECT_EQ(r.code, 3) << r.out;
  EXPECT_NE(r.out.find(fmt::format("busy, held by PID {}", ::getpid())), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("error: infrastructure (error kind busy)"), std::string::npos) << r.out;
  // Several scenarios: 2 before 3 before 1.
  EXPECT_EQ(run(rig("run " + bad.string() + " " + broken.string() + " --db " + db_ + " >/dev/null 2>&1")).code, 2);
  EXPECT_EQ(run(rig("run " + bad.string() + " " + ok.string() + " --db " + db_ +
                    " --port pty:/dev/does-not-exist >/dev/null 2>&1")).code, 3);
  // Stored: the failed phase and the drivers' ErrorKind the code was mapped from.
  const auto doc = runs_json();
  std::set<std::string> kinds;
  for (const auto& run : doc["runs"])
    if (run["status"] == "aborted") kinds.insert(run["error_kind"].is_null() ? "-" : run["error_kind"].get<std::string>());
  EXPECT_TRUE(kinds.count("not_found")) << doc.dump();
  EXPECT_TRUE(kinds.count("busy")) << doc.dump();
}

TEST_F(LabCli, EveryHelpStatesTheExitCodes) {
  for (const char* command : {"", "run", "runs", "show", "export", "report", "scenario", "config", "analyze", "ports"}) {
    Cmd c = run(rig_plain(fmt::format("{} --help", command)));
    EXPECT_EQ(c.code, 0) << command;
    EXPECT_NE(c.out.find("3 infrastructure"), std::string::npos) << "rig " << command << " --help:\n" << c.out;
    EXPECT_NE(c.out.find("130/143"), std::string::npos) << command;
  }
  Cmd emu = run(std::string(RIG_EMULATOR) + " --help");
  EXPECT_EQ(emu.code, 0);
  EXPECT_NE(emu.out.find("Exit codes: 0"), std::string::npos) << emu.out;
  EXPECT_NE(emu.out.find("3 --die-after-samples"), std::string::npos) << emu.out;
}

// ---- JUnit (#13 item 6) ----

TEST_F(LabCli, JUnitHasATestcasePerCriterionAnErrorForAnInvalidFileAndValidatesAgainstTheXsd) {
  if (!fs::exists(kXmllint)) GTEST_SKIP() << "no " << kXmllint << " (Debian libxml2-utils; scripts/setup.sh installs it)";
  passing("alpha", "set");
  failing("beta", "set");
  invalid("gamma", "set");
  const fs::path xml = dir_ / "out" / "junit.xml";
  fs::create_directories(xml.parent_path());
  const auto t0 = std::chrono::steady_clock::now();
  Cmd r = run(rig(fmt::format("run {} --jobs 2 --db {} --junit {} --dut SN-7 --station bench-3 2>&1",
                              (dir_ / "set").string(), db_, xml.string())));
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(r.code, 2) << "an invalid file is bad input, and the rest still ran:\n" << r.out;
  EXPECT_NE(r.out.find("PASSED  alpha"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("FAILED  beta"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("gamma.toml:6: source.bais: unknown key"), std::string::npos) << r.out;
  const std::string x = slurp(xml);
  EXPECT_EQ(junit_schema_errors(xml), "") << x;
  // One testcase per criterion, classname = scenario; the failure says value, limit and unit.
  EXPECT_NE(x.find("<testcase classname=\"alpha\" name=\"variance_reduction\""), std::string::npos) << x;
  EXPECT_NE(x.find("<testcase classname=\"alpha\" name=\"mean_shift_abs\""), std::string::npos) << x;
  std::smatch m;
  ASSERT_TRUE(std::regex_search(x, m, std::regex("<testcase classname=\"beta\" name=\"variance_reduction\" time=\"[0-9.]+\">\n"
                                                 "      <failure type=\"acceptance\" message=\"variance_reduction = "
                                                 "([0-9.]+), limit &gt;= 1e\\+09 \\(dimensionless\\): fail\">")))
      << x;
  EXPECT_GT(std::stod(m[1]), 10.0);
  EXPECT_NE(x.find("mean_shift_abs = "), std::string::npos);
  EXPECT_NE(x.find(" deg/s, limit &lt;= 5e-05 deg/s: pass"), std::string::npos) << x;
  EXPECT_NE(x.find("<testcase classname=\"gamma\" name=\"run\" time=\"0.000\">\n      <error type=\"input\" message=\""),
            std::string::npos)
      << x;
  EXPECT_EQ(count_of(x, "<testcase "), 5u);
  EXPECT_NE(x.find("tests=\"5\" failures=\"1\" errors=\"1\" skipped=\"0\""), std::string::npos) << x;
  EXPECT_NE(x.find("<property name=\"dut\" value=\"SN-7\"/>"), std::string::npos);
  EXPECT_NE(x.find("<property name=\"station\" value=\"bench-3\"/>"), std::string::npos);
  EXPECT_NE(x.find("hostname=\"" + rig::db::this_host() + "\""), std::string::npos);
  EXPECT_TRUE(std::regex_search(x, std::regex("timestamp=\"20[0-9]{2}-[0-9]{2}-[0-9]{2}T[0-9]{2}:[0-9]{2}:[0-9]{2}Z\"")));
  // The suite's time is the wall time of the whole command, never more.
  ASSERT_TRUE(std::regex_search(x, m, std::regex("<testsuite name=\"rig\"[^>]* time=\"([0-9.]+)\"")));
  EXPECT_LE(std::stod(m[1]), wall);
  // <system-out> holds the verdict tables.
  EXPECT_NE(x.find("<system-out>\nPASSED  alpha"), std::string::npos) << x;
  EXPECT_NE(x.find("criterion                          value"), std::string::npos);
  // Nothing but the file itself in its folder: it is written through a temp file and renamed.
  EXPECT_EQ(std::distance(fs::directory_iterator(xml.parent_path()), fs::directory_iterator()), 1);
}

TEST_F(LabCli, JUnitNamesBadBytesAndMarkupWithoutBreakingTheXml) {
  if (!fs::exists(kXmllint)) GTEST_SKIP() << "no " << kXmllint;
  // An invalid file's testcase is named after the file: markup and a byte that is no UTF-8.
  const fs::path p = dir_ / "we<ird&\xff.toml";
  std::ofstream(p) << "name = \"w\"\n[source]\nkind = \"synth\"\nsamples = 1000\n[acceptance]\nvariance_reduction_min = \"x\"\n";
  const fs::path xml = dir_ / "j.xml";
  EXPECT_EQ(run(rig(fmt::format("run '{}' --db {} --junit {} >/dev/null 2>&1", p.string(), db_, xml.string()))).code, 2);
  const std::string x = slurp(xml);
  EXPECT_EQ(junit_schema_errors(xml), "") << x;
  EXPECT_NE(x.find("classname=\"we&lt;ird&amp;\xEF\xBF\xBD\""), std::string::npos) << x;
}

// ---- interrupted runs (#12 item 9) ----

namespace {

// A rig process whose stderr is read as it comes, so a test can signal it at a given moment.
class Child {
 public:
  explicit Child(const std::string& command) {
    int err[2];
    if (::pipe(err) != 0) return;
    pid_ = ::fork();
    if (pid_ == 0) {
      ::dup2(err[1], STDERR_FILENO);
      ::close(err[0]);
      ::close(err[1]);
      ::execl("/bin/sh", "sh", "-c", ("exec env " + command).c_str(), static_cast<char*>(nullptr));
      ::_exit(127);
    }
    ::close(err[1]);
    fd_ = err[0];
  }
  ~Child() {
    if (pid_ > 0 && !reaped_) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
    if (fd_ >= 0) ::close(fd_);
  }
  // Reads stderr until `marker` appears (true) or EOF / the deadline (false).
  bool wait_for(const std::string& marker, std::chrono::seconds limit = std::chrono::seconds(60)) {
    const auto deadline = std::chrono::steady_clock::now() + limit;
    while (err_.find(marker) == std::string::npos) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0) return false;
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, static_cast<int>(left.count())) <= 0) continue;
      char buf[4096];
      const ssize_t n = ::read(fd_, buf, sizeof buf);
      if (n <= 0) return false;
      err_.append(buf, static_cast<std::size_t>(n));
    }
    return true;
  }
  // The child processes (the emulator) right now.
  std::vector<pid_t> children() const {
    std::vector<pid_t> out;
    std::error_code ec;
    for (const auto& task : fs::directory_iterator(fmt::format("/proc/{}/task", pid_), ec)) {
      std::ifstream f(task.path() / "children");
      for (pid_t c; f >> c;) out.push_back(c);
    }
    return out;
  }
  // Drains stderr and waits; the exit code, or -N for a death by signal N (the rig must exit, not die).
  int finish() {
    char buf[4096];
    for (ssize_t n; (n = ::read(fd_, buf, sizeof buf)) > 0;) err_.append(buf, static_cast<std::size_t>(n));
    int st = 0;
    ::waitpid(pid_, &st, 0);
    reaped_ = true;
    return WIFEXITED(st) ? WEXITSTATUS(st) : -WTERMSIG(st);
  }
  pid_t pid() const { return pid_; }
  const std::string& err() const { return err_; }

 private:
  pid_t pid_ = -1;
  int fd_ = -1;
  bool reaped_ = false;
  std::string err_;
};

}  // namespace

TEST_F(LabCli, SigtermDuringTheStreamRecordsTheRunAbortedStopsTheEmulatorAndLeavesValidJUnit) {
  passing("first");
  scenario("second", "variance_reduction_min = 10.0\n", 20000, "baud = 115200");  // paced: ~7 s of stream
  const fs::path xml = dir_ / "j.xml";
  Child rig_process(rig(fmt::format("--log-level info run {} {} --db {} --junit {} >/dev/null", (dir_ / "first.toml").string(),
                                    (dir_ / "second.toml").string(), db_, xml.string())));
  ASSERT_TRUE(rig_process.wait_for("second: phase stream")) << rig_process.err();
  // Valid after every finished scenario: the first one is in it already.
  EXPECT_NE(slurp(xml).find("<testcase classname=\"first\" name=\"variance_reduction\""), std::string::npos);
  if (fs::exists(kXmllint)) {
    EXPECT_EQ(junit_schema_errors(xml), "") << slurp(xml);
  }
  const auto emulators = rig_process.children();
  ASSERT_EQ(emulators.size(), 1u) << "the spawned emulator of the run in progress";
  ::kill(rig_process.pid(), SIGTERM);
  EXPECT_EQ(rig_process.finish(), 143) << rig_process.err();
  EXPECT_NE(rig_process.err().find("rig: interrupted by SIGTERM: 1 run(s) recorded as aborted"), std::string::npos)
      << rig_process.err();
  EXPECT_NE(::kill(emulators[0], 0), 0) << "the emulator is stopped and reaped";
  const auto doc = runs_json();
  ASSERT_EQ(doc["runs"].size(), 2u) << doc.dump();
  EXPECT_EQ(doc["runs"][0]["status"], "passed");
  const auto& cut = doc["runs"][1];
  EXPECT_EQ(cut["status"], "aborted");
  EXPECT_EQ(cut["reason"], "interrupted by SIGTERM during stream");
  EXPECT_EQ(cut["failed_phase"], "stream");
  EXPECT_EQ(cut["error_kind"], "SIGTERM");
  ASSERT_TRUE(fs::exists(xml));
  if (fs::exists(kXmllint)) {
    EXPECT_EQ(junit_schema_errors(xml), "") << slurp(xml);
  }
  const std::string x = slurp(xml);
  EXPECT_NE(x.find("<testcase classname=\"first\" name=\"variance_reduction\""), std::string::npos) << x;
  EXPECT_NE(x.find("<error type=\"interrupted\" message=\"interrupted by SIGTERM during stream\">"), std::string::npos) << x;
}

TEST_F(LabCli, SigintDuringTheModelFitRecordsTheRunAbortedInCalibrate) {
  // A long calibration segment: the ARMA(2,1) fit takes about a second.
  scenario("fit", "variance_reduction_min = 10.0\n", 1200000, "", "", "[calibration]\nfraction = 0.8\n");
  const fs::path xml = dir_ / "j.xml";
  Child rig_process(rig(fmt::format("--log-level info run {} --db {} --junit {} >/dev/null", (dir_ / "fit.toml").string(),
                                    db_, xml.string())));
  ASSERT_TRUE(rig_process.wait_for("fit: phase calibrate")) << rig_process.err();
  ::kill(rig_process.pid(), SIGINT);
  EXPECT_EQ(rig_process.finish(), 130) << rig_process.err();
  const auto doc = runs_json();
  ASSERT_EQ(doc["runs"].size(), 1u) << doc.dump();
  EXPECT_EQ(doc["runs"][0]["status"], "aborted");
  EXPECT_EQ(doc["runs"][0]["reason"], "interrupted by SIGINT during calibrate") << rig_process.err();
  EXPECT_EQ(doc["runs"][0]["failed_phase"], "calibrate");
  EXPECT_TRUE(doc["runs"][0]["board"].is_null()) << "no board was connected yet";
  if (fs::exists(kXmllint)) {
    EXPECT_EQ(junit_schema_errors(xml), "") << slurp(xml);
  }
}

TEST_F(LabCli, SighupWithTwoJobsRecordsBothRunsAndExits129) {
  scenario("one", "variance_reduction_min = 10.0\n", 20000, "baud = 115200");
  scenario("two", "variance_reduction_min = 10.0\n", 20000, "baud = 115200");
  Child rig_process(rig(fmt::format("--log-level info run {} {} --jobs 2 --db {} >/dev/null", (dir_ / "one.toml").string(),
                                    (dir_ / "two.toml").string(), db_)));
  ASSERT_TRUE(rig_process.wait_for("one: phase stream")) << rig_process.err();
  ASSERT_TRUE(rig_process.wait_for("two: phase stream")) << rig_process.err();
  ::kill(rig_process.pid(), SIGHUP);
  EXPECT_EQ(rig_process.finish(), 129) << rig_process.err();
  const auto doc = runs_json();
  ASSERT_EQ(doc["runs"].size(), 2u) << doc.dump();
  for (const auto& r : doc["runs"]) {
    EXPECT_EQ(r["status"], "aborted");
    EXPECT_EQ(r["reason"], "interrupted by SIGHUP during stream");
  }
  EXPECT_TRUE(runs_json()["runs"][0]["reason"].get<std::string>().find("recovered") == std::string::npos)
      << "recorded by the rig itself, not recovered by a later open";
}

// ---- who and what was tested (#13 item 8) ----

TEST_F(LabCli, DutStationAndOperatorAreStoredShownAndFilterTheHistory) {
  const auto s = passing("ident");
  ASSERT_EQ(run(rig(fmt::format("run {} --db {} --dut SN-0042 --station lab-a/bench-3 --operator 'Zoë Q' >/dev/null 2>&1",
                                s.string(), db_))).code,
            0);
  ASSERT_EQ(run("USER=bob " + rig(fmt::format("run {} --db {} --dut SN-0043 >/dev/null 2>&1", s.string(), db_))).code, 0);
  auto doc = runs_json();
  ASSERT_EQ(doc["runs"].size(), 2u);
  EXPECT_EQ(doc["runs"][0]["dut"], "SN-0042");
  EXPECT_EQ(doc["runs"][0]["station"], "lab-a/bench-3");
  EXPECT_EQ(doc["runs"][0]["operator"], "Zoë Q");
  EXPECT_EQ(doc["runs"][0]["operator_source"], "--operator");
  EXPECT_EQ(doc["runs"][1]["operator"], "bob");
  EXPECT_EQ(doc["runs"][1]["operator_source"], "$USER") << "the default is said, never silent";
  EXPECT_TRUE(doc["runs"][1]["station"].is_null());
  // One board's history.
  doc = runs_json("--dut SN-0043");
  ASSERT_EQ(doc["runs"].size(), 1u);
  EXPECT_EQ(doc["runs"][0]["dut"], "SN-0043");
  Cmd list = run(rig_plain("runs --db " + db_ + " --dut SN-0042"));
  EXPECT_NE(list.out.find("SN-0042"), std::string::npos) << list.out;
  EXPECT_EQ(list.out.find("SN-0043"), std::string::npos) << list.out;
  Cmd show = run(rig_plain("show 1 --db " + db_));
  EXPECT_NE(show.out.find("dut          SN-0042"), std::string::npos) << show.out;
  EXPECT_NE(show.out.find("operator     Zoë Q (from --operator)"), std::string::npos) << show.out;
  EXPECT_NE(show.out.find("station      lab-a/bench-3"), std::string::npos) << show.out;
  // A serial number with a space, or a control character in a name, is refused.
  Cmd bad = run(rig(fmt::format("run {} --db {} --dut 'SN 1' 2>&1", s.string(), db_)));
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.out.find("--dut: dut: 'SN 1' has a space"), std::string::npos) << bad.out;
  EXPECT_EQ(run(rig(fmt::format("run {} --db {} --operator \"$(printf 'a\\tb')\" 2>/dev/null", s.string(), db_))).code, 2);
}

// ---- the lab configuration (#13 item 9) ----

TEST_F(LabCli, ConfigFileEnvironmentAndFlagsWithTheirSources) {
  const fs::path cfg = dir_ / "rig" / "rig.toml";
  fs::create_directories(cfg.parent_path());
  std::ofstream(cfg) << "# bench 3\ndatabase = \"" << (dir_ / "lab.sqlite").string() << "\"\noperator = \"carol\"\n"
                     << "station = \"bench-3\"\n\n[ports.bench3]\nport = \"rfc2217://127.0.0.1:9\"\nbaud = 57600\n";
  // Found in $XDG_CONFIG_HOME/rig/rig.toml (rig_plain points XDG_CONFIG_HOME at dir_).
  Cmd c = run(rig_plain("config --port bench3"));
  ASSERT_EQ(c.code, 0) << c.out;
  EXPECT_NE(c.out.find("configuration file  " + cfg.string() + " (found by $XDG_CONFIG_HOME)"), std::string::npos) << c.out;
  EXPECT_NE(c.out.find((dir_ / "lab.sqlite").string()), std::string::npos);
  EXPECT_TRUE(std::regex_search(c.out, std::regex("database +\\S+lab\\.sqlite +\\S+rig\\.toml:2\n"))) << c.out;
  EXPECT_TRUE(std::regex_search(c.out, std::regex("port +rfc2217://127\\.0\\.0\\.1:9 +--port via \\S+rig\\.toml:6 \\[ports\\.bench3\\]")))
      << c.out;
  EXPECT_TRUE(std::regex_search(c.out, std::regex("baud +57600 +\\S+rig\\.toml:6 \\[ports\\.bench3\\]"))) << c.out;
  EXPECT_TRUE(std::regex_search(c.out, std::regex("operator +carol +\\S+rig\\.toml:3"))) << c.out;
  // environment over file, flag over environment
  c = run(fmt::format("RIG_CONFIG= XDG_CONFIG_HOME={} RIG_DB=/tmp/env.sqlite {} config --json", dir_.string(), RIG_BINARY));
  auto j = nlohmann::json::parse(c.out);
  EXPECT_EQ(j["database"]["value"], "/tmp/env.sqlite");
  EXPECT_EQ(j["database"]["source"], "RIG_DB");
  c = run(fmt::format("RIG_CONFIG= XDG_CONFIG_HOME={} RIG_DB=/tmp/env.sqlite {} config --json --db /tmp/flag.sqlite "
                      "--operator dave",
                      dir_.string(), RIG_BINARY));
  j = nlohmann::json::parse(c.out);
  EXPECT_EQ(j["database"]["source"], "--db");
  EXPECT_EQ(j["operator"]["value"], "dave");
  // RIG_CONFIG points elsewhere; the configured database is where runs go.
  const fs::path other = dir_ / "other.toml";
  std::ofstream(other) << "database = \"" << (dir_ / "other.sqlite").string() << "\"\n";
  const auto s = passing("conf");
  ASSERT_EQ(run(fmt::format("RIG_CONFIG={} RIG_DB= RIG_PORT= {} run {} --emulator {} >/dev/null 2>&1", other.string(),
                            RIG_BINARY, s.string(), RIG_EMULATOR)).code,
            0);
  EXPECT_TRUE(fs::exists(dir_ / "other.sqlite"));
  Cmd listed = run(fmt::format("RIG_CONFIG={} {} runs", other.string(), RIG_BINARY));
  EXPECT_NE(listed.out.find("conf"), std::string::npos) << listed.out;
  // --port NAME that is not configured; a configured port with --jobs 2
  Cmd bad = run(rig("run " + s.string() + " --port bench9 2>&1"));
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.out.find("--port: bench9: no port of that name in " + cfg.string() + " (named ports: bench3)"),
            std::string::npos)
      << bad.out;
  bad = run(rig("run " + s.string() + " --port bench3 --jobs 2 2>&1"));
  EXPECT_EQ(bad.code, 2) << bad.out;
  // RIG_CONFIG naming a missing file is an error, not silence.
  EXPECT_EQ(run(fmt::format("RIG_CONFIG={} {} config 2>/dev/null", (dir_ / "nope.toml").string(), RIG_BINARY)).code, 2);
}

TEST_F(LabCli, ConfigIsLoadedStrictly) {
  const fs::path cfg = dir_ / "bad.toml";
  auto check = [&](const std::string& text, const std::string& expected) {
    std::ofstream(cfg) << text;
    Cmd c = run(fmt::format("RIG_CONFIG={} {} config 2>&1", cfg.string(), RIG_BINARY));
    EXPECT_EQ(c.code, 2) << text;
    EXPECT_NE(c.out.find(cfg.string() + expected), std::string::npos) << c.out;
  };
  check("database = \"x\"\ncolour = \"red\"\n", ":2: colour: unknown key");
  check("baud = \"fast\"\n", ":1: baud: expected an integer, got a string");
  check("baud = 10\n", ":1: baud: must be a baud rate in 50..12000000, got 10");
  check("[ports.b1]\nbaud = 9600\n", ":1: ports.b1.port: missing");
  check("[ports.b1]\nport = \"tcp://h:1\"\nspeed = 9600\n", ":3: ports.b1.speed: unknown key");
  check("[ports.b1]\nport = \"bench\"\n", ":1: ports.b1.port: 'bench' is no port");
  check("operator = 7\n", ":1: operator: expected a string, got an integer");
  check("database = \n", ":1: TOML syntax");
}

// ---- selecting runs like ctest (#13 item 10) ----

TEST_F(LabCli, FoldersRecurseSortedSuitesListScenariosAndEachRunsOnce) {
  passing("b-two", "set");
  passing("a-one", "set/sub");
  passing("c-three", "set");
  passing("elsewhere", "other");
  std::ofstream(dir_ / "set" / "extra.suite") << "# a suite: paths relative to it\n../other/elsewhere.toml\nb-two.toml\n";
  fs::create_directories(dir_ / "set" / ".hidden");
  passing("hidden", "set/.hidden");
  Cmd l = run(rig_plain("run " + (dir_ / "set").string() + " --list"));
  ASSERT_EQ(l.code, 0) << l.out;
  // Sorted by entry name at each level: b-two.toml, c-three.toml, extra.suite (-> elsewhere), sub/
  const auto b = l.out.find("b-two"), c = l.out.find("c-three"), e = l.out.find("elsewhere"), a = l.out.find("a-one");
  ASSERT_NE(a, std::string::npos) << l.out;
  EXPECT_LT(b, c);
  EXPECT_LT(c, e);
  EXPECT_LT(e, a);
  EXPECT_EQ(count_of(l.out, "b-two.toml"), 1u) << "listed by the folder and the suite: runs once\n" << l.out;
  EXPECT_EQ(l.out.find("hidden"), std::string::npos);
  EXPECT_NE(l.out.find("4 scenario(s); nothing was run"), std::string::npos) << l.out;
  EXPECT_FALSE(fs::exists(db_));
  // -R on the names
  l = run(rig_plain("run " + (dir_ / "set").string() + " -R '^(a|c)-' --list"));
  EXPECT_NE(l.out.find("a-one"), std::string::npos);
  EXPECT_NE(l.out.find("c-three"), std::string::npos);
  EXPECT_EQ(l.out.find("b-two"), std::string::npos) << l.out;
  EXPECT_EQ(run(rig_plain("run " + (dir_ / "set").string() + " -R 'zzz' --list 2>/dev/null")).code, 2);
  EXPECT_EQ(run(rig_plain("run " + (dir_ / "set").string() + " -R '(' --list 2>/dev/null")).code, 2);
  // A suite line naming nothing says where.
  std::ofstream(dir_ / "broken.suite") << "set/b-two.toml\nset/missing.toml\n";
  l = run(rig_plain("run " + (dir_ / "broken.suite").string() + " --list 2>&1"));
  EXPECT_EQ(l.code, 2);
  EXPECT_NE(l.out.find("broken.suite:2: set/missing.toml: no such scenario file, suite or folder"), std::string::npos)
      << l.out;
  // The shipped nightly set is a suite, no symlinks.
  // (replay-static's record is $SHARED/, ../shared beside the checkout: tests/common/shared_record.hpp)
  const fs::path shared = test_common::shared_dir_for_loading(RIG_SHARED_DIR, dir_);
  l = run(rig_plain(std::string("run ") + RIG_SOURCE_DIR + "/scenarios/nightly --list --shared " + shared.string()));
  EXPECT_EQ(l.code, 0) << l.out;
  EXPECT_NE(l.out.find("13 scenario(s); nothing was run"), std::string::npos) << l.out;
  for (const char* name : {"paper", "paper-exact", "rate-fidelity", "soak", "index-2e24", "link-faults", "replay-static", "filter-100hz",
                           "numeric-fault", "order4-arma", "order4-paper", "order4-steady", "paced-1khz"})
    EXPECT_NE(l.out.find(std::string(name) + " "), std::string::npos) << name << "\n" << l.out;
  for (const auto& f : fs::recursive_directory_iterator(fs::path(RIG_SOURCE_DIR) / "scenarios"))
    EXPECT_FALSE(f.is_symlink()) << f.path();
  // Everything `rig run scenarios/` takes (folders recurse, suites expand) is a valid scenario:
  // nothing else under scenarios/ is named .toml (the drift models are .model files).
  l = run(rig_plain(std::string("run ") + RIG_SOURCE_DIR + "/scenarios --list --shared " + shared.string()));
  EXPECT_EQ(l.code, 0) << l.out;
  EXPECT_EQ(l.out.find("invalid"), std::string::npos) << l.out;
}

TEST_F(LabCli, RepeatUntilFailAndStopOnFailure) {
  const auto ok = passing("steady"), bad = failing("flaky");
  Cmd r = run(rig(fmt::format("run {} --repeat until-fail:3 --db {} 2>&1", ok.string(), db_)));
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("3 run(s) of 1 scenario(s): 3 passed"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("PASSED  steady#3"), std::string::npos) << r.out;
  r = run(rig(fmt::format("run {} --repeat until-fail:3 --db {} 2>&1", bad.string(), db_)));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("1 scenario(s): 0 passed, 1 failed"), std::string::npos) << "stops at the first failure\n" << r.out;
  EXPECT_EQ(run(rig("run " + ok.string() + " --repeat 3 2>/dev/null")).code, 2);
  EXPECT_EQ(run(rig("run " + ok.string() + " --repeat until-fail:0 2>/dev/null")).code, 2);
  // --stop-on-failure: after the failure nothing starts; JUnit reports the rest as skipped.
  passing("a1", "stop");
  failing("b2", "stop");
  passing("c3", "stop");
  const fs::path xml = dir_ / "stop.xml";
  r = run(rig(fmt::format("run {} --stop-on-failure --db {} --junit {} 2>&1", (dir_ / "stop").string(), db_, xml.string())));
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("2 run(s) of 3 scenario(s): 1 passed, 1 failed, 0 error(s), 1 not run"), std::string::npos) << r.out;
  const std::string x = slurp(xml);
  EXPECT_NE(x.find("<testcase classname=\"c3\" name=\"run\" time=\"0.000\">\n      <skipped message=\"not run: "
                   "--stop-on-failure after b2\"/>"),
            std::string::npos)
      << x;
  if (fs::exists(kXmllint)) {
    EXPECT_EQ(junit_schema_errors(xml), "") << x;
  }
}

// ---- LAVA output (the dispatcher's own pattern: tests/lab/check_lava_signals.py) ----

TEST_F(LabCli, LavaFormatPrintsATestCasePerCriterionWithMeasurementAndUnits) {
  const auto s = passing("lava-one");
  const auto broken = invalid("lava-two");
  Cmd r = run(rig(fmt::format("run {} {} --format lava --dut SN-9 --db {} 2>/dev/null", s.string(), broken.string(), db_)));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("rig: lava-one run 1: PASSED, dut SN-9"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("<LAVA_SIGNAL_TESTSET START lava-one>\n<LAVA_SIGNAL_TESTCASE TEST_CASE_ID=variance_reduction "
                       "RESULT=pass MEASUREMENT="),
            std::string::npos)
      << r.out;
  EXPECT_TRUE(std::regex_search(r.out, std::regex("TEST_CASE_ID=mean_shift_abs RESULT=pass MEASUREMENT=[-0-9.e]+ UNITS=deg/s>")))
      << r.out;
  EXPECT_NE(r.out.find("<LAVA_SIGNAL_TESTSET START lava-two>\n<LAVA_SIGNAL_TESTCASE TEST_CASE_ID=run RESULT=fail>\n"
                       "<LAVA_SIGNAL_TESTSET STOP>"),
            std::string::npos)
      << r.out;
  EXPECT_EQ(r.out.find("PASSED  lava-one"), std::string::npos) << "the verdict tables go to stderr";
}

// ---- the progress line (#13 item 11): a terminal only, one part per running job ----

TEST_F(LabCli, ProgressLineOnATerminalShowsEveryJobAndTheModelFit) {
  if (!fs::exists("/usr/bin/script")) GTEST_SKIP() << "no /usr/bin/script (util-linux)";
  scenario("fit-a", "variance_reduction_min = 10.0\n", 200000, "", "", "[calibration]\nfraction = 0.8\n");
  scenario("fit-b", "variance_reduction_min = 10.0\n", 200000, "", "", "[calibration]\nfraction = 0.8\n");
  const std::string inner = rig(fmt::format("run {} {} --jobs 2 --db {}", (dir_ / "fit-a.toml").string(),
                                            (dir_ / "fit-b.toml").string(), db_));
  Cmd r = run(fmt::format("/usr/bin/script -qfec \"{}\" /dev/null", inner));
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("calibrate (model fit)"), std::string::npos) << r.out;
  EXPECT_TRUE(std::regex_search(r.out, std::regex("fit-(a|b): [a-z]+[^|\r\n]* \\| fit-(a|b): "))) << r.out;
  // Not on a pipe:
  Cmd piped = run(inner + " 2>&1");
  EXPECT_EQ(piped.out.find("(model fit)"), std::string::npos);
}

// rig.toml's board_clock_hz: the bench states its board's clock; HELLO must agree (board.clock_hz
// joins the criteria), a named port's wins over the file's, and a bad value names file:line.
TEST_F(LabCli, TheBenchsBoardClockIsACriterionAndItsBudget) {
  const fs::path sc = passing("clocked");
  const fs::path cfg = dir_ / "rig.toml";
  auto run_with = [&](const std::string& toml, const std::string& port) {
    std::ofstream(cfg) << toml;
    return run(fmt::format("RIG_CONFIG={} RIG_DB= RIG_PORT= {} run {} --db {} --json --emulator {}{} 2>&1", cfg.string(),
                           RIG_BINARY, sc.string(), db_, RIG_EMULATOR, port));
  };
  auto criterion = [&](const Cmd& c, const std::string& metric) {
    const auto doc = nlohmann::json::parse(c.out.substr(c.out.find('{')));
    const auto id = doc["runs"][0]["id"].get<std::int64_t>();
    const Cmd show = run(rig_plain(fmt::format("show {} --db {} --json", id, db_)));
    const auto shown = nlohmann::json::parse(show.out);
    for (const auto& c2 : shown["criteria"])
      if (c2["metric"] == metric) return c2;
    return nlohmann::json();
  };
  Cmd c = run_with("board_clock_hz = 150e6\n", "");  // the emulator's clock
  ASSERT_EQ(c.code, 0) << c.out;
  auto k = criterion(c, "board_clock_error");
  ASSERT_FALSE(k.is_null()) << c.out;
  EXPECT_TRUE(k["pass"].get<bool>());
  EXPECT_NE(k["keys"].get<std::string>().find("rig.toml:1"), std::string::npos) << k;
  c = run_with("board_clock_hz = 75e6\n", "");  // the bench says 75 MHz: the board's 150 MHz is a lie
  ASSERT_EQ(c.code, 1) << c.out;
  k = criterion(c, "board_clock_error");
  EXPECT_FALSE(k["pass"].get<bool>());
  EXPECT_DOUBLE_EQ(k["value"].get<double>(), 1.0);
  // A named port's clock wins over the file's.
  c = run_with("board_clock_hz = 75e6\n[ports.bench]\nport = \"emulator\"\nboard_clock_hz = 150e6\n", " --port bench");
  EXPECT_EQ(c.code, 0) << c.out;
  c = run_with("board_clock_hz = \"fast\"\n", "");
  EXPECT_EQ(c.code, 2);
  EXPECT_NE(c.out.find("rig.toml:1: board_clock_hz: expected a number of Hz"), std::string::npos) << c.out;
  c = run_with("board_clock_hz = -1\n", "");
  EXPECT_EQ(c.code, 2);
  EXPECT_NE(c.out.find("must be a clock in Hz"), std::string::npos) << c.out;
}
