// kf_fast.cpp - the filter core's fixed-gain phase as fast host loops (declarations and contract:
// kf_fast.h; docs/filter.md, "Batch runs and the fast host path").
//
// Once the gain is fixed (form STEADY, or the covariance recursion at its bitwise fixed point)
// a step of kf_core.c is: de-trend, x_p = T x, x = x_p + K (u - x_p[0]), output. The loop below
// is that branch of kf_step_core written once more, operation for operation in the same order,
// on the same stored (single-word) values, with these changes, none of which alters a result:
//   - the state lives in locals for the whole run and is written back at the end;
//   - n and the form are template parameters, so the loops over the state are unrolled;
//   - the C3x arithmetic is the inline exact one of c3x_fast.hpp instead of the calls into
//     c3x_float.c, and the flags are ORed into the faults once at the end (OR is all a step does
//     with them);
//   - in the double variant, the trend is computed once when it cannot depend on the index.
// No cycles are counted here: kf_<v>_run takes them from the fixed-gain step it ran first.
// tests/filter/test_kf_fast.cpp compares these loops with kf_<v>_step word for word.
#include "kf_fast.h"

#include <cstdint>
#include <cstring>
#include <type_traits>

#include "c3x_fast.hpp"
#include "c3x_float.h"

namespace {

// The arithmetic of one variant: the primitives of kf_core.c (ld/st/add/sub/mul, FLOAT of the
// index, the finite test) and its input/output conversions (word_to_mem, mem_to_word,
// value_to_mem, mem_to_value).
template <class Float, class State>
struct IeeeArith {
  using state = State;
  using reg = Float;
  using mem = Float;
  DSP_C3X_FAST_INLINE static mem from_state(mem m) { return m; }
  DSP_C3X_FAST_INLINE static mem to_state(mem m) { return m; }
  DSP_C3X_FAST_INLINE static reg ld(mem m) { return m; }
  DSP_C3X_FAST_INLINE static mem st(reg r) { return r; }
  DSP_C3X_FAST_INLINE static reg add(reg a, reg b) { return a + b; }
  DSP_C3X_FAST_INLINE static reg sub(reg a, reg b) { return a - b; }
  DSP_C3X_FAST_INLINE static reg mul(reg a, reg b) { return a * b; }
  DSP_C3X_FAST_INLINE static reg from_index(dsp_u32 i) { return static_cast<reg>(i); }
  DSP_C3X_FAST_INLINE static bool finite(mem a) {
    const mem d = a - a;  // 0 for every finite a, NaN for inf and NaN
    return d == static_cast<mem>(0);
  }
  DSP_C3X_FAST_INLINE static bool word_in(dsp_u32 w, mem& out) {
    out = static_cast<mem>(dsp::c3x::to_double(w));
    return finite(out);
  }
  DSP_C3X_FAST_INLINE static dsp_u32 word_out(mem m) { return c3x_from_double(static_cast<double>(m)); }
  DSP_C3X_FAST_INLINE static mem value_in(double v) { return static_cast<mem>(v); }
  DSP_C3X_FAST_INLINE static double value_out(mem m) { return static_cast<double>(m); }
  // Computing m once helps the double reference (up to ~10 % in bench_filter), not IEEE single.
  static constexpr bool hoist_trend = std::is_same_v<Float, double>;
  // m(k) = bias + t (trend1 + trend2 t), t = k dt, is the same for every k when both trends are
  // +0 and t is finite for every 32-bit k (the largest |t| is that of k = 2^32 - 1): then
  // trend2 t and t (trend1 + trend2 t) are zeros whose sign is that of t, which is the sign of
  // dt for every k (0 dt included).
  static bool trend_is_constant(const State* s) {
    const mem zero = 0;
    return std::memcmp(&s->trend1, &zero, sizeof zero) == 0 && std::memcmp(&s->trend2, &zero, sizeof zero) == 0 &&
           finite(mul(from_index(0xFFFFFFFFu), ld(s->dt)));
  }
  unsigned flags = 0;  // the IEEE variants raise no arithmetic flags
};
using DoubleArith = IeeeArith<double, kf_dbl_state>;
using SingleArith = IeeeArith<float, kf_f32_state>;

// A stored word is held in the loop as the register LDF would load from it (low 8 mantissa
// bits zero): word -> load -> store gives the word back, and for every register r,
// load(store(r)) is r with the low 8 bits of its mantissa cleared, so STF + LDF become one AND.
struct C3xArith {
  using state = kf_c3x_state;
  using reg = dsp::c3x::Reg;
  using mem = dsp::c3x::Reg;  // a word, as load() gives it
  DSP_C3X_FAST_INLINE static mem from_state(dsp_u32 w) { return dsp::c3x::load(w); }
  DSP_C3X_FAST_INLINE static dsp_u32 to_state(mem m) { return dsp::c3x::store(m); }
  DSP_C3X_FAST_INLINE static reg ld(mem m) { return m; }
  DSP_C3X_FAST_INLINE static mem st(reg r) { return dsp::c3x::reload(r); }
  DSP_C3X_FAST_INLINE reg add(reg a, reg b) { return dsp::c3x::addf(a, b, flags); }
  DSP_C3X_FAST_INLINE reg sub(reg a, reg b) { return dsp::c3x::subf(a, b, flags); }
  DSP_C3X_FAST_INLINE reg mul(reg a, reg b) { return dsp::c3x::mpyf(a, b, flags); }
  DSP_C3X_FAST_INLINE static reg from_index(dsp_u32 i) { return dsp::c3x::float_u32(i); }
  DSP_C3X_FAST_INLINE static bool finite(mem) { return true; }  // every C3x word is a number
  DSP_C3X_FAST_INLINE static bool word_in(dsp_u32 w, mem& out) {
    out = dsp::c3x::load(w);
    return true;
  }
  DSP_C3X_FAST_INLINE static dsp_u32 word_out(mem m) { return dsp::c3x::store(m); }
  DSP_C3X_FAST_INLINE static mem value_in(double v) { return dsp::c3x::load(c3x_from_double(v)); }
  DSP_C3X_FAST_INLINE static double value_out(mem m) { return dsp::c3x::to_double(dsp::c3x::store(m)); }
  static constexpr bool hoist_trend = false;  // no gain measured: the loop is latency-bound
  unsigned flags = 0;  // C3X_FLAG_V / _UF, the same bits as KF_FAULT_OVERFLOW / _UNDERFLOW
};

// What goes in and out: C3x words (kf_<v>_step), values (kf_<v>_step_value), or words in and
// values out (kf_<v>_step_value of the word's exact value).
enum class Io { words, values, words_values };
template <Io io>
struct IoTypes {
  using in = std::conditional_t<io == Io::values, double, dsp_u32>;
  using out = std::conditional_t<io == Io::words, dsp_u32, double>;
};

// ConstantTrend: A::trend_is_constant(s) holds, so m is computed once (for the first sample)
// instead of per sample (A::hoist_trend: only where that is faster).
template <class A, unsigned N, bool Harvey, Io io, bool ConstantTrend>
void fixed_gain_loop(typename A::state* s, const typename IoTypes<io>::in* in, typename IoTypes<io>::out* out,
                     dsp_u32 count) {
  using reg = typename A::reg;
  using mem = typename A::mem;
  A ar;
  mem x[N], k[N], phi[N];
  for (unsigned i = 0; i < N; ++i) {
    x[i] = A::from_state(s->x[i]);
    k[i] = A::from_state(s->k[i]);
    phi[i] = A::from_state(s->phi[i]);
  }
  const mem dt = A::from_state(s->dt), bias = A::from_state(s->bias), trend1 = A::from_state(s->trend1),
            trend2 = A::from_state(s->trend2);
  dsp_u32 index = s->index;
  dsp_u32 faults = 0;
  // de-trend: m = bias + t (trend1 + trend2 t), t = index dt
  const auto trend = [&](dsp_u32 k) {
    const reg t = ar.mul(A::from_index(k), ar.ld(dt));
    return ar.add(ar.ld(bias), ar.mul(t, ar.add(ar.ld(trend1), ar.mul(ar.ld(trend2), t))));
  };
  reg m_constant{};
  if constexpr (ConstantTrend) {
    if (count > 0) m_constant = trend(index);
  }
  for (dsp_u32 j = 0; j < count; ++j) {
    mem zin;
    if constexpr (io == Io::words) {
      if (!A::word_in(in[j], zin)) faults |= KF_FAULT_NONFINITE;
    } else if constexpr (io == Io::values) {
      zin = A::value_in(in[j]);
    } else {
      zin = A::value_in(dsp::c3x::to_double(in[j]));
    }
    const reg z = ar.ld(zin);
    reg m;
    if constexpr (ConstantTrend) {
      m = m_constant;
    } else {
      m = trend(index);
    }
    const reg u = ar.sub(z, m);
    // state prediction xp = T x
    mem xp[N];
    if constexpr (Harvey) {
      const reg x0 = ar.ld(x[0]);
      for (unsigned i = 0; i < N; ++i) {
        reg v = ar.mul(ar.ld(phi[i]), x0);
        if (i + 1 < N) v = ar.add(v, ar.ld(x[i + 1]));
        xp[i] = ar.st(v);
      }
    } else {
      reg acc = ar.mul(ar.ld(phi[0]), ar.ld(x[0]));
      for (unsigned i = 1; i < N; ++i) acc = ar.add(acc, ar.mul(ar.ld(phi[i]), ar.ld(x[i])));
      xp[0] = ar.st(acc);
      for (unsigned i = 1; i < N; ++i) xp[i] = x[i - 1];
    }
    const reg innov = ar.sub(u, ar.ld(xp[0]));
    for (unsigned i = 0; i < N; ++i) x[i] = ar.st(ar.add(ar.ld(xp[i]), ar.mul(ar.ld(k[i]), innov)));
    const mem y = ar.st(ar.add(ar.ld(x[0]), m));
    index = (index + 1u) & DSP_U32_MASK;
    if (!A::finite(y) || !A::finite(x[0])) faults |= KF_FAULT_NONFINITE;
    if constexpr (io == Io::words) {
      out[j] = A::word_out(y);
    } else {
      out[j] = A::value_out(y);
    }
  }
  for (unsigned i = 0; i < N; ++i) s->x[i] = A::to_state(x[i]);
  s->index = index;
  s->faults |= faults | static_cast<dsp_u32>(ar.flags);
}

template <class A, unsigned N, Io io>
void dispatch_n(typename A::state* s, const typename IoTypes<io>::in* in, typename IoTypes<io>::out* out,
                dsp_u32 count) {
  const bool harvey = s->form != KF_FORM_PAPER;
  if constexpr (A::hoist_trend) {
    if (A::trend_is_constant(s)) {
      return harvey ? fixed_gain_loop<A, N, true, io, true>(s, in, out, count)
                    : fixed_gain_loop<A, N, false, io, true>(s, in, out, count);
    }
  }
  return harvey ? fixed_gain_loop<A, N, true, io, false>(s, in, out, count)
                : fixed_gain_loop<A, N, false, io, false>(s, in, out, count);
}

template <class A, Io io>
void dispatch(typename A::state* s, const typename IoTypes<io>::in* in, typename IoTypes<io>::out* out,
              dsp_u32 count) {
  switch (s->n) {
    case 1: return dispatch_n<A, 1, io>(s, in, out, count);
    case 2: return dispatch_n<A, 2, io>(s, in, out, count);
    case 3: return dispatch_n<A, 3, io>(s, in, out, count);
    case 4: return dispatch_n<A, 4, io>(s, in, out, count);
    default: return;  // unreachable: kf_<v>_fixed_gain requires 1 <= n <= 4
  }
}

}  // namespace

// The entry points of kf_fast.h, one set per variant.
#define KF_FAST_ENTRIES(v, Arith)                                                                      \
  void kf_##v##_fixed_gain_run(kf_##v##_state* s, const dsp_u32* in, dsp_u32* out, dsp_u32 count) {   \
    dispatch<Arith, Io::words>(s, in, out, count);                                                     \
  }                                                                                                    \
  void kf_##v##_fixed_gain_run_values(kf_##v##_state* s, const double* in, double* out, dsp_u32 count) { \
    dispatch<Arith, Io::values>(s, in, out, count);                                                    \
  }                                                                                                    \
  void kf_##v##_fixed_gain_run_words_values(kf_##v##_state* s, const dsp_u32* in, double* out,        \
                                            dsp_u32 count) {                                           \
    dispatch<Arith, Io::words_values>(s, in, out, count);                                              \
  }

extern "C" {
KF_FAST_ENTRIES(dbl, DoubleArith)
KF_FAST_ENTRIES(f32, SingleArith)
KF_FAST_ENTRIES(c3x, C3xArith)
}  // extern "C"
