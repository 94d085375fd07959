/*
 * kf_core.c - the one source of the per-sample Kalman filter (C89). API and filter: kf_core.h;
 * numerics, storage rules and the cycle model: docs/filter.md.
 *
 * Built once per arithmetic: define KF_ARITH to one of the KF_ARITH_* values below before
 * compiling (the kf_<v>.c wrappers do, or -DKF_ARITH=...). The arithmetic is reached only through
 * the small set of primitives below (ld/st/add/sub/mul/rcp), so every variant executes the same
 * operation sequence; only the rounding differs.
 *
 * Storage rule (the C3x compiler's, docs/filter.md): every element of an array (state x, P, K,
 * and the temporary vectors/matrices of one step) and the output live in memory as single
 * precision (kf_mem; the C3x STF truncates the 40-bit register to the 32-bit word); scalar
 * temporaries of one expression (trend m, innovation, S, 1/S, R*K_i, dot-product accumulators)
 * stay in 40-bit extended registers (kf_reg).
 */
#include "kf_core.h"

#define KF_ARITH_DOUBLE 1
#define KF_ARITH_IEEE32 2
#define KF_ARITH_C3X    3
#define KF_ARITH_NATIVE 4

#ifndef KF_ARITH
#error "define KF_ARITH (KF_ARITH_DOUBLE, KF_ARITH_IEEE32, KF_ARITH_C3X or KF_ARITH_NATIVE)"
#endif

#if KF_ARITH == KF_ARITH_DOUBLE
#define KF_FN(name) kf_dbl_##name
#define KF_STATE kf_dbl_state
#elif KF_ARITH == KF_ARITH_IEEE32
#define KF_FN(name) kf_f32_##name
#define KF_STATE kf_f32_state
#elif KF_ARITH == KF_ARITH_C3X
#define KF_FN(name) kf_c3x_##name
#define KF_STATE kf_c3x_state
#elif KF_ARITH == KF_ARITH_NATIVE
#define KF_FN(name) kf_nat_##name
#define KF_STATE kf_nat_state
#else
#error "unknown KF_ARITH"
#endif

/* KF_NAT_TARGET: 1 when the native variant is compiled by TI's C3x compiler for the board, 0 for
 * the host build of the same variant (docs/filter.md, "Numeric faults on the board").
 * The TMS320C3x/C4x C compiler (SPRU034) predefines _TMS320C3x (and _C3x) for every C3x target and
 * _TMS320C30/_C30, _TMS320C31/_C31, ... for the -v3x option; the -v33 spellings are listed too.
 * The names are from TI's manual as remembered and from GCC's c4x port, which mirrored them
 * (CPP_SPEC: -D_TMS320C3x -D_C3x -D_TMS320C30 -D_C30 ...); not checked against a TI compiler here.
 * A board build that defines none of them can say -DKF_NAT_TARGET=1. */
#if KF_ARITH == KF_ARITH_NATIVE && !defined(KF_NAT_TARGET)
#if defined(_TMS320C3x) || defined(_C3x) || defined(_TMS320C30) || defined(_TMS320C31) \
    || defined(_TMS320C32) || defined(_TMS320C33)
#define KF_NAT_TARGET 1
#else
#define KF_NAT_TARGET 0
#endif
#endif

#if KF_ARITH != KF_ARITH_NATIVE || !KF_NAT_TARGET
#include "c3x_float.h" /* the host's words <-> values (the board's float *is* the word) */
#endif
#if KF_ARITH == KF_ARITH_NATIVE && !KF_NAT_TARGET
#include <float.h>     /* FLT_MAX, FLT_MIN of the host's IEEE single: the range check */
#endif

/* Host builds only (the kf_dbl/f32/c3x.c wrappers): kf_<v>_run hands the fixed-gain phase to
 * the fast exact loops of kf_fast.cpp. Never defined for the board (KF_ARITH_NATIVE). */
#ifdef KF_HOST_FAST
#if KF_ARITH == KF_ARITH_NATIVE
#error "KF_HOST_FAST is for the host arithmetics only"
#endif
#include "kf_fast.h"
#endif

