/*
 * kf_fast.h - host-only fast loops of the filter core's fixed-gain phase (implemented in C++,
 * kf_fast.cpp). Internal to dsp_filter: kf_core.c calls them from kf_<v>_run,
 * kf_<v>_run_values and kf_<v>_run_words_values when built with KF_HOST_FAST (the dbl, f32 and
 * c3x variants, never the board's nat build). Callers use those entry points.
 *
 * Precondition: kf_<v>_fixed_gain(s) is 1 and at least one fixed-gain step has just been taken
 * (s->cycles holds its modelled cycles, which every fixed-gain step repeats).
 * Effect: exactly that of count kf_<v>_step calls (or kf_<v>_step_value of the values, or of the
 * words' exact values): out, x, index and faults; the loops perform the same operations in the
 * same order on the same stored values. in and out may be the same array.
 */
#ifndef KF_FAST_H
#define KF_FAST_H

#include "kf_core.h"

#ifdef __cplusplus
extern "C" {
#endif

#define KF_DECLARE_FAST(v)                                                                      \
    void kf_##v##_fixed_gain_run(kf_##v##_state *s, const dsp_u32 *in, dsp_u32 *out,            \
                                 dsp_u32 count);                                                \
    void kf_##v##_fixed_gain_run_values(kf_##v##_state *s, const double *in, double *out,       \
                                        dsp_u32 count);                                         \
    void kf_##v##_fixed_gain_run_words_values(kf_##v##_state *s, const dsp_u32 *in,             \
                                              double *out, dsp_u32 count);

KF_DECLARE_FAST(dbl)
KF_DECLARE_FAST(f32)
KF_DECLARE_FAST(c3x)

#ifdef __cplusplus
}
#endif
#endif /* KF_FAST_H */
