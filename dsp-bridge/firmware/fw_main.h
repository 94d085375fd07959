/*
 * fw_main.h - the board firmware: protocol handling, reply cache, filter dispatch (C89, no heap).
 *
 * One fw_state is one board. It owns no memory outside itself except the filter state the caller
 * provides (fw_init's filter argument), so a board's start-up code can place everything
 * statically. The filter arithmetic is chosen by the fw_filter_ops table the caller passes:
 * on the board only the native arithmetic exists; the emulator picks c3x / ieee32 / double at
 * run time. Protocol rules implemented here: docs/protocol.md and docs/emulator.md.
 */
#ifndef FW_MAIN_H
#define FW_MAIN_H

#include <stddef.h>
#include "dsp_types.h"
#include "wire.h"
#include "fw_hal.h"

#ifdef __cplusplus
extern "C" {
#endif

#define FW_CACHE_BATCHES WIRE_REPLY_CACHE /* FILTERED replies kept for retransmitted SAMPLES */

/* The filter core, seen through one arithmetic. Every entry gets the opaque filter state. */
typedef struct fw_filter_ops {
    unsigned float_format;    /* WIRE_FLOAT_* reported in HELLO */
    unsigned max_state;       /* largest state dimension the core supports */
    /* Validate and load a configuration; also resets the filter state. 0 = accepted, otherwise a
     * nonzero code reported (as a u32) in ERROR BAD_CONFIG detail; the board is then
     * unconfigured (the previous configuration is lost). */
    long (*configure)(void *filter, const wire_configure *cfg);
    /* Filter state back to its configured initial values. */
    void (*reset)(void *filter);
    /* Filter n samples (C3x words) in order into out; return the modelled C3x cycles spent. */
    dsp_u32 (*step_batch)(void *filter, const dsp_u32 *in_words, dsp_u32 *out_words, unsigned n);
    /* Latched numeric fault flags (C3X_FLAG_*), cleared by configure/reset. */
    dsp_u32 (*faults)(const void *filter);
} fw_filter_ops;

typedef struct fw_cached_reply {
    int valid;
    wire_filtered reply;
} fw_cached_reply;

typedef struct fw_state {
    fw_hal hal;
    fw_filter_ops ops;
    void *filter;
    fw_board_info info;

    int configured;
    int numeric_reported;     /* ERROR NUMERIC sent for the current fault latch */
    dsp_u32 next_index;       /* next sample index expected */
    fw_cached_reply cache[FW_CACHE_BATCHES];
    unsigned cache_next;      /* slot the next batch goes to */

    /* statistics since boot (the decoder counts frames_ok, crc_errors, framing_errors) */
    dsp_u32 samples_filtered;
    dsp_u32 cycles_total_lo, cycles_total_hi; /* 64-bit sum of batch cycles */
    dsp_u32 cycles_max_per_sample;            /* worst batch, cycles / count, rounded up */
    dsp_u32 frames_sent;
    dsp_u32 replays, naks, errors_sent;

    wire_decoder dec;
    wire_frame rx;
    wire_frame tx;
    wire_samples samples;
    dsp_u8 tx_bytes[WIRE_MAX_ENCODED];
    dsp_u8 rx_chunk[64];
} fw_state;

/* Power-on: clear fw, keep hal/ops/filter/info, and send one idle 0x00 then the unsolicited
 * HELLO (seq 0), state unconfigured.
 * filter points at storage for the arithmetic's filter state (owned by the caller). */
void fw_init(fw_state *fw, const fw_hal *hal, const fw_filter_ops *ops, void *filter,
             const fw_board_info *info);

/* Feed received bytes. Stops right after the first frame that ends (well-formed or broken) so the
 * caller can act between frames; returns how many bytes were consumed (n when no frame ended).
 * Replies go out through hal.uart_write before this returns. */
size_t fw_rx(fw_state *fw, const dsp_u8 *bytes, size_t n);

/* One pass of the main loop: drain whatever hal.uart_read has waiting. Returns bytes handled. */
size_t fw_poll(fw_state *fw);

#ifdef FW_BOARD_MAIN
/* The real board's entry point: never returns. Built only with the board toolchain. */
void fw_main(fw_state *fw);
#endif

#ifdef __cplusplus
}
#endif
#endif /* FW_MAIN_H */