/* Per-step context: the flags the arithmetic raised and the modelled cycle count. */
typedef struct kf_ctx {
    unsigned flags;
    dsp_u32 cycles;
} kf_ctx;

/* ------------------------------------------------------------------------------------------ */
/* Arithmetic primitives                                                                      */
/* ------------------------------------------------------------------------------------------ */
#if KF_ARITH == KF_ARITH_C3X

typedef c3x_ext kf_reg;
typedef dsp_u32 kf_mem;
#define KF_CYC(cx, n) ((cx)->cycles += (dsp_u32)(n))

static kf_reg kf_zero(void) { return c3x_ext_zero(); }
static kf_reg ld(kf_ctx *cx, kf_mem m) { KF_CYC(cx, 1); return c3x_ext_from_single(m); }  /* LDF */
static kf_mem st(kf_ctx *cx, kf_reg r) { KF_CYC(cx, 1); return c3x_ext_to_single(r); }    /* STF */
/* the model ORs its C3X_FLAG_* bits into cx->flags (c3x_float.h) */
static kf_reg add(kf_ctx *cx, kf_reg a, kf_reg b) { KF_CYC(cx, 1); return c3x_addf(a, b, &cx->flags); }
static kf_reg sub(kf_ctx *cx, kf_reg a, kf_reg b) { KF_CYC(cx, 1); return c3x_subf(a, b, &cx->flags); }
static kf_reg mul(kf_ctx *cx, kf_reg a, kf_reg b) { KF_CYC(cx, 1); return c3x_mpyf(a, b, &cx->flags); }
static kf_reg rcp(kf_ctx *cx, kf_reg a) { KF_CYC(cx, KF_C3X_CYCLES_RCP); return c3x_rcp(a, &cx->flags); }
/* FLOAT: integer to extended, exact for 32-bit integers (32-bit mantissa). */
static kf_reg from_index(kf_ctx *cx, dsp_u32 i) { KF_CYC(cx, 1); return c3x_ext_from_double((double)i); }
static int reg_gt0(kf_reg a) { return c3x_cmpf(a, kf_zero()) > 0; }
static int reg_lt0(kf_reg a) { return c3x_cmpf(a, kf_zero()) < 0; }
static int mem_eq(kf_mem a, kf_mem b) { return a == b; }
static int mem_finite(kf_mem a) { (void)a; return 1; } /* every C3x word is a number */
static kf_mem mem_zero(void) { return c3x_ext_to_single(kf_zero()); }
static int word_to_mem(dsp_u32 w, kf_mem *out) { *out = w; return 1; }
static dsp_u32 mem_to_word(kf_mem m) { return m; }
static kf_mem value_to_mem(double v) { return c3x_from_double(v); }
static double mem_to_value(kf_mem m) { return c3x_to_double(m); }

#else /* the C float types */

#if KF_ARITH == KF_ARITH_DOUBLE
typedef double kf_reg;
typedef double kf_mem;
#else
typedef float kf_reg;
typedef float kf_mem;
#endif
#define KF_CYC(cx, n) ((void)(cx))

static kf_reg ld(kf_ctx *cx, kf_mem m) { (void)cx; return m; }
static kf_mem st(kf_ctx *cx, kf_reg r) { (void)cx; return r; }
#if KF_ARITH == KF_ARITH_NATIVE && !KF_NAT_TARGET
/* The native variant on the host: the board's operators in the host's IEEE single, each result
 * checked against the range the way the C3x's ST latches it (on the board the hardware does this,
 * kf_hw_collect below). Per operation, because an underflow leaves no trace in later values (a
 * flushed 1e-40 is just a zero), so a per-step look at the state cannot see it; the check is a few
 * compares (C89: no isnan/isfinite; r != r is NaN).
 *   overflow : |r| > FLT_MAX, inf or NaN (the C3x saturates instead and sets V);
 *   underflow: the result is below the normal range (|r| < FLT_MIN) although the exact result is
 *              not zero. For a sum or difference that is the result being subnormal: with
 *              gradual underflow an IEEE sum that is subnormal or zero is exact (so a zero sum is
 *              an exact cancellation, x - x, which is no underflow, as on the C3x); for a product
 *              it is a tiny result of two nonzero operands; for 1/a a tiny result of a finite a.
 * The C3x range differs at the bottom: its least normal is 2^-127, IEEE's 2^-126, so a result in
 * [2^-127, 2^-126) underflows here and not on the board (docs/filter.md). */
