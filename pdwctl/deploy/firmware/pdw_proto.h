/* pdwctl firmware: the serial protocol of docs/protocol.md, device side, byte driven.
 *
 *     pdw_proto p;
 *     pdw_proto_init(&p);                    (boots the image store)
 *     for each byte received on the SCI:
 *         n = pdw_proto_feed(&p, byte, pdw_hal_line_millis(), &reply);
 *         if (n) send the n bytes at reply;
 *
 * The parser resynchronises on A5 5A after garbage (a length over 128 is not a frame), and
 * after a partial frame: a byte that comes more than PDW_GAP_MS after the one before it
 * starts afresh (an inter-byte timeout, so a frame cut off by a host that went away never
 * swallows the next host's first requests). It checks
 * every CRC (a bad one is answered cmd 0xFF, seq 0, BAD_CRC), and answers a request that
 * repeats the last one's seq and cmd with the cached reply, without executing it again. It
 * parses as pdwctl's emulator does (pdwctl/deploy/frames.py), so the two answer the same bytes
 * with the same bytes (tests/deploy/test_firmware.py feeds both).
 * C99, integers only, no allocation: all state is in the pdw_proto the caller owns (about
 * 328 bytes on x86-64).
 */
#ifndef PDW_PROTO_H
#define PDW_PROTO_H

#include <stdint.h>

#include "pdw_store.h"

#define PDW_MAX_PAYLOAD 128u
#define PDW_FRAME_MAX (6u + PDW_MAX_PAYLOAD + 2u)
#define PDW_PROTO_MAJOR 1u
#define PDW_PROTO_MINOR 0u
#define PDW_GAP_MS 100u /* the longest pause inside a frame; a host writes a frame at once */

typedef struct {
    pdw_store store;
    uint8_t buf[PDW_FRAME_MAX + 1u]; /* bytes received and not yet parsed */
    uint16_t n;
    uint32_t last_byte_ms;           /* when the last byte came (the line's clock) */
    uint8_t have_last;               /* a reply is cached */
    uint8_t last_cmd, last_seq;
    uint8_t reply[PDW_FRAME_MAX];    /* the last reply, kept for a repeated request */
    uint16_t reply_len;
    uint8_t nak[9];                  /* the answer to a frame whose CRC fails */
    uint16_t telemetry_ms;           /* TELEMETRY period, 0: off */
    uint32_t executed;               /* requests executed (a cached reply does not count) */
} pdw_proto;

void pdw_proto_init(pdw_proto *p);

/* Take one received byte, which came at now_ms (ms, any origin, may wrap); returns the length
 * of a reply to send (at *reply), or 0. */
uint16_t pdw_proto_feed(pdw_proto *p, uint8_t byte, uint32_t now_ms, const uint8_t **reply);

/* A frame into out (at least PDW_FRAME_MAX bytes); returns its length. */
uint16_t pdw_frame(uint8_t *out, uint8_t cmd, uint8_t seq, const uint8_t *payload, uint8_t len);

#endif
