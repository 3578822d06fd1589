/* pdwctl firmware: the serial protocol, device side (pdw_proto.h). */
#include "pdw_proto.h"

#define SYNC0 0xA5u
#define SYNC1 0x5Au
#define VERSION 1u
#define REPLY 0x80u
#define BAD_CRC_REPLY 0xFFu
#define BAD_CRC 1u
#define UNKNOWN 8u

enum { HELLO = 0x01, BEGIN = 0x02, DATA = 0x03, END = 0x04, READ = 0x05, COMMIT = 0x06,
       ABORT = 0x07, RESET = 0x08, TELEMETRY = 0x10 };

static const char FIRMWARE_ID[] = "pdwctl-c 0.1";

static uint32_t le32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) |
           ((uint32_t)p[3] << 24);
}

static void put32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    p[2] = (uint8_t)(v >> 16);
    p[3] = (uint8_t)(v >> 24);
}

uint16_t pdw_frame(uint8_t *out, uint8_t cmd, uint8_t seq, const uint8_t *payload, uint8_t len)
{
    uint16_t i, crc;
    out[0] = SYNC0;
    out[1] = SYNC1;
    out[2] = VERSION;
    out[3] = cmd;
    out[4] = seq;
    out[5] = len;
    for (i = 0; i < len; i++) {
        out[6 + i] = payload[i];
    }
    crc = pdw_crc16(out + 2, 4u + len, 0xFFFFu);
    out[6 + len] = (uint8_t)crc;
    out[7 + len] = (uint8_t)(crc >> 8);
    return (uint16_t)(8u + len);
}

void pdw_proto_init(pdw_proto *p)
{
    p->n = 0;
    p->last_byte_ms = 0;
    p->have_last = 0;
    p->last_cmd = 0;
    p->last_seq = 0;
    p->reply_len = 0;
    p->telemetry_ms = 0;
    p->executed = 0;
    pdw_store_boot(&p->store);
}

/* Execute one request; its reply payload (status first) into out; returns its length. */
static uint8_t execute(pdw_proto *p, uint8_t cmd, const uint8_t *in, uint8_t len, uint8_t *out)
{
    pdw_store *s = &p->store;
    uint8_t slot;
    uint32_t crc;
    switch (cmd) {
    case HELLO: {
        uint8_t i, k = 5;
        out[1] = PDW_PROTO_MAJOR;
        out[2] = PDW_PROTO_MINOR;
        out[3] = (uint8_t)PDW_MAX_PAYLOAD;
        out[4] = s->active;
        for (slot = 0; slot < 2u; slot++) {
            pdw_slot_info info = pdw_store_slot(slot);
            put32(out + k, info.generation);
            put32(out + k + 4, info.crc);
            out[k + 8] = info.committed;
            k = (uint8_t)(k + 9);
        }
        for (i = 0; FIRMWARE_ID[i] != '\0'; i++) {
            out[k++] = (uint8_t)FIRMWARE_ID[i];
        }
        out[0] = PDW_OK;
        return k;
    }
    case BEGIN:
        if (len != 8u) {
            out[0] = PDW_BAD_LEN;
            return 1;
        }
        out[0] = (uint8_t)pdw_store_begin(s, le32(in), le32(in + 4), &slot);
        if (out[0] != PDW_OK) {
            return 1;
        }
        out[1] = slot;
        return 2;
    case DATA:
        if (!s->uploading || s->ended) {
            out[0] = PDW_BAD_STATE;
            return 1;
        }
        if (len < 4u) {
            out[0] = PDW_BAD_LEN;
            return 1;
        }
        out[0] = (uint8_t)pdw_store_data(s, le32(in), in + 4, (uint16_t)(len - 4u));
        return 1;
    case END:
        out[0] = (uint8_t)pdw_store_end(s, &crc);
        if (out[0] != PDW_OK) {
            return 1;
        }
        put32(out + 1, crc);
        return 5;
    case READ: {
        uint32_t offset;
        if (len != 6u) {
            out[0] = PDW_BAD_LEN;
            return 1;
        }
        offset = le32(in + 1);
        if (in[0] > 1u || in[5] > 120u || offset > PDW_SLOT_BYTES ||
            in[5] > PDW_SLOT_BYTES - offset) {
            out[0] = PDW_RANGE;
            return 1;
        }
        if (pdw_hal_flash_read(in[0], offset, out + 1, in[5]) != 0) {
            out[0] = PDW_FLASH_ERR;
            return 1;
        }
        out[0] = PDW_OK;
        return (uint8_t)(1u + in[5]);
    }
    case COMMIT:
        if (len != 5u) {
            out[0] = PDW_BAD_LEN;
            return 1;
        }
        out[0] = (uint8_t)pdw_store_commit(s, in[0], le32(in + 1));
        if (out[0] != PDW_OK) {
            return 1;
        }
        out[1] = s->active;
        return 2;
    case ABORT:
        pdw_store_abort(s);
        out[0] = PDW_OK;
        return 1;
    case RESET:
        pdw_store_boot(s);
        out[0] = PDW_OK;
        return 1;
    case TELEMETRY: { /* its length check deliberately as every handler's */
        uint16_t period;
        if (len != 2u) {
            out[0] = PDW_BAD_LEN;
            return 1;
        }
        period = (uint16_t)(in[0] | (in[1] << 8));
        if (period && s->active == PDW_NO_SLOT) {
            out[0] = PDW_BAD_STATE;
            return 1;
        }
        p->telemetry_ms = period;
        out[0] = PDW_OK;
        return 1;
    }
    default:
        out[0] = UNKNOWN;
        return 1;
    }
}

