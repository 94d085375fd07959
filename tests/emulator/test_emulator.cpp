// Drives the real vc33-emu process (path VC33_EMU_PATH) through a pty or TCP with the real wire
// codec. Independent reference for the outputs: the filter core run in this process on the same
// words (the emulator must transport and sequence them, not compute anything of its own).
#include "emu_harness.hpp"
#include "hostio/tcp.hpp"

namespace {

using namespace emu_test;
using namespace std::chrono_literals;

// ---- tests ----

TEST(Emulator, BootHelloThenHelloRequest) {
  PtyBoard b({"--board-id", "42", "--fw-version", "2.3", "--boot-count", "7", "--boot-banner",
              "VC33 boot monitor 1.0\r\nchecking RAM... ok\r\n"});
  // the banner before the boot HELLO was dropped by the receiver as one bad frame
  EXPECT_EQ(b.link.decoder().framing_errors, 1u);
  EXPECT_EQ(b.boot.board_id, 42u);
  EXPECT_EQ(b.boot.fw_version, 0x00020003u);
  EXPECT_EQ(b.boot.proto_version, WIRE_PROTOCOL_VERSION);
  EXPECT_EQ(b.boot.float_format, WIRE_FLOAT_C3X);
  EXPECT_EQ(b.boot.max_batch, WIRE_MAX_SAMPLES);
  EXPECT_EQ(b.boot.max_state, KF_MAX_STATE);
  EXPECT_EQ(b.boot.boot_count, 7u);
  EXPECT_EQ(b.boot.cpu_hz, 150000000u);

  b.link.send_raw({0x00});  // the host's link start: one idle 0x00, then HELLO seq 1
  b.link.send(empty_request(WIRE_HELLO, 1));
  const wire_hello h = expect_hello(b.link, 1);
  EXPECT_EQ(h.board_id, 42u);
  EXPECT_EQ(h.boot_count, 7u);

  b.link.send(empty_request(WIRE_STATUS, 2));
  const wire_status s = expect_status(b.link, 2);
  EXPECT_EQ(s.state, WIRE_STATE_UNCONFIGURED);
  EXPECT_EQ(s.next_index, 0u);
  EXPECT_EQ(s.frames_ok, 2u);
  EXPECT_EQ(s.boot_count, 7u);
}

struct ArithCase {
  const char* name;
  unsigned float_format;
};
void PrintTo(const ArithCase& a, std::ostream* os) { *os << a.name; }

class EmulatorArith : public ::testing::TestWithParam<ArithCase> {};

// The outputs of every arithmetic equal the filter core's, run here on the same words, bit for
// bit; for c3x also the modelled cycles. Batches are pipelined (8 outstanding) as the host does.
TEST_P(EmulatorArith, FilteredEqualsInProcessCore) {
  const std::string arith = GetParam().name;
  PtyBoard b({"--arith", arith});
  EXPECT_EQ(b.boot.float_format, GetParam().float_format);
  const wire_configure cfg = paper_config();
  b.configure(1, cfg);

  const std::size_t total = 4000, batch = 100;
  const auto in = gyro_words(total);
  std::vector<dsp_u32> expect(total), got(total);
  std::vector<dsp_u32> expect_cycles(total / batch, 0);
  const kf_config kc = to_kf(cfg);
  kf_c3x_state c3x{};
  kf_f32_state f32{};
  kf_dbl_state dbl{};
  ASSERT_EQ(kf_c3x_configure(&c3x, &kc), KF_OK);
  ASSERT_EQ(kf_f32_configure(&f32, &kc), KF_OK);
  ASSERT_EQ(kf_dbl_configure(&dbl, &kc), KF_OK);
  for (std::size_t i = 0; i < total; ++i) {
    if (arith == "c3x") {
      expect[i] = kf_c3x_step(&c3x, in[i]);
      expect_cycles[i / batch] += kf_c3x_cycles(&c3x);
    } else if (arith == "ieee32") {
      expect[i] = kf_f32_step(&f32, in[i]);
    } else {
      expect[i] = kf_dbl_step(&dbl, in[i]);
    }
  }

  unsigned seq = 2;
  std::size_t sent = 0, received = 0;
  while (received < total / batch) {
    while (sent < total / batch && sent - received < 8) {
      b.link.send(samples_frame(seq + static_cast<unsigned>(sent), static_cast<dsp_u32>(sent * batch),
                                &in[sent * batch], batch));
      ++sent;
    }
    const wire_filtered f = expect_filtered(b.link, seq + static_cast<unsigned>(received));
    ASSERT_EQ(f.first_index, received * batch);
    ASSERT_EQ(f.count, batch);
    std::memcpy(&got[received * batch], f.words, batch * sizeof(dsp_u32));
    if (arith == "c3x") {
      EXPECT_EQ(f.cycles, expect_cycles[received]) << "batch " << received;
      EXPECT_GT(f.cycles, 0u);
    } else {
      EXPECT_EQ(f.cycles, 0u);  // only the C3x variant models cycles
    }
    ++received;
  }
  for (std::size_t i = 0; i < total; ++i) ASSERT_EQ(got[i], expect[i]) << "sample " << i;
  // the filter does something: the output is smoother than the input, mean kept
  double var_in = 0, var_out = 0;
  for (std::size_t i = total / 2; i < total; ++i) {
    var_in += (c3x_to_double(in[i]) - 2.4899) * (c3x_to_double(in[i]) - 2.4899);
    var_out += (c3x_to_double(got[i]) - 2.4899) * (c3x_to_double(got[i]) - 2.4899);
  }
  EXPECT_LT(var_out, var_in / 4);
}

INSTANTIATE_TEST_SUITE_P(Arith, EmulatorArith,
                         ::testing::Values(ArithCase{"c3x", WIRE_FLOAT_C3X}, ArithCase{"ieee32", WIRE_FLOAT_IEEE32},
                                           ArithCase{"double", WIRE_FLOAT_DOUBLE}),
                         [](const auto& info) { return std::string(info.param.name); });

TEST(Emulator, GapNakReplayAndStale) {
  PtyBoard b({});
  b.configure(1);
  const auto in = gyro_words(40);
  b.link.send(samples_frame(2, 0, in.data(), 10));
  const wire_filtered first = expect_filtered(b.link, 2);
  EXPECT_EQ(first.first_index, 0u);
  EXPECT_EQ(first.count, 10u);

  // a batch beyond next_index: samples 10..19 were lost -> go back to 10
  b.link.send(samples_frame(3, 20, in.data() + 20, 10));
  const wire_nak gap = expect_nak(b.link, 3);
  EXPECT_EQ(gap.reason, WIRE_NAK_GAP);
  EXPECT_EQ(gap.expected_index, 10u);

  // a retransmission of batch 0 (its reply was lost): replayed from the cache, not re-filtered
  b.link.send(samples_frame(4, 0, in.data(), 10));
  const wire_filtered replay = expect_filtered(b.link, 4);
  EXPECT_EQ(replay.first_index, 0u);
  ASSERT_EQ(replay.count, 10u);
  EXPECT_EQ(replay.cycles, first.cycles);
  for (unsigned i = 0; i < 10; ++i) EXPECT_EQ(replay.words[i], first.words[i]);

  // same first_index, other count: nothing cached matches
  b.link.send(samples_frame(5, 0, in.data(), 5));
  const wire_nak stale = expect_nak(b.link, 5);
  EXPECT_EQ(stale.reason, WIRE_NAK_STALE);
  EXPECT_EQ(stale.expected_index, 10u);

  b.link.send(empty_request(WIRE_STATUS, 6));
  const wire_status s = expect_status(b.link, 6);
  EXPECT_EQ(s.state, WIRE_STATE_READY);
  EXPECT_EQ(s.next_index, 10u);

  // the stream continues where it was: the second batch is the core's samples 10..19
  b.link.send(samples_frame(7, 10, in.data() + 10, 10));
  const wire_filtered second = expect_filtered(b.link, 7);
  kf_c3x_state ref{};
  const kf_config kc = to_kf(paper_config());
  ASSERT_EQ(kf_c3x_configure(&ref, &kc), KF_OK);
  for (unsigned i = 0; i < 20; ++i) {
    const dsp_u32 y = kf_c3x_step(&ref, in[i]);
    EXPECT_EQ(i < 10 ? first.words[i] : second.words[i - 10], y) << i;
  }
}

TEST(Emulator, ReplayCacheHoldsSixteenBatches) {
  PtyBoard b({});
  b.configure(1);
  const auto in = gyro_words(17 * 4);
  for (unsigned k = 0; k < 17; ++k) {
    b.link.send(samples_frame(2 + k, k * 4, &in[k * 4], 4));
    expect_filtered(b.link, 2 + k);
  }
  b.link.send(samples_frame(100, 4, &in[4], 4));  // batch 1: the oldest of the last 16
  EXPECT_EQ(expect_filtered(b.link, 100).first_index, 4u);
  b.link.send(samples_frame(101, 0, &in[0], 4));  // batch 0: evicted
  EXPECT_EQ(expect_nak(b.link, 101).reason, WIRE_NAK_STALE);
}

TEST(Emulator, ErrorReplies) {
  PtyBoard b({});
  const auto in = gyro_words(4);
  b.link.send(samples_frame(1, 0, in.data(), 4));
  wire_error e = expect_error(b.link, 1);
  EXPECT_EQ(e.code, WIRE_ERR_NOT_CONFIGURED);
  EXPECT_EQ(e.detail, 0u);

  wire_configure bad = paper_config();
  bad.r_word = c3x_from_double(0.0);  // R must be > 0
  b.link.send(configure_frame(2, bad));
  e = expect_error(b.link, 2);
  EXPECT_EQ(e.code, WIRE_ERR_BAD_CONFIG);
  EXPECT_EQ(e.detail, static_cast<dsp_u32>(KF_E_R));

  wire_frame unknown{};
  unknown.version = WIRE_PROTOCOL_VERSION;
  unknown.type = 0x42;
  unknown.seq = 3;
  unknown.len = 0;
  b.link.send(unknown);
  e = expect_error(b.link, 3);
  EXPECT_EQ(e.code, WIRE_ERR_BAD_MESSAGE);
  EXPECT_EQ(e.detail, 0x42u);

  wire_frame hello_len = empty_request(WIRE_HELLO, 4);  // a HELLO request with a payload
  hello_len.len = 3;
  b.link.send(hello_len);
  e = expect_error(b.link, 4);
  EXPECT_EQ(e.code, WIRE_ERR_BAD_MESSAGE);
  EXPECT_EQ(e.detail, static_cast<dsp_u32>(WIRE_HELLO));

  wire_frame v2 = empty_request(WIRE_HELLO, 5);
  v2.version = 2;
  b.link.send(v2);
  e = expect_error(b.link, 5);
  EXPECT_EQ(e.code, WIRE_ERR_VERSION);
  EXPECT_EQ(e.detail, 2u);

  // RESET is acknowledged also when unconfigured
  b.link.send(empty_request(WIRE_RESET, 6));
  EXPECT_EQ(expect_ack(b.link, 6).acked_type, WIRE_RESET);
}

TEST(Emulator, GarbageAndCorruptionAreDroppedAndCounted) {
  PtyBoard b({});
  // line noise ending at a delimiter, then a frame: the board resynchronises
  b.link.send_raw({0x13, 0x37, 0xAA, 0x55, 0xFF, 0x01, 0x00});
  b.link.send(empty_request(WIRE_HELLO, 1));
  expect_hello(b.link, 1);

  // a frame with one payload bit flipped: dropped unanswered, counted as a CRC error
  Bytes bad = Link::encode(empty_request(WIRE_HELLO, 2));
  ASSERT_GT(bad.size(), 8u);
  bad[7] ^= 0x10;
  ASSERT_NE(bad[7], 0u);
  b.link.send_raw(bad);
  b.link.send(empty_request(WIRE_STATUS, 3));
  const wire_status s = expect_status(b.link, 3);  // the next reply answers seq 3, not 2
  EXPECT_EQ(s.crc_errors, 1u);
  EXPECT_EQ(s.framing_errors, 1u);
  EXPECT_EQ(s.frames_ok, 2u);
}

TEST(Emulator, NumericFaultReportedOnce) {
  PtyBoard b({});
  b.configure(1);
  // alternating near-full-scale samples: the innovation overflows the C3x range
  std::vector<dsp_u32> in(8);
  for (std::size_t i = 0; i < in.size(); ++i) in[i] = c3x_from_double(i % 2 ? -3.0e38 : 3.0e38);
  kf_c3x_state ref{};
  const kf_config kc = to_kf(paper_config());
  ASSERT_EQ(kf_c3x_configure(&ref, &kc), KF_OK);
  for (unsigned i = 0; i < 4; ++i) kf_c3x_step(&ref, in[i]);
  const dsp_u32 flags = kf_c3x_faults(&ref);
  ASSERT_NE(flags, 0u) << "precondition: these samples latch a fault in the core";

  b.link.send(samples_frame(2, 0, in.data(), 4));
  expect_filtered(b.link, 2);
  const wire_error e = expect_error(b.link, 2);  // follows the FILTERED, same seq
  EXPECT_EQ(e.code, WIRE_ERR_NUMERIC);
  EXPECT_EQ(e.detail, flags);
  b.link.send(samples_frame(3, 4, in.data() + 4, 4));
  expect_filtered(b.link, 3);
  b.link.send(empty_request(WIRE_STATUS, 4));  // no second ERROR NUMERIC: next is STATUS
  wire_status s = expect_status(b.link, 4);
  EXPECT_EQ(s.state, WIRE_STATE_FAULT);
  EXPECT_NE(s.fault_flags, 0u);
  b.link.send(empty_request(WIRE_RESET, 5));
  expect_ack(b.link, 5);
  b.link.send(empty_request(WIRE_STATUS, 6));
  s = expect_status(b.link, 6);
  EXPECT_EQ(s.state, WIRE_STATE_READY);
  EXPECT_EQ(s.fault_flags, 0u);
  EXPECT_EQ(s.next_index, 0u);
}

TEST(Emulator, TcpServesOneClientAtATimeAndKeepsState) {
  Emulator emu({"--tcp", "127.0.0.1:0", "--log-level", "warn"});
  ASSERT_EQ(emu.address().rfind("tcp://127.0.0.1:", 0), 0u) << emu.address();
  const auto in = gyro_words(10);
  {
    Link link = Link::connect_tcp(emu.address());
    link.send_raw({0x00});
    link.send(empty_request(WIRE_HELLO, 1));
    EXPECT_EQ(expect_hello(link, 1).boot_count, 1u);  // the boot HELLO went to nobody
    link.send(configure_frame(2, paper_config()));
    expect_ack(link, 2);
    link.send(samples_frame(3, 0, in.data(), 10));
    expect_filtered(link, 3);
  }
  Link again = Link::connect_tcp(emu.address());
  again.send(empty_request(WIRE_STATUS, 1));
  const wire_status s = expect_status(again, 1);
  EXPECT_EQ(s.state, WIRE_STATE_READY);
  EXPECT_EQ(s.next_index, 10u);
}

namespace {
// A HELLO round trip on a fresh TCP connection to `address`.
void expect_tcp_hello(const std::string& address) {
  Link link = Link::connect_address(address);
  link.send_raw({0x00});
  link.send(empty_request(WIRE_HELLO, 1));
  EXPECT_EQ(expect_hello(link, 1).proto_version, WIRE_PROTOCOL_VERSION);
}
}  // namespace

// --tcp takes a host name (it said "Invalid argument" for localhost) and prints a numeric address.
TEST(Emulator, TcpOnLocalhostByName) {
  Emulator emu({"--tcp", "localhost:0", "--log-level", "warn"});
  const bool v4 = emu.address().rfind("tcp://127.0.0.1:", 0) == 0, v6 = emu.address().rfind("tcp://[::1]:", 0) == 0;
  EXPECT_TRUE(v4 || v6) << emu.address();
  expect_tcp_hello(emu.address());
}

// IPv6: the address line brackets the host, tcp://[::1]:PORT, which rig's --port parses.
TEST(Emulator, TcpOnIpv6LoopbackPrintsABracketedAddress) {
  if (!hostio::ipv6_loopback_available()) GTEST_SKIP() << "IPv6 loopback ::1 not available here";
  Emulator emu({"--tcp", "[::1]:0", "--log-level", "warn"});
  ASSERT_EQ(emu.address().rfind("tcp://[::1]:", 0), 0u) << emu.address();
  EXPECT_GT(std::stoi(emu.address().substr(12)), 0);
  expect_tcp_hello(emu.address());
}

TEST(Emulator, TcpAddressErrorsExitTwoSayingWhy) {
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"::1:0", "an IPv6 host goes in brackets"},
      {"127.0.0.1:65536", "is not a TCP port number (0 to 65535)"},
      {"127.0.0.1:-1", "is not a TCP port number"},
      {"no-such-host.invalid:0", "cannot set up the link: resolving no-such-host.invalid:0"},
  };
  for (const auto& [address, why] : bad) {
    const EmulatorRun r = run_emulator({"--tcp", address});
    EXPECT_EQ(r.exit_code, 2) << address;
    EXPECT_NE(r.err.find(why), std::string::npos) << address << ": " << r.err;
  }
}