#define KF_NAT_OVER(r) ((r) != (r) || (r) > FLT_MAX || (r) < -FLT_MAX)
#define KF_NAT_TINY(r) ((r) < FLT_MIN && (r) > -FLT_MIN) /* zero or subnormal */
static kf_reg nat_sum(kf_ctx *cx, kf_reg r)
{
    if (KF_NAT_OVER(r)) {
        cx->flags |= KF_FAULT_OVERFLOW;
    } else if (KF_NAT_TINY(r) && r != (kf_reg)0) {
        cx->flags |= KF_FAULT_UNDERFLOW;
    }
    return r;
}
static kf_reg add(kf_ctx *cx, kf_reg a, kf_reg b) { return nat_sum(cx, a + b); }
static kf_reg sub(kf_ctx *cx, kf_reg a, kf_reg b) { return nat_sum(cx, a - b); }
static kf_reg mul(kf_ctx *cx, kf_reg a, kf_reg b)
{
    kf_reg r = a * b;
    if (KF_NAT_OVER(r)) {
        cx->flags |= KF_FAULT_OVERFLOW;
    } else if (KF_NAT_TINY(r) && a != (kf_reg)0 && b != (kf_reg)0) {
        cx->flags |= KF_FAULT_UNDERFLOW;
    }
    return r;
}
static kf_reg rcp(kf_ctx *cx, kf_reg a)
{
    kf_reg r = (kf_reg)1 / a;
    if (KF_NAT_OVER(r)) {
        cx->flags |= KF_FAULT_OVERFLOW;  /* 1/a of a subnormal a (the core never passes 0) */
    } else if (KF_NAT_TINY(r) && !KF_NAT_OVER(a)) {
        cx->flags |= KF_FAULT_UNDERFLOW; /* |a| > 2^126 */
    }
    return r;
}
#else
/* double, IEEE single (inf/NaN caught per step: KF_FAULT_NONFINITE) and the native variant on
 * the board (the C3x's own ST latches its faults: kf_hw_collect) */
static kf_reg add(kf_ctx *cx, kf_reg a, kf_reg b) { (void)cx; return a + b; }
static kf_reg sub(kf_ctx *cx, kf_reg a, kf_reg b) { (void)cx; return a - b; }
static kf_reg mul(kf_ctx *cx, kf_reg a, kf_reg b) { (void)cx; return a * b; }
static kf_reg rcp(kf_ctx *cx, kf_reg a) { (void)cx; return (kf_reg)1 / a; }
#endif
static kf_reg from_index(kf_ctx *cx, dsp_u32 i) { (void)cx; return (kf_reg)i; }
static int reg_gt0(kf_reg a) { return a > (kf_reg)0; }
static int reg_lt0(kf_reg a) { return a < (kf_reg)0; }
static int mem_eq(kf_mem a, kf_mem b) { return a == b; }
/* v - v is 0 for every finite v, NaN for inf and NaN. */
static int mem_finite(kf_mem a) { kf_mem d = a - a; return d == (kf_mem)0; }
static kf_mem mem_zero(void) { return (kf_mem)0; }

#if KF_ARITH == KF_ARITH_NATIVE && KF_NAT_TARGET
/* On the C3x, float is the C3x single word: reinterpret, convert nothing. */
typedef union kf_pun { dsp_u32 w; float f; } kf_pun;
static int word_to_mem(dsp_u32 w, kf_mem *out) { kf_pun p; p.w = w; *out = p.f; return 1; }
static dsp_u32 mem_to_word(kf_mem m) { kf_pun p; p.f = m; return p.w; }
static kf_mem value_to_mem(double v) { return (kf_mem)v; }
static double mem_to_value(kf_mem m) { return (double)m; }
#else
static int word_to_mem(dsp_u32 w, kf_mem *out)
{
    *out = (kf_mem)c3x_to_double(w); /* exact for double; for float exact in the normal range */
    return mem_finite(*out);
}
static dsp_u32 mem_to_word(kf_mem m) { return c3x_from_double((double)m); }
static kf_mem value_to_mem(double v) { return (kf_mem)v; }
static double mem_to_value(kf_mem m) { return (double)m; }
#endif

