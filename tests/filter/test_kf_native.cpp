// (i) The board's own build of the filter, kf_nat (KF_ARITH_NATIVE), on the host: the same C89
// source computing with plain float operators, here in the host's IEEE single with the portable
// overflow/underflow check of kf_core.c (on a VC33 the C3x's ST register latches LV/LUF instead;
// docs/filter.md, "Numeric faults on the board"), and the board's fw_kf_ops_nat table.
//
// The expectations come from outside the check under test: each overflow/underflow case states
// the exact value (computed here in double) that leaves the single range; the first overflow of
// an exploding state is the first step at which kf_f32 (the same IEEE single arithmetic, no range
// check) stores an inf or NaN; and the C3x model (kf_c3x, its own integer arithmetic and V/UF
// flags, docs/c3x-float.md) raises the same fault where its range agrees. Where the ranges
// differ the test says so: the largest number is the same, (2 - 2^-23) 2^127 = FLT_MAX, but the
// C3x's least normal is 2^-127 and IEEE's FLT_MIN = 2^-126, so a result in [2^-127, 2^-126) is an
// underflow on the host and a normal number on the board (IEEE holds it as a subnormal: the C3x
// has none and would flush what is below 2^-127).
#include <cfloat>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <random>
#include <vector>

#include <gtest/gtest.h>

extern "C" {
#include "fw_kf_ops.h"
}
#include "../common/paper_config.hpp"
#include "kf_test_support.hpp"

