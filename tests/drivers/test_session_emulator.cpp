// The link session against the real vc33-emu process over a real pty and over loopback TCP:
// a damaged line (1 % bytes corrupted, 1 % frames dropped) gives output bit-identical to a
// clean run; a board that dies, stops answering or resets ends the run with an error naming
// the sample index, within the session's timeouts.
#include <signal.h>

#include <chrono>
#include <cstdlib>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include <fstream>

#include "drivers/emulator_transport.hpp"
#include "drivers/fault_injector.hpp"
#include "drivers/link_session.hpp"

#include <nlohmann/json.hpp>
#include "support.hpp"

using namespace drivers;
using Clock = std::chrono::steady_clock;

namespace {

constexpr std::size_t kSamples = 20000;

std::unique_ptr<EmulatorTransport> spawn(std::vector<std::string> args, bool tcp = false) {
  args.insert(args.begin(), {"--log-level", std::getenv("DRIVERS_TEST_EMU_LOG") ? std::getenv("DRIVERS_TEST_EMU_LOG") : "error"});
  auto emu = std::make_unique<EmulatorTransport>(EmulatorOptions{drivers_test::emulator_path(), std::move(args), tcp, 5000, 1000});
  auto rc = emu->open();
  if (!rc) ADD_FAILURE() << rc.error().message;
  return emu;
}

SessionOptions test_options() {
  SessionOptions o;
  o.batch_samples = 8;  // small frames: at 1 % byte corruption a 50-byte frame survives ~60 % of the time
  o.min_frame_timeout_ms = 5;  // unpaced pty: RTT ~0.1 ms; a spurious retransmission costs only a replay
  o.window_frames = 8;
  o.request_timeout_ms = 200;
  o.request_tries = 10;
  o.frame_timeout_ms = 300;
  o.link_timeout_ms = 1500;
  o.max_transmissions = 1000;  // at 1 % corruption a round trip succeeds ~20 % of the time; link_timeout_ms is the guard
  return o;
}

struct LinkRun {
  drivers_test::StreamOutcome result;
  std::vector<std::uint32_t> out;
};

LinkRun run_session(Transport& t, const std::vector<std::uint32_t>& in, SessionOptions o = test_options()) {
  LinkSession session(t, o);
  LinkRun run;
  auto info = session.handshake();
  if (!info) {
    run.result.error = info.error();
    return run;
  }
  if (auto rc = session.configure(drivers_test::paper_config()); !rc) {
    run.result.error = rc.error();
    return run;
  }
  if (auto rc = session.reset(); !rc) {
    run.result.error = rc.error();
    return run;
  }
  run.out.assign(in.size(), 0);
  run.result = drivers_test::outcome_of(session.stream(in, run.out));
  return run;
}

const std::vector<std::uint32_t>& input() {
  static const auto words = drivers_test::drift_words(kSamples, 2007);
  return words;
}

const std::vector<std::uint32_t>& clean_output() {
  static const std::vector<std::uint32_t> out = [] {
    auto emu = spawn({});
    LinkRun r = run_session(*emu, input());
    EXPECT_TRUE(r.result.ok) << (r.result.error ? r.result.error->message : "");
    return r.out;
  }();
  return out;
}

FaultPlan one_percent() {
  DirectionFaults f;
  f.corrupt_byte_p = 0.01;
  f.drop_frame_p = 0.01;
  return FaultPlan::both(f);
}

}  // namespace