#endif /* arithmetic */

/* The board's hardware fault latches (native variant on the C3x): ST's LV (bit 5, latched
 * overflow) and LUF (bit 6, latched floating underflow), TMS320C3x User's Guide (SPRU031),
 * "Status Register" figure (13-6 in the 757-page edition): bits 0 C, 1 V, 2 Z, 3 N, 4 UF, 5 LV,
 * 6 LUF, 7 OVM, 8 RM, 9 reserved, 10 CF, 11 CE, 12 CC, 13 GIE. LV/LUF are set with V/UF by
 * every floating-point result and cleared only by a reset or a write to ST, so the step clears
 * them when it starts and reads them after its last floating-point result: one ANDN and one STI,
 * nothing per operation. Integer instructions also set V (signed overflow), hence LV: the read is
 * placed before the sample index is incremented (0x7FFFFFFF + 1 would set it). Other variants:
 * nothing to do (the C3x model and the host's native check set cx->flags per operation).
 * The asm lines are TI's asm("...") statement (a line of assembly each, leading blank: not a
 * label); the C name kf_nat_st_word is _kf_nat_st_word in assembly. LDP loads its data page
 * (needed in the big model, harmless in the small one, where all data shares one page). */
#if KF_ARITH == KF_ARITH_NATIVE && KF_NAT_TARGET
#define KF_C3X_ST_LV  0x20u
#define KF_C3X_ST_LUF 0x40u
volatile unsigned long kf_nat_st_word; /* ST as read by kf_hw_collect (read only by it) */
static void kf_hw_clear(void)
{
    asm("\tANDN\t060h,ST"); /* ST &= ~(LV | LUF) */
}
static void kf_hw_collect(kf_ctx *cx)
{
    unsigned long st_word;
    asm("\tLDP\t_kf_nat_st_word");
    asm("\tSTI\tST,@_kf_nat_st_word");
    st_word = kf_nat_st_word;
    if (st_word & KF_C3X_ST_LV) {
        cx->flags |= KF_FAULT_OVERFLOW;
    }
    if (st_word & KF_C3X_ST_LUF) {
        cx->flags |= KF_FAULT_UNDERFLOW;
    }
}
#else
static void kf_hw_clear(void) {}
static void kf_hw_collect(kf_ctx *cx) { (void)cx; }
#endif

/* ------------------------------------------------------------------------------------------ */
/* Configuration                                                                              */
/* ------------------------------------------------------------------------------------------ */

void KF_FN(reset)(KF_STATE *s)
{
    unsigned i, j;
    if (s == 0) {
        return;
    }
    for (i = 0; i < KF_MAX_STATE; ++i) {
        s->x[i] = mem_zero();
        for (j = 0; j < KF_MAX_STATE; ++j) {
            s->P[i][j] = (i == j && i < s->n && s->form != KF_FORM_STEADY) ? s->p0 : mem_zero();
        }
    }
    if (s->form != KF_FORM_STEADY) {
        for (i = 0; i < KF_MAX_STATE; ++i) {
            s->k[i] = mem_zero();
        }
    }
    s->index = 0;
    s->p_fixed = 0;
    s->faults = 0;
    s->cycles = 0;
    kf_hw_clear();
}

