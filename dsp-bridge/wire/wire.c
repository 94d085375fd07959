/*
 * wire.c - CRC-32, COBS, frame codec, incremental decoder and message packing (C89).
 * Contract: wire.h; byte-level spec and test vectors: docs/protocol.md.
 *
 * Portability: bytes live in dsp_u8, which is 32 bits wide on the C3x, so every byte read is
 * masked with 0xFF and every 32-bit quantity with DSP_U32_MASK (dsp_u32 may be wider than 32
 * bits where unsigned int is not 32 bits). No heap, no I/O, no mutable statics.
 */
#include "wire.h"

#define BYTE(x) ((unsigned)((x) & 0xFFu))

/* CRC-32/ISO-HDLC, reflected polynomial 0xEDB88320: crc32_table[n] is the register after shifting
 * byte n through eight steps. Generated offline (docs/protocol.md, section 4). */
static const dsp_u32 crc32_table[256] = {
    0x00000000UL, 0x77073096UL, 0xEE0E612CUL, 0x990951BAUL,
    0x076DC419UL, 0x706AF48FUL, 0xE963A535UL, 0x9E6495A3UL,
    0x0EDB8832UL, 0x79DCB8A4UL, 0xE0D5E91EUL, 0x97D2D988UL,
    0x09B64C2BUL, 0x7EB17CBDUL, 0xE7B82D07UL, 0x90BF1D91UL,
    0x1DB71064UL, 0x6AB020F2UL, 0xF3B97148UL, 0x84BE41DEUL,
    0x1ADAD47DUL, 0x6DDDE4EBUL, 0xF4D4B551UL, 0x83D385C7UL,
    0x136C9856UL, 0x646BA8C0UL, 0xFD62F97AUL, 0x8A65C9ECUL,
    0x14015C4FUL, 0x63066CD9UL, 0xFA0F3D63UL, 0x8D080DF5UL,
    0x3B6E20C8UL, 0x4C69105EUL, 0xD56041E4UL, 0xA2677172UL,
    0x3C03E4D1UL, 0x4B04D447UL, 0xD20D85FDUL, 0xA50AB56BUL,
    0x35B5A8FAUL, 0x42B2986CUL, 0xDBBBC9D6UL, 0xACBCF940UL,
    0x32D86CE3UL, 0x45DF5C75UL, 0xDCD60DCFUL, 0xABD13D59UL,
    0x26D930ACUL, 0x51DE003AUL, 0xC8D75180UL, 0xBFD06116UL,
    0x21B4F4B5UL, 0x56B3C423UL, 0xCFBA9599UL, 0xB8BDA50FUL,
    0x2802B89EUL, 0x5F058808UL, 0xC60CD9B2UL, 0xB10BE924UL,
    0x2F6F7C87UL, 0x58684C11UL, 0xC1611DABUL, 0xB6662D3DUL,
    0x76DC4190UL, 0x01DB7106UL, 0x98D220BCUL, 0xEFD5102AUL,
    0x71B18589UL, 0x06B6B51FUL, 0x9FBFE4A5UL, 0xE8B8D433UL,
    0x7807C9A2UL, 0x0F00F934UL, 0x9609A88EUL, 0xE10E9818UL,
    0x7F6A0DBBUL, 0x086D3D2DUL, 0x91646C97UL, 0xE6635C01UL,
    0x6B6B51F4UL, 0x1C6C6162UL, 0x856530D8UL, 0xF262004EUL,
    0x6C0695EDUL, 0x1B01A57BUL, 0x8208F4C1UL, 0xF50FC457UL,
    0x65B0D9C6UL, 0x12B7E950UL, 0x8BBEB8EAUL, 0xFCB9887CUL,
    0x62DD1DDFUL, 0x15DA2D49UL, 0x8CD37CF3UL, 0xFBD44C65UL,
    0x4DB26158UL, 0x3AB551CEUL, 0xA3BC0074UL, 0xD4BB30E2UL,
    0x4ADFA541UL, 0x3DD895D7UL, 0xA4D1C46DUL, 0xD3D6F4FBUL,
    0x4369E96AUL, 0x346ED9FCUL, 0xAD678846UL, 0xDA60B8D0UL,
    0x44042D73UL, 0x33031DE5UL, 0xAA0A4C5FUL, 0xDD0D7CC9UL,
    0x5005713CUL, 0x270241AAUL, 0xBE0B1010UL, 0xC90C2086UL,
    0x5768B525UL, 0x206F85B3UL, 0xB966D409UL, 0xCE61E49FUL,
    0x5EDEF90EUL, 0x29D9C998UL, 0xB0D09822UL, 0xC7D7A8B4UL,
    0x59B33D17UL, 0x2EB40D81UL, 0xB7BD5C3BUL, 0xC0BA6CADUL,
    0xEDB88320UL, 0x9ABFB3B6UL, 0x03B6E20CUL, 0x74B1D29AUL,
    0xEAD54739UL, 0x9DD277AFUL, 0x04DB2615UL, 0x73DC1683UL,
    0xE3630B12UL, 0x94643B84UL, 0x0D6D6A3EUL, 0x7A6A5AA8UL,
    0xE40ECF0BUL, 0x9309FF9DUL, 0x0A00AE27UL, 0x7D079EB1UL,
    0xF00F9344UL, 0x8708A3D2UL, 0x1E01F268UL, 0x6906C2FEUL,
    0xF762575DUL, 0x806567CBUL, 0x196C3671UL, 0x6E6B06E7UL,
    0xFED41B76UL, 0x89D32BE0UL, 0x10DA7A5AUL, 0x67DD4ACCUL,
    0xF9B9DF6FUL, 0x8EBEEFF9UL, 0x17B7BE43UL, 0x60B08ED5UL,
    0xD6D6A3E8UL, 0xA1D1937EUL, 0x38D8C2C4UL, 0x4FDFF252UL,
    0xD1BB67F1UL, 0xA6BC5767UL, 0x3FB506DDUL, 0x48B2364BUL,
    0xD80D2BDAUL, 0xAF0A1B4CUL, 0x36034AF6UL, 0x41047A60UL,
    0xDF60EFC3UL, 0xA867DF55UL, 0x316E8EEFUL, 0x4669BE79UL,
    0xCB61B38CUL, 0xBC66831AUL, 0x256FD2A0UL, 0x5268E236UL,
    0xCC0C7795UL, 0xBB0B4703UL, 0x220216B9UL, 0x5505262FUL,
    0xC5BA3BBEUL, 0xB2BD0B28UL, 0x2BB45A92UL, 0x5CB36A04UL,
    0xC2D7FFA7UL, 0xB5D0CF31UL, 0x2CD99E8BUL, 0x5BDEAE1DUL,
    0x9B64C2B0UL, 0xEC63F226UL, 0x756AA39CUL, 0x026D930AUL,
    0x9C0906A9UL, 0xEB0E363FUL, 0x72076785UL, 0x05005713UL,
    0x95BF4A82UL, 0xE2B87A14UL, 0x7BB12BAEUL, 0x0CB61B38UL,
    0x92D28E9BUL, 0xE5D5BE0DUL, 0x7CDCEFB7UL, 0x0BDBDF21UL,
    0x86D3D2D4UL, 0xF1D4E242UL, 0x68DDB3F8UL, 0x1FDA836EUL,
    0x81BE16CDUL, 0xF6B9265BUL, 0x6FB077E1UL, 0x18B74777UL,
    0x88085AE6UL, 0xFF0F6A70UL, 0x66063BCAUL, 0x11010B5CUL,
    0x8F659EFFUL, 0xF862AE69UL, 0x616BFFD3UL, 0x166CCF45UL,
    0xA00AE278UL, 0xD70DD2EEUL, 0x4E048354UL, 0x3903B3C2UL,
    0xA7672661UL, 0xD06016F7UL, 0x4969474DUL, 0x3E6E77DBUL,
    0xAED16A4AUL, 0xD9D65ADCUL, 0x40DF0B66UL, 0x37D83BF0UL,
    0xA9BCAE53UL, 0xDEBB9EC5UL, 0x47B2CF7FUL, 0x30B5FFE9UL,
    0xBDBDF21CUL, 0xCABAC28AUL, 0x53B39330UL, 0x24B4A3A6UL,
    0xBAD03605UL, 0xCDD70693UL, 0x54DE5729UL, 0x23D967BFUL,
    0xB3667A2EUL, 0xC4614AB8UL, 0x5D681B02UL, 0x2A6F2B94UL,
    0xB40BBE37UL, 0xC30C8EA1UL, 0x5A05DF1BUL, 0x2D02EF8DUL
};

