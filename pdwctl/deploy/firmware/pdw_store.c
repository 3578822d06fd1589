/* pdwctl firmware: the two-slot image store (pdw_store.h). Reads flash in small chunks:
 * no buffer of an image's size, so it fits the 2407A's RAM. */
#include "pdw_store.h"

#include "pdw_fis.h"

#define CHUNK 32u

/* Image record types and the dimensions' offset in the header (docs/protocol.md). */
#define REC_GAIT 1u
#define REC_PARTITION 2u
#define REC_ACTIONS 3u
#define REC_RULES 4u
#define REC_CALIBRATION 5u
#define DIMS_AT 20u

uint16_t pdw_crc16(const uint8_t *data, uint32_t n, uint16_t crc)
{
    uint32_t i;
    int b;
    for (i = 0; i < n; i++) {
        crc = (uint16_t)(crc ^ (uint16_t)((uint16_t)data[i] << 8));
        for (b = 0; b < 8; b++) {
            crc = (crc & 0x8000u) ? (uint16_t)((crc << 1) ^ 0x1021u) : (uint16_t)(crc << 1);
        }
    }
    return crc;
}

uint32_t pdw_crc32_update(uint32_t crc, const uint8_t *data, uint32_t n)
{
    uint32_t i;
    int b;
    crc = ~crc;
    for (i = 0; i < n; i++) {
        crc ^= data[i];
        for (b = 0; b < 8; b++) {
            crc = (crc & 1u) ? (crc >> 1) ^ 0xEDB88320u : crc >> 1;
        }
    }
    return ~crc;
}

static uint32_t le32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) |
           ((uint32_t)p[3] << 24);
}

static uint16_t le16(const uint8_t *p)
{
    return (uint16_t)((uint16_t)p[0] | (uint16_t)((uint16_t)p[1] << 8));
}

/* CRC-32 of n bytes of a slot from offset 0. */
static int slot_crc32(uint8_t slot, uint32_t n, uint32_t *crc)
{
    uint8_t buf[CHUNK];
    uint32_t at = 0, c = 0;
    while (at < n) {
        uint16_t k = (uint16_t)((n - at) < CHUNK ? (n - at) : CHUNK);
        if (pdw_hal_flash_read(slot, at, buf, k) != 0) {
            return -1;
        }
        c = pdw_crc32_update(c, buf, k);
        at += k;
    }
    *crc = c;
    return 0;
}

/* The records a device needs, present once each with the lengths the dimensions give, and
 * rule indices within their action sets: an image that fails this is never run. */
static int records_ok(uint8_t slot, uint32_t size, const uint8_t dims[8])
{
    uint32_t at = PDW_HEADER_SIZE, end = size - 4u;
    uint8_t seen[32] = {0};
    uint8_t head[4];
    const uint32_t want[6] = {0u, 60u, 24u, 2u * ((uint32_t)dims[4] + dims[5] + dims[6]), 244u,
                              80u};
    while (at < end) {
        uint32_t length;
        uint8_t kind;
        if (at + 4u > end || pdw_hal_flash_read(slot, at, head, 4) != 0) {
            return 0;
        }
        kind = head[0];
        length = le16(head + 2);
        if (head[1] != 0u || (length & 1u) || at + 4u + length > end) {
            return 0;
        }
        if (seen[kind >> 3] & (1u << (kind & 7u))) {
            return 0; /* a record type twice */
        }
        seen[kind >> 3] = (uint8_t)(seen[kind >> 3] | (1u << (kind & 7u)));
        if (kind >= REC_GAIT && kind <= REC_CALIBRATION && length != want[kind]) {
            return 0;
        }
        if (kind == REC_RULES) {
            uint8_t rule[3];
            uint32_t r;
            for (r = 0; r < 81u; r++) {
                if (pdw_hal_flash_read(slot, at + 4u + 3u * r, rule, 3) != 0 ||
                    rule[0] >= dims[4] || rule[1] >= dims[5] || rule[2] >= dims[6]) {
                    return 0;
                }
            }
        }
        /* each table record's own check, deliberately in the rules' loop shape */
        if (kind == REC_PARTITION) {
            uint8_t c[6];
            uint32_t i;
            for (i = 0; i < 4u; i++) {
                if (pdw_hal_flash_read(slot, at + 4u + 6u * i, c, 6) != 0 ||
                    !((int16_t)le16(c) < (int16_t)le16(c + 2) &&
                      (int16_t)le16(c + 2) < (int16_t)le16(c + 4))) {
                    return 0;
                }
            }
        }
        at += 4u + length;
    }
    return (seen[0] & 0x1Eu) == 0x1Eu; /* records 1..4 all present */
}