int KF_FN(configure)(KF_STATE *s, const kf_config *cfg)
{
    kf_mem phi[4], g[4], gain[4], q, r, p0, bias, tr1, tr2, dt;
    unsigned n, i, j;
    kf_ctx cx;
    int ok = 1;

    if (s == 0 || cfg == 0) {
        return KF_E_NULL;
    }
    if (cfg->form != KF_FORM_PAPER && cfg->form != KF_FORM_ARMA && cfg->form != KF_FORM_STEADY) {
        return KF_E_FORM;
    }
    if (cfg->p > KF_MAX_P || cfg->q > KF_MAX_Q) {
        return KF_E_ORDER;
    }
    if (cfg->form == KF_FORM_PAPER) {
        n = cfg->p;               /* companion AR(p) state; theta is not used */
    } else {
        n = cfg->p > cfg->q + 1u ? cfg->p : cfg->q + 1u;
    }
    if (n == 0u || n > KF_MAX_STATE) {
        return KF_E_ORDER;
    }

    for (i = 0; i < 4u; ++i) {
        phi[i] = mem_zero();
        g[i] = mem_zero();
        gain[i] = mem_zero();
    }
    for (i = 0; i < cfg->p; ++i) {
        ok &= word_to_mem(cfg->phi_word[i], &phi[i]);
    }
    ok &= word_to_mem(cfg->q_word, &q);
    ok &= word_to_mem(cfg->r_word, &r);
    ok &= word_to_mem(cfg->p0_word, &p0);
    ok &= word_to_mem(cfg->bias_word, &bias);
    ok &= word_to_mem(cfg->trend1_word, &tr1);
    ok &= word_to_mem(cfg->trend2_word, &tr2);
    ok &= word_to_mem(cfg->dt_word, &dt);
    /* noise loading vector g: e1 for the published filter, [1 theta] for Harvey's form */
    g[0] = value_to_mem(1.0);
    if (cfg->form != KF_FORM_PAPER) {
        for (i = 0; i < cfg->q; ++i) {
            ok &= word_to_mem(cfg->theta_word[i], &g[i + 1u]);
        }
    }
    if (cfg->form == KF_FORM_STEADY) {
        for (i = 0; i < n; ++i) {
            ok &= word_to_mem(cfg->gain_word[i], &gain[i]);
        }
    }
    if (!ok) {
        return KF_E_VALUE;
    }
    cx.flags = 0;
    cx.cycles = 0;
    kf_hw_clear();
    if (!reg_gt0(ld(&cx, r))) {
        return KF_E_R;
    }
    if (reg_lt0(ld(&cx, q))) {
        return KF_E_Q;
    }
    if (cfg->form != KF_FORM_STEADY && !reg_gt0(ld(&cx, p0))) {
        return KF_E_P0;
    }
    if (reg_lt0(ld(&cx, dt))) {
        return KF_E_DT;
    }

    s->configured = 1;
    s->form = cfg->form;
    s->n = n;
    s->r = r;
    s->p0 = p0;
    s->bias = bias;
    s->trend1 = tr1;
    s->trend2 = tr2;
    s->dt = dt;
    for (i = 0; i < 4u; ++i) {
        s->phi[i] = phi[i];
        s->k[i] = gain[i];
    }
    /* Q = sigma_a^2 g g^T, in the variant's arithmetic, stored */
    for (i = 0; i < 4u; ++i) {
        for (j = 0; j < 4u; ++j) {
            s->qm[i][j] = mem_zero();
        }
    }
    for (i = 0; i < n; ++i) {
        kf_reg qg = mul(&cx, ld(&cx, q), ld(&cx, g[i]));
        for (j = i; j < n; ++j) {
            s->qm[i][j] = st(&cx, mul(&cx, qg, ld(&cx, g[j])));
            s->qm[j][i] = s->qm[i][j];
        }
    }
    kf_hw_collect(&cx); /* before reset, which clears the hardware latches */
    KF_FN(reset)(s);
    /* configure-time numeric trouble (e.g. sigma_a^2 theta^2 underflowing) is latched */
    s->faults = (dsp_u32)(cx.flags & (KF_FAULT_OVERFLOW | KF_FAULT_UNDERFLOW));
    return KF_OK;
}

/* ------------------------------------------------------------------------------------------ */
/* One sample                                                                                 */
/* ------------------------------------------------------------------------------------------ */