dsp_u32 wire_crc32_update(dsp_u32 crc, const dsp_u8 *data, size_t len)
{
    size_t i;
    crc &= DSP_U32_MASK;
    for (i = 0; i < len; ++i) {
        crc = crc32_table[BYTE(crc ^ BYTE(data[i]))] ^ (crc >> 8);
    }
    return crc & DSP_U32_MASK;
}

dsp_u32 wire_crc32(const dsp_u8 *data, size_t len)
{
    return (wire_crc32_update(DSP_U32_MASK, data, len) ^ DSP_U32_MASK) & DSP_U32_MASK;
}

/* ---- COBS ----
 * Streaming encoder: a block's code byte is reserved lazily, so that a 254-byte run ending the
 * input is not followed by a superfluous 0x01 block (canonical COBS, as in Cheshire & Baker). */
typedef struct cobs_enc {
    dsp_u8 *out;
    size_t cap;
    size_t pos;       /* next free output index */
    size_t code_pos;  /* where the open block's code byte goes */
    unsigned code;    /* 1 + data bytes in the open block */
    int open;         /* a block (and its code byte) is reserved */
    int ok;
} cobs_enc;

static void cobs_enc_init(cobs_enc *e, dsp_u8 *out, size_t cap)
{
    e->out = out;
    e->cap = cap;
    e->code_pos = 0;
    e->pos = 1;
    e->code = 1;
    e->open = 1;
    e->ok = cap >= 1;
}

