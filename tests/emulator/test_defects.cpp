// vc33-emu --defect and --realtime through the real process, over its pty, with the real wire
// codec. Every defect's words are checked against a prediction computed here, independently, from
// the bit-exact filter model (dsp::filter::ModelledFilter, kf_host.hpp) and the definitions in
// docs/emulator.md ("Defects"): never against the emulator's own earlier output.
#include <algorithm>
#include <cmath>
#include <set>

#include "emu_harness.hpp"
#include "kf_host.hpp"

namespace {

using namespace emu_test;
using namespace std::chrono_literals;
using dsp::filter::Arithmetic;
using dsp::filter::ModelledFilter;

// What the board sent for a record: the output words, and FILTERED.cycles per batch.
struct Streamed {
  std::vector<dsp_u32> out;
  std::vector<dsp_u32> cycles;
};

// Streams `in` from index 0 in batches of `batch`, 8 outstanding (as the host does).
Streamed stream(PtyBoard& b, const std::vector<dsp_u32>& in, unsigned batch, unsigned& seq) {
  const std::size_t batches = (in.size() + batch - 1) / batch;
  auto count_of = [&](std::size_t k) {
    return static_cast<unsigned>(std::min<std::size_t>(batch, in.size() - k * batch));
  };
  Streamed s;
  s.out.resize(in.size());
  const unsigned first_seq = seq;
  std::size_t sent = 0, received = 0;
  while (received < batches) {
    while (sent < batches && sent - received < 8) {
      b.link.send(samples_frame(first_seq + static_cast<unsigned>(sent), static_cast<dsp_u32>(sent * batch),
                                &in[sent * batch], count_of(sent)));
      ++sent;
    }
    const wire_filtered f = expect_filtered(b.link, first_seq + static_cast<unsigned>(received));
    EXPECT_EQ(f.first_index, received * batch);
    EXPECT_EQ(f.count, count_of(received));
    if (f.count != count_of(received)) break;
    std::memcpy(&s.out[received * batch], f.words, f.count * sizeof(dsp_u32));
    s.cycles.push_back(f.cycles);
    ++received;
  }
  seq = first_seq + static_cast<unsigned>(batches);
  return s;
}

// The bit-exact model of the board: output words and modelled cycles of every sample.
struct Model {
  std::vector<dsp_u32> out;
  std::vector<std::uint32_t> cycles;
  std::uint32_t batch_cycles(std::size_t k, unsigned batch) const {
    std::uint32_t sum = 0;
    for (std::size_t i = k * batch; i < std::min(cycles.size(), (k + 1) * batch); ++i) sum += cycles[i];
    return sum;
  }
};
Model model_run(const wire_configure& cfg, const std::vector<dsp_u32>& in, Arithmetic a = Arithmetic::c3x) {
  ModelledFilter f(to_kf(cfg), a);
  Model m;
  for (dsp_u32 w : in) {
    m.out.push_back(f.step(w));
    m.cycles.push_back(f.last_cycles());
  }
  return m;
}

std::size_t mismatches(const std::vector<dsp_u32>& a, const std::vector<dsp_u32>& b) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < std::min(a.size(), b.size()); ++i) n += a[i] != b[i];
  return n + (a.size() > b.size() ? a.size() - b.size() : b.size() - a.size());
}

// paper_config() with a linear and a quadratic trend, so the de-trend mean m(k) is not the bias.
wire_configure trending_config() {
  wire_configure c = paper_config();
  c.trend1_word = c3x_from_double(2.0e-3);
  c.trend2_word = c3x_from_double(-1.5e-6);
  return c;
}

