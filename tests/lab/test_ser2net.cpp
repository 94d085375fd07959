// Boards exported through Debian's real ser2net (raw TCP and telnet RFC 2217), as a lab exports
// them: the real vc33-emu on a pty paced at 2 Mbaud, ser2net serving it on 127.0.0.1 on a port
// chosen at run time. The drivers' transports carry a link session through both; `rig run` of
// the paper scenario through each export captures a board stream bit-identical to the direct
// run's; the link-fault scenario passes through it; a raw port taken for RFC 2217, a second
// client and a second rig are refused with clear errors; and no ser2net or emulator survives
// the test, not even a test process that is SIGKILLed.
#include <signal.h>
#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "drivers/emulator_transport.hpp"
#include "drivers/link_session.hpp"
#include "drivers/open_transport.hpp"
#include "drivers/port_lock.hpp"
#include "drivers/rfc2217_transport.hpp"
#include "../common/cli_support.hpp"
#include "../drivers/support.hpp"
#include "lab_fixture.hpp"

namespace fs = std::filesystem;
using namespace drivers;
using lab_test::Protocol;

namespace {

bool process_exists(pid_t pid) { return pid > 0 && (::kill(pid, 0) == 0 || errno != ESRCH); }

using rig::test::Cmd;
using rig::test::run;

// A fresh folder for one test, removed with everything in it when the test ends (declare it
// before the export, so the export - whose logs live there - is stopped first).
struct TempDir {
  explicit TempDir(const std::string& name)
      : path(fs::temp_directory_path() / fmt::format("rig-ser2net-{}-{}", ::getpid(), name)) {
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  operator const fs::path&() const { return path; }
  fs::path operator/(const std::string& name) const { return path / name; }
  fs::path path;
};

lab_test::ExportOptions export_options(const fs::path& dir, Protocol p) {
  lab_test::ExportOptions o;
  o.emulator = RIG_EMULATOR;
  o.dir = dir.string();
  o.protocol = p;
  o.baud = 2'000'000;  // 200 kB/s each way: the paper scenario's 1e5 samples in a few seconds
  return o;
}

// The paper filter and reproducible gyro-like input (the drivers tests' own helpers).
drivers::FilterConfig paper_config() { return drivers_test::paper_config(); }
std::vector<std::uint32_t> input_words(std::size_t n) { return drivers_test::drift_words(n, 2007); }

// LinkSession::stream()'s result is changing with the link rewrite (a StreamResult with ok/error,
// or an Expected<LinkStats, Error>): this accepts either, so this test does not pin that API.
template <class R>
std::optional<Error> stream_error(const R& r) {
  if constexpr (requires { r.ok; }) {
    if (r.ok) return std::nullopt;
    return r.error.value_or(make_error(ErrorKind::io, "stream failed"));
  } else {
    if (r) return std::nullopt;
    return r.error();
  }
}

// handshake, configure, reset, stream: the board's output words, or the error.
Expected<std::vector<std::uint32_t>, Error> stream_through(Transport& t, const std::vector<std::uint32_t>& in) {
  SessionOptions o;
  o.batch_samples = 128;
  o.window_frames = 8;
  LinkSession s(t, o);
  if (auto h = s.handshake(); !h) return unexpected(h.error());
  if (auto c = s.configure(paper_config()); !c) return unexpected(c.error());
  if (auto r = s.reset(); !r) return unexpected(r.error());
  std::vector<std::uint32_t> out(in.size());
  if (auto e = stream_error(s.stream(in, out))) return unexpected(*e);
  return out;
}

const std::vector<std::uint32_t>& direct_output() {
  static const std::vector<std::uint32_t> out = [] {
    EmulatorTransport emu(EmulatorOptions{RIG_EMULATOR, {"--log-level", "error"}, false, 5000, 1000});
    if (auto rc = emu.open(); !rc) throw std::runtime_error(rc.error().message);
    auto words = stream_through(emu, input_words(20000));
    if (!words) throw std::runtime_error(words.error().message);
    return *words;
  }();
  return out;
}

}  // namespace

TEST(Ser2net, Rfc2217NegotiatesTheLineAndCarriesALinkSessionBitExactly) {
  const TempDir dir("rfc2217-session");
  lab_test::Ser2netExport exp(export_options(dir, Protocol::rfc2217));
  auto t = open_transport(exp.url());
  ASSERT_TRUE(t) << t.error().message << "\n" << exp.ser2net_log();
  auto* rfc = dynamic_cast<Rfc2217Transport*>(t->get());
  ASSERT_NE(rfc, nullptr) << (*t)->describe();
  EXPECT_EQ((*t)->describe(), fmt::format("rfc2217://127.0.0.1:{} 2000000 8N1", exp.port()));
  // ser2net confirmed every setting we asked for, and the data path is binary both ways.
  const auto negotiated = rfc->server_state();
  EXPECT_EQ(negotiated.baud, 2000000u);
  EXPECT_EQ(negotiated.data_bits, 8);
  EXPECT_EQ(negotiated.parity, static_cast<std::uint8_t>(rfc2217::Parity::none));
  EXPECT_EQ(negotiated.stop_bits, static_cast<std::uint8_t>(rfc2217::StopBits::one));
  EXPECT_TRUE(rfc->binary_both_ways());

  const auto out = stream_through(**t, input_words(20000));
  ASSERT_TRUE(out) << out.error().message << "\n" << exp.ser2net_log();
  EXPECT_EQ(*out, direct_output());
  // The samples are C3x floats: 0xFF bytes crossed the line both ways, escaped as IAC IAC.
  const auto after = rfc->server_state();
  EXPECT_GT(after.iac_bytes_out, 50u);
  EXPECT_GT(after.iac_bytes_in, 50u);
  EXPECT_EQ(after.line_errors, 0u);
  EXPECT_EQ(after.ignored_subnegotiations, 0u);
}

TEST(Ser2net, RawExportCarriesALinkSessionBitExactly) {
  const TempDir dir("raw-session");
  lab_test::Ser2netExport exp(export_options(dir, Protocol::raw));
  auto t = open_transport(exp.url());
  ASSERT_TRUE(t) << t.error().message;
  const auto out = stream_through(**t, input_words(20000));
  ASSERT_TRUE(out) << out.error().message << "\n" << exp.ser2net_log();
  EXPECT_EQ(*out, direct_output());
}

TEST(Ser2net, Rfc2217ToARawPortSaysItIsRaw) {
  const TempDir dir("raw-as-rfc2217");
  lab_test::Ser2netExport exp(export_options(dir, Protocol::raw));
  PortOptions po;
  po.connect_timeout_ms = 700;
  const std::string url = fmt::format("rfc2217://127.0.0.1:{}", exp.port());
  auto t = open_transport(url, po);
  ASSERT_FALSE(t);
  EXPECT_EQ(t.error().kind, ErrorKind::timeout);
  EXPECT_NE(t.error().message.find("is it a raw TCP port? Use tcp://127.0.0.1:" + std::to_string(exp.port())),
            std::string::npos)
      << t.error().message;
}

TEST(Ser2net, ASecondOpenOfOneExportIsRefused) {
  const TempDir dir("second-client");
  lab_test::Ser2netExport exp(export_options(dir, Protocol::rfc2217));
  auto first = open_transport(exp.url());
  ASSERT_TRUE(first) << first.error().message;
  // The same port again from this process: our own lock says no, before connecting.
  auto again = open_transport(exp.url());
  ASSERT_FALSE(again);
  EXPECT_EQ(again.error().kind, ErrorKind::busy);
  EXPECT_EQ(again.error().holder_pid, ::getpid());
  EXPECT_NE(again.error().message.find(fmt::format("port 127.0.0.1:{} busy, held by PID {}", exp.port(), ::getpid())),
            std::string::npos)
      << again.error().message;
  // tcp:// to the same HOST:PORT is the same exported port.
  auto raw = open_transport(fmt::format("tcp://127.0.0.1:{}", exp.port()));
  ASSERT_FALSE(raw);
  EXPECT_EQ(raw.error().kind, ErrorKind::busy);
  // Another host name for it escapes our lock (documented), but ser2net itself refuses a second
  // client of a max-connections 1 port ("Port already in use", then it hangs up): busy too, the
  // holder unknown (it may be on another host), and the first client keeps the line.
  auto other_name = open_transport(fmt::format("rfc2217://localhost:{}", exp.port()));
  ASSERT_FALSE(other_name);
  EXPECT_EQ(other_name.error().kind, ErrorKind::busy) << other_name.error().message;
  EXPECT_EQ(other_name.error().holder_pid, 0);
  EXPECT_NE(other_name.error().message.find("Port already in use"), std::string::npos) << other_name.error().message;
  // The first client still works.
  const auto out = stream_through(**first, input_words(2000));
  ASSERT_TRUE(out) << out.error().message;
  EXPECT_EQ(*out, std::vector<std::uint32_t>(direct_output().begin(), direct_output().begin() + 2000));
  (*first)->close();
  // Released: the port opens again.
  auto later = open_transport(exp.url());
  EXPECT_TRUE(later) << later.error().message;
}

TEST(Ser2net, NothingSurvivesATestProcessKilledMidRun) {
  // A stand-in for a crashing test: a child process starts an export, reports the PIDs, and is
  // SIGKILLed (no destructor runs). PR_SET_PDEATHSIG must take ser2net and the emulator with it.
  const TempDir dir("killed");
  int report[2];
  ASSERT_EQ(::pipe(report), 0);
  const pid_t tester = ::fork();
  ASSERT_GE(tester, 0);
  if (tester == 0) {
    ::close(report[0]);
    try {
      lab_test::Ser2netExport exp(export_options(dir, Protocol::rfc2217));
      const pid_t pids[2] = {exp.ser2net_pid(), exp.emulator_pid()};
      (void)!::write(report[1], pids, sizeof pids);
      ::pause();  // until SIGKILLed
    } catch (...) {
    }
    ::_exit(1);
  }
  ::close(report[1]);
  pid_t pids[2] = {0, 0};
  const ssize_t n = ::read(report[0], pids, sizeof pids);
  ::close(report[0]);
  ASSERT_EQ(n, static_cast<ssize_t>(sizeof pids)) << "the child did not start the export";
  EXPECT_TRUE(process_exists(pids[0]));
  EXPECT_TRUE(process_exists(pids[1]));
  ::kill(tester, SIGKILL);
  int st = 0;
  ASSERT_EQ(::waitpid(tester, &st, 0), tester);
  // They are now orphans being killed by the kernel; init reaps them. Wait for that (bounded).
  const auto deadline = lab_test::Clock::now() + std::chrono::seconds(5);
  while ((process_exists(pids[0]) || process_exists(pids[1])) && lab_test::Clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  EXPECT_FALSE(process_exists(pids[0])) << "ser2net " << pids[0] << " outlived its test";
  EXPECT_FALSE(process_exists(pids[1])) << "vc33-emu " << pids[1] << " outlived its test";
}

// ---- the rig, as a lab runs it ---------------------------------------------------------------

namespace {

std::string rig_binary() { return std::string(RIG_BINARY); }

struct RigRun {
  int code = -1;
  std::string err;
  nlohmann::json run;  // runs[0] of --json
  std::string board_csv;
};

fs::path shipped(const std::string& scenario) { return fs::path(RIG_SOURCE_DIR) / "scenarios" / scenario; }

RigRun rig_run(const fs::path& dir, const fs::path& scenario, const std::string& port_args) {
  RigRun r;
  const fs::path db = dir / "results.sqlite";
  const Cmd c = run(fmt::format("{} run {} --db {} --json --emulator {} {} 2>{}", rig_binary(), scenario.string(), db.string(),
                                RIG_EMULATOR, port_args, (dir / "err.txt").string()));
  r.code = c.code;
  r.err = lab_test::slurp(dir / "err.txt");
  try {
    r.run = nlohmann::json::parse(c.out).at("runs").at(0);
  } catch (const std::exception& e) {
    r.err += std::string("\n(no JSON: ") + e.what() + ")\n" + c.out;
    return r;
  }
  if (!r.run["id"].is_number()) return r;
  const fs::path csv = dir / "board.csv";
  const Cmd e = run(fmt::format("{} export {} --stream board --db {} --out {} 2>&1", rig_binary(), r.run["id"].dump(), db.string(),
                                csv.string()));
  if (e.code != 0) r.err += "\nexport failed: " + e.out;
  r.board_csv = lab_test::slurp(csv);
  return r;
}

// The paper scenario run directly (the spawned emulator, no network): the reference stream.
const std::string& direct_paper_board() {
  static const std::string csv = [] {
    const TempDir dir("direct-paper");
    const RigRun r = rig_run(dir, shipped("paper.toml"), "");
    if (r.code != 0 || r.board_csv.empty()) throw std::runtime_error("direct paper run failed: " + r.err);
    return r.board_csv;
  }();
  return csv;
}

std::size_t lines(const std::string& s) { return static_cast<std::size_t>(std::count(s.begin(), s.end(), '\n')); }

}  // namespace

TEST(Ser2netRig, PaperThroughARawExportIsBitIdenticalToTheDirectRun) {
  const TempDir dir("rig-raw");
  lab_test::Ser2netExport exp(export_options(dir, Protocol::raw));
  const RigRun r = rig_run(dir, shipped("paper.toml"), "--port " + exp.url());
  ASSERT_EQ(r.code, 0) << r.err << "\n" << exp.ser2net_log();
  EXPECT_EQ(r.run["status"], "passed");
  EXPECT_EQ(r.run["port"], exp.url()) << r.run.dump();
  EXPECT_EQ(lines(r.board_csv), 100001u);  // header + 1e5 samples
  EXPECT_TRUE(r.board_csv == direct_paper_board()) << "the board stream through ser2net differs from the direct run";
}

TEST(Ser2netRig, PaperThroughAnRfc2217ExportIsBitIdenticalToTheDirectRun) {
  const TempDir dir("rig-rfc2217");
  lab_test::Ser2netExport exp(export_options(dir, Protocol::rfc2217));
  const RigRun r = rig_run(dir, shipped("paper.toml"), "--port '" + exp.url() + "'");
  ASSERT_EQ(r.code, 0) << r.err << "\n" << exp.ser2net_log();
  EXPECT_EQ(r.run["status"], "passed");
  EXPECT_EQ(lines(r.board_csv), 100001u);
  EXPECT_TRUE(r.board_csv == direct_paper_board()) << "the board stream through ser2net differs from the direct run";
}

TEST(Ser2netRig, LinkFaultScenarioPassesThroughAnRfc2217Export) {
  const TempDir dir("rig-link-faults");
  lab_test::Ser2netExport exp(export_options(dir, Protocol::rfc2217));
  // scenarios/link-faults.toml as shipped, plus one line: an overall deadline. Its run takes
  // ~50-60 s on a loaded 2-core machine (the session's retransmissions, not the network: the
  // direct pty at this pacing takes as long, docs/performance.md), and the runner's default
  // deadline for 1e5 samples at an unknown line rate is 65 s - too close under a sanitizer.
  const std::string shipped_text = lab_test::slurp(shipped("link-faults.toml"));
  const auto link = shipped_text.find("\n[link]\n");
  ASSERT_NE(link, std::string::npos);
  std::string text = shipped_text;
  text.insert(link + 8, "run_timeout_s = 300\n");
  ASSERT_EQ(text.size(), shipped_text.size() + 20);
  const fs::path scenario = dir / "link-faults.toml";
  std::ofstream(scenario) << text;
  const RigRun r = rig_run(dir, scenario, "--port '" + exp.url() + "'");
  ASSERT_EQ(r.code, 0) << r.err << "\n" << exp.ser2net_log();
  EXPECT_EQ(r.run["status"], "passed");
  EXPECT_EQ(r.run["scenario"], "link-faults");
  EXPECT_GT(r.run["link_stats"]["crc_errors"].get<double>(), 0) << "the faults were not injected";
  // Its source and filter are paper's: the repaired capture is paper's, bit for bit.
  EXPECT_TRUE(r.board_csv == direct_paper_board()) << "the repaired capture differs from the clean direct run";
}

TEST(Ser2netRig, ASecondRigOnTheSameExportIsRefusedNamingTheFirst) {
  const TempDir dir("rig-busy");
  lab_test::Ser2netExport exp(export_options(dir, Protocol::rfc2217));
  const std::string url = exp.url();
  // The first rig holds the port for the paper run (seconds); the lock file shows when it has it.
  lab_test::Child first({rig_binary(), "run", std::string(RIG_SOURCE_DIR) + "/scenarios/paper.toml", "--db",
                         (dir / "first.sqlite").string(), "--port", url},
                        (dir / "first.err").string());
  auto lockdir = lock_directory();
  ASSERT_TRUE(lockdir) << lockdir.error().message;
  const fs::path lock_file = fs::path(*lockdir) / lock_file_name(network_lock_key("127.0.0.1", std::to_string(exp.port())));
  const auto deadline = lab_test::Clock::now() + std::chrono::seconds(10);
  while (!fs::exists(lock_file) && first.running() && lab_test::Clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(2));  // the lock file appearing has no event
  ASSERT_TRUE(fs::exists(lock_file)) << "the first rig never locked " << lock_file << ": " << first.output()
                                     << lab_test::slurp(dir / "first.err");
  const Cmd second = run(fmt::format("{} run {}/scenarios/paper.toml --db {} --port '{}' 2>&1", rig_binary(), RIG_SOURCE_DIR,
                                     (dir / "second.sqlite").string(), url));
  EXPECT_NE(second.code, 0);
  EXPECT_NE(second.out.find(fmt::format("busy, held by PID {} (rig run", first.pid())), std::string::npos) << second.out;
  EXPECT_EQ(first.wait(60000), 0) << first.output() << lab_test::slurp(dir / "first.err");  // undisturbed
}
