/*
 * wire.h - the board link's one definition (C89, pure: no I/O, no heap).
 * Shared by the firmware, the emulator and the host driver. Byte-level spec: docs/protocol.md.
 *
 * Frame before stuffing:  version(1) type(1) seq(2,LE) len(2,LE) payload(len) crc32(4,LE)
 *   crc32 = CRC-32/ISO-HDLC (poly 0x04C11DB7 reflected, init 0xFFFFFFFF, xorout 0xFFFFFFFF)
 *           over version..payload.
 * On the line: COBS(frame) followed by one 0x00 delimiter. A receiver that sees 0x00 ends the
 * current frame; garbage between delimiters is dropped and counted, so the stream
 * resynchronises at the next 0x00.
 *
 * Byte values are held in dsp_u8 (on the C3x that is a 32-bit unsigned; only the low 8 bits are
 * meaningful). Multi-byte fields are little-endian. Every dsp_u32 field named *_word holds a C3x
 * single-precision word (see c3x_float.h): samples and coefficients travel as C3x words so the
 * board converts nothing.
 */
#ifndef WIRE_H
#define WIRE_H

#include <stddef.h>
#include "dsp_types.h"

#ifdef __cplusplus
extern "C" {
#endif

#define WIRE_PROTOCOL_VERSION 1u

/* ---- limits ---- */
#define WIRE_MAX_SAMPLES      128u                 /* per SAMPLES / FILTERED frame */
#define WIRE_REPLY_CACHE      16u   /* FILTERED replies the board keeps for retransmitted SAMPLES
                                       (docs/protocol.md section 6.2); the host's window <= this */
#define WIRE_HEADER_LEN       6u
#define WIRE_CRC_LEN          4u
#define WIRE_MAX_PAYLOAD      (12u + 4u * WIRE_MAX_SAMPLES)
#define WIRE_MAX_FRAME        (WIRE_HEADER_LEN + WIRE_MAX_PAYLOAD + WIRE_CRC_LEN)
/* COBS adds at most one byte per 254, plus one; then the delimiter. */
#define WIRE_MAX_ENCODED      (WIRE_MAX_FRAME + WIRE_MAX_FRAME / 254u + 2u)

/* ---- the vocabulary: one table per enumeration (X-macros) ----
 * Each table is the one definition of its values: the enum below, the names (wire_names.c), the
 * drivers' C++ enums and the checks of docs/protocol.md against the code are generated from it.
 * Enumerated tables: X(NAME, cxx, code, "text"): WIRE_<prefix>NAME = code; cxx is the C++
 * enumerator the drivers generate; "text" what logs and messages print. Each enum ends with an
 * ..._END member, one past the last code (C89 allows no comma after the last enumerator). */

/* message types: X(NAME, code, batch, host_len, board_len). host_len / board_len: the payload
 * length of the frame of this type the host / the board sends (WIRE_LEN_NONE: that side never
 * sends it); for a batch (batch = 1) the length of its head, followed by 1..WIRE_MAX_SAMPLES
 * words. A HELLO or STATUS frame of length 0 is the host's request, of the full length the
 * board's reply. A board reply carries in its header the seq of the request it answers. */
#define WIRE_MESSAGE_TYPES(X)                                                                      \
    X(HELLO,     0x01, 0, WIRE_LEN_EMPTY,      WIRE_LEN_HELLO)  /* request; reply, or unsolicited  \
                                                                   at boot with seq 0 */           \
    X(CONFIGURE, 0x02, 0, WIRE_LEN_CONFIGURE,  WIRE_LEN_NONE)   /* answered ACK or ERROR */        \
    X(RESET,     0x03, 0, WIRE_LEN_EMPTY,      WIRE_LEN_NONE)   /* filter state and sample index   \
                                                                   to 0; ACK */                    \
    X(SAMPLES,   0x04, 1, WIRE_LEN_SAMPLES(0), WIRE_LEN_NONE)   /* answered FILTERED, NAK, ERROR */ \
    X(FILTERED,  0x05, 1, WIRE_LEN_NONE,       WIRE_LEN_FILTERED(0))                               \
    X(ACK,       0x06, 0, WIRE_LEN_NONE,       WIRE_LEN_ACK)                                       \
    X(NAK,       0x07, 0, WIRE_LEN_NONE,       WIRE_LEN_NAK)                                       \
    X(ERROR,     0x08, 0, WIRE_LEN_NONE,       WIRE_LEN_ERROR)                                     \
    X(STATUS,    0x09, 0, WIRE_LEN_EMPTY,      WIRE_LEN_STATUS)

/* float formats a board may compute in (wire_hello.float_format) */
#define WIRE_FLOAT_FORMATS(X)                                                                      \
    X(C3X,    c3x,     1, "c3x")     /* TMS320C3x single precision, the board's native format */   \
    X(IEEE32, ieee32,  2, "ieee32")  /* IEEE-754 single */                                         \
    X(DOUBLE, float64, 3, "double")  /* IEEE-754 double (a host reference build) */

/* filter forms (wire_configure.form) */
#define WIRE_FORMS(X)                                                                              \
    X(PAPER,  paper,  1, "paper")   /* the published 2-state filter: Q = diag(sigma_a^2, 0), MA    \
                                       term dropped */                                             \
    X(ARMA,   arma,   2, "arma")    /* Harvey state-space ARMA(p,q), state dim max(p, q+1) <= 4 */ \
    X(STEADY, steady, 3, "steady")  /* ARMA form with a host-computed steady-state gain */

/* NAK reasons (wire_nak.reason) */
#define WIRE_NAK_REASONS(X)                                                                        \
    X(GAP,   gap,   1, "GAP")    /* SAMPLES first_index beyond the next expected index */          \
    X(STALE, stale, 2, "STALE")  /* duplicate too old to replay from the reply cache */

/* ERROR codes (wire_error.code) */
#define WIRE_ERROR_CODES(X)                                                                        \
    X(NOT_CONFIGURED, not_configured, 1, "NOT_CONFIGURED")                                         \
    X(BAD_CONFIG,     bad_config,     2, "BAD_CONFIG")   /* detail = the core's KF_E_* as u32 */   \
    X(BAD_MESSAGE,    bad_message,    3, "BAD_MESSAGE")  /* unknown type or wrong payload length */ \
    X(VERSION,        version,        4, "VERSION")      /* frame version != WIRE_PROTOCOL_VERSION */ \
    X(NUMERIC,        numeric,        5, "NUMERIC")      /* filter overflow/underflow latched;     \
                                                            detail = flags */

/* board states (wire_status.state) */
#define WIRE_BOARD_STATES(X)                                                                       \
    X(UNCONFIGURED, unconfigured, 0, "UNCONFIGURED")                                               \
    X(READY,        ready,        1, "READY")                                                      \
    X(FAULT,        fault,        2, "FAULT")

#define WIRE_ENUM_TYPE_(NAME, code, batch, host_len, board_len) WIRE_##NAME = code,
#define WIRE_ENUM_FLOAT_(NAME, cxx, code, text) WIRE_FLOAT_##NAME = code,
#define WIRE_ENUM_FORM_(NAME, cxx, code, text) WIRE_FORM_##NAME = code,
#define WIRE_ENUM_NAK_(NAME, cxx, code, text) WIRE_NAK_##NAME = code,
#define WIRE_ENUM_ERR_(NAME, cxx, code, text) WIRE_ERR_##NAME = code,
#define WIRE_ENUM_STATE_(NAME, cxx, code, text) WIRE_STATE_##NAME = code,
enum wire_type { WIRE_MESSAGE_TYPES(WIRE_ENUM_TYPE_) WIRE_TYPE_END };
enum wire_float_format { WIRE_FLOAT_FORMATS(WIRE_ENUM_FLOAT_) WIRE_FLOAT_END };
enum wire_form { WIRE_FORMS(WIRE_ENUM_FORM_) WIRE_FORM_END };
enum wire_nak_reason { WIRE_NAK_REASONS(WIRE_ENUM_NAK_) WIRE_NAK_END };
enum wire_error_code { WIRE_ERROR_CODES(WIRE_ENUM_ERR_) WIRE_ERR_END };
enum wire_board_state { WIRE_BOARD_STATES(WIRE_ENUM_STATE_) WIRE_STATE_END };

/* ---- payloads: one field table per message ----
 * FIELDS(F, A): F(name, kind) a field, A(name, kind, n) an array of n, in wire order (offsets
 * follow from the order; layouts: docs/protocol.md section 5). The C structs, their packing and
 * unpacking (wire.c), the payload lengths and the firmware's configuration copy are generated
 * from these tables. Field kinds, their size on the wire (WIRE_W_*) and C type (WIRE_T_*):
 *   U8, U16, U32 unsigned integers of 1, 2, 4 bytes; WORD a C3x single-precision word (4 bytes);
 *   TYPE, FLOAT, FORM, NAK, ERR, STATE a u8 holding a value of that table. */
#define WIRE_W_U8    1u
#define WIRE_W_U16   2u
#define WIRE_W_U32   4u
#define WIRE_W_WORD  4u
#define WIRE_W_TYPE  1u
#define WIRE_W_FLOAT 1u
#define WIRE_W_FORM  1u
#define WIRE_W_NAK   1u
#define WIRE_W_ERR   1u
#define WIRE_W_STATE 1u
#define WIRE_T_U8    unsigned
#define WIRE_T_U16   unsigned
#define WIRE_T_U32   dsp_u32
#define WIRE_T_WORD  dsp_u32
#define WIRE_T_TYPE  unsigned
#define WIRE_T_FLOAT unsigned
#define WIRE_T_FORM  unsigned
#define WIRE_T_NAK   unsigned
#define WIRE_T_ERR   unsigned
#define WIRE_T_STATE unsigned

#define WIRE_HELLO_FIELDS(F, A)                                                                    \
    F(board_id, U32)                                                                               \
    F(fw_version, U32)       /* major << 16 | minor */                                             \
    F(proto_version, U8)                                                                           \
    F(float_format, FLOAT)   /* WIRE_FLOAT_* */                                                    \
    F(max_batch, U16)        /* samples per frame the board accepts, <= WIRE_MAX_SAMPLES */        \
    F(max_state, U8)         /* largest state dimension */                                         \
    F(boot_count, U32)       /* increments at every board power-up / hardware reset (not at a     \
                                RESET message); a change means the board rebooted */               \
    F(cpu_hz, U32)

#define WIRE_CONFIGURE_FIELDS(F, A)                                                                \
    F(form, FORM)            /* WIRE_FORM_* */                                                     \
    F(p, U8)                 /* AR order, p <= 4 */                                                \
    F(q, U8)                 /* MA order, q <= 3 */                                                \
    A(phi_word, WORD, 4)                                                                           \
    A(theta_word, WORD, 3)                                                                         \
    F(q_word, WORD)          /* process noise variance sigma_a^2 */                                \
    F(r_word, WORD)          /* measurement noise variance R */                                    \
    F(p0_word, WORD)         /* P(0) = p0 * I */                                                   \
    A(gain_word, WORD, 4)    /* steady-state gain (WIRE_FORM_STEADY only) */                       \
    F(bias_word, WORD)       /* removed before filtering, added back after */                      \
    F(trend1_word, WORD)     /* units per second */                                                \
    F(trend2_word, WORD)     /* units per second^2 */                                              \
    F(dt_word, WORD)         /* sample period, seconds */

/* The head every batch starts with; the words follow the message's own head. */
#define WIRE_BATCH_HEAD_FIELDS(F, A)                                                               \
    F(first_index, U32)      /* board sample index of words[0] */                                  \
    F(count, U16)            /* words in the batch, 1..WIRE_MAX_SAMPLES */

#define WIRE_SAMPLES_FIELDS(F, A) WIRE_BATCH_HEAD_FIELDS(F, A)

#define WIRE_FILTERED_FIELDS(F, A)                                                                 \
    WIRE_BATCH_HEAD_FIELDS(F, A)                                                                   \
    F(cycles, U32)           /* modelled/measured CPU cycles spent filtering this batch */

#define WIRE_ACK_FIELDS(F, A) F(acked_type, TYPE)
#define WIRE_NAK_FIELDS(F, A) F(reason, NAK) F(expected_index, U32)
#define WIRE_ERROR_FIELDS(F, A) F(code, ERR) F(detail, U32)

#define WIRE_STATUS_FIELDS(F, A)                                                                   \
    F(state, STATE)          /* WIRE_STATE_* */                                                    \
    F(next_index, U32)       /* next sample index the board expects */                             \
    F(frames_ok, U32)                                                                              \
    F(crc_errors, U32)                                                                             \
    F(framing_errors, U32)   /* COBS errors, overlong frames, garbage */                           \
    F(fault_flags, U32)      /* latched numeric flags (C3X_FLAG_*) */                              \
    F(boot_count, U32)

/* Payload lengths in bytes, summed from the tables. */
#define WIRE_SUM_F_(name, kind) + WIRE_W_##kind
#define WIRE_SUM_A_(name, kind, n) + WIRE_W_##kind * (n)
#define WIRE_LEN_OF(FIELDS) (0u FIELDS(WIRE_SUM_F_, WIRE_SUM_A_))
#define WIRE_LEN_NONE           0xFFFFu          /* (message tables) that side never sends it */
#define WIRE_LEN_EMPTY          0u
#define WIRE_LEN_HELLO          WIRE_LEN_OF(WIRE_HELLO_FIELDS)           /* 21 */
#define WIRE_LEN_CONFIGURE      WIRE_LEN_OF(WIRE_CONFIGURE_FIELDS)       /* 75 */
#define WIRE_LEN_SAMPLES(n)     (WIRE_LEN_OF(WIRE_SAMPLES_FIELDS) + 4u * (n))   /* 6 + 4n */
#define WIRE_LEN_FILTERED(n)    (WIRE_LEN_OF(WIRE_FILTERED_FIELDS) + 4u * (n))  /* 10 + 4n */
#define WIRE_LEN_ACK            WIRE_LEN_OF(WIRE_ACK_FIELDS)             /* 1 */
#define WIRE_LEN_NAK            WIRE_LEN_OF(WIRE_NAK_FIELDS)             /* 5 */
#define WIRE_LEN_ERROR          WIRE_LEN_OF(WIRE_ERROR_FIELDS)           /* 5 */
#define WIRE_LEN_STATUS         WIRE_LEN_OF(WIRE_STATUS_FIELDS)          /* 25 */

/* A compile-time check in C89: a negative array size when cond is false. */
#define WIRE_STATIC_ASSERT(name, cond) typedef char wire_static_assert_##name[(cond) ? 1 : -1]

typedef struct wire_frame {
    unsigned version;
    unsigned type;
    unsigned seq;       /* 0..65535 */
    unsigned len;       /* payload length in bytes */
    dsp_u8 payload[WIRE_MAX_PAYLOAD];
} wire_frame;

#define WIRE_DECLARE_F_(name, kind) WIRE_T_##kind name;
#define WIRE_DECLARE_A_(name, kind, n) WIRE_T_##kind name[n];
typedef struct wire_hello { WIRE_HELLO_FIELDS(WIRE_DECLARE_F_, WIRE_DECLARE_A_) } wire_hello;
typedef struct wire_configure { WIRE_CONFIGURE_FIELDS(WIRE_DECLARE_F_, WIRE_DECLARE_A_) } wire_configure;
typedef struct wire_samples {
    WIRE_SAMPLES_FIELDS(WIRE_DECLARE_F_, WIRE_DECLARE_A_)
    dsp_u32 words[WIRE_MAX_SAMPLES];
} wire_samples;
typedef struct wire_filtered {
    WIRE_FILTERED_FIELDS(WIRE_DECLARE_F_, WIRE_DECLARE_A_)
    dsp_u32 words[WIRE_MAX_SAMPLES];
} wire_filtered;
typedef struct wire_ack { WIRE_ACK_FIELDS(WIRE_DECLARE_F_, WIRE_DECLARE_A_) } wire_ack;
typedef struct wire_nak { WIRE_NAK_FIELDS(WIRE_DECLARE_F_, WIRE_DECLARE_A_) } wire_nak;
typedef struct wire_error { WIRE_ERROR_FIELDS(WIRE_DECLARE_F_, WIRE_DECLARE_A_) } wire_error;
typedef struct wire_status { WIRE_STATUS_FIELDS(WIRE_DECLARE_F_, WIRE_DECLARE_A_) } wire_status;

/* ---- results: X(NAME, code, "text"), in ascending order ---- */
#define WIRE_RESULTS(X)                                                                            \
    X(E_TYPE,    -9, "wrong type")  /* unknown type, or unpack/pack_empty called for another type */ \
    X(E_RANGE,   -8, "field out of range")  /* pack: a field value does not fit its wire width */  \
    X(E_SPACE,   -7, "no space")            /* encoder: output buffer too small */                 \
    X(E_VERSION, -6, "foreign protocol version")                                                   \
    X(E_LENGTH,  -5, "length mismatch")  /* header len disagrees with frame size, or payload       \
                                            wrong for type */                                      \
    X(E_SHORT,   -4, "short frame")      /* frame shorter than header + crc */                     \
    X(E_OVERFLOW, -3, "overlong frame")  /* frame (delimiter included) longer than                 \
                                            WIRE_MAX_ENCODED */                                    \
    X(E_COBS,    -2, "COBS error")                                                                 \
    X(E_CRC,     -1, "CRC error")                                                                  \
    X(OK,         0, "ok")                                                                         \
    X(NEED_MORE,  1, "need more")  /* decoder: no complete frame yet */
#define WIRE_ENUM_RESULT_(NAME, code, text) WIRE_##NAME = code,
enum wire_result { WIRE_RESULTS(WIRE_ENUM_RESULT_) WIRE_RESULT_END };

/* ---- names (wire_names.c; host-side: the board build need not link that file) ----
 * The "text" of the value in its table; "unknown" for a value outside it (never NULL). */
const char *wire_type_name(unsigned type);
const char *wire_float_format_name(unsigned float_format);
const char *wire_form_name(unsigned form);
const char *wire_nak_name(unsigned reason);
const char *wire_error_name(unsigned code);
const char *wire_state_name(unsigned state);
const char *wire_result_name(int result);

/* CRC-32/ISO-HDLC, incremental: crc = wire_crc32_update(0xFFFFFFFF, ...) ^ 0xFFFFFFFF, or use wire_crc32. */
dsp_u32 wire_crc32_update(dsp_u32 crc, const dsp_u8 *data, size_t len);
dsp_u32 wire_crc32(const dsp_u8 *data, size_t len);

/* COBS: returns the encoded length, or 0 when out_cap is too small. No delimiter is written. */
size_t wire_cobs_encode(const dsp_u8 *in, size_t len, dsp_u8 *out, size_t out_cap);
/* returns decoded length, or (size_t)-1 on a malformed block (a 0x00 inside, a block running past
 * the end) or when out_cap is too small. out may equal in (in-place decoding is safe).
 * An empty input decodes to 0 bytes. */
size_t wire_cobs_decode(const dsp_u8 *in, size_t len, dsp_u8 *out, size_t out_cap);

/* Encode a frame into out (COBS + trailing 0x00). Returns bytes written, or 0 if it does not fit
 * or a header field is out of range (version/type > 255, seq > 65535, len > WIRE_MAX_PAYLOAD).
 * version is written as given (tests use it to make foreign-version frames).
 * out_cap >= WIRE_MAX_ENCODED always suffices. */
size_t wire_encode(const wire_frame *frame, dsp_u8 *out, size_t out_cap);

/* Incremental decoder: feed bytes one at a time. */
typedef struct wire_decoder {
    dsp_u8 buf[WIRE_MAX_ENCODED];
    size_t len;
    int overflowed;
    dsp_u32 frames_ok, crc_errors, framing_errors, bytes_dropped;
} wire_decoder;

void wire_decoder_init(wire_decoder *d);
/* Returns WIRE_OK when *out holds a complete, CRC-checked frame; WIRE_NEED_MORE; or a WIRE_E_*
 * code for a frame that ended (at a delimiter) broken; the decoder is then ready for the next.
 * Only the low 8 bits of byte are used. Empty frames (0x00 0x00) are idle fill: ignored, never
 * counted. Checks, in order: overlong (WIRE_E_OVERFLOW: more than WIRE_MAX_ENCODED - 1 bytes before
 * a delimiter, or more than WIRE_MAX_FRAME bytes decoded), COBS (WIRE_E_COBS), shorter than
 * header + crc (WIRE_E_SHORT), CRC (WIRE_E_CRC), version (WIRE_E_VERSION), header len versus
 * frame size (WIRE_E_LENGTH). For WIRE_E_VERSION and WIRE_E_LENGTH the CRC was good, so
 * out->version, type and seq are filled in (len = 0) for the board to answer ERROR with that seq.
 * Counters: frames_ok counts WIRE_OK results; crc_errors counts WIRE_E_CRC; framing_errors counts
 * every other WIRE_E_*; bytes_dropped counts the non-delimiter bytes of every frame not returned
 * WIRE_OK. Counters wrap modulo 2^32. The type and payload are not checked here: see
 * wire_check_payload and the unpack functions. */
int wire_decoder_push(wire_decoder *d, dsp_u8 byte, wire_frame *out);

/* ---- message payloads: pack into / unpack from frame->payload (set type/len; not version/seq) ----
 * All return WIRE_OK or a WIRE_E_* code and leave the output untouched on error.
 * unpack: WIRE_E_TYPE if f->type is not the function's type; WIRE_E_LENGTH if f->len is not the
 *         type's exact length, or a SAMPLES/FILTERED count is 0, > WIRE_MAX_SAMPLES, or disagrees
 *         with len. Enumerated values (form, state, reason, code, ...) and orders are passed
 *         through unchecked: judging them is the application's job (e.g. ERROR BAD_CONFIG).
 * pack:   WIRE_E_RANGE if a u8/u16 field exceeds 255/65535; WIRE_E_LENGTH for a bad count. */
int wire_pack_hello(wire_frame *f, const wire_hello *m);
int wire_unpack_hello(const wire_frame *f, wire_hello *m);
int wire_pack_configure(wire_frame *f, const wire_configure *m);
int wire_unpack_configure(const wire_frame *f, wire_configure *m);
int wire_pack_samples(wire_frame *f, const wire_samples *m);
int wire_unpack_samples(const wire_frame *f, wire_samples *m);
int wire_pack_filtered(wire_frame *f, const wire_filtered *m);
int wire_unpack_filtered(const wire_frame *f, wire_filtered *m);
int wire_pack_ack(wire_frame *f, const wire_ack *m);
int wire_unpack_ack(const wire_frame *f, wire_ack *m);
int wire_pack_nak(wire_frame *f, const wire_nak *m);
int wire_unpack_nak(const wire_frame *f, wire_nak *m);
int wire_pack_error(wire_frame *f, const wire_error *m);
int wire_unpack_error(const wire_frame *f, wire_error *m);
int wire_pack_status(wire_frame *f, const wire_status *m);
int wire_unpack_status(const wire_frame *f, wire_status *m);
/* An empty request (HELLO, RESET, STATUS); other types give WIRE_E_TYPE. */
int wire_pack_empty(wire_frame *f, unsigned type);
/* WIRE_OK if f is an empty HELLO/RESET/STATUS request; WIRE_E_TYPE for another type;
 * WIRE_E_LENGTH if len != 0. */
int wire_unpack_empty(const wire_frame *f);
/* Does f->type exist and f->len (and the count field of SAMPLES/FILTERED) fit it, in either
 * direction? WIRE_OK, WIRE_E_TYPE (unknown type) or WIRE_E_LENGTH. For the board's
 * ERROR BAD_MESSAGE decision before dispatching on the type. */
int wire_check_payload(const wire_frame *f);

#ifdef __cplusplus
}
#endif
#endif /* WIRE_H */