// The sporadic defect's documented choice (docs/emulator.md section 9): splitmix64's output
// function over seed + 0x9E3779B97F4A7C15 (index + 1); off if the top 53 bits / 2^53 < RATE, by
// 1 + (z & 3) ulp, downwards if z & 4.
int sporadic_prediction(std::uint64_t seed, double rate, std::uint32_t index) {
  std::uint64_t z = seed + 0x9E3779B97F4A7C15ull * (std::uint64_t{index} + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  z ^= z >> 31;
  if (!(std::ldexp(static_cast<double>(z >> 11), -53) < rate)) return 0;
  const int m = 1 + static_cast<int>(z & 3);
  return (z & 4) ? -m : m;
}

// `ulps` units of the C3x fraction, turned around where the fraction would leave 0..2^23-1.
dsp_u32 moved_by_ulps(dsp_u32 w, int ulps) {
  const long f = w & 0x7FFFFF;
  const long moved = (f + ulps < 0 || f + ulps > 0x7FFFFF) ? f - ulps : f + ulps;
  return (w & 0xFF800000u) | static_cast<dsp_u32>(moved);
}

constexpr unsigned kBatch = 100;

// ---- a good board ----

TEST(EmulatorDefects, GoodBoardIsBitIdenticalToTheModel) {
  for (const auto& [arith, model_arith] : {std::pair{"c3x", Arithmetic::c3x}, std::pair{"ieee32", Arithmetic::ieee32}}) {
    SCOPED_TRACE(arith);
    // a defect seed alone changes nothing
    PtyBoard b({"--arith", arith, "--defect-seed", "99"});
    b.configure(1);
    unsigned seq = 2;
    const auto in = gyro_words(3000);
    const Streamed got = stream(b, in, kBatch, seq);
    const Model want = model_run(paper_config(), in, model_arith);
    EXPECT_EQ(mismatches(got.out, want.out), 0u);
    for (std::size_t k = 0; k < got.cycles.size(); ++k) {
      EXPECT_EQ(got.cycles[k], model_arith == Arithmetic::c3x ? want.batch_cycles(k, kBatch) : 0u) << k;
    }
  }
}

// ---- the filter-path defects ----

TEST(EmulatorDefects, ConstantOutputSendsTheBiasWord) {
  PtyBoard b({"--defect", "constant-output"});
  const wire_configure cfg = trending_config();  // the bias, not the trend's mean m(k)
  b.configure(1, cfg);
  unsigned seq = 2;
  const auto in = gyro_words(1000);
  const Streamed got = stream(b, in, kBatch, seq);
  for (std::size_t i = 0; i < in.size(); ++i) ASSERT_EQ(got.out[i], cfg.bias_word) << i;
  EXPECT_GT(mismatches(got.out, model_run(cfg, in).out), 900u);  // the good board differs
  for (dsp_u32 c : got.cycles) EXPECT_EQ(c, KF_C3X_CYCLES_CALL * kBatch);  // a call returning at once
}

TEST(EmulatorDefects, StaleIsTheModelOneSampleLate) {
  PtyBoard b({"--defect", "stale"});
  const wire_configure cfg = paper_config();
  b.configure(1, cfg);
  unsigned seq = 2;
  const auto in = gyro_words(1000);
  const Model want = model_run(cfg, in);
  Streamed got = stream(b, in, kBatch, seq);
  ASSERT_EQ(got.out.size(), in.size());
  EXPECT_EQ(got.out[0], cfg.bias_word);  // the reset state's output, Z x(0) + m(0)
  for (std::size_t k = 1; k < in.size(); ++k) ASSERT_EQ(got.out[k], want.out[k - 1]) << k;  // across batches too
  for (std::size_t k = 0; k < got.cycles.size(); ++k) EXPECT_EQ(got.cycles[k], want.batch_cycles(k, kBatch));

  // RESET empties the delay register: the bias again, then the model from its initial state
  b.link.send(empty_request(WIRE_RESET, seq));
  expect_ack(b.link, seq++);
  got = stream(b, std::vector<dsp_u32>(in.begin(), in.begin() + 300), kBatch, seq);
  EXPECT_EQ(got.out[0], cfg.bias_word);
  for (std::size_t k = 1; k < 300; ++k) ASSERT_EQ(got.out[k], want.out[k - 1]) << k;
}

TEST(EmulatorDefects, NoUpdateIsThePredictionAlone) {
  PtyBoard b({"--defect", "no-update"});
  const wire_configure cfg = trending_config();
  b.configure(1, cfg);
  unsigned seq = 2;
  const auto in = gyro_words(2000);
  const Streamed got = stream(b, in, kBatch, seq);
  // prediction only: the model with a gain of zero (the steady form skips the covariance
  // recursion and applies x = T x + K (u - Z T x)); from x(0) = 0 the state stays 0
  wire_configure zero_gain = cfg;
  zero_gain.form = WIRE_FORM_STEADY;
  for (auto& g : zero_gain.gain_word) g = c3x_from_double(0.0);
  EXPECT_EQ(mismatches(got.out, model_run(zero_gain, in).out), 0u);
  // second method: the output is the de-trend mean m(k) = bias + trend1 t + trend2 t^2
  const double bias = c3x_to_double(cfg.bias_word), t1 = c3x_to_double(cfg.trend1_word),
               t2 = c3x_to_double(cfg.trend2_word), dt = c3x_to_double(cfg.dt_word);
  for (std::size_t k = 0; k < in.size(); ++k) {
    const double t = static_cast<double>(k) * dt;
    ASSERT_NEAR(c3x_to_double(got.out[k]), bias + t1 * t + t2 * t * t, 1e-6) << k;  // a few ulp of 2.5
  }
  EXPECT_GT(mismatches(got.out, model_run(cfg, in).out), 1900u);
}

TEST(EmulatorDefects, CoefficientBitflipIsTheModelWithThatBitFlipped) {
  for (const auto& [arg, bit] : {std::pair{"coefficient-bitflip", 12u}, std::pair{"coefficient-bitflip:20", 20u},
                                 std::pair{"coefficient-bitflip:0", 0u}}) {
    SCOPED_TRACE(arg);
    PtyBoard b({"--defect", arg});
    const wire_configure cfg = paper_config();
    b.configure(1, cfg);
    unsigned seq = 2;
    const auto in = gyro_words(2000);
    const Streamed got = stream(b, in, kBatch, seq);
    wire_configure flipped = cfg;
    flipped.phi_word[0] ^= 1u << bit;
    const Model want = model_run(flipped, in);
    EXPECT_EQ(mismatches(got.out, want.out), 0u);
    for (std::size_t k = 0; k < got.cycles.size(); ++k) EXPECT_EQ(got.cycles[k], want.batch_cycles(k, kBatch));
    EXPECT_GT(mismatches(got.out, model_run(cfg, in).out), 0u);  // and it is not the good board
  }
}

TEST(EmulatorDefects, IeeeAsC3xComputesIeeeSingleAndSaysC3x) {
  PtyBoard b({"--defect", "ieee-as-c3x"});
  EXPECT_EQ(b.boot.float_format, WIRE_FLOAT_C3X);
  b.link.send(empty_request(WIRE_HELLO, 1));
  EXPECT_EQ(expect_hello(b.link, 1).float_format, WIRE_FLOAT_C3X);
  const wire_configure cfg = paper_config();
  b.configure(2, cfg);
  unsigned seq = 3;
  const auto in = gyro_words(4000);
  const Streamed got = stream(b, in, kBatch, seq);
  EXPECT_EQ(mismatches(got.out, model_run(cfg, in, Arithmetic::ieee32).out), 0u);
  const Model c3x = model_run(cfg, in);
  EXPECT_GT(mismatches(got.out, c3x.out), 0u);  // what the C3x it claims to be would send
  // the cycles look like a C3x's: the C3x model's count for the same input
  for (std::size_t k = 0; k < got.cycles.size(); ++k) EXPECT_EQ(got.cycles[k], c3x.batch_cycles(k, kBatch));
}

TEST(EmulatorDefects, IeeeAsC3xRejectsAnotherArithmetic) {
  for (const char* arith : {"ieee32", "double"}) {
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      const int devnull = ::open("/dev/null", O_WRONLY);
      ::dup2(devnull, STDERR_FILENO);
      ::execl(VC33_EMU_PATH, VC33_EMU_PATH, "--pty", "--defect", "ieee-as-c3x", "--arith", arith,
              static_cast<char*>(nullptr));
      ::_exit(127);
    }
    int status = 0;
    ::waitpid(pid, &status, 0);
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 2) << arith;
  }
}

