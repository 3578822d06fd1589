/* pdwctl firmware: the two-slot image store of docs/protocol.md, power-cut safe.
 *
 * Two slots, one flash sector each (pdw_hal.h). An upload goes to the slot that is not
 * active: BEGIN erases it, DATA programs it in order, END reports the CRC-32 of what was
 * written, COMMIT checks the image (header, its CRC-16, size, CRC-32 trailer, generation) and
 * then, last, programs the commit mark: the sector's last four bytes, 0xFFFFFFFF until
 * committed, then 0. At boot the committed slot whose image checks out and whose generation
 * is the highest becomes active. A reset after any single flash operation therefore boots
 * the old image or the complete new one, never a mix (tests/deploy/test_firmware.py cuts the
 * power after every program call of an upload and a commit).
 *
 * C99, integers only, no allocation: the state is one pdw_store the caller owns.
 * Status codes are the protocol's (PDW_OK ... PDW_RANGE).
 */
#ifndef PDW_STORE_H
#define PDW_STORE_H

#include <stdint.h>

#include "pdw_hal.h"

enum {
    PDW_OK = 0,
    PDW_BAD_LEN = 2,
    PDW_BAD_STATE = 3,
    PDW_FLASH_ERR = 4,
    PDW_BAD_IMAGE = 5,
    PDW_VERSION = 6,
    PDW_RANGE = 9
};

#define PDW_NO_SLOT 0xFFu
#define PDW_MARK_OFFSET (PDW_SLOT_BYTES - 4u)
#define PDW_MAX_IMAGE PDW_MARK_OFFSET
#define PDW_HEADER_SIZE 32u
#define PDW_FORMAT_MAJOR 1u

typedef struct {
    uint8_t active;     /* the slot the device runs, or PDW_NO_SLOT */
    uint32_t active_crc; /* its image's CRC-32 (0 with no active slot), found at boot */
    uint8_t uploading;  /* 1 between BEGIN and COMMIT or ABORT */
    uint8_t ended;      /* END seen with every byte written */
    uint8_t slot;       /* the slot being written */
    uint32_t size;      /* announced by BEGIN */
    uint32_t crc;       /* the image CRC-32 announced by BEGIN */
    uint32_t next;      /* the next offset DATA must bring */
} pdw_store;

typedef struct {
    uint32_t generation; /* 0 unless valid */
    uint32_t crc;        /* the image's CRC-32 trailer; 0 unless valid */
    uint32_t size;       /* the header's image size; 0 unless valid */
    uint8_t committed;   /* the commit mark is written */
    uint8_t valid;       /* the image checks out */
    uint8_t version;     /* 1: a PDWC header of another format major (the device refuses it) */
} pdw_slot_info;

uint16_t pdw_crc16(const uint8_t *data, uint32_t n, uint16_t crc); /* CCITT-FALSE, start 0xFFFF */
uint32_t pdw_crc32_update(uint32_t crc, const uint8_t *data, uint32_t n); /* zlib's, start 0 */

/* What a slot holds (HELLO reports it for both slots). */
pdw_slot_info pdw_store_slot(uint8_t slot);

/* Select the active slot, as at power-up; forgets an upload in progress. */
void pdw_store_boot(pdw_store *s);

int pdw_store_begin(pdw_store *s, uint32_t size, uint32_t crc, uint8_t *slot);
int pdw_store_data(pdw_store *s, uint32_t offset, const uint8_t *data, uint16_t n);
int pdw_store_end(pdw_store *s, uint32_t *crc);
int pdw_store_commit(pdw_store *s, uint8_t slot, uint32_t generation);
void pdw_store_abort(pdw_store *s);

/* The policy tables of a valid slot's image, read from flash into RAM. PDW_OK, or
 * PDW_BAD_IMAGE (no valid image, or action sets of other sizes than 7, 7, 3). */
struct pdw_policy_s;
int pdw_store_policy(uint8_t slot, struct pdw_policy_s *p);

#endif
