// c3x_fast.hpp - host-only fast versions of the C3x model's LDF, STF, ADDF, SUBF, MPYF, NEGF,
// FLOAT (of an unsigned index) and the exact word -> double conversion (C++20, header-only).
//
// They compute exactly what the integer model in c3x_float.c computes (result and flags) and
// exist only for the host's hot loops (dsp-bridge/filter/kf_fast.cpp). c3x_float.c stays the
// definition (C89, what the board's tools build, no 64-bit type); tests/c3x/test_c3x_fast.cpp
// checks every function here against it on edge cases and many millions of random operands.
// What makes them fast: inline, flags ORed into a local, few data-dependent branches, and a
// register format that needs no unpacking between instructions (Reg below).
// Docs: docs/c3x-float.md ("Fast exact host path").
#pragma once

#include <bit>
#include <cstdint>

#include "c3x_float.h"

// The hot loops need these inlined whole (GCC otherwise keeps SUBF with its NEGF out of line).
#if defined(__GNUC__)
#define DSP_C3X_FAST_INLINE [[gnu::always_inline]] inline
#else
#define DSP_C3X_FAST_INLINE inline
#endif

namespace dsp::c3x {

inline constexpr std::int32_t kExpZero = -128;
inline constexpr std::uint32_t kSign = 0x80000000u;

// A 40-bit register as the model's arithmetic sees it: the exponent and the 33-bit
// two's-complement mantissa S (value S * 2^(exp - 31); S in [2^31, 2^32) for 01.f, in
// [-2^32, -2^31) for 10.f) in one 64-bit integer. The low 32 bits of s are always the register's
// mantissa word XOR the sign bit, so a zero (exp -128) keeps whatever mantissa bits the model
// would keep (it passes a zero operand's bits through ADDF and STF).
struct Reg {
  std::int32_t exp;
  std::int64_t s;
};

// The 33-bit S of a mantissa word W: low 32 bits W ^ sign bit, the upper bits minus the sign.
DSP_C3X_FAST_INLINE constexpr std::int64_t mantissa33(std::uint32_t w) noexcept {
  return static_cast<std::int64_t>(static_cast<std::int32_t>(w ^ kSign)) ^
         static_cast<std::int64_t>(0xFFFFFFFF00000000u);
}

DSP_C3X_FAST_INLINE constexpr Reg to_reg(c3x_ext a) noexcept { return Reg{a.exp, mantissa33(a.mant)}; }
DSP_C3X_FAST_INLINE constexpr c3x_ext to_ext(Reg r) noexcept {
  return c3x_ext{r.exp, static_cast<dsp_u32>(static_cast<std::uint32_t>(r.s) ^ kSign)};
}

inline constexpr Reg kZero{kExpZero, std::int64_t{1} << 31};  // the model's c3x_ext_zero()

// LDF: single word to register (low 8 mantissa bits zero).
DSP_C3X_FAST_INLINE constexpr Reg load(std::uint32_t w) noexcept {
  return Reg{static_cast<std::int8_t>(static_cast<std::uint8_t>(w >> 24)), mantissa33(w << 8)};
}

// STF: truncates the low 8 mantissa bits.
DSP_C3X_FAST_INLINE constexpr std::uint32_t store(Reg a) noexcept {
  return ((static_cast<std::uint32_t>(a.exp + 256) & 0xFFu) << 24) | ((static_cast<std::uint32_t>(a.s) ^ kSign) >> 8);
}

// load(store(r)): STF then LDF is clearing the low 8 mantissa bits (the exponent byte round-trips,
// and clearing bits 0-7 of S keeps the sign relation between bit 31 and the upper bits).
DSP_C3X_FAST_INLINE constexpr Reg reload(Reg r) noexcept { return Reg{r.exp, r.s & ~std::int64_t{0xFF}}; }

namespace detail {

DSP_C3X_FAST_INLINE constexpr Reg saturated(bool negative, unsigned& flags) noexcept {
  flags |= C3X_FLAG_V;  // the most positive or most negative extended value
  return Reg{127, negative ? -(std::int64_t{1} << 32) : (std::int64_t{1} << 32) - 1};
}

DSP_C3X_FAST_INLINE constexpr Reg flushed(unsigned& flags) noexcept {
  flags |= C3X_FLAG_UF;
  return kZero;
}

// Leading zeros of a 64-bit value, 64 for 0.
DSP_C3X_FAST_INLINE constexpr int clz64(std::uint64_t v) noexcept { return std::countl_zero(v); }

// The model's pack(): normalise S * 2^(exp - 31), |S| < 2^33. S = 0 gives zero without a flag;
// S = -1 normalises by a full 32-bit shift, as in the model (SPRU031 Example 5-15).
DSP_C3X_FAST_INLINE constexpr Reg normalise(std::int64_t s, std::int32_t exp, unsigned& flags) noexcept {
  if (s == 0) return kZero;
  // For S < 0 the leading sign bits of S are the leading zeros of ~S: normalised means the
  // leading one of v = S ^ (S >> 63) is bit 31 (S in [2^31, 2^32) or [-2^32, -2^31)). The
  // shift is left by c - 1 (c = 0: right by one, discarding the LSB toward minus infinity; c = 33
  // for S = -1), done as << c then an arithmetic >> 1, without a branch on the direction.
  // (2v + 1 has one leading zero fewer than v and is never 0.)
  const std::uint64_t v = static_cast<std::uint64_t>(s ^ (s >> 63));
  const int c = clz64((v << 1) | 1u) - 30;  // 0 .. 33
  s = static_cast<std::int64_t>(static_cast<std::uint64_t>(s) << c) >> 1;
  exp += 1 - c;
  if (exp > 127) [[unlikely]]
    return saturated(s < 0, flags);
  if (exp < -127) [[unlikely]]
    return flushed(flags);
  return Reg{exp, s};
}

// ADDF (negate_b false) / SUBF (true) of two nonzero registers: the operand with the smaller
// exponent is shifted right (LSBs discarded, at most 63 places: beyond 33 the result is 0 or -1,
// as the model's shifter gives), the 33-bit mantissas are added exactly and normalised.
DSP_C3X_FAST_INLINE constexpr Reg add_nonzero(Reg a, Reg b, bool negate_b, unsigned& flags) noexcept {
  const std::int32_t exp = a.exp >= b.exp ? a.exp : b.exp;
  const int da = exp - a.exp, db = exp - b.exp;
  const std::int64_t sa = a.s >> (da < 63 ? da : 63);
  const std::int64_t sb = b.s >> (db < 63 ? db : 63);
  return normalise(negate_b ? sa - sb : sa + sb, exp, flags);
}

}  // namespace detail

// NEGF (the model's case analysis on the mantissa word)
DSP_C3X_FAST_INLINE constexpr Reg negf(Reg a, unsigned& flags) noexcept {
  const std::uint32_t w = static_cast<std::uint32_t>(a.s) ^ kSign;
  if (a.exp == kExpZero) return kZero;
  if (w & 0x7FFFFFFFu) return Reg{a.exp, mantissa33(0u - w)};
  if (w & kSign) {  // -(-2 * 2^e) = 1.0 * 2^(e+1)
    if (a.exp + 1 > 127) return detail::saturated(false, flags);
    return Reg{a.exp + 1, std::int64_t{1} << 31};
  }
  if (a.exp - 1 < -127) return detail::flushed(flags);  // -(1.0 * 2^e) = 10.0b * 2^(e-1)
  return Reg{a.exp - 1, -(std::int64_t{1} << 32)};
}

// ADDF: a zero operand returns the other one unchanged, as in the model.
DSP_C3X_FAST_INLINE constexpr Reg addf(Reg a, Reg b, unsigned& flags) noexcept {
  if (a.exp == kExpZero) return b;
  if (b.exp == kExpZero) return a;
  return detail::add_nonzero(a, b, false, flags);
}

// SUBF
DSP_C3X_FAST_INLINE constexpr Reg subf(Reg a, Reg b, unsigned& flags) noexcept {
  if (b.exp == kExpZero) return a;
  if (a.exp == kExpZero) return negf(b, flags);
  return detail::add_nonzero(a, b, true, flags);
}

// MPYF: 24-bit operand mantissas (the low 8 bits of an extended operand ignored: S >> 8 is the
// 25-bit signed 01.f / 10.f), their exact signed product P (|P| in (2^46, 2^48], >= 2^46 when
// positive), and a normalising arithmetic right shift of 15 + 0, 1 or 2 bits: floor(P / 2^k),
// which is the model's truncated magnitude for a positive product and its -ceil(|P| / 2^k) for a
// negative one. The extra shift is 1 from |P| >= 2^47 (positive) or > 2^47 (negative), 2 from
// P = 2^48: both read off v = P ^ (P >> 63) (P, or |P| - 1 when negative).
DSP_C3X_FAST_INLINE constexpr Reg mpyf(Reg a, Reg b, unsigned& flags) noexcept {
  if (a.exp == kExpZero || b.exp == kExpZero) return kZero;
  const std::int64_t p = (a.s >> 8) * (b.s >> 8);
  const std::uint64_t v = static_cast<std::uint64_t>(p ^ (p >> 63));
  const int sh = static_cast<int>(v >= (std::uint64_t{1} << 47)) + static_cast<int>(v >= (std::uint64_t{1} << 48));
  const std::int64_t s = p >> (15 + sh);
  const std::int32_t exp = a.exp + b.exp + sh;
  if (exp > 127) [[unlikely]]
    return detail::saturated(p < 0, flags);
  if (exp < -127) [[unlikely]]
    return detail::flushed(flags);
  return Reg{exp, s};
}

// FLOAT of an unsigned 32-bit integer: exact (32 significant bits fit the extended mantissa),
// the value c3x_ext_from_double((double)i) gives.
DSP_C3X_FAST_INLINE constexpr Reg float_u32(std::uint32_t i) noexcept {
  if (i == 0) return kZero;
  const int lz = std::countl_zero(i);
  return Reg{31 - lz, static_cast<std::int64_t>(i << lz)};
}

// c3x_to_double without ldexp: the 25-bit signed mantissa times an exact power of two.
DSP_C3X_FAST_INLINE double to_double(std::uint32_t w) noexcept {
  const int e = static_cast<std::int8_t>(static_cast<std::uint8_t>(w >> 24));
  if (e == kExpZero) return 0.0;
  const std::int32_t f = static_cast<std::int32_t>(w & 0x7FFFFFu);
  const std::int32_t m = (w & 0x800000u) ? f - 0x1000000 : f + 0x800000;  // 10.f or 01.f, units 2^-23
  const double scale = std::bit_cast<double>(static_cast<std::uint64_t>(e - 23 + 1023) << 52);
  return static_cast<double>(m) * scale;
}

}  // namespace dsp::c3x