TEST(Emulator, SigtermAndSigintExitZeroWithinASecond) {
  for (const int signo : {SIGTERM, SIGINT}) {
    Emulator emu({"--pty", "--log-level", "warn"});
    Link link = Link::open_pty(emu.address());
    expect_hello(link, 0);
    emu.signal(signo);
    const auto status = emu.wait_exit(1000ms);
    ASSERT_TRUE(status.has_value()) << "still running 1 s after signal " << signo;
    ASSERT_TRUE(WIFEXITED(*status));
    EXPECT_EQ(WEXITSTATUS(*status), 0);
  }
}

TEST(Emulator, ExitAfterFramesAndDieAfterSamples) {
  {
    PtyBoard b({"--exit-after-frames", "2"});
    b.link.send(empty_request(WIRE_HELLO, 1));
    b.link.send(empty_request(WIRE_HELLO, 2));
    expect_hello(b.link, 1);
    expect_hello(b.link, 2);
    const auto status = b.emu.wait_exit(5000ms);
    ASSERT_TRUE(status && WIFEXITED(*status));
    EXPECT_EQ(WEXITSTATUS(*status), 0);
  }
  {
    PtyBoard b({"--die-after-samples", "30"});
    b.configure(1);
    const auto in = gyro_words(40);
    b.link.send(samples_frame(2, 0, in.data(), 20));
    expect_filtered(b.link, 2);
    b.link.send(samples_frame(3, 20, in.data() + 20, 20));  // reaches 30: dies, no reply
    const auto status = b.emu.wait_exit(5000ms);
    ASSERT_TRUE(status && WIFEXITED(*status));
    EXPECT_EQ(WEXITSTATUS(*status), 3);
    EXPECT_FALSE(b.link.recv(100ms).has_value());
  }
}

