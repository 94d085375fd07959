// The board library (vc33_board) in-process: --defect parsing, the ulp arithmetic of the sporadic
// defect against c3x_to_double, and --realtime's release times on a clock the test owns (exact to
// the nanosecond: at cpu_hz = 2 GHz one instruction cycle is one nanosecond).
#include <chrono>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <spdlog/sinks/null_sink.h>
#include <spdlog/spdlog.h>

#include "board.hpp"
#include "emu_messages.hpp"
#include "kf_host.hpp"

namespace {

using namespace emu_test;
using namespace std::chrono_literals;
using Clock = vc33::Board::Clock;

std::shared_ptr<spdlog::logger> quiet_log() {
  return std::make_shared<spdlog::logger>("test", std::make_shared<spdlog::sinks::null_sink_st>());
}

vc33::Defects parse(std::initializer_list<const char*> specs) {
  vc33::Defects d;
  for (const char* s : specs) vc33::add_defect(d, s);
  return d;
}

std::string parse_error(const char* spec) {
  vc33::Defects d;
  try {
    vc33::add_defect(d, spec);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(accepted)";
}

TEST(BoardDefects, ParseDefaultsAndParameters) {
  vc33::Defects d = parse({"slow", "coefficient-bitflip", "resetting", "sporadic", "saturating"});
  EXPECT_DOUBLE_EQ(d.slow_factor, 1.5);
  EXPECT_EQ(d.bitflip_bit, 12u);
  EXPECT_EQ(d.reset_every, 2000u);
  EXPECT_DOUBLE_EQ(d.sporadic_rate, 1e-4);
  EXPECT_EQ(d.saturation_limit, 5.0);
  EXPECT_TRUE(d.filter_path());

  d = parse({"slow:2.5", "coefficient-bitflip:22", "resetting:7", "sporadic:0.5", "saturating:300"});
  EXPECT_DOUBLE_EQ(d.slow_factor, 2.5);
  EXPECT_EQ(d.bitflip_bit, 22u);
  EXPECT_EQ(d.reset_every, 7u);
  EXPECT_DOUBLE_EQ(d.sporadic_rate, 0.5);
  EXPECT_EQ(d.saturation_limit, 300.0);

  d = parse({"resetting:10"});
  EXPECT_FALSE(d.filter_path());  // the board defect leaves the core's own table in place
  EXPECT_TRUE(d.any());
  EXPECT_EQ(parse({"stale", "constant-output"}).describe(), "constant-output, stale");
  EXPECT_EQ(vc33::Defects{}.describe(), "none");
  EXPECT_FALSE(vc33::Defects{}.any());
}

TEST(BoardDefects, ParseErrorsNameTheSpecAndWhatWasExpected) {
  EXPECT_NE(parse_error("stale-ish").find("--defect 'stale-ish': unknown defect 'stale-ish'; expected one of"),
            std::string::npos);
  EXPECT_EQ(parse_error("stale:1"), "--defect 'stale:1': stale takes no parameter");
  EXPECT_EQ(parse_error("coefficient-bitflip:23"),
            "--defect 'coefficient-bitflip:23': BIT must be a C3x fraction bit, 0..22, got 23");
  EXPECT_EQ(parse_error("coefficient-bitflip:x"),
            "--defect 'coefficient-bitflip:x': BIT must be a non-negative integer, got 'x'");
  EXPECT_EQ(parse_error("slow:-1"), "--defect 'slow:-1': FACTOR must be > 0 and <= 1e6, got -1");
  EXPECT_EQ(parse_error("slow:"), "--defect 'slow:': FACTOR must be a finite number, got ''");
  EXPECT_EQ(parse_error("slow:nan"), "--defect 'slow:nan': FACTOR must be a finite number, got 'nan'");
  EXPECT_EQ(parse_error("resetting:0"), "--defect 'resetting:0': N must be 1..4294967295 samples, got 0");
  EXPECT_EQ(parse_error("sporadic:1.5"), "--defect 'sporadic:1.5': RATE must be a probability in (0, 1], got 1.5");
  EXPECT_EQ(parse_error("saturating:0"), "--defect 'saturating:0': LIMIT must be > 0 (signal units), got 0");
  vc33::Defects d = parse({"stale"});
  EXPECT_THROW(vc33::add_defect(d, "stale"), std::invalid_argument);  // given twice
}

// One ulp of a C3x word is 2^(e - 23) for either sign (value = (1.f) 2^e or (-2 + .f) 2^e).
TEST(BoardDefects, UlpOffsetsMoveTheValueByThatManyUnits) {
  for (const double v : {2.4899, -2.4899, 1.0, -1.0, 3.0e-5, -7.5e10}) {
    const dsp_u32 w = c3x_from_double(v);
    const int e = static_cast<std::int8_t>(w >> 24);
    const long f = w & 0x7FFFFF;
    for (const int ulps : {1, -1, 4, -3}) {
      const dsp_u32 moved = vc33::c3x_offset_ulps(w, ulps);
      // the offset turns around where the fraction would leave 0..2^23-1 (1.0 and -1.0 have f = 0)
      const int expect = (f + ulps < 0 || f + ulps > 0x7FFFFF) ? -ulps : ulps;
      EXPECT_DOUBLE_EQ(c3x_to_double(moved) - c3x_to_double(w), expect * std::ldexp(1.0, e - 23)) << v << " " << ulps;
    }
  }
  // at the ends of the fraction the offset turns around instead of changing the exponent
  const dsp_u32 top = 0x007FFFFEu;  // 1.99999976
  EXPECT_EQ(vc33::c3x_offset_ulps(top, 3), 0x007FFFFBu);
  EXPECT_EQ(vc33::c3x_offset_ulps(0x01000001u, -2), 0x01000003u);
  EXPECT_EQ(vc33::c3x_offset_ulps(C3X_WORD_ZERO, 2), C3X_WORD_ZERO);  // zero has no ulp
}

TEST(BoardDefects, SporadicChoiceIsAPureFunctionWithTheRequestedRate) {
  std::size_t hits = 0;
  for (std::uint32_t i = 0; i < 1'000'000; ++i) {
    const int a = vc33::sporadic_offset(7, 1e-3, i);
    ASSERT_EQ(a, vc33::sporadic_offset(7, 1e-3, i));
    ASSERT_LE(std::abs(a), 4);
    hits += a != 0;
  }
  EXPECT_NEAR(static_cast<double>(hits), 1000.0, 5 * std::sqrt(1000.0));
  EXPECT_EQ(vc33::sporadic_offset(7, 1.0, 12) != 0, true);  // rate 1: every output
}

// ---- the board in-process, with the test's clock ----

// Collects the frames in `bytes`.
std::vector<wire_frame> frames_in(std::span<const std::uint8_t> bytes) {
  wire_decoder dec{};
  wire_decoder_init(&dec);
  wire_frame f{};
  std::vector<wire_frame> out;
  for (std::uint8_t b : bytes) {
    if (wire_decoder_push(&dec, b, &f) == WIRE_OK) out.push_back(f);
  }
  return out;
}

std::vector<std::uint8_t> configure_bytes(unsigned seq) { return encode_frame(configure_frame(seq, paper_config())); }

std::vector<std::uint8_t> samples_bytes(unsigned seq, std::uint32_t first, const std::vector<dsp_u32>& words) {
  return encode_frame(samples_frame(seq, first, words.data(), static_cast<unsigned>(words.size())));
}

std::vector<std::uint8_t> status_bytes(unsigned seq) { return encode_frame(empty_request(WIRE_STATUS, seq)); }

std::vector<dsp_u32> record(std::size_t n, double offset = 0.0) {
  std::vector<dsp_u32> out(n);
  for (std::size_t i = 0; i < n; ++i) out[i] = c3x_from_double(2.4899 + offset + 1e-3 * std::sin(0.37 * i));
  return out;
}

// What the bit-exact model spends on `in` (from its initial state), in instruction cycles.
std::uint64_t model_cycles(dsp::filter::ModelledFilter& m, const std::vector<dsp_u32>& in) {
  std::uint64_t c = 0;
  for (dsp_u32 w : in) {
    m.step(w);
    c += m.last_cycles();
  }
  return c;
}

// Takes every byte ready at `now`; returns its frames.
std::vector<wire_frame> take_ready(vc33::Board& b, Clock::time_point now) {
  const auto ready = b.pending_output(now);
  std::vector<std::uint8_t> copy(ready.begin(), ready.end());
  b.take_output(copy.size());
  return frames_in(copy);
}

// Boot HELLO and ACK taken at t0: the board is configured with paper_config() and idle.
void power_on_and_configure(vc33::Board& b, Clock::time_point t0) {
  b.power_on();
  ASSERT_EQ(take_ready(b, t0).size(), 1u);
  b.receive(configure_bytes(1), t0);
  ASSERT_EQ(take_ready(b, t0).size(), 1u);
}

vc33::BoardOptions realtime_options(std::uint32_t cpu_hz = 2'000'000'000u) {
  vc33::BoardOptions o;
  o.cpu_hz = cpu_hz;  // 2 GHz: one instruction cycle (two clocks) per nanosecond
  o.realtime = true;
  return o;
}

TEST(BoardRealtime, CpuTimeRoundsUpToTheNanosecond) {
  EXPECT_EQ(vc33::cpu_time(0, 150'000'000u), 0ns);
  EXPECT_EQ(vc33::cpu_time(75'000'000u, 150'000'000u), 1s);  // 75 MIPS
  EXPECT_EQ(vc33::cpu_time(3, 150'000'000u), 40ns);
  EXPECT_EQ(vc33::cpu_time(1, 150'000'000u), 14ns);  // 13.33 ns up
  EXPECT_EQ(vc33::cpu_time(0xFFFFFFFFull, 1000u), std::chrono::nanoseconds(0xFFFFFFFFll * 2'000'000ll));
  // saturates at 2^62 - 1 ns (146 years) so that adding it to a time point cannot overflow
  EXPECT_EQ(vc33::cpu_time(0xFFFFFFFFull, 1u), std::chrono::nanoseconds(INT64_MAX / 2));
  EXPECT_EQ(vc33::cpu_time(5, 0u), 0ns);
}

TEST(BoardRealtime, RepliesLeaveWhenTheirCpuTimeHasPassedAndQueue) {
  vc33::Board b(realtime_options(), quiet_log());
  b.power_on();
  const Clock::time_point t0 = Clock::time_point{} + 10s;
  ASSERT_EQ(take_ready(b, t0).size(), 1u);  // the boot HELLO, at once

  b.receive(configure_bytes(1), t0);
  auto f = take_ready(b, t0);  // protocol handling is not modelled: the ACK is ready at once
  ASSERT_EQ(f.size(), 1u);
  EXPECT_EQ(f[0].type, WIRE_ACK);

  // two batches and a STATUS arrive together at t1
  const auto in = record(96);
  const std::vector<dsp_u32> first(in.begin(), in.begin() + 64), second(in.begin() + 64, in.end());
  dsp::filter::ModelledFilter model(to_kf(paper_config()));
  const std::uint64_t c1 = model_cycles(model, first), c2 = model_cycles(model, second);
  ASSERT_GT(c1, 0u);
  ASSERT_GT(c2, 0u);
  std::vector<std::uint8_t> burst = samples_bytes(2, 0, first);
  for (const auto& part : {samples_bytes(3, 64, second), status_bytes(4)}) burst.insert(burst.end(), part.begin(), part.end());
  const Clock::time_point t1 = t0 + 1ms;
  b.receive(burst, t1);
  EXPECT_GT(b.queued_output_bytes(), 0u);

  const auto done1 = t1 + std::chrono::nanoseconds(c1), done2 = done1 + std::chrono::nanoseconds(c2);
  EXPECT_TRUE(take_ready(b, done1 - 1ns).empty());
  EXPECT_EQ(b.next_output_after(t1), done1);
  f = take_ready(b, done1);
  ASSERT_EQ(f.size(), 1u);
  wire_filtered r{};
  ASSERT_EQ(wire_unpack_filtered(&f[0], &r), WIRE_OK);
  EXPECT_EQ(r.first_index, 0u);
  EXPECT_EQ(r.cycles, c1);
  // the second batch waited for the first: it is done c2 after the first, and the STATUS that
  // came with it is answered in order, behind it
  EXPECT_EQ(b.next_output_after(done1), done2);
  EXPECT_TRUE(take_ready(b, done2 - 1ns).empty());
  f = take_ready(b, done2);
  ASSERT_EQ(f.size(), 2u);
  ASSERT_EQ(wire_unpack_filtered(&f[0], &r), WIRE_OK);
  EXPECT_EQ(r.first_index, 64u);
  EXPECT_EQ(r.cycles, c2);
  EXPECT_EQ(f[1].type, WIRE_STATUS);
  EXPECT_EQ(b.queued_output_bytes(), 0u);
  EXPECT_FALSE(b.next_output_after(done2).has_value());

  // an idle CPU does not bank time: a batch arriving a second later takes its own time from then
  const Clock::time_point t2 = done2 + 1s;
  const auto third = record(32, 0.001);
  const std::uint64_t c3 = model_cycles(model, third);
  b.receive(samples_bytes(5, 96, third), t2);
  EXPECT_TRUE(take_ready(b, t2 + std::chrono::nanoseconds(c3) - 1ns).empty());
  EXPECT_EQ(take_ready(b, t2 + std::chrono::nanoseconds(c3)).size(), 1u);
}

TEST(BoardRealtime, SlowBoardsRepliesTakeTheirStallAtTheRealClock) {
  // slow:2 at 150 MHz and dt = 0.01: 1.5e6 stall cycles per sample = 20 ms of CPU per sample
  vc33::BoardOptions o = realtime_options(150'000'000u);
  vc33::add_defect(o.defects, "slow:2");
  vc33::Board b(o, quiet_log());
  const Clock::time_point t0 = Clock::time_point{} + 5s;
  power_on_and_configure(b, t0);
  const auto in = record(10);
  dsp::filter::ModelledFilter model(to_kf(paper_config()));
  const std::uint64_t cycles = model_cycles(model, in) + 10u * 1'500'000u;
  b.receive(samples_bytes(2, 0, in), t0);
  const auto done = t0 + vc33::cpu_time(cycles, 150'000'000u);
  EXPECT_GE(done - t0, 200ms);
  EXPECT_TRUE(take_ready(b, done - 1ns).empty());
  const auto f = take_ready(b, done);
  ASSERT_EQ(f.size(), 1u);
  wire_filtered r{};
  ASSERT_EQ(wire_unpack_filtered(&f[0], &r), WIRE_OK);
  EXPECT_EQ(r.cycles, cycles);
}

TEST(BoardRealtime, AResetsBootOutputLeavesWhenTheFatalBatchWouldHaveFinished) {
  vc33::BoardOptions o = realtime_options();
  vc33::add_defect(o.defects, "resetting:20");
  vc33::Board b(o, quiet_log());
  const Clock::time_point t0 = Clock::time_point{} + 1s;
  power_on_and_configure(b, t0);
  const auto in = record(20);
  dsp::filter::ModelledFilter model(to_kf(paper_config()));
  const std::uint64_t c = model_cycles(model, in);
  b.receive(samples_bytes(2, 0, in), t0);
  EXPECT_TRUE(take_ready(b, t0 + std::chrono::nanoseconds(c) - 1ns).empty());
  const auto f = take_ready(b, t0 + std::chrono::nanoseconds(c));
  ASSERT_EQ(f.size(), 1u);  // no FILTERED: the unsolicited HELLO of the next boot
  wire_hello h{};
  ASSERT_EQ(wire_unpack_hello(&f[0], &h), WIRE_OK);
  EXPECT_EQ(f[0].seq, 0u);
  EXPECT_EQ(h.boot_count, 2u);
  EXPECT_EQ(b.boots(), 2u);
}

TEST(BoardRealtime, WithoutRealtimeEverythingIsReadyAtOnce) {
  vc33::Board b(vc33::BoardOptions{}, quiet_log());
  b.power_on();
  const Clock::time_point t0 = Clock::time_point{} + 1s;
  b.receive(configure_bytes(1), t0);
  b.receive(samples_bytes(2, 0, record(128)), t0);
  EXPECT_FALSE(b.next_output_after(t0).has_value());
  const auto f = take_ready(b, Clock::time_point{});
  ASSERT_EQ(f.size(), 3u);
  EXPECT_EQ(f[2].type, WIRE_FILTERED);
}

}  // namespace

// The firmware's CONFIGURE -> kf_config copy (generated from wire.h's field table): every field
// lands in the field of its name, written out here by hand, with a value no other field has.
TEST(FirmwareConfigCopy, EveryFieldByName) {
  wire_configure w{};
  w.form = 3;
  w.p = 4;
  w.q = 2;
  for (unsigned i = 0; i < 4; ++i) w.phi_word[i] = 0x100u + i, w.gain_word[i] = 0x200u + i;
  for (unsigned i = 0; i < 3; ++i) w.theta_word[i] = 0x300u + i;
  w.q_word = 0x401;
  w.r_word = 0x402;
  w.p0_word = 0x403;
  w.bias_word = 0x404;
  w.trend1_word = 0x405;
  w.trend2_word = 0x406;
  w.dt_word = 0x407;
  kf_config k{};
  fw_kf_config_from_wire(&w, &k);
  EXPECT_EQ(k.form, 3u);
  EXPECT_EQ(k.p, 4u);
  EXPECT_EQ(k.q, 2u);
  for (unsigned i = 0; i < 4; ++i) {
    EXPECT_EQ(k.phi_word[i], 0x100u + i);
    EXPECT_EQ(k.gain_word[i], 0x200u + i);
  }
  for (unsigned i = 0; i < 3; ++i) EXPECT_EQ(k.theta_word[i], 0x300u + i);
  EXPECT_EQ(k.q_word, 0x401u);
  EXPECT_EQ(k.r_word, 0x402u);
  EXPECT_EQ(k.p0_word, 0x403u);
  EXPECT_EQ(k.bias_word, 0x404u);
  EXPECT_EQ(k.trend1_word, 0x405u);
  EXPECT_EQ(k.trend2_word, 0x406u);
  EXPECT_EQ(k.dt_word, 0x407u);
  EXPECT_EQ(KF_FORM_STEADY, static_cast<unsigned>(WIRE_FORM_STEADY));
}