TEST(SessionEmulator, CleanRunOverPtyFiltersEverySample) {
  REQUIRE_EMULATOR();
  auto emu = spawn({});
  // A clean line loses nothing, so a retransmission here could only be the timer firing before a
  // reply: the fault tests' 5 ms floor does on a loaded machine (or under ASan) when the
  // emulator is descheduled. 500 ms keeps "nothing retransmitted" a statement about the link.
  SessionOptions o = test_options();
  o.min_frame_timeout_ms = 500;
  LinkRun r = run_session(*emu, input(), o);
  ASSERT_TRUE(r.result.ok) << r.result.error->message << "\n" << r.result.stats.to_json().dump();
  EXPECT_EQ(r.result.samples_done, kSamples);
  const LinkStats& s = r.result.stats;
  EXPECT_EQ(s.samples, kSamples);
  EXPECT_EQ(s.crc_errors, 0u);
  EXPECT_EQ(s.retransmits, 0u);
  EXPECT_EQ(s.duplicates, 0u);
  EXPECT_GT(s.board_cycles_per_batch_mean, 0.0);
  EXPECT_GT(s.rtt_count, 0u);
  EXPECT_LE(s.rtt_median_ms, s.rtt_p99_ms);
  EXPECT_LE(s.rtt_p99_ms, s.rtt_max_ms);
  EXPECT_EQ(r.out, clean_output());  // deterministic board: two clean runs agree
  // The board really filtered: the output is not the input.
  EXPECT_NE(r.out, input());
}

TEST(SessionEmulator, DamagedPtyLineGivesBitIdenticalOutput) {
  REQUIRE_EMULATOR();
  FaultInjector line(spawn({}), one_percent(), 99);
  LinkRun r = run_session(line, input());
  ASSERT_TRUE(r.result.ok) << r.result.error->message << "\n" << r.result.stats.to_json().dump();
  EXPECT_EQ(r.out, clean_output());
  const LinkStats& s = r.result.stats;
  EXPECT_GT(s.crc_errors, 0u);
  EXPECT_GT(s.retransmits, 0u);
  EXPECT_GT(line.to_board_counters().bytes_corrupted, 0u);
  EXPECT_GT(line.from_board_counters().frames_dropped, 0u);
}

TEST(SessionEmulator, DamagedTcpLineGivesBitIdenticalOutput) {
  REQUIRE_EMULATOR();
  FaultInjector line(spawn({}, /*tcp=*/true), one_percent(), 7);
  LinkRun r = run_session(line, input());
  ASSERT_TRUE(r.result.ok) << r.result.error->message << "\n" << r.result.stats.to_json().dump();
  EXPECT_EQ(r.out, clean_output());
  EXPECT_GT(r.result.stats.crc_errors, 0u);
  EXPECT_GT(r.result.stats.retransmits, 0u);
}

