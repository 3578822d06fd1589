/* Host harness for pdw_proto over the simulated flash.
 *
 * proto_harness --stream FLASH_OUT
 *     Feeds stdin to the device byte by byte, writes every reply to stdout as it is made, and
 *     at the end the two flash sectors to FLASH_OUT: the Python emulator, fed the same bytes
 *     at the same times, must say and store the same (tests/deploy/test_firmware.py). Stdin
 *     is a sequence of chunks: arrival time u32 (ms, little-endian), length u16, the bytes.
 * proto_harness --fuzz N SEED
 *     N frames, random or mutated from valid requests (a seeded xorshift), byte by byte;
 *     after every byte the state must be consistent and every reply a well-formed frame.
 *     Prints "ok N frames, R replies" or the first inconsistency (exit 1).
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "pdw_proto.h"
#include "sim_flash.h"

static pdw_proto dev;

static int consistent(const pdw_proto *p, const uint8_t *reply, uint16_t n)
{
    const pdw_store *s = &p->store;
    if (!(s->active == 0u || s->active == 1u || s->active == PDW_NO_SLOT)) {
        return 0;
    }
    if (s->uploading && (s->slot > 1u || s->slot == s->active || s->next > s->size ||
                         s->size > PDW_MAX_IMAGE)) {
        return 0;
    }
    if (p->n > PDW_FRAME_MAX) {
        return 0;
    }
    if (n) {
        uint16_t crc;
        if (n < 8u || reply[0] != 0xA5u || reply[1] != 0x5Au || reply[5] > PDW_MAX_PAYLOAD ||
            n != 8u + reply[5]) {
            return 0;
        }
        crc = pdw_crc16(reply + 2, 4u + reply[5], 0xFFFFu);
        if (reply[6 + reply[5]] != (uint8_t)crc || reply[7 + reply[5]] != (uint8_t)(crc >> 8)) {
            return 0;
        }
    }
    return 1;
}

static uint32_t rng = 1u;

static uint32_t next(void)
{
    rng ^= rng << 13;
    rng ^= rng >> 17;
    rng ^= rng << 5;
    return rng;
}

static int stream(const char *flash_out)
{
    uint8_t head[6];
    FILE *f;
    pdw_proto_init(&dev);
    while (fread(head, 1, sizeof head, stdin) == sizeof head) {
        uint32_t at = (uint32_t)head[0] | ((uint32_t)head[1] << 8) | ((uint32_t)head[2] << 16) |
                      ((uint32_t)head[3] << 24);
        uint16_t n = (uint16_t)(head[4] | (head[5] << 8)), i;
        for (i = 0; i < n; i++) {
            const uint8_t *reply;
            int c = getchar();
            uint16_t m;
            if (c == EOF) {
                return 3;
            }
            m = pdw_proto_feed(&dev, (uint8_t)c, at, &reply);
            if (m) {
                fwrite(reply, 1, m, stdout);
            }
        }
    }
    f = fopen(flash_out, "wb");
    if (!f) {
        return 2;
    }
    fwrite(flash, 1, sizeof flash, f);
    fclose(f);
    return 0;
}

static int fuzz(long frames, uint32_t seed)
{
    static const uint8_t cmds[] = {0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x07, 0x08, 0x10, 0x42};
    uint8_t frame[PDW_FRAME_MAX + 8], payload[PDW_MAX_PAYLOAD];
    long k, replies = 0;
    uint32_t now = 0;
    rng = seed ? seed : 1u;
    memset(flash, 0xFF, sizeof flash);
    pdw_proto_init(&dev);
    for (k = 0; k < frames; k++) {
        uint16_t n, i;
        uint8_t len = (uint8_t)(next() % (PDW_MAX_PAYLOAD + 1u));
        uint32_t kind = next() % 4u;
        for (i = 0; i < len; i++) {
            payload[i] = (uint8_t)next();
        }
        if (kind == 0u) { /* a valid BEGIN / DATA / END / COMMIT of small sizes */
            uint8_t cmd = cmds[1 + next() % 5u];
            len = (uint8_t)(cmd == 0x02 ? 8 : cmd == 0x05 ? 6 : cmd == 0x06 ? 5 : len);
            if (cmd == 0x02 || cmd == 0x05) {
                payload[1] = payload[2] = payload[3] = 0; /* keep offsets and sizes small */
            }
            n = pdw_frame(frame, cmd, (uint8_t)next(), payload, len);
        } else {
            n = pdw_frame(frame, cmds[next() % sizeof cmds], (uint8_t)next(), payload, len);
        }
        if (kind == 2u) { /* mutate: flip bits, or change the length or a sync byte */
            uint16_t flips = (uint16_t)(1u + next() % 4u);
            for (i = 0; i < flips; i++) {
                frame[next() % n] ^= (uint8_t)(1u << (next() % 8u));
            }
        }
        if (kind == 3u) { /* garbage before the frame, or the frame cut short */
            uint16_t g = (uint16_t)(next() % 8u);
            memmove(frame + g, frame, n);
            for (i = 0; i < g; i++) {
                frame[i] = (uint8_t)next();
            }
            n = (uint16_t)(n + g - (next() % 2u ? next() % (n / 2u + 1u) : 0u));
        }
        for (i = 0; i < n; i++) {
            const uint8_t *reply;
            uint16_t m;
            now += next() % 64u == 0u ? PDW_GAP_MS + next() % 1000u : next() % 3u; /* pauses */
            m = pdw_proto_feed(&dev, frame[i], now, &reply);
            replies += m != 0;
            if (!consistent(&dev, reply, m)) {
                printf("inconsistent after frame %ld byte %u\n", k, i);
                return 1;
            }
        }
    }
    printf("ok %ld frames, %ld replies\n", frames, replies);
    return 0;
}

int main(int argc, char **argv)
{
    if (argc == 3 && strcmp(argv[1], "--stream") == 0) {
        memset(flash, 0xFF, sizeof flash);
        return stream(argv[2]);
    }
    if (argc == 4 && strcmp(argv[1], "--fuzz") == 0) {
        return fuzz(atol(argv[2]), (uint32_t)strtoul(argv[3], 0, 10));
    }
    fprintf(stderr, "usage: proto_harness --stream FLASH_OUT | --fuzz N SEED\n");
    return 2;
}