TEST(Emulator, ResetAfterSamplesRebootsWithNewBootCount) {
  PtyBoard b({"--reset-after-samples", "50", "--boot-count", "3", "--boot-banner", "BOOT\r\n"});
  EXPECT_EQ(b.boot.boot_count, 3u);
  b.configure(1);
  const auto in = gyro_words(60);
  b.link.send(samples_frame(2, 0, in.data(), 40));
  expect_filtered(b.link, 2);
  b.link.send(samples_frame(3, 40, in.data() + 40, 20));  // the board resets during this batch
  const wire_hello h = expect_hello(b.link, 0);          // unsolicited, instead of FILTERED
  EXPECT_EQ(h.boot_count, 4u);
  b.link.send(empty_request(WIRE_STATUS, 4));
  const wire_status s = expect_status(b.link, 4);
  EXPECT_EQ(s.state, WIRE_STATE_UNCONFIGURED);
  EXPECT_EQ(s.next_index, 0u);
  EXPECT_EQ(s.boot_count, 4u);
  b.link.send(samples_frame(5, 40, in.data() + 40, 20));
  EXPECT_EQ(expect_error(b.link, 5).code, WIRE_ERR_NOT_CONFIGURED);
}

// --baud paces the line: replies never come faster than the UART (10 bits per byte) would carry
// them. A lower bound on elapsed time only: a loaded machine can only make it slower.
TEST(Emulator, BaudPacingIsNotFasterThanTheLine) {
  constexpr unsigned kBaud = 57600;
  constexpr double kLineBytesPerS = kBaud / 10.0;
  PtyBoard b({"--baud", std::to_string(kBaud)});
  b.configure(1);
  const auto in = gyro_words(6 * 64);
  Bytes burst;
  for (unsigned k = 0; k < 6; ++k) {
    const Bytes f = Link::encode(samples_frame(2 + k, k * 64, &in[k * 64], 64));
    burst.insert(burst.end(), f.begin(), f.end());
  }
  const std::size_t read_before = b.link.bytes_read();
  const auto t0 = Clock::now();
  b.link.send_raw(burst);
  for (unsigned k = 0; k < 6; ++k) expect_filtered(b.link, 2 + k);
  const double elapsed_s = std::chrono::duration<double>(Clock::now() - t0).count();
  const double reply_bytes = static_cast<double>(b.link.bytes_read() - read_before);
  // documented margin (docs/emulator.md): one 5 ms pacing chunk per direction, and 5 %
  const double chunk_s = 0.005;
  EXPECT_GE(elapsed_s, reply_bytes / kLineBytesPerS / 1.05 - chunk_s);
  // the board cannot start replying before the first request has crossed the line either
  EXPECT_GE(elapsed_s, (static_cast<double>(burst.size()) / 6.0 + reply_bytes) / kLineBytesPerS / 1.05 - 2 * chunk_s);
}

}  // namespace