static void cobs_enc_put(cobs_enc *e, unsigned byte)
{
    byte = BYTE(byte);
    if (!e->ok) {
        return;
    }
    if (!e->open) {
        if (e->pos >= e->cap) {
            e->ok = 0;
            return;
        }
        e->code_pos = e->pos++;
        e->code = 1;
        e->open = 1;
    }
    if (byte == 0u) {
        e->out[e->code_pos] = (dsp_u8)e->code;
        if (e->pos >= e->cap) {
            e->ok = 0;
            return;
        }
        e->code_pos = e->pos++;
        e->code = 1;
        return;
    }
    if (e->pos >= e->cap) {
        e->ok = 0;
        return;
    }
    e->out[e->pos++] = (dsp_u8)byte;
    e->code++;
    if (e->code == 0xFFu) {
        e->out[e->code_pos] = (dsp_u8)0xFFu;
        e->open = 0;
    }
}

/* Returns the encoded length, or 0 if the output did not fit. */
static size_t cobs_enc_finish(cobs_enc *e)
{
    if (!e->ok) {
        return 0;
    }
    if (e->open) {
        e->out[e->code_pos] = (dsp_u8)e->code;
    }
    return e->pos;
}

size_t wire_cobs_encode(const dsp_u8 *in, size_t len, dsp_u8 *out, size_t out_cap)
{
    cobs_enc e;
    size_t i;
    cobs_enc_init(&e, out, out_cap);
    for (i = 0; i < len && e.ok; ++i) {
        cobs_enc_put(&e, BYTE(in[i]));
    }
    return cobs_enc_finish(&e);
}

#define COBS_MALFORMED ((size_t)-1)
#define COBS_TOO_LONG  ((size_t)-2)