/* Runs one step on the (already loaded) input z; returns the stored output. */
static kf_mem kf_step_core(KF_STATE *s, kf_mem zin)
{
    kf_ctx cx;
    kf_mem xp[4], tp[4][4], pp[4][4], a[4][4], pn[4][4], out;
    kf_reg z, t, m, u, innov;
    unsigned n, i, j, kk;
    int harvey;

    cx.flags = 0;
    cx.cycles = 0;
    KF_CYC(&cx, KF_C3X_CYCLES_CALL);
    kf_hw_clear(); /* what the rest of the firmware latched in ST is not this step's */
    n = s->n;
    if (!s->configured || n - 1u >= KF_MAX_STATE) { /* configure() guarantees 1 <= n <= 4 */
        s->faults |= KF_FAULT_NOT_CONFIGURED;
        return mem_zero();
    }
    z = ld(&cx, zin);
    harvey = s->form != KF_FORM_PAPER;

    /* de-trend: m = bias + t (trend1 + trend2 t), t = index dt; u = z - m */
    t = mul(&cx, from_index(&cx, s->index), ld(&cx, s->dt));
    m = add(&cx, ld(&cx, s->bias),
            mul(&cx, t, add(&cx, ld(&cx, s->trend1), mul(&cx, ld(&cx, s->trend2), t))));
    u = sub(&cx, z, m);

    /* state prediction xp = T x */
    if (harvey) {
        kf_reg x0 = ld(&cx, s->x[0]);
        for (i = 0; i < n; ++i) {
            kf_reg v = mul(&cx, ld(&cx, s->phi[i]), x0);
            if (i + 1u < n) {
                v = add(&cx, v, ld(&cx, s->x[i + 1u]));
            }
            xp[i] = st(&cx, v);
        }
    } else {
        kf_reg acc = mul(&cx, ld(&cx, s->phi[0]), ld(&cx, s->x[0]));
        for (i = 1; i < n; ++i) {
            acc = add(&cx, acc, mul(&cx, ld(&cx, s->phi[i]), ld(&cx, s->x[i])));
        }
        xp[0] = st(&cx, acc);
        for (i = 1; i < n; ++i) {
            xp[i] = s->x[i - 1u]; /* a shift: the board moves the word (counted as LDF+STF) */
            KF_CYC(&cx, 2);
        }
    }
    innov = sub(&cx, u, ld(&cx, xp[0]));

    if (s->form != KF_FORM_STEADY && !s->p_fixed) {
        kf_reg sv, inv;
        int fixed = 1;
        /* covariance prediction pp = T P T^T + Q, upper triangle, mirrored */
        if (harvey) {
            /* tp = T P: tp[i][j] = phi_i P[0][j] + P[i+1][j] */
            for (i = 0; i < n; ++i) {
                kf_reg ph = ld(&cx, s->phi[i]);
                for (j = 0; j < n; ++j) {
                    kf_reg v = mul(&cx, ph, ld(&cx, s->P[0][j]));
                    if (i + 1u < n) {
                        v = add(&cx, v, ld(&cx, s->P[i + 1u][j]));
                    }
                    tp[i][j] = st(&cx, v);
                }
            }
            /* pp[i][j] = tp[i][0] phi_j + tp[i][j+1] + Q[i][j] */
            for (i = 0; i < n; ++i) {
                kf_reg t0 = ld(&cx, tp[i][0]);
                for (j = i; j < n; ++j) {
                    kf_reg v = mul(&cx, t0, ld(&cx, s->phi[j]));
                    if (j + 1u < n) {
                        v = add(&cx, v, ld(&cx, tp[i][j + 1u]));
                    }
                    v = add(&cx, v, ld(&cx, s->qm[i][j]));
                    pp[i][j] = st(&cx, v);
                    pp[j][i] = pp[i][j];
                }
            }
        } else {
            /* companion: row 0 of T P is phi^T P, rows i >= 1 are rows i-1 of P */
            for (j = 0; j < n; ++j) {
                kf_reg acc = mul(&cx, ld(&cx, s->phi[0]), ld(&cx, s->P[0][j]));
                for (kk = 1; kk < n; ++kk) {
                    acc = add(&cx, acc, mul(&cx, ld(&cx, s->phi[kk]), ld(&cx, s->P[kk][j])));
                }
                tp[0][j] = st(&cx, acc);
            }
            for (i = 0; i < n; ++i) {
                for (j = i; j < n; ++j) {
                    kf_reg v;
                    if (j == 0u) {
                        /* (T P T^T)[0][0] = (T P)[0][.] phi */
                        v = mul(&cx, ld(&cx, tp[0][0]), ld(&cx, s->phi[0]));
                        for (kk = 1; kk < n; ++kk) {
                            v = add(&cx, v, mul(&cx, ld(&cx, tp[0][kk]), ld(&cx, s->phi[kk])));
                        }
                    } else if (i == 0u) {
                        v = ld(&cx, tp[0][j - 1u]);
                    } else {
                        v = ld(&cx, s->P[i - 1u][j - 1u]);
                    }
                    v = add(&cx, v, ld(&cx, s->qm[i][j]));
                    pp[i][j] = st(&cx, v);
                    pp[j][i] = pp[i][j];
                }
            }
        }

        sv = add(&cx, ld(&cx, pp[0][0]), ld(&cx, s->r));
        if (!reg_gt0(sv)) {
            /* cannot happen for R > 0 and P >= 0; keep going on the prediction */
            s->faults |= KF_FAULT_INNOVATION;
            for (i = 0; i < n; ++i) {
                s->x[i] = xp[i];
                for (j = 0; j < n; ++j) {
                    s->P[i][j] = pp[i][j];
                }
            }
        } else {
            inv = rcp(&cx, sv);
            for (i = 0; i < n; ++i) {
                s->k[i] = st(&cx, mul(&cx, ld(&cx, pp[i][0]), inv));
            }
            /* Joseph form: A = (I - K Z) P = P - K P[0][.];
             * P+ = A (I - K Z)^T + K R K^T: P+[i][j] = A[i][j] - A[i][0] K_j + (R K_i) K_j */
            for (i = 0; i < n; ++i) {
                kf_reg ki = ld(&cx, s->k[i]);
                for (j = 0; j < n; ++j) {
                    a[i][j] = st(&cx, sub(&cx, ld(&cx, pp[i][j]), mul(&cx, ki, ld(&cx, pp[0][j]))));
                }
            }
            for (i = 0; i < n; ++i) {
                kf_reg ai0 = ld(&cx, a[i][0]);
                kf_reg rk = mul(&cx, ld(&cx, s->r), ld(&cx, s->k[i]));
                for (j = i; j < n; ++j) {
                    kf_reg kj = ld(&cx, s->k[j]);
                    kf_reg v = sub(&cx, ld(&cx, a[i][j]), mul(&cx, ai0, kj));
                    v = add(&cx, v, mul(&cx, rk, kj));
                    pn[i][j] = st(&cx, v);
                    pn[j][i] = pn[i][j];
                }
            }
            /* fixed point of the (data-independent) recursion: skip it from now on (exact) */
            for (i = 0; i < n; ++i) {
                for (j = i; j < n; ++j) {
                    fixed &= mem_eq(pn[i][j], s->P[i][j]);
                    KF_CYC(&cx, 2); /* CMPI + conditional branch */
                    s->P[i][j] = pn[i][j];
                    s->P[j][i] = pn[i][j];
                }
            }
            s->p_fixed = (unsigned)fixed;
            for (i = 0; i < n; ++i) {
                s->x[i] = st(&cx, add(&cx, ld(&cx, xp[i]), mul(&cx, ld(&cx, s->k[i]), innov)));
            }
        }
    } else {
        for (i = 0; i < n; ++i) {
            s->x[i] = st(&cx, add(&cx, ld(&cx, xp[i]), mul(&cx, ld(&cx, s->k[i]), innov)));
        }
    }

    out = st(&cx, add(&cx, ld(&cx, s->x[0]), m));
    kf_hw_collect(&cx); /* after the last floating-point result, before the integer increment */
    s->index = (s->index + 1u) & DSP_U32_MASK;
    if (!mem_finite(out) || !mem_finite(s->x[0])) {
        cx.flags |= KF_FAULT_NONFINITE;
    }
    s->faults |= (dsp_u32)cx.flags;
    s->cycles = cx.cycles;
    return out;
}