TEST(EmulatorDefects, SlowReportsCyclesOverTheBudget) {
  // budget per sample = cpu_hz / 2 * dt (dt from CONFIGURE): 75e6 * 0.01 = 750000 cycles
  const double budget = 150e6 / 2.0 * c3x_to_double(paper_config().dt_word);
  for (const auto& [arg, factor] : {std::pair{"slow", 1.5}, std::pair{"slow:3", 3.0}, std::pair{"slow:0.25", 0.25}}) {
    SCOPED_TRACE(arg);
    PtyBoard b({"--defect", arg});
    b.configure(1);
    unsigned seq = 2;
    const auto in = gyro_words(1000);
    const Streamed got = stream(b, in, kBatch, seq);
    const Model want = model_run(paper_config(), in);
    EXPECT_EQ(mismatches(got.out, want.out), 0u);  // right numbers, too late
    const auto stall = static_cast<std::uint32_t>(std::ceil(factor * budget));
    for (std::size_t k = 0; k < got.cycles.size(); ++k) {
      EXPECT_EQ(got.cycles[k], want.batch_cycles(k, kBatch) + kBatch * stall) << k;
      EXPECT_EQ(got.cycles[k] / kBatch > budget, factor >= 1.0) << k;
    }
  }
  // dt = 0 in CONFIGURE: the budget is taken at --sample-rate-hz
  PtyBoard b({"--defect", "slow:2", "--sample-rate-hz", "400", "--cpu-hz", "100000000"});
  wire_configure no_dt = paper_config();
  no_dt.dt_word = c3x_from_double(0.0);
  b.configure(1, no_dt);
  unsigned seq = 2;
  const auto in = gyro_words(200);
  const Streamed got = stream(b, in, kBatch, seq);
  const Model want = model_run(no_dt, in);
  for (std::size_t k = 0; k < got.cycles.size(); ++k) {
    EXPECT_EQ(got.cycles[k], want.batch_cycles(k, kBatch) + kBatch * 250000u) << k;  // 2 * 5e7 / 400
  }
}