/* Reads in[i] before writing out[j] with j < i, so out == in is safe. */
static size_t cobs_decode_core(const dsp_u8 *in, size_t len, dsp_u8 *out, size_t out_cap)
{
    size_t i = 0;
    size_t j = 0;
    while (i < len) {
        unsigned code = BYTE(in[i]);
        unsigned k;
        if (code == 0u) {
            return COBS_MALFORMED;
        }
        ++i;
        if ((size_t)(code - 1u) > len - i) {
            return COBS_MALFORMED;
        }
        for (k = 1u; k < code; ++k) {
            unsigned b = BYTE(in[i]);
            ++i;
            if (b == 0u) {
                return COBS_MALFORMED;
            }
            if (j >= out_cap) {
                return COBS_TOO_LONG;
            }
            out[j++] = (dsp_u8)b;
        }
        if (code != 0xFFu && i < len) {
            if (j >= out_cap) {
                return COBS_TOO_LONG;
            }
            out[j++] = (dsp_u8)0u;
        }
    }
    return j;
}

size_t wire_cobs_decode(const dsp_u8 *in, size_t len, dsp_u8 *out, size_t out_cap)
{
    size_t n = cobs_decode_core(in, len, out, out_cap);
    return n == COBS_TOO_LONG ? COBS_MALFORMED : n;
}

/* ---- frames ---- */

static void enc_put_crc(cobs_enc *e, dsp_u32 *crc, unsigned byte)
{
    dsp_u8 b = (dsp_u8)BYTE(byte);
    *crc = wire_crc32_update(*crc, &b, 1);
    cobs_enc_put(e, b);
}

size_t wire_encode(const wire_frame *frame, dsp_u8 *out, size_t out_cap)
{
    cobs_enc e;
    dsp_u32 crc = DSP_U32_MASK;
    size_t i;
    size_t n;
    if (frame->version > 0xFFu || frame->type > 0xFFu || frame->seq > 0xFFFFu ||
        frame->len > WIRE_MAX_PAYLOAD) {
        return 0;
    }
    cobs_enc_init(&e, out, out_cap);
    enc_put_crc(&e, &crc, frame->version);
    enc_put_crc(&e, &crc, frame->type);
    enc_put_crc(&e, &crc, frame->seq);
    enc_put_crc(&e, &crc, frame->seq >> 8);
    enc_put_crc(&e, &crc, frame->len);
    enc_put_crc(&e, &crc, frame->len >> 8);
    for (i = 0; i < frame->len; ++i) {
        enc_put_crc(&e, &crc, BYTE(frame->payload[i]));
    }
    crc = (crc ^ DSP_U32_MASK) & DSP_U32_MASK;
    cobs_enc_put(&e, (unsigned)(crc & 0xFFu));
    cobs_enc_put(&e, (unsigned)((crc >> 8) & 0xFFu));
    cobs_enc_put(&e, (unsigned)((crc >> 16) & 0xFFu));
    cobs_enc_put(&e, (unsigned)((crc >> 24) & 0xFFu));
    n = cobs_enc_finish(&e);
    if (n == 0 || n >= out_cap) {
        return 0;
    }
    out[n] = (dsp_u8)0u;
    return n + 1;
}

void wire_decoder_init(wire_decoder *d)
{
    d->len = 0;
    d->overflowed = 0;
    d->frames_ok = 0;
    d->crc_errors = 0;
    d->framing_errors = 0;
    d->bytes_dropped = 0;
}

/* Little-endian fields of `width` bytes (1, 2 or 4). */
static dsp_u32 get_le(const dsp_u8 *p, unsigned width)
{
    dsp_u32 v = 0u;
    unsigned i;
    for (i = width; i > 0u; --i) {
        v = (dsp_u32)((v << 8) | (dsp_u32)BYTE(p[i - 1u]));
    }
    return v & DSP_U32_MASK;
}