TEST(SessionEmulator, BoardThatDiesEndsTheRunNamingTheSampleIndex) {
  REQUIRE_EMULATOR();
  auto emu = spawn({"--die-after-samples", "5000"});
  const auto t0 = Clock::now();
  LinkRun r = run_session(*emu, input());
  ASSERT_FALSE(r.result.ok);
  EXPECT_EQ(r.result.error->kind, ErrorKind::closed) << r.result.error->message;
  // The batch reaching sample 5000 (samples 4992..4999) is never answered; replies still in
  // flight when the pty hangs up may be lost with it, so the run ends at most a window earlier.
  const std::size_t done = r.result.samples_done;
  EXPECT_LE(done, 4992u);
  EXPECT_GE(done, 4992u - 8 * 8);
  EXPECT_NE(r.result.error->message.find("sample index " + std::to_string(done)), std::string::npos)
      << r.result.error->message;
  EXPECT_LT(Clock::now() - t0, std::chrono::seconds(10));
  // The emulator gives the host up to 2 s to read what it sent before it exits 3 (longer under
  // ASan); close() would SIGTERM it first. Wait until it is a zombie, then close() reaps it.
  const std::string stat_path = "/proc/" + std::to_string(emu->pid()) + "/stat";
  for (int i = 0; i < 200; ++i) {
    std::ifstream stat(stat_path);
    std::string line;
    std::getline(stat, line);
    const auto paren = line.rfind(')');
    if (paren != std::string::npos && paren + 2 < line.size() && line[paren + 2] == 'Z') break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  emu->close();
  EXPECT_EQ(emu->exit_status(), 3);
}

TEST(SessionEmulator, KilledBoardEndsTheRun) {
  REQUIRE_EMULATOR();
  auto emu = spawn({"--baud", "230400"});
  const pid_t pid = emu->pid();
  std::thread killer([pid] {
    std::this_thread::sleep_for(std::chrono::milliseconds(400));
    ::kill(pid, SIGKILL);
  });
  LinkRun r = run_session(*emu, input());
  killer.join();
  ASSERT_FALSE(r.result.ok);
  EXPECT_EQ(r.result.error->kind, ErrorKind::closed) << r.result.error->message;
  EXPECT_NE(r.result.error->message.find("sample index"), std::string::npos);
  EXPECT_LT(r.result.samples_done, kSamples);
}

TEST(SessionEmulator, StallLongerThanTheLinkTimeoutEndsTheRun) {
  REQUIRE_EMULATOR();
  DirectionFaults stall;
  stall.stall_at_frame = 200;  // board-to-host frame 200 (a few handshake replies, then FILTERED)
  stall.stall_ms = 60000;
  FaultInjector line(spawn({}), FaultPlan{DirectionFaults{}, stall}, 1);
  SessionOptions o = test_options();
  o.link_timeout_ms = 800;
  const auto t0 = Clock::now();
  LinkRun r = run_session(line, input(), o);
  const auto elapsed = Clock::now() - t0;
  ASSERT_FALSE(r.result.ok);
  EXPECT_EQ(r.result.error->kind, ErrorKind::timeout) << r.result.error->message;
  EXPECT_NE(r.result.error->message.find("stopped answering"), std::string::npos) << r.result.error->message;
  EXPECT_NE(r.result.error->message.find("sample index"), std::string::npos);
  EXPECT_LT(r.result.samples_done, kSamples);
  EXPECT_LT(elapsed, std::chrono::seconds(10));
}

TEST(SessionEmulator, ShortStallIsRepaired) {
  REQUIRE_EMULATOR();
  DirectionFaults stall;
  stall.stall_at_frame = 100;
  stall.stall_ms = 300;
  FaultInjector line(spawn({}), FaultPlan{stall, stall}, 1);
  LinkRun r = run_session(line, input());
  ASSERT_TRUE(r.result.ok) << r.result.error->message << "\n" << r.result.stats.to_json().dump();
  EXPECT_EQ(r.out, clean_output());
  EXPECT_GT(r.result.stats.timeouts, 0u);
}

TEST(SessionEmulator, BoardResetIsReportedWithTheSampleIndex) {
  REQUIRE_EMULATOR();
  auto emu = spawn({"--reset-after-samples", "8000", "--boot-banner", "VC33 boot\r\n"});
  LinkRun r = run_session(*emu, input());
  ASSERT_FALSE(r.result.ok);
  EXPECT_EQ(r.result.error->kind, ErrorKind::board_reset) << r.result.error->message;
  // The reset hits the batch reaching sample 8000 (samples 7992..7999): output is valid before it.
  EXPECT_NE(r.result.error->message.find("board reset detected at sample index 7992"), std::string::npos)
      << r.result.error->message;
  EXPECT_EQ(r.result.samples_done, 7992u);
}

TEST(SessionEmulator, BoardResetWithRestartReproducesTheCleanRun) {
  REQUIRE_EMULATOR();
  auto emu = spawn({"--reset-after-samples", "8000", "--boot-banner", "VC33 boot\r\n"});
  SessionOptions o = test_options();
  o.restart_on_board_reset = true;
  LinkRun r = run_session(*emu, input(), o);
  ASSERT_TRUE(r.result.ok) << r.result.error->message << "\n" << r.result.stats.to_json().dump();
  EXPECT_EQ(r.out, clean_output());
  EXPECT_EQ(r.result.stats.board_resets, 1u);
  EXPECT_EQ(r.result.stats.restarts, 1u);
  ASSERT_EQ(r.result.events.size(), 1u);
  EXPECT_NE(r.result.events[0].find("restarted from sample 0"), std::string::npos) << r.result.events[0];
}