dsp_u32 KF_FN(step)(KF_STATE *s, dsp_u32 in_word)
{
    kf_mem zin;
    if (!word_to_mem(in_word, &zin)) {
        s->faults |= KF_FAULT_NONFINITE;
    }
    return mem_to_word(kf_step_core(s, zin));
}

double KF_FN(step_value)(KF_STATE *s, double z)
{
    return mem_to_value(kf_step_core(s, value_to_mem(z)));
}

dsp_u32 KF_FN(faults)(const KF_STATE *s) { return s->faults; }

dsp_u32 KF_FN(cycles)(const KF_STATE *s) { return s->cycles; }

void KF_FN(snapshot)(const KF_STATE *s, kf_snapshot *out)
{
    unsigned i, j;
    out->n = s->n;
    out->p_fixed = s->p_fixed;
    out->index = s->index;
    out->faults = s->faults;
    for (i = 0; i < 4u; ++i) {
        out->x[i] = mem_to_value(s->x[i]);
        out->k[i] = mem_to_value(s->k[i]);
        for (j = 0; j < 4u; ++j) {
            out->P[i][j] = mem_to_value(s->P[i][j]);
        }
    }
}

int KF_FN(fixed_gain)(const KF_STATE *s)
{
    /* the condition under which kf_step_core takes its fixed-gain branch */
    return s->configured && s->n - 1u < KF_MAX_STATE && (s->form == KF_FORM_STEADY || s->p_fixed);
}