static dsp_u8 *put_le(dsp_u8 *p, dsp_u32 v, unsigned width)
{
    unsigned i;
    for (i = 0u; i < width; ++i) {
        p[i] = (dsp_u8)((v >> (8u * i)) & 0xFFu);
    }
    return p + width;
}

/* Does v fit a field of `width` bytes? 4-byte fields take any value (masked to 32 bits). */
static int fits(dsp_u32 v, unsigned width)
{
    return width >= 4u || (v >> (8u * width)) == 0u;
}

/* A complete body of n stuffed bytes sits in d->buf. */
static int decode_body(wire_decoder *d, size_t n, wire_frame *out)
{
    size_t m = cobs_decode_core(d->buf, n, d->buf, WIRE_MAX_FRAME);
    size_t i;
    dsp_u32 crc;
    unsigned len;
    if (m == COBS_TOO_LONG) {
        return WIRE_E_OVERFLOW;
    }
    if (m == COBS_MALFORMED) {
        return WIRE_E_COBS;
    }
    if (m < WIRE_HEADER_LEN + WIRE_CRC_LEN) {
        return WIRE_E_SHORT;
    }
    crc = wire_crc32(d->buf, m - WIRE_CRC_LEN);
    if (crc != get_le(d->buf + (m - WIRE_CRC_LEN), 4u)) {
        return WIRE_E_CRC;
    }
    out->version = BYTE(d->buf[0]);
    out->type = BYTE(d->buf[1]);
    out->seq = (unsigned)get_le(d->buf + 2, 2u);
    out->len = 0;
    if (out->version != WIRE_PROTOCOL_VERSION) {
        return WIRE_E_VERSION;
    }
    len = (unsigned)get_le(d->buf + 4, 2u);
    if ((size_t)len != m - (WIRE_HEADER_LEN + WIRE_CRC_LEN)) {
        return WIRE_E_LENGTH;
    }
    for (i = 0; i < len; ++i) {
        out->payload[i] = (dsp_u8)BYTE(d->buf[WIRE_HEADER_LEN + i]);
    }
    out->len = len;
    return WIRE_OK;
}

int wire_decoder_push(wire_decoder *d, dsp_u8 byte, wire_frame *out)
{
    unsigned b = BYTE(byte);
    size_t n;
    int rc;
    if (b != 0u) {
        if (d->overflowed) {
            d->bytes_dropped = (d->bytes_dropped + 1u) & DSP_U32_MASK;
        } else if (d->len >= WIRE_MAX_ENCODED - 1u) {
            /* no valid frame is this long: drop it all and wait for the next delimiter */
            d->overflowed = 1;
            d->bytes_dropped = (d->bytes_dropped + (dsp_u32)d->len + 1u) & DSP_U32_MASK;
            d->len = 0;
        } else {
            d->buf[d->len++] = (dsp_u8)b;
        }
        return WIRE_NEED_MORE;
    }
    if (d->overflowed) {
        d->overflowed = 0;
        d->framing_errors = (d->framing_errors + 1u) & DSP_U32_MASK;
        return WIRE_E_OVERFLOW;
    }
    if (d->len == 0) {
        return WIRE_NEED_MORE;
    }
    n = d->len;
    d->len = 0;
    rc = decode_body(d, n, out);
    if (rc == WIRE_OK) {
        d->frames_ok = (d->frames_ok + 1u) & DSP_U32_MASK;
        return WIRE_OK;
    }
    d->bytes_dropped = (d->bytes_dropped + (dsp_u32)n) & DSP_U32_MASK;
    if (rc == WIRE_E_CRC) {
        d->crc_errors = (d->crc_errors + 1u) & DSP_U32_MASK;
    } else {
        d->framing_errors = (d->framing_errors + 1u) & DSP_U32_MASK;
    }
    return rc;
}

/* ---- payloads ----
 * Generated from the field tables of wire.h: each message's fields are checked, written and read
 * in table order, so no offset is written anywhere. `i` is the array index, `p` the cursor. */