/* A complete frame at buf[0..]: its reply, at *out. */
static uint16_t answer(pdw_proto *p, uint8_t length, const uint8_t **out)
{
    uint8_t payload[PDW_MAX_PAYLOAD];
    uint8_t cmd = p->buf[3], seq = p->buf[4], n;
    uint16_t crc = (uint16_t)(p->buf[6 + length] | (p->buf[7 + length] << 8));
    if (crc != pdw_crc16(p->buf + 2, 4u + length, 0xFFFFu)) {
        uint8_t status = BAD_CRC;
        *out = p->nak;
        return pdw_frame(p->nak, BAD_CRC_REPLY, 0, &status, 1);
    }
    *out = p->reply;
    if (p->have_last && p->last_seq == seq && p->last_cmd == cmd) {
        return p->reply_len; /* the cached reply, not executed again */
    }
    p->executed++;
    n = execute(p, cmd, p->buf + 6, length, payload);
    p->reply_len = pdw_frame(p->reply, (uint8_t)(cmd | REPLY), seq, payload, n);
    p->have_last = 1;
    p->last_cmd = cmd;
    p->last_seq = seq;
    return p->reply_len;
}

static void drop(pdw_proto *p, uint16_t k)
{
    uint16_t i;
    for (i = k; i < p->n; i++) {
        p->buf[i - k] = p->buf[i];
    }
    p->n = (uint16_t)(p->n - k);
}

uint16_t pdw_proto_feed(pdw_proto *p, uint8_t byte, uint32_t now_ms, const uint8_t **reply)
{
    uint16_t sent = 0;
    *reply = 0;
    if (p->n && (uint32_t)(now_ms - p->last_byte_ms) > PDW_GAP_MS) {
        p->n = 0; /* a pause inside a frame: what came before is not the start of this one */
    }
    p->last_byte_ms = now_ms;
    p->buf[p->n++] = byte;
    for (;;) {
        uint16_t at = 0, end;
        uint8_t length;
        while (at + 1u < p->n && !(p->buf[at] == SYNC0 && p->buf[at + 1] == SYNC1)) {
            at++;
        }
        if (at + 1u >= p->n) { /* no sync yet: keep the last byte, it may start one */
            if (p->n > 1u) {
                drop(p, (uint16_t)(p->n - 1u));
            }
            break;
        }
        drop(p, at);
        if (p->n < 6u) {
            break;
        }
        length = p->buf[5];
        if (length > PDW_MAX_PAYLOAD) { /* not a frame: resynchronise after the sync */
            drop(p, 2);
            continue;
        }
        end = (uint16_t)(6u + length + 2u);
        if (p->n < end) {
            break;
        }
        sent = answer(p, length, reply);
        drop(p, end);
    }
    return sent;
}