pdw_slot_info pdw_store_slot(uint8_t slot)
{
    pdw_slot_info info = {0u, 0u, 0u, 0u, 0u, 0u};
    uint8_t h[PDW_HEADER_SIZE];
    uint8_t mark[4], trailer[4];
    uint32_t size, crc;
    if (slot > 1u || pdw_hal_flash_read(slot, PDW_MARK_OFFSET, mark, 4) != 0 ||
        pdw_hal_flash_read(slot, 0, h, PDW_HEADER_SIZE) != 0) {
        return info;
    }
    info.committed = (uint8_t)(le32(mark) == 0u);
    size = le32(h + 8);
    if (h[0] != 'P' || h[1] != 'D' || h[2] != 'W' || h[3] != 'C') {
        return info;
    }
    if (h[4] != PDW_FORMAT_MAJOR) {
        info.version = 1u;
        return info;
    }
    if (le16(h + 6) != PDW_HEADER_SIZE || size < PDW_HEADER_SIZE + 4u || size > PDW_MAX_IMAGE ||
        le16(h + 28) != pdw_crc16(h, 28, 0xFFFFu)) {
        return info;
    }
    if (h[DIMS_AT] != 3u || h[DIMS_AT + 1] != 4u || h[DIMS_AT + 2] != 3u ||
        h[DIMS_AT + 3] != 81u || h[DIMS_AT + 4] == 0u || h[DIMS_AT + 5] == 0u ||
        h[DIMS_AT + 6] == 0u || h[DIMS_AT + 7] != 0u) {
        return info;
    }
    if (pdw_hal_flash_read(slot, size - 4u, trailer, 4) != 0 || slot_crc32(slot, size - 4u, &crc)) {
        return info;
    }
    if (crc != le32(trailer) || !records_ok(slot, size, h + DIMS_AT)) {
        return info;
    }
    info.crc = crc;
    info.size = size;
    info.generation = le32(h + 12);
    info.valid = 1u;
    return info;
}

void pdw_store_boot(pdw_store *s)
{
    uint8_t slot;
    uint32_t best = 0;
    s->active = PDW_NO_SLOT;
    s->active_crc = 0u;
    for (slot = 0; slot < 2u; slot++) {
        pdw_slot_info info = pdw_store_slot(slot);
        if (info.committed && info.valid && (s->active == PDW_NO_SLOT || info.generation > best)) {
            s->active = slot;
            s->active_crc = info.crc;
            best = info.generation;
        }
    }
    pdw_store_abort(s);
}

void pdw_store_abort(pdw_store *s)
{
    s->uploading = 0u;
    s->ended = 0u;
    s->slot = PDW_NO_SLOT;
    s->size = 0u;
    s->crc = 0u;
    s->next = 0u;
}

int pdw_store_begin(pdw_store *s, uint32_t size, uint32_t crc, uint8_t *slot)
{
    if (size < PDW_HEADER_SIZE + 4u || size > PDW_MAX_IMAGE) {
        return PDW_RANGE;
    }
    pdw_store_abort(s);
    s->slot = (uint8_t)(s->active == 0u ? 1u : 0u);
    if (pdw_hal_flash_erase(s->slot) != 0) {
        s->slot = PDW_NO_SLOT;
        return PDW_FLASH_ERR;
    }
    s->uploading = 1u;
    s->size = size;
    s->crc = crc;
    *slot = s->slot;
    return PDW_OK;
}

