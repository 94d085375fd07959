/*
 * kf_core.h - the per-sample Kalman filter of the board (C89, pure: no heap, no I/O).
 *
 * One source (kf_core.c) builds in several arithmetics; each build gets its own name prefix so
 * the variants coexist in one host binary:
 *
 *   prefix    KF_ARITH          arithmetic                               "memory" type
 *   kf_dbl_   KF_ARITH_DOUBLE   host double: the golden reference        double
 *   kf_f32_   KF_ARITH_IEEE32   IEEE-754 single (float)                  float
 *   kf_c3x_   KF_ARITH_C3X      TMS320C3x model (c3x_float.h): 40-bit    dsp_u32 (C3x single word)
 *                               registers, single-precision stores
 *   kf_nat_   KF_ARITH_NATIVE   the board build with TI's compiler:      float (= C3x float there)
 *                               plain C float operators; faults from ST's LV/LUF (on the host:
 *                               IEEE single, each result range-checked; docs/filter.md)
 *
 * Every variant has the same API (replace <v> by dbl, f32, c3x, nat):
 *
 *   int     kf_<v>_configure(kf_<v>_state *s, const kf_config *cfg);  KF_OK or KF_E_*; then reset
 *   void    kf_<v>_reset(kf_<v>_state *s);          x = 0, P = p0*I, sample index 0, faults cleared
 *   dsp_u32 kf_<v>_step(kf_<v>_state *s, dsp_u32 in_word);   one sample: C3x word in, C3x word out
 *   double  kf_<v>_step_value(kf_<v>_state *s, double z);    the same with values (the reference
 *                                                            entry; the variant quantises z first)
 *   dsp_u32 kf_<v>_faults(const kf_<v>_state *s);            latched KF_FAULT_* bits
 *   dsp_u32 kf_<v>_cycles(const kf_<v>_state *s);            modelled C3x cycles of the last step
 *                                                            (kf_c3x_ only; 0 in other variants)
 *   void    kf_<v>_snapshot(const kf_<v>_state *s, kf_snapshot *out);   state for tests/host
 *   dsp_u32 kf_<v>_run(kf_<v>_state *s, const dsp_u32 *in, dsp_u32 *out, dsp_u32 count);
 *           count samples in a row, exactly as count kf_<v>_step calls (out[i], state, faults,
 *           last cycles); returns the sum of the steps' modelled cycles (mod 2^32). in and out
 *           may be the same array. The host builds (dbl, f32, c3x) take a fast exact loop in the
 *           fixed-gain phase (kf_fast.h); the board build is the plain loop.
 *   void    kf_<v>_run_values(kf_<v>_state *s, const double *in, double *out, dsp_u32 count);
 *           the same for kf_<v>_step_value
 *   void    kf_<v>_run_words_values(kf_<v>_state *s, const dsp_u32 *in, double *out, dsp_u32 count);
 *           C3x words in, values out: kf_<v>_step_value of each word's exact value (the host's
 *           reference over board input)
 *   int     kf_<v>_fixed_gain(const kf_<v>_state *s);   1 when the next step runs with a fixed
 *           gain: configured, and form STEADY or the covariance at its fixed point (p_fixed)
 *
 * Filter (docs/filter.md): the input z(k) is de-trended, u = z - m(k) with
 * m(k) = bias + trend1*t + trend2*t^2, t = k*dt (k = sample index since reset); the state-space
 * filter runs on u; the output is y(k) = Z x(k|k) + m(k), so the mean/trend passes unchanged.
 *   KF_FORM_PAPER : the published filter: companion AR(p) state [x(k) .. x(k-p+1)],
 *                   A = [[phi1..phip],[I 0]], Q = diag(sigma_a^2, 0, ...): the MA term drops out.
 *   KF_FORM_ARMA  : Harvey's ARMA(p,q) form, n = max(p, q+1): T = [phi | I ; 0],
 *                   g = [1 theta1 .. theta_{n-1}]^T, Q = sigma_a^2 g g^T.
 *   KF_FORM_STEADY: Harvey's form with the host-computed steady-state gain (cfg->gain_word),
 *                   no covariance recursion: x = T x + K (u - Z T x).
 * Full forms: predict x = T x, P = T P T^T + Q; S = P00 + R; K = P(:,0)/S; x += K (u - x0);
 * P = (I-KZ) P (I-KZ)^T + K R K^T (Joseph form, upper triangle computed and mirrored so P stays
 * exactly symmetric). When the stored P after an update equals the stored P before it bit for
 * bit, the recursion has reached its fixed point (it does not depend on the data), so the
 * covariance update is skipped from then on: exact, not an approximation.
 */
#ifndef KF_CORE_H
#define KF_CORE_H

#include "dsp_types.h"