namespace {

using dsp::filter::Form;

constexpr dsp_u32 kRange = KF_FAULT_OVERFLOW | KF_FAULT_UNDERFLOW;

// A configuration of hand-picked coefficients; every word it does not set is the C3x zero.
kf_config hand_config(unsigned form, const std::vector<double>& phi, const std::vector<double>& theta,
                      double q, double r, double p0, const std::vector<double>& gain = {}) {
  kf_config c{};
  c.form = form;
  c.p = static_cast<unsigned>(phi.size());
  c.q = static_cast<unsigned>(theta.size());
  for (auto& w : c.phi_word) w = C3X_WORD_ZERO;
  for (auto& w : c.theta_word) w = C3X_WORD_ZERO;
  for (auto& w : c.gain_word) w = C3X_WORD_ZERO;
  for (std::size_t i = 0; i < phi.size(); ++i) c.phi_word[i] = c3x_from_double(phi[i]);
  for (std::size_t i = 0; i < theta.size(); ++i) c.theta_word[i] = c3x_from_double(theta[i]);
  for (std::size_t i = 0; i < gain.size(); ++i) c.gain_word[i] = c3x_from_double(gain[i]);
  c.q_word = c3x_from_double(q);
  c.r_word = c3x_from_double(r);
  c.p0_word = c3x_from_double(p0);
  c.bias_word = c.trend1_word = c.trend2_word = c.dt_word = C3X_WORD_ZERO;
  return c;
}

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

bool snapshots_equal(const kf_snapshot& a, const kf_snapshot& b) {
  bool eq = a.n == b.n && a.p_fixed == b.p_fixed && a.index == b.index;
  for (int i = 0; i < 4; ++i) {
    eq = eq && same_bits(a.x[i], b.x[i]) && same_bits(a.k[i], b.k[i]);
    for (int j = 0; j < 4; ++j) eq = eq && same_bits(a.P[i][j], b.P[i][j]);
  }
  return eq;
}

bool state_finite(const kf_snapshot& s) {
  for (int i = 0; i < 4; ++i) {
    if (!std::isfinite(s.x[i]) || !std::isfinite(s.k[i])) return false;
    for (int j = 0; j < 4; ++j)
      if (!std::isfinite(s.P[i][j])) return false;
  }
  return true;
}

// kf_nat and kf_f32 side by side, one sample at a time: the same arithmetic, so the same output
// words and the same state bit for bit, and the same faults apart from the range bits only kf_nat
// has. nat_faults[k] / f32_faults[k] are the latched faults after sample k; first_nonfinite_f32 the
// first sample after which kf_f32's stored state (x, P, K) or output is not finite.
struct PairRun {
  std::vector<dsp_u32> nat_faults, f32_faults, out;
  std::size_t first_nonfinite_f32 = SIZE_MAX;
};

PairRun run_pair(const kf_config& c, const std::vector<dsp_u32>& words) {
  kf_nat_state n{};
  kf_f32_state f{};
  PairRun r;
  const int sn = kf_nat_configure(&n, &c);
  EXPECT_EQ(sn, kf_f32_configure(&f, &c));
  if (sn != KF_OK) return r;
  for (std::size_t k = 0; k < words.size(); ++k) {
    const dsp_u32 on = kf_nat_step(&n, words[k]);
    const dsp_u32 of = kf_f32_step(&f, words[k]);
    EXPECT_EQ(on, of) << "sample " << k;
    kf_snapshot sn_nat{}, sn_f32{};
    kf_nat_snapshot(&n, &sn_nat);
    kf_f32_snapshot(&f, &sn_f32);
    EXPECT_TRUE(snapshots_equal(sn_nat, sn_f32)) << "sample " << k;
    EXPECT_EQ(kf_nat_faults(&n) & ~kRange, kf_f32_faults(&f)) << "sample " << k;
    // inf/NaN in IEEE single comes only from an overflowing operation (or the C3x word -2^128,
    // which IEEE cannot hold and whose first use overflows): kf_nat must have seen it
    if (kf_f32_faults(&f) & KF_FAULT_NONFINITE) {
      EXPECT_NE(kf_nat_faults(&n) & KF_FAULT_OVERFLOW, 0u) << "sample " << k;
    }
    if (r.first_nonfinite_f32 == SIZE_MAX && (!state_finite(sn_f32) || (kf_f32_faults(&f) & KF_FAULT_NONFINITE)))
      r.first_nonfinite_f32 = k;
    r.nat_faults.push_back(kf_nat_faults(&n));
    r.f32_faults.push_back(kf_f32_faults(&f));
    r.out.push_back(on);
  }
  return r;
}

std::size_t first_with(const std::vector<dsp_u32>& faults, dsp_u32 bit) {
  for (std::size_t k = 0; k < faults.size(); ++k)
    if (faults[k] & bit) return k;
  return SIZE_MAX;
}

// The C3x model's latched faults after each sample.
std::vector<dsp_u32> c3x_faults(const kf_config& c, const std::vector<dsp_u32>& words) {
  kf_c3x_state s{};
  EXPECT_EQ(kf_c3x_configure(&s, &c), KF_OK);
  std::vector<dsp_u32> f;
  for (dsp_u32 w : words) {
    kf_c3x_step(&s, w);
    f.push_back(kf_c3x_faults(&s));
  }
  return f;
}

// The paper model's drift plus the bias, as board words.
std::vector<dsp_u32> drift_words(std::size_t n, std::uint64_t seed) {
  auto x = kf_test::arma_series({1.023, -0.042}, {-0.997}, 4e-7, n, seed);
  for (double& v : x) v += 2.4899;
  return kf_test::to_words(x);
}

// The published filter and Harvey's forms on the paper model at R/Q = 1, 10, 100: no range fault
// in 40000 samples, and the board build computes what kf_f32 computes, bit for bit.
TEST(KfNative, PaperModelRunLatchesNothing) {
  const auto words = drift_words(40000, 3);
  for (Form form : {Form::paper, Form::arma, Form::steady}) {
    for (double rq : {1.0, 10.0, 100.0}) {
      SCOPED_TRACE(testing::Message() << "form " << static_cast<int>(form) << " R/Q " << rq);
      auto m = kf_test::paper_model(form, rq);
      m.bias = 2.4899;
      m.dt_s = 0.01;
      const kf_config c = dsp::filter::design_filter(m).config;
      const PairRun r = run_pair(c, words);
      ASSERT_EQ(r.nat_faults.size(), words.size());
      EXPECT_EQ(r.nat_faults.back(), 0u);
      EXPECT_EQ(r.f32_faults.back(), 0u);
      EXPECT_EQ(c3x_faults(c, words).back(), 0u);  // and the C3x model agrees: nothing to latch
    }
  }
}

// p0 = 3e38 (representable: below FLT_MAX) with phi1^2 + phi2^2 = 2.5 > 1: the first covariance
// prediction multiplies phi1 = 1.5 by P00 = 3e38, which is 4.5e38 > FLT_MAX.
TEST(KfNative, HugeP0UnstableModelOverflowsAtOnce) {
  const double p0 = 3e38, phi1 = 1.5;
  ASSERT_LT(p0, FLT_MAX);
  ASSERT_GT(phi1 * p0, FLT_MAX);
  const kf_config c = hand_config(KF_FORM_PAPER, {phi1, 0.5}, {}, 1e-6, 1e-6, p0);
  const std::vector<dsp_u32> words(10, c3x_from_double(1.0));
  const PairRun r = run_pair(c, words);
  ASSERT_EQ(r.nat_faults.size(), words.size());
  EXPECT_EQ(first_with(r.nat_faults, KF_FAULT_OVERFLOW), 0u);
  EXPECT_EQ(r.first_nonfinite_f32, 0u);  // IEEE single: inf at once, NaN in the gain
  EXPECT_EQ(r.nat_faults[0] & KF_FAULT_UNDERFLOW, 0u);
  // The C3x saturates instead (no inf; what follows differs from IEEE), and it too latches the
  // overflow on the first sample.
  EXPECT_NE(c3x_faults(c, words)[0] & KF_FAULT_OVERFLOW, 0u);
}

// A state that grows 1.9x per sample (STEADY with a closed loop that is unstable): it leaves the
// range after ~140 samples. kf_nat latches the overflow exactly at the sample at which kf_f32
// first stores an inf/NaN and the C3x model (same top of range) first saturates, and not before.
TEST(KfNative, ExplodingStateOverflowsWhereTheOthersDo) {
  const kf_config c = hand_config(KF_FORM_STEADY, {1.9, 0.0}, {}, 0.0, 1.0, 1.0, {1e-3, 1e-3});
  const std::vector<dsp_u32> words(400, c3x_from_double(1.0));
  const PairRun r = run_pair(c, words);
  ASSERT_EQ(r.nat_faults.size(), words.size());
  const std::size_t k = first_with(r.nat_faults, KF_FAULT_OVERFLOW);
  ASSERT_NE(k, SIZE_MAX);
  EXPECT_GT(k, 100u);
  EXPECT_EQ(k, r.first_nonfinite_f32);
  EXPECT_EQ(k, first_with(c3x_faults(c, words), KF_FAULT_OVERFLOW));
  EXPECT_EQ(r.nat_faults[k - 1], 0u);
}

// x = K u with K = 2^-64 and u = 2^-70: the exact product 2^-134 is below FLT_MIN = 2^-126 and
// below the C3x's least normal 2^-127, so both lose it: kf_nat and the C3x model latch an
// underflow; kf_f32 keeps a subnormal and latches nothing (it has no underflow check).
TEST(KfNative, TinyInputAndGainUnderflow) {
  const double gain = std::ldexp(1.0, -64), z = std::ldexp(1.0, -70);
  ASSERT_LT(gain * z, FLT_MIN);
  ASSERT_LT(gain * z, std::ldexp(1.0, -127));
  ASSERT_GT(gain * z, 0.0);
  const kf_config c = hand_config(KF_FORM_STEADY, {0.0}, {}, 0.0, 1.0, 1.0, {gain});
  const std::vector<dsp_u32> words(5, c3x_from_double(z));
  const PairRun r = run_pair(c, words);
  ASSERT_EQ(r.nat_faults.size(), words.size());
  EXPECT_EQ(r.nat_faults[0], KF_FAULT_UNDERFLOW);
  EXPECT_EQ(r.f32_faults.back(), 0u);
  EXPECT_EQ(c3x_faults(c, words)[0], KF_FAULT_UNDERFLOW);
  EXPECT_EQ(r.out[0], C3X_WORD_ZERO);  // the board word of 2^-134 is 0 (below the C3x range)
}

// Where the ranges differ: K u = 2^-64 * 1.5 2^-63 = 1.5 2^-127 is a normal C3x number (the model
// latches nothing and stores it exactly) but below IEEE's FLT_MIN: the host's check latches an
// underflow that the board's ST would not. Every variant sends the same word.
TEST(KfNative, RangeDifferenceBelowIeeeMinNormal) {
  const double gain = std::ldexp(1.0, -64), z = 1.5 * std::ldexp(1.0, -63);
  const double x = gain * z;
  ASSERT_LT(x, FLT_MIN);
  ASSERT_GE(x, std::ldexp(1.0, -127));
  const kf_config c = hand_config(KF_FORM_STEADY, {0.0}, {}, 0.0, 1.0, 1.0, {gain});
  const std::vector<dsp_u32> words(3, c3x_from_double(z));
  const PairRun r = run_pair(c, words);
  ASSERT_EQ(r.nat_faults.size(), words.size());
  EXPECT_EQ(r.nat_faults[0], KF_FAULT_UNDERFLOW);
  EXPECT_EQ(c3x_faults(c, words).back(), 0u);
  kf_c3x_state s{};
  ASSERT_EQ(kf_c3x_configure(&s, &c), KF_OK);
  EXPECT_EQ(kf_c3x_step(&s, words[0]), c3x_from_double(x));
  EXPECT_EQ(r.out[0], c3x_from_double(x));
}

// Underflow at configure: Q = sigma_a^2 g g^T with sigma_a^2 = 1e-30 and theta1 = 1e-10 holds
// sigma_a^2 theta1 = 1e-40 < FLT_MIN (and < 2^-127): latched by configure (as the C3x model
// does), cleared by reset.
TEST(KfNative, ConfigureTimeUnderflowLatchedAndClearedByReset) {
  ASSERT_LT(1e-30 * 1e-10, std::ldexp(1.0, -127));
  const kf_config c = hand_config(KF_FORM_ARMA, {0.5}, {1e-10}, 1e-30, 1.0, 1.0);
  kf_nat_state n{};
  ASSERT_EQ(kf_nat_configure(&n, &c), KF_OK);
  EXPECT_EQ(kf_nat_faults(&n), KF_FAULT_UNDERFLOW);
  kf_c3x_state x{};
  ASSERT_EQ(kf_c3x_configure(&x, &c), KF_OK);
  EXPECT_EQ(kf_c3x_faults(&x), KF_FAULT_UNDERFLOW);
  kf_nat_reset(&n);
  EXPECT_EQ(kf_nat_faults(&n), 0u);
}

// The latch holds until reset or configure, which clear it; after either a good run latches
// nothing. Step before configure: KF_FAULT_NOT_CONFIGURED and output 0, as in every variant.
TEST(KfNative, ResetAndConfigureClearTheLatch) {
  kf_nat_state n{};
  EXPECT_EQ(kf_nat_step(&n, c3x_from_double(1.0)), C3X_WORD_ZERO);
  EXPECT_EQ(kf_nat_faults(&n), KF_FAULT_NOT_CONFIGURED);

  const kf_config bad = hand_config(KF_FORM_PAPER, {1.5, 0.5}, {}, 1e-6, 1e-6, 3e38);
  const kf_config good = dsp::filter::design_filter(kf_test::paper_model(Form::paper, 10.0)).config;
  const auto words = drift_words(2000, 5);
  ASSERT_EQ(kf_nat_configure(&n, &bad), KF_OK);
  EXPECT_EQ(kf_nat_faults(&n), 0u);
  kf_nat_step(&n, words[0]);
  EXPECT_NE(kf_nat_faults(&n) & KF_FAULT_OVERFLOW, 0u);
  kf_nat_step(&n, words[1]);
  EXPECT_NE(kf_nat_faults(&n) & KF_FAULT_OVERFLOW, 0u);  // latched, not per sample
  kf_nat_reset(&n);
  EXPECT_EQ(kf_nat_faults(&n), 0u);
  kf_nat_step(&n, words[0]);  // P = 3e38 again: overflows again
  EXPECT_NE(kf_nat_faults(&n) & KF_FAULT_OVERFLOW, 0u);

  ASSERT_EQ(kf_nat_configure(&n, &good), KF_OK);
  EXPECT_EQ(kf_nat_faults(&n), 0u);
  std::vector<dsp_u32> out(words.size());
  kf_nat_run(&n, words.data(), out.data(), static_cast<dsp_u32>(words.size()));
  EXPECT_EQ(kf_nat_faults(&n), 0u);

  // a rejected configure leaves the state (and its latch) alone, as in every variant
  ASSERT_EQ(kf_nat_configure(&n, &bad), KF_OK);
  kf_nat_step(&n, words[0]);
  kf_config rejected = good;
  rejected.r_word = C3X_WORD_ZERO;
  EXPECT_EQ(kf_nat_configure(&n, &rejected), KF_E_R);
  EXPECT_NE(kf_nat_faults(&n) & KF_FAULT_OVERFLOW, 0u);
}

// Random words over the whole C3x range through every form (n = 1..4) of a stable design: wild
// input overflows the de-trending and the state, and tiny input underflows. Sample by sample
// kf_nat's outputs and state equal kf_f32's bit for bit and its other fault bits are kf_f32's;
// every inf/NaN kf_f32 reports is an overflow kf_nat latched (run_pair). Both range bits occur.
TEST(KfNative, AgreesWithIeeeSingleOnRandomWords) {
  std::mt19937_64 gen(99);
  std::vector<dsp_u32> words(3000);
  for (auto& w : words) w = static_cast<dsp_u32>(gen() & 0xFFFFFFFFu);
  const std::vector<std::vector<double>> phis = {{0.9}, {1.023, -0.042}, {0.5, 0.2, 0.1}, {0.4, 0.2, 0.1, 0.05}};
  const std::vector<std::vector<double>> thetas = {{}, {-0.6}, {0.3, 0.2}, {0.3, 0.2, 0.1}};
  dsp_u32 seen = 0;
  for (Form form : {Form::paper, Form::arma, Form::steady}) {
    for (std::size_t n = 1; n <= 4; ++n) {
      SCOPED_TRACE(testing::Message() << "form " << static_cast<int>(form) << " n " << n);
      dsp::filter::ModelCoefficients m;
      m.form = form;
      m.phi = phis[n - 1];
      if (form != Form::paper) m.theta = thetas[n - 1];
      m.sigma2 = 1e-2;
      m.r = 1e-1;
      const kf_config c = dsp::filter::design_filter(m).config;
      // in runs of 100 after a reset each, so that not every run is poisoned by its first inf
      for (std::size_t b = 0; b < words.size(); b += 100) {
        const std::vector<dsp_u32> batch(words.begin() + static_cast<std::ptrdiff_t>(b),
                                         words.begin() + static_cast<std::ptrdiff_t>(b + 100));
        const PairRun r = run_pair(c, batch);
        if (!r.nat_faults.empty()) seen |= r.nat_faults.back();
      }
    }
  }
  EXPECT_NE(seen & KF_FAULT_OVERFLOW, 0u);
  EXPECT_NE(seen & KF_FAULT_UNDERFLOW, 0u);
}

// The board's firmware table, fw_kf_ops_nat, built on the host (FW_KF_OPS_NATIVE): what HELLO
// reports, configure's status codes, step_batch = kf_nat_run (and, in IEEE single, = the ieee32
// table's outputs), faults, and reset.
TEST(KfNativeFirmware, TableRunsTheBoardFilter) {
  EXPECT_EQ(fw_kf_ops_nat.float_format, static_cast<unsigned>(WIRE_FLOAT_C3X));
  EXPECT_EQ(fw_kf_ops_nat.max_state, KF_MAX_STATE);
  fw_kf_storage board{}, ieee{};
  const wire_configure cfg = test_common::paper_configure(1e-7);
  ASSERT_EQ(fw_kf_ops_nat.configure(&board, &cfg), 0L);
  ASSERT_EQ(fw_kf_ops_f32.configure(&ieee, &cfg), 0L);
  const auto words = drift_words(5000, 9);
  std::vector<dsp_u32> out_board(words.size()), out_ieee(words.size()), out_direct(words.size());
  const unsigned half = 1234;  // two batches
  EXPECT_EQ(fw_kf_ops_nat.step_batch(&board, words.data(), out_board.data(), half), 0u);
  fw_kf_ops_nat.step_batch(&board, words.data() + half, out_board.data() + half,
                           static_cast<unsigned>(words.size()) - half);
  fw_kf_ops_f32.step_batch(&ieee, words.data(), out_ieee.data(), static_cast<unsigned>(words.size()));
  kf_config k{};
  fw_kf_config_from_wire(&cfg, &k);
  kf_nat_state direct{};
  ASSERT_EQ(kf_nat_configure(&direct, &k), KF_OK);
  kf_nat_run(&direct, words.data(), out_direct.data(), static_cast<dsp_u32>(words.size()));
  EXPECT_EQ(out_board, out_direct);
  EXPECT_EQ(out_board, out_ieee);
  EXPECT_EQ(fw_kf_ops_nat.faults(&board), 0u);

  wire_configure rejected = cfg;
  rejected.r_word = C3X_WORD_ZERO;
  EXPECT_EQ(fw_kf_ops_nat.configure(&board, &rejected), static_cast<long>(KF_E_R));

  wire_configure exploding = cfg;  // p0 = 3e38, phi1^2 + phi2^2 > 1: overflows at once
  exploding.phi_word[0] = c3x_from_double(1.5);
  exploding.phi_word[1] = c3x_from_double(0.5);
  exploding.p0_word = c3x_from_double(3e38);
  ASSERT_EQ(fw_kf_ops_nat.configure(&board, &exploding), 0L);
  EXPECT_EQ(fw_kf_ops_nat.faults(&board), 0u);
  fw_kf_ops_nat.step_batch(&board, words.data(), out_board.data(), 4);
  EXPECT_NE(fw_kf_ops_nat.faults(&board) & KF_FAULT_OVERFLOW, 0u);
  fw_kf_ops_nat.reset(&board);
  EXPECT_EQ(fw_kf_ops_nat.faults(&board), 0u);
}

}  // namespace