int pdw_store_data(pdw_store *s, uint32_t offset, const uint8_t *data, uint16_t n)
{
    if (!s->uploading || s->ended || offset != s->next) {
        return PDW_BAD_STATE;
    }
    if (n > s->size - offset) {
        return PDW_RANGE;
    }
    if (pdw_hal_flash_program(s->slot, offset, data, n) != 0) {
        return PDW_FLASH_ERR;
    }
    s->next = offset + n;
    return PDW_OK;
}

int pdw_store_end(pdw_store *s, uint32_t *crc)
{
    if (!s->uploading || s->next != s->size) {
        return PDW_BAD_STATE;
    }
    if (slot_crc32(s->slot, s->size, crc) != 0) {
        return PDW_FLASH_ERR;
    }
    s->ended = 1u;
    return PDW_OK;
}

int pdw_store_commit(pdw_store *s, uint8_t slot, uint32_t generation)
{
    static const uint8_t zero[4] = {0u, 0u, 0u, 0u};
    pdw_slot_info info;
    if (!s->uploading || !s->ended || slot != s->slot) {
        return PDW_BAD_STATE;
    }
    info = pdw_store_slot(slot);
    if (info.version) {
        return PDW_VERSION;
    }
    if (!info.valid || info.size != s->size || info.generation != generation ||
        info.crc != s->crc) {
        return PDW_BAD_IMAGE;
    }
    if (pdw_hal_flash_program(slot, PDW_MARK_OFFSET, zero, 4) != 0) { /* the mark, last */
        return PDW_FLASH_ERR;
    }
    pdw_store_boot(s);
    return PDW_OK;
}

/* n Q10 values of a record's payload at offset at into out. */
static int read_q10(uint8_t slot, uint32_t at, int16_t *out, uint16_t n)
{
    uint8_t b[2];
    uint16_t i;
    for (i = 0; i < n; i++) {
        if (pdw_hal_flash_read(slot, at + 2u * i, b, 2) != 0) {
            return -1;
        }
        out[i] = (int16_t)le16(b);
    }
    return 0;
}

int pdw_store_policy(uint8_t slot, struct pdw_policy_s *p)
{
    pdw_slot_info info = pdw_store_slot(slot);
    uint8_t dims[8], head[4];
    uint32_t at = PDW_HEADER_SIZE, end;
    if (!info.valid) {
        return PDW_BAD_IMAGE;
    }
    if (pdw_hal_flash_read(slot, DIMS_AT, dims, 8) != 0) {
        return PDW_FLASH_ERR;
    }
    if (dims[4] != 7u || dims[5] != 7u || dims[6] != 3u) {
        return PDW_BAD_IMAGE; /* action sets of other sizes than Table III's */
    }
    end = info.size - 4u;
    while (at < end) { /* records_ok has checked every header and length */
        uint16_t length;
        int bad = 0;
        if (pdw_hal_flash_read(slot, at, head, 4) != 0) {
            return PDW_FLASH_ERR;
        }
        length = le16(head + 2);
        switch (head[0]) {
        case REC_GAIT:
            bad = read_q10(slot, at + 4u, &p->gait[0][0], 30);
            break;
        case REC_PARTITION:
            bad = read_q10(slot, at + 4u, &p->partition[0][0], 12);
            break;
        case REC_ACTIONS:
            bad = read_q10(slot, at + 4u, p->phi_hip, 7) ||
                  read_q10(slot, at + 18u, p->k_hip, 7) ||
                  read_q10(slot, at + 32u, p->phi_knee, 3);
            break;
        case REC_RULES:
            bad = pdw_hal_flash_read(slot, at + 4u, &p->rules[0][0], 243);
            break;
        default: /* CALIBRATION is the port's, and unknown records are skipped */
            break;
        }
        if (bad) {
            return PDW_FLASH_ERR;
        }
        at += 4u + length;
    }
    return PDW_OK;
}