#ifdef __cplusplus
extern "C" {
#endif

#define KF_MAX_STATE 4u
#define KF_MAX_P     4u
#define KF_MAX_Q     3u

/* forms: the values of wire.h's WIRE_FORM_* (checked at compile time where the two meet,
 * dsp-bridge/firmware/fw_kf_ops.c; the core itself does not depend on the wire) */
#define KF_FORM_PAPER  1u
#define KF_FORM_ARMA   2u
#define KF_FORM_STEADY 3u

/* configure() results */
#define KF_OK            0
#define KF_E_NULL       -1  /* null state or config */
#define KF_E_FORM       -2  /* unknown form */
#define KF_E_ORDER      -3  /* p > 4, q > 3, p == 0 (PAPER), max(p, q+1) > 4 */
#define KF_E_R          -4  /* R not > 0 (or not finite in this arithmetic) */
#define KF_E_Q          -5  /* sigma_a^2 < 0 (or not finite) */
#define KF_E_P0         -6  /* p0 not > 0 for the full forms */
#define KF_E_DT         -7  /* dt < 0 */
#define KF_E_VALUE      -8  /* a coefficient is not representable in this arithmetic */

/* latched fault bits (kf_<v>_faults); cleared by reset/configure */
#define KF_FAULT_OVERFLOW       0x01u  /* C3X_FLAG_V: a result saturated (kf_nat: ST.LV) */
#define KF_FAULT_UNDERFLOW      0x02u  /* C3X_FLAG_UF: a nonzero result flushed to zero (ST.LUF) */
#define KF_FAULT_NONFINITE      0x04u  /* IEEE/double variants: inf or NaN produced */
#define KF_FAULT_INNOVATION     0x08u  /* S = P00 + R not > 0: update skipped this sample */
#define KF_FAULT_NOT_CONFIGURED 0x10u  /* step() before a successful configure(); output 0 */

/* CONFIGURE as C3x single words: the fields of wire_configure, same names and order (the firmware
 * copies them with a loop generated from wire.h's table; fw_kf_ops.c checks the sizes agree).
 * For PAPER theta is ignored (the published filter drops it); gain_word only for STEADY. */
typedef struct kf_config {
    unsigned form;          /* KF_FORM_* */
    unsigned p, q;          /* AR and MA orders */
    dsp_u32 phi_word[4];
    dsp_u32 theta_word[3];
    dsp_u32 q_word;         /* sigma_a^2 */
    dsp_u32 r_word;         /* measurement noise variance R */
    dsp_u32 p0_word;        /* P(0) = p0 * I */
    dsp_u32 gain_word[4];   /* steady-state gain (STEADY) */
    dsp_u32 bias_word;      /* units */
    dsp_u32 trend1_word;    /* units per second */
    dsp_u32 trend2_word;    /* units per second^2 */
    dsp_u32 dt_word;        /* seconds */
} kf_config;

/* A variant-independent view of the state, in double (TI's double is single: fine for the board). */
typedef struct kf_snapshot {
    unsigned n;             /* state dimension */
    unsigned p_fixed;       /* 1 once the covariance recursion reached its fixed point */
    dsp_u32 index;          /* samples since reset */
    dsp_u32 faults;
    double x[4];            /* x(k|k) */
    double P[4][4];         /* P(k|k) (zero for STEADY) */
    double k[4];            /* gain used at the last step */
} kf_snapshot;

/* State body, one memory type per variant. Everything here is what the board keeps in RAM. */
#define KF_STATE_BODY(mem_t)                                                              \
    unsigned configured;                                                                  \
    unsigned form;                                                                        \
    unsigned n;             /* state dimension */                                         \
    mem_t phi[4];           /* AR coefficients, zero beyond p */                          \
    mem_t qm[4][4];         /* Q = sigma_a^2 g g^T (upper triangle used) */               \
    mem_t r, p0;                                                                          \
    mem_t bias, trend1, trend2, dt;                                                       \
    mem_t x[4];                                                                           \
    mem_t P[4][4];                                                                        \
    mem_t k[4];             /* gain (the configured one for STEADY) */                    \
    dsp_u32 index;          /* sample index since reset, the t of the trend */            \
    unsigned p_fixed;                                                                     \
    dsp_u32 faults;                                                                       \
    dsp_u32 cycles;         /* modelled C3x cycles of the last step (C3X variant) */

typedef struct kf_dbl_state { KF_STATE_BODY(double) } kf_dbl_state;
typedef struct kf_f32_state { KF_STATE_BODY(float) } kf_f32_state;
typedef struct kf_c3x_state { KF_STATE_BODY(dsp_u32) } kf_c3x_state;
typedef struct kf_nat_state { KF_STATE_BODY(float) } kf_nat_state;

#define KF_DECLARE_VARIANT(v)                                                    \
    int kf_##v##_configure(kf_##v##_state *s, const kf_config *cfg);             \
    void kf_##v##_reset(kf_##v##_state *s);                                      \
    dsp_u32 kf_##v##_step(kf_##v##_state *s, dsp_u32 in_word);                   \
    double kf_##v##_step_value(kf_##v##_state *s, double z);                     \
    dsp_u32 kf_##v##_faults(const kf_##v##_state *s);                            \
    dsp_u32 kf_##v##_cycles(const kf_##v##_state *s);                            \
    void kf_##v##_snapshot(const kf_##v##_state *s, kf_snapshot *out);          \
    dsp_u32 kf_##v##_run(kf_##v##_state *s, const dsp_u32 *in, dsp_u32 *out,     \
                         dsp_u32 count);                                         \
    void kf_##v##_run_values(kf_##v##_state *s, const double *in, double *out,   \
                             dsp_u32 count);                                     \
    void kf_##v##_run_words_values(kf_##v##_state *s, const dsp_u32 *in,         \
                                   double *out, dsp_u32 count);                  \
    int kf_##v##_fixed_gain(const kf_##v##_state *s);

KF_DECLARE_VARIANT(dbl)
KF_DECLARE_VARIANT(f32)
KF_DECLARE_VARIANT(c3x)
KF_DECLARE_VARIANT(nat)

/* Modelled cycle counts of the C3x variant (docs/filter.md, "Cycle model"). */
#define KF_C3X_CYCLES_CALL  12u  /* CALL + RETS + frame set-up / register saves of kf_step */
#define KF_C3X_CYCLES_RCP   35u  /* TI's inverse routine: ~27 instructions + CALL (4) + RETS (4) */

#ifdef __cplusplus
}
#endif
#endif /* KF_CORE_H */