TEST(EmulatorDefects, SporadicOffsetsArePredictedExactlyAndWithinBinomialBounds) {
  auto predicted = sporadic_prediction;
  struct Case {
    const char* arg;
    std::uint64_t seed;
    double rate;
    std::size_t samples;
  };
  std::set<std::size_t> hits_seed3;
  for (const Case& c : {Case{"sporadic", 1, 1e-4, 200'000}, Case{"sporadic:0.01", 3, 0.01, 20'000},
                        Case{"sporadic:0.01", 4, 0.01, 20'000}}) {
    SCOPED_TRACE(std::string(c.arg) + " seed " + std::to_string(c.seed));
    PtyBoard b({"--defect", c.arg, "--defect-seed", std::to_string(c.seed)});
    b.configure(1);
    unsigned seq = 2;
    const auto in = gyro_words(c.samples);
    const Streamed got = stream(b, in, 128, seq);
    const Model want = model_run(paper_config(), in);
    ASSERT_EQ(got.out.size(), want.out.size());
    std::size_t off = 0;
    std::set<std::size_t> hits;
    for (std::size_t i = 0; i < want.out.size(); ++i) {
      const int ulps = predicted(c.seed, c.rate, static_cast<std::uint32_t>(i));
      if (got.out[i] == want.out[i]) {
        ASSERT_EQ(ulps, 0) << "sample " << i << " should be off";
        continue;
      }
      ++off;
      hits.insert(i);
      // a few ulp: same exponent and sign, fraction moved by 1..4, exactly as predicted
      ASSERT_EQ(got.out[i] & 0xFF800000u, want.out[i] & 0xFF800000u) << i;
      const long moved = static_cast<long>(got.out[i] & 0x7FFFFFu) - static_cast<long>(want.out[i] & 0x7FFFFFu);
      ASSERT_GE(std::labs(moved), 1) << i;
      ASSERT_LE(std::labs(moved), 4) << i;
      ASSERT_NE(ulps, 0) << "sample " << i << " should be untouched";
      ASSERT_EQ(got.out[i], moved_by_ulps(want.out[i], ulps)) << i;  // by exactly the predicted offset
    }
    // the count is binomial(n, RATE): within 5 standard deviations (a false alarm ~ 6e-7)
    const double n = static_cast<double>(c.samples), mean = n * c.rate, sd = std::sqrt(n * c.rate * (1 - c.rate));
    EXPECT_GE(static_cast<double>(off), std::max(1.0, mean - 5 * sd)) << "mean " << mean;
    EXPECT_LE(static_cast<double>(off), mean + 5 * sd) << "mean " << mean;
    if (c.seed == 3) hits_seed3 = hits;
    if (c.seed == 4) {
      EXPECT_NE(hits, hits_seed3);  // another seed, other samples
    }
    for (std::size_t k = 0; k < got.cycles.size(); ++k) EXPECT_EQ(got.cycles[k], want.batch_cycles(k, 128));
  }
}

TEST(EmulatorDefects, SaturatingIsTheModelOnClippedInput) {
  // the drift record with rate segments beyond the input range: +8, then -9 deg/s
  auto in = gyro_words(3000);
  for (std::size_t i = 1000; i < 1600; ++i) in[i] = c3x_from_double(c3x_to_double(in[i]) + 8.0);
  for (std::size_t i = 2000; i < 2500; ++i) in[i] = c3x_from_double(c3x_to_double(in[i]) - 9.0 - 2.4899);
  for (const auto& [arg, limit] : {std::pair{"saturating", 5.0}, std::pair{"saturating:2.5", 2.5}}) {
    SCOPED_TRACE(arg);
    PtyBoard b({"--defect", arg});
    b.configure(1);
    unsigned seq = 2;
    const Streamed got = stream(b, in, kBatch, seq);
    std::vector<dsp_u32> clipped = in;
    std::size_t clips = 0;
    for (auto& w : clipped) {
      const double v = c3x_to_double(w);
      if (std::fabs(v) > limit) {
        w = c3x_from_double(std::copysign(limit, v));
        ++clips;
      }
    }
    EXPECT_EQ(clips, 1100u);
    const Model want = model_run(paper_config(), clipped);
    EXPECT_EQ(mismatches(got.out, want.out), 0u);
    const Model good = model_run(paper_config(), in);
    // identical while the signal is inside the range, wrong once it is not
    EXPECT_EQ(mismatches(std::vector<dsp_u32>(got.out.begin(), got.out.begin() + 1000),
                         std::vector<dsp_u32>(good.out.begin(), good.out.begin() + 1000)),
              0u);
    EXPECT_GT(mismatches(got.out, good.out), 1000u);
  }
}

TEST(EmulatorDefects, CombinedDefectsActInTheDocumentedOrder) {
  // the input stage, then the filter, then the output path: clip, filter, delay, corrupt
  auto in = gyro_words(3000);
  for (std::size_t i = 500; i < 900; ++i) in[i] = c3x_from_double(c3x_to_double(in[i]) + 6.0);
  for (const auto& args : {std::vector<std::string>{"--defect", "saturating,stale,sporadic:0.02", "--defect-seed", "11"},
                           std::vector<std::string>{"--defect", "sporadic:0.02", "--defect", "stale", "--defect",
                                                    "saturating", "--defect-seed", "11"}}) {
    SCOPED_TRACE(args[1]);
    PtyBoard b(args);
    const wire_configure cfg = paper_config();
    b.configure(1, cfg);
    unsigned seq = 2;
    const Streamed got = stream(b, in, kBatch, seq);
    std::vector<dsp_u32> clipped = in;
    for (auto& w : clipped) {
      if (c3x_to_double(w) > 5.0) w = c3x_from_double(5.0);
    }
    const Model model = model_run(cfg, clipped);
    std::vector<dsp_u32> want(in.size());
    want[0] = cfg.bias_word;
    for (std::size_t k = 1; k < in.size(); ++k) want[k] = model.out[k - 1];
    std::size_t offsets = 0;
    for (std::size_t k = 0; k < in.size(); ++k) {
      const int ulps = sporadic_prediction(11, 0.02, static_cast<std::uint32_t>(k));
      if (ulps != 0) {
        want[k] = moved_by_ulps(want[k], ulps);
        ++offsets;
      }
    }
    EXPECT_GT(offsets, 20u);
    EXPECT_EQ(mismatches(got.out, want), 0u);
  }
}

// ---- the board defect ----

TEST(EmulatorDefects, ResettingRebootsExactlyEveryNSamples) {
  PtyBoard b({"--defect", "resetting:100", "--boot-count", "5", "--boot-banner", "VC33 boot\r\n"});
  EXPECT_EQ(b.boot.boot_count, 5u);
  const wire_configure cfg = paper_config();
  const auto in = gyro_words(100);
  const Model want = model_run(cfg, in);
  unsigned seq = 1;
  for (std::uint32_t boot = 5; boot < 9; ++boot) {
    SCOPED_TRACE("boot_count " + std::to_string(boot));
    b.configure(seq++, cfg);
    // samples 0..74 of this boot come back, the model's from its initial state (state lost)
    for (unsigned k = 0; k < 3; ++k) {
      b.link.send(samples_frame(seq, k * 25, &in[k * 25], 25));
      const wire_filtered f = expect_filtered(b.link, seq++);
      for (unsigned i = 0; i < 25; ++i) ASSERT_EQ(f.words[i], want.out[k * 25 + i]) << k * 25 + i;
    }
    b.link.send(empty_request(WIRE_STATUS, seq));
    EXPECT_EQ(expect_status(b.link, seq++).boot_count, boot);
    // the batch that reaches 100 samples since boot: reset instead of a reply
    b.link.send(samples_frame(seq++, 75, &in[75], 25));
    const wire_hello h = expect_hello(b.link, 0);
    EXPECT_EQ(h.boot_count, boot + 1);
    b.link.send(empty_request(WIRE_STATUS, seq));
    const wire_status s = expect_status(b.link, seq++);
    EXPECT_EQ(s.state, WIRE_STATE_UNCONFIGURED);
    EXPECT_EQ(s.next_index, 0u);
    EXPECT_EQ(s.boot_count, boot + 1);
  }
}

// ---- --realtime ----

// A batch's reply leaves no earlier than its modelled CPU time after the board could start it:
// four batches sent at once queue, so reply k comes >= (k + 1) batch times after the burst; a host
// streaming at the real sample rate sees a slow board fall further behind every batch.
TEST(EmulatorDefects, RealtimeReplyLatencyIsAtLeastTheModelledCpuTime) {
  constexpr double kCpuHz = 150e6;
  // slow:0.05 at dt = 0.01 s: 37500 stall cycles/sample = 0.5 ms/sample, 10 ms per 20-sample batch
  {
    PtyBoard b({"--realtime", "--defect", "slow:0.05"});
    b.configure(1);
    const auto in = gyro_words(80);
    Bytes burst;
    for (unsigned k = 0; k < 4; ++k) {
      const Bytes f = Link::encode(samples_frame(2 + k, k * 20, &in[k * 20], 20));
      burst.insert(burst.end(), f.begin(), f.end());
    }
    const auto t0 = Clock::now();
    b.link.send_raw(burst);
    double modelled_s = 0;
    for (unsigned k = 0; k < 4; ++k) {
      const wire_filtered f = expect_filtered(b.link, 2 + k);
      const double elapsed_s = std::chrono::duration<double>(Clock::now() - t0).count();
      modelled_s += f.cycles * 2.0 / kCpuHz;
      EXPECT_GE(f.cycles, 20u * 37500u);
      EXPECT_GE(elapsed_s, modelled_s) << "reply " << k;
    }
    EXPECT_GE(modelled_s, 0.040);
  }
  // paced at the real rate (dt = 1 ms here: a 10-sample batch every 10 ms) a slow:1.5 board's
  // replies come 15 ms apart: reply k is at least 5 ms x k late against its due time
  {
    PtyBoard b({"--realtime", "--defect", "slow:1.5"});
    wire_configure cfg = paper_config();
    cfg.dt_word = c3x_from_double(0.001);
    b.configure(1, cfg);
    const auto in = gyro_words(60);
    const auto t0 = Clock::now();
    std::vector<Clock::time_point> replies;
    unsigned sent = 0;
    while (replies.size() < 6) {
      if (sent < 6 && Clock::now() >= t0 + sent * 10ms) {
        b.link.send(samples_frame(2 + sent, sent * 10, &in[sent * 10], 10));
        ++sent;
        continue;
      }
      const auto f = b.link.recv(2ms);
      if (!f) continue;
      ASSERT_EQ(f->type, WIRE_FILTERED);
      replies.push_back(Clock::now());
    }
    for (unsigned k = 0; k < 6; ++k) {
      const double late_s = std::chrono::duration<double>(replies[k] - (t0 + (k + 1) * 10ms)).count();
      EXPECT_GE(late_s, 0.005 * k) << "reply " << k;  // an overrun the host's pacing can see
    }
  }
}

}  // namespace