/* The exact value of a C3x word (for kf_<v>_run_words_values). */
#if KF_ARITH == KF_ARITH_NATIVE && KF_NAT_TARGET
static double kf_word_value(dsp_u32 w)
{
    kf_mem m;
    word_to_mem(w, &m);
    return mem_to_value(m);
}
#else
static double kf_word_value(dsp_u32 w) { return c3x_to_double(w); }
#endif

/* The loop of the run entry points: input words (in_w) or values (in_v), output words (out_w)
 * or values (out_v), the unused pointer of each pair null; words in and values out steps with
 * the words' exact values. Returns the sum of the steps' cycles.
 * Host builds: once a step starts with a fixed gain, the rest of the batch goes to the fast
 * loop (kf_fast.h). A fixed-gain step's cycles depend only on the form and n (every count in
 * that branch is unconditional), so each of the rest costs what that first one did. */
static dsp_u32 kf_run_batch(KF_STATE *s, const dsp_u32 *in_w, const double *in_v, dsp_u32 *out_w,
                            double *out_v, dsp_u32 count)
{
    dsp_u32 i, total = 0;
    for (i = 0; i < count; ++i) {
#ifdef KF_HOST_FAST
        int fixed = KF_FN(fixed_gain)(s);
#endif
        if (out_w != 0) {
            out_w[i] = KF_FN(step)(s, in_w[i]);
        } else {
            out_v[i] = KF_FN(step_value)(s, in_v != 0 ? in_v[i] : kf_word_value(in_w[i]));
        }
        total = (total + s->cycles) & DSP_U32_MASK;
#ifdef KF_HOST_FAST
        if (fixed) {
            dsp_u32 rest = count - i - 1u;
            if (out_w != 0) {
                KF_FN(fixed_gain_run)(s, in_w + i + 1u, out_w + i + 1u, rest);
            } else if (in_v != 0) {
                KF_FN(fixed_gain_run_values)(s, in_v + i + 1u, out_v + i + 1u, rest);
            } else {
                KF_FN(fixed_gain_run_words_values)(s, in_w + i + 1u, out_v + i + 1u, rest);
            }
            return (total + s->cycles * rest) & DSP_U32_MASK;
        }
#endif
    }
    return total;
}

dsp_u32 KF_FN(run)(KF_STATE *s, const dsp_u32 *in, dsp_u32 *out, dsp_u32 count)
{
    return kf_run_batch(s, in, 0, out, 0, count);
}

void KF_FN(run_values)(KF_STATE *s, const double *in, double *out, dsp_u32 count)
{
    (void)kf_run_batch(s, 0, in, 0, out, count);
}

void KF_FN(run_words_values)(KF_STATE *s, const dsp_u32 *in, double *out, dsp_u32 count)
{
    (void)kf_run_batch(s, in, 0, 0, out, count);
}
