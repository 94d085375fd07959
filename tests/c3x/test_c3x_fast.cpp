// The host-only fast C3x instructions (c3x_fast.hpp) against the integer model (c3x_float.c,
// the definition): the same result register, bit for bit (a zero's stray mantissa bits
// included), and the same flags, on structured edge cases (every exponent difference the
// alignment can see, mantissa patterns at the ends of the ranges, exponents at saturation and
// underflow, exact cancellation) and millions of random operands. This executable is also
// built against the model's 32-bit-only code path (the .portable tests).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <random>
#include <vector>

#include "c3x_fast.hpp"
#include "c3x_float.h"

namespace {

namespace fast = dsp::c3x;

::testing::AssertionResult SameRegister(c3x_ext got, unsigned got_flags, c3x_ext want, unsigned want_flags) {
  if (got.exp == want.exp && got.mant == want.mant && got_flags == want_flags) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << std::hex << "fast (" << std::dec << got.exp << ", 0x" << std::hex << got.mant
                                       << ", flags " << got_flags << "), model (" << std::dec << want.exp << ", 0x"
                                       << std::hex << want.mant << ", flags " << want_flags << ")";
}

constexpr std::uint32_t kPatterns[] = {0x00000000u, 0x00000001u, 0x000000FFu, 0x00000100u, 0x3FFFFFFFu,
                                       0x40000000u, 0x7FFFFF00u, 0x7FFFFFFFu, 0x80000000u, 0x80000001u,
                                       0x800000FFu, 0x80000100u, 0xBFFFFFFFu, 0xC0000000u, 0xFFFFFF00u,
                                       0xFFFFFFFFu};

struct Rng {
  std::mt19937_64 g{19910601};
  std::uint32_t u32() { return static_cast<std::uint32_t>(g()); }
  int in(int lo, int hi) { return lo + static_cast<int>(g() % static_cast<std::uint64_t>(hi - lo + 1)); }
  std::uint32_t mant() {
    switch (g() % 8) {
      case 0: return kPatterns[g() % std::size(kPatterns)];
      case 1: return kPatterns[g() % std::size(kPatterns)] ^ (u32() & 0xFFu);  // near a pattern
      case 2: return u32() & 0xFFFFFF00u;                                       // a single-precision value
      default: return u32();
    }
  }
  // exponents: anywhere (zero included), at the ends of the range, or within `near` of `around`
  int exp(int around, int near) {
    switch (g() % 8) {
      case 0: return in(-128, 127);
      case 1: return in(-128, -118);
      case 2: return in(117, 127);
      default: return std::clamp(around + in(-near, near), -128, 127);
    }
  }
  c3x_ext ext(int around = 0, int near = 40) { return c3x_ext{exp(around, near), mant()}; }
};

using Binary = c3x_ext (*)(c3x_ext, c3x_ext, unsigned*);
using FastBinary = fast::Reg (*)(fast::Reg, fast::Reg, unsigned&);

::testing::AssertionResult SameBinary(Binary model, FastBinary f, c3x_ext a, c3x_ext b) {
  unsigned mf = 0, ff = 0;
  const c3x_ext want = model(a, b, &mf);
  const c3x_ext got = fast::to_ext(f(fast::to_reg(a), fast::to_reg(b), ff));
  auto r = SameRegister(got, ff, want, mf);
  if (!r) r << std::hex << " for a = (" << std::dec << a.exp << ", 0x" << std::hex << a.mant << "), b = (" << std::dec
            << b.exp << ", 0x" << std::hex << b.mant << ")";
  return r;
}

// Every pattern pair at every exponent difference -40..40 (the alignment shifts, including
// the >= 32 cases), at a middle exponent and at both ends of the range.
void structured(Binary model, FastBinary f) {
  for (int base : {-127, -100, 0, 95, 127}) {
    for (int d = -40; d <= 40; ++d) {
      const int eb = base + d;
      if (eb < -128 || eb > 127) continue;
      for (std::uint32_t ma : kPatterns) {
        for (std::uint32_t mb : kPatterns) {
          ASSERT_TRUE(SameBinary(model, f, c3x_ext{base, ma}, c3x_ext{eb, mb}));
          ASSERT_TRUE(SameBinary(model, f, c3x_ext{eb, mb}, c3x_ext{base, ma}));
        }
      }
    }
  }
}

void random(Binary model, FastBinary f, std::size_t count) {
  Rng rng;
  for (std::size_t i = 0; i < count; ++i) {
    const c3x_ext a = rng.ext(rng.in(-127, 127));
    c3x_ext b = rng.ext(a.exp, (i & 1) ? 3 : 40);
    if (i % 16 == 0) b.mant = a.mant ^ (rng.u32() & 0x1FFu);  // near-cancellation
    if (i % 64 == 0) b = c3x_negf(a, nullptr);               // a + (-a), a - a
    ASSERT_TRUE(SameBinary(model, f, a, b)) << "operand pair " << i;
  }
}

constexpr std::size_t kRandomPairs = 2'000'000;

TEST(C3xFast, AddfEdgeCases) { structured(c3x_addf, fast::addf); }
TEST(C3xFast, SubfEdgeCases) { structured(c3x_subf, fast::subf); }
TEST(C3xFast, MpyfEdgeCases) { structured(c3x_mpyf, fast::mpyf); }
TEST(C3xFast, AddfRandom) { random(c3x_addf, fast::addf, kRandomPairs); }
TEST(C3xFast, SubfRandom) { random(c3x_subf, fast::subf, kRandomPairs); }
TEST(C3xFast, MpyfRandom) { random(c3x_mpyf, fast::mpyf, kRandomPairs); }

TEST(C3xFast, Negf) {
  for (int e = -128; e <= 127; ++e) {
    for (std::uint32_t m : kPatterns) {
      unsigned mf = 0, ff = 0;
      const c3x_ext x{e, m};
      ASSERT_TRUE(SameRegister(fast::to_ext(fast::negf(fast::to_reg(x), ff)), ff, c3x_negf(x, &mf), mf)) << e;
    }
  }
  Rng rng;
  for (int i = 0; i < 500000; ++i) {
    unsigned mf = 0, ff = 0;
    const c3x_ext x = rng.ext(rng.in(-128, 127));
    ASSERT_TRUE(SameRegister(fast::to_ext(fast::negf(fast::to_reg(x), ff)), ff, c3x_negf(x, &mf), mf)) << i;
  }
}

// The register format round trip, LDF, STF and STF + LDF (reload).
TEST(C3xFast, LoadStoreReload) {
  Rng rng;
  for (std::uint32_t i = 0; i < 2'000'000; ++i) {
    // every exponent byte with the patterns' top 24 bits as sign and fraction, then random words
    const std::uint32_t w = i < 256 * 16 ? (i / 16) << 24 | kPatterns[i % 16] >> 8 : rng.u32();
    const c3x_ext want = c3x_ext_from_single(w);
    const c3x_ext got = fast::to_ext(fast::load(w));
    ASSERT_EQ(got.exp, want.exp) << std::hex << w;
    ASSERT_EQ(got.mant, want.mant) << std::hex << w;
    ASSERT_EQ(fast::store(fast::load(w)), w) << std::hex << w;

    const c3x_ext x = rng.ext(rng.in(-128, 127));
    const fast::Reg r = fast::to_reg(x);
    ASSERT_EQ(fast::to_ext(r).exp, x.exp);
    ASSERT_EQ(fast::to_ext(r).mant, x.mant);
    ASSERT_EQ(fast::store(r), c3x_ext_to_single(x)) << i;
    const c3x_ext reloaded = fast::to_ext(fast::reload(r)), model = c3x_ext_from_single(c3x_ext_to_single(x));
    ASSERT_EQ(reloaded.exp, model.exp) << i;
    ASSERT_EQ(reloaded.mant, model.mant) << i;
  }
}

// FLOAT of the sample index: the model converts (double)i (exact) to the nearest extended value.
TEST(C3xFast, FloatOfUnsignedIndex) {
  std::vector<std::uint32_t> v = {0u, 1u, 2u, 3u, 0x7FFFFFFFu, 0x80000000u, 0x80000001u, 0xFFFFFFFEu, 0xFFFFFFFFu};
  for (int k = 0; k < 32; ++k) {
    const std::uint32_t p = std::uint32_t{1} << k;
    v.insert(v.end(), {p, p - 1u, p + 1u, p | (p >> 1)});
  }
  Rng rng;
  for (int i = 0; i < 1'000'000; ++i) v.push_back(rng.u32() >> (i % 32));
  for (std::uint32_t i : v) {
    const c3x_ext want = c3x_ext_from_double(static_cast<double>(i));
    const c3x_ext got = fast::to_ext(fast::float_u32(i));
    ASSERT_EQ(got.exp, want.exp) << i;
    ASSERT_EQ(got.mant, want.mant) << i;
  }
}

// Word to double: every exponent byte with all 2^16 values of the sign and the top 15 fraction
// bits (the low 8 random), and one exponent with all 2^24 sign/fraction patterns.
TEST(C3xFast, ToDoubleIsExact) {
  Rng rng;
  for (std::uint32_t e = 0; e < 256; ++e) {
    for (std::uint32_t hi = 0; hi < 0x10000u; ++hi) {
      const std::uint32_t w = e << 24 | hi << 8 | (rng.u32() & 0xFFu);
      ASSERT_EQ(fast::to_double(w), c3x_to_double(w)) << std::hex << w;
    }
  }
  for (std::uint32_t low = 0; low < 0x1000000u; ++low) {
    const std::uint32_t w = 0x81000000u | low;  // exponent -127, the smallest numbers
    ASSERT_EQ(fast::to_double(w), c3x_to_double(w)) << std::hex << w;
  }
}

}  // namespace