#define CHECK_F(name, kind) \
    if (!fits((dsp_u32)m->name, WIRE_W_##kind)) { return WIRE_E_RANGE; }
#define CHECK_A(name, kind, n) \
    for (i = 0u; i < (n); ++i) { if (!fits((dsp_u32)m->name[i], WIRE_W_##kind)) { return WIRE_E_RANGE; } }
#define PUT_F(name, kind) p = put_le(p, (dsp_u32)m->name, WIRE_W_##kind);
#define PUT_A(name, kind, n) \
    for (i = 0u; i < (n); ++i) { p = put_le(p, (dsp_u32)m->name[i], WIRE_W_##kind); }
#define GET_F(name, kind) \
    m->name = (WIRE_T_##kind)get_le(p, WIRE_W_##kind); \
    p += WIRE_W_##kind;
#define GET_A(name, kind, n) \
    for (i = 0u; i < (n); ++i) { m->name[i] = (WIRE_T_##kind)get_le(p, WIRE_W_##kind); p += WIRE_W_##kind; }

/* The head of a SAMPLES/FILTERED payload, for the batch-length rule. */
typedef struct batch_head { WIRE_BATCH_HEAD_FIELDS(WIRE_DECLARE_F_, WIRE_DECLARE_A_) } batch_head;

static void get_batch_head(const dsp_u8 *p, batch_head *m)
{
    unsigned i = 0u;
    (void)i;
    WIRE_BATCH_HEAD_FIELDS(GET_F, GET_A)
}

/* The batch-length rule, the one place it lives: a batch whose head is head_len bytes carries
 * count words, 1 <= count <= WIRE_MAX_SAMPLES, and len == head_len + 4 count. */
static int batch_count_ok(unsigned count)
{
    return count >= 1u && count <= WIRE_MAX_SAMPLES;
}

static int batch_len_ok(const wire_frame *f, unsigned head_len)
{
    batch_head h;
    if (f->len < head_len + 4u || f->len > head_len + 4u * WIRE_MAX_SAMPLES) {
        return 0;
    }
    get_batch_head(f->payload, &h);
    return batch_count_ok(h.count) && f->len == head_len + 4u * h.count;
}

/* pack and unpack of a message of fixed length; the output is untouched on error. */
#define FIXED_MESSAGE(msg, TYPE, FIELDS)                                    \
    int wire_pack_##msg(wire_frame *f, const wire_##msg *m)                 \
    {                                                                       \
        dsp_u8 *p = f->payload;                                             \
        unsigned i = 0u;                                                    \
        (void)i;                                                            \
        FIELDS(CHECK_F, CHECK_A)                                            \
        FIELDS(PUT_F, PUT_A)                                                \
        f->type = WIRE_##TYPE;                                              \
        f->len = WIRE_LEN_##TYPE;                                           \
        return WIRE_OK;                                                     \
    }                                                                       \
    int wire_unpack_##msg(const wire_frame *f, wire_##msg *m)               \
    {                                                                       \
        const dsp_u8 *p = f->payload;                                       \
        unsigned i = 0u;                                                    \
        (void)i;                                                            \
        if (f->type != WIRE_##TYPE) {                                       \
            return WIRE_E_TYPE;                                             \
        }                                                                   \
        if (f->len != WIRE_LEN_##TYPE) {                                    \
            return WIRE_E_LENGTH;                                           \
        }                                                                   \
        FIELDS(GET_F, GET_A)                                                \
        return WIRE_OK;                                                     \
    }

FIXED_MESSAGE(hello, HELLO, WIRE_HELLO_FIELDS)
FIXED_MESSAGE(configure, CONFIGURE, WIRE_CONFIGURE_FIELDS)
FIXED_MESSAGE(ack, ACK, WIRE_ACK_FIELDS)
FIXED_MESSAGE(nak, NAK, WIRE_NAK_FIELDS)
FIXED_MESSAGE(error, ERROR, WIRE_ERROR_FIELDS)
FIXED_MESSAGE(status, STATUS, WIRE_STATUS_FIELDS)

/* pack and unpack of a batch: the message's head, then count words. */
#define BATCH_MESSAGE(msg, TYPE, FIELDS)                                        \
    int wire_pack_##msg(wire_frame *f, const wire_##msg *m)                     \
    {                                                                           \
        dsp_u8 *p = f->payload;                                                 \
        unsigned i = 0u;                                                        \
        (void)i;                                                                \
        if (!batch_count_ok(m->count)) {                                        \
            return WIRE_E_LENGTH;                                               \
        }                                                                       \
        FIELDS(PUT_F, PUT_A)                                                    \
        for (i = 0u; i < m->count; ++i) {                                       \
            p = put_le(p, m->words[i], 4u);                                     \
        }                                                                       \
        f->type = WIRE_##TYPE;                                                  \
        f->len = WIRE_LEN_##TYPE(m->count);                                     \
        return WIRE_OK;                                                         \
    }                                                                           \
    int wire_unpack_##msg(const wire_frame *f, wire_##msg *m)                   \
    {                                                                           \
        const dsp_u8 *p = f->payload;                                           \
        unsigned i = 0u;                                                        \
        if (f->type != WIRE_##TYPE) {                                           \
            return WIRE_E_TYPE;                                                 \
        }                                                                       \
        if (!batch_len_ok(f, WIRE_LEN_##TYPE(0u))) {                            \
            return WIRE_E_LENGTH;                                               \
        }                                                                       \
        FIELDS(GET_F, GET_A)                                                    \
        for (i = 0u; i < m->count; ++i) {                                       \
            m->words[i] = get_le(p, 4u);                                        \
            p += 4u;                                                            \
        }                                                                       \
        return WIRE_OK;                                                         \
    }

BATCH_MESSAGE(samples, SAMPLES, WIRE_SAMPLES_FIELDS)
BATCH_MESSAGE(filtered, FILTERED, WIRE_FILTERED_FIELDS)

/* HELLO, RESET and STATUS: the types whose host frame is empty (the message table). */
static int is_empty_request_type(unsigned type)
{
    switch (type) {
#define EMPTY_REQUEST_CASE(NAME, code, batch, host_len, board_len) \
    case WIRE_##NAME: return !(batch) && (host_len) == WIRE_LEN_EMPTY;
    WIRE_MESSAGE_TYPES(EMPTY_REQUEST_CASE)
#undef EMPTY_REQUEST_CASE
    default: return 0;
    }
}

int wire_pack_empty(wire_frame *f, unsigned type)
{
    if (!is_empty_request_type(type)) {
        return WIRE_E_TYPE;
    }
    f->type = type;
    f->len = WIRE_LEN_EMPTY;
    return WIRE_OK;
}

int wire_unpack_empty(const wire_frame *f)
{
    if (!is_empty_request_type(f->type)) {
        return WIRE_E_TYPE;
    }
    return f->len == WIRE_LEN_EMPTY ? WIRE_OK : WIRE_E_LENGTH;
}

/* Does f fit one side's frame of its type (len: that side's length, or its batch head)? */
static int side_len_ok(const wire_frame *f, int batch, unsigned len)
{
    if (len == WIRE_LEN_NONE) {
        return 0;
    }
    return batch ? batch_len_ok(f, len) : f->len == len;
}

int wire_check_payload(const wire_frame *f)
{
    switch (f->type) {
#define CHECK_PAYLOAD_CASE(NAME, code, batch, host_len, board_len)                         \
    case WIRE_##NAME:                                                                      \
        return side_len_ok(f, batch, host_len) || side_len_ok(f, batch, board_len) ? WIRE_OK \
                                                                                   : WIRE_E_LENGTH;
    WIRE_MESSAGE_TYPES(CHECK_PAYLOAD_CASE)
#undef CHECK_PAYLOAD_CASE
    default:
        return WIRE_E_TYPE;
    }
}
