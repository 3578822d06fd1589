/* Host harness for pdw_store: a simulated NOR flash whose power can be cut after any number
 * of byte programs (an erase counts as one), so a cut lands between calls and inside them.
 *
 * Usage: store_harness OLD.pdwc NEW.pdwc
 * Flashes OLD (generation 1) and commits it, then for every cut point k = 0, 1, ... uploads
 * NEW (generation 2) in DATA chunks of 124 bytes and commits it, with the power lost after k
 * operations; reboots and prints "cut k: old", "cut k: new", "cut k: none" or "cut k: MIX".
 * The last line, "uncut: new", is the upload that ran to its end.
 *
 * Usage: store_harness --boot IMAGE.pdwc
 * Writes IMAGE into slot 0 as committed, with generation 1 and its CRCs made right, boots and
 * prints "active 0" or "active none": what a device would run after a reset.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "pdw_store.h"

#include "sim_flash.h"

static long load(const char *path, uint8_t *buf, long cap)
{
    FILE *f = fopen(path, "rb");
    long n;
    if (!f) {
        return -1;
    }
    n = (long)fread(buf, 1, (size_t)cap, f);
    fclose(f);
    return n;
}

static void stamp(uint8_t *img, long n, uint32_t generation)
{
    uint16_t h;
    uint32_t c;
    img[12] = (uint8_t)generation;
    img[13] = (uint8_t)(generation >> 8);
    img[14] = (uint8_t)(generation >> 16);
    img[15] = (uint8_t)(generation >> 24);
    h = pdw_crc16(img, 28, 0xFFFFu);
    img[28] = (uint8_t)h;
    img[29] = (uint8_t)(h >> 8);
    c = pdw_crc32_update(0, img, (uint32_t)(n - 4));
    img[n - 4] = (uint8_t)c;
    img[n - 3] = (uint8_t)(c >> 8);
    img[n - 2] = (uint8_t)(c >> 16);
    img[n - 1] = (uint8_t)(c >> 24);
}

static uint32_t trailer(const uint8_t *img, long n)
{
    return (uint32_t)img[n - 4] | ((uint32_t)img[n - 3] << 8) | ((uint32_t)img[n - 2] << 16) |
           ((uint32_t)img[n - 1] << 24);
}

/* BEGIN, DATA..., END, COMMIT as the protocol drives them; stops at the first failure. */
static void upload(pdw_store *s, const uint8_t *img, long n, uint32_t generation)
{
    uint8_t slot;
    uint32_t crc;
    long at;
    if (pdw_store_begin(s, (uint32_t)n, trailer(img, n), &slot) != PDW_OK) {
        return;
    }
    for (at = 0; at < n; at += 124) {
        uint16_t k = (uint16_t)(n - at < 124 ? n - at : 124);
        if (pdw_store_data(s, (uint32_t)at, img + at, k) != PDW_OK) {
            return;
        }
    }
    /* END's CRC-32 covers every byte written, the trailer too (the host's check) */
    if (pdw_store_end(s, &crc) != PDW_OK || crc != pdw_crc32_update(0, img, (uint32_t)n)) {
        return;
    }
    (void)pdw_store_commit(s, slot, generation);
}

static const char *verdict(const pdw_store *s, const uint8_t *old, long n_old, const uint8_t *nw,
                           long n_new)
{
    if (s->active == PDW_NO_SLOT) {
        return "none";
    }
    if (memcmp(flash[s->active], old, (size_t)n_old) == 0) {
        return "old";
    }
    if (memcmp(flash[s->active], nw, (size_t)n_new) == 0) {
        return "new";
    }
    return "MIX";
}

int main(int argc, char **argv)
{
    static uint8_t old[PDW_SLOT_BYTES], nw[PDW_SLOT_BYTES];
    static uint8_t base[2][PDW_SLOT_BYTES];
    long n_old, n_new, k;
    pdw_store s;
    if (argc == 3 && strcmp(argv[1], "--boot") == 0) {
        static const uint8_t zero[4] = {0u, 0u, 0u, 0u};
        if ((n_old = load(argv[2], old, PDW_MAX_IMAGE)) < 36) {
            return 2;
        }
        stamp(old, n_old, 1u);
        memset(flash, 0xFF, sizeof flash);
        (void)pdw_hal_flash_program(0, 0, old, (uint16_t)n_old);
        (void)pdw_hal_flash_program(0, PDW_MARK_OFFSET, zero, 4);
        pdw_store_boot(&s);
        printf(s.active == 0u ? "active 0\n" : "active none\n");
        return 0;
    }
    if (argc != 3 || (n_old = load(argv[1], old, PDW_MAX_IMAGE)) < 36 ||
        (n_new = load(argv[2], nw, PDW_MAX_IMAGE)) < 36) {
        fprintf(stderr, "usage: store_harness OLD.pdwc NEW.pdwc\n");
        return 2;
    }
    stamp(old, n_old, 1u);
    stamp(nw, n_new, 2u);
    memset(flash, 0xFF, sizeof flash);
    pdw_store_boot(&s);
    upload(&s, old, n_old, 1u);
    if (s.active != 0u || strcmp(verdict(&s, old, n_old, nw, n_new), "old") != 0) {
        fprintf(stderr, "the first image did not become active\n");
        return 1;
    }
    memcpy(base, flash, sizeof flash);
    for (k = 0;; k++) {
        memcpy(flash, base, sizeof flash);
        pdw_store_boot(&s);
        budget = k;
        upload(&s, nw, n_new, 2u);
        if (budget > 0) { /* the power was never cut: every cut point is behind us */
            break;
        }
        budget = -1; /* power back: reboot */
        pdw_store_boot(&s);
        printf("cut %ld: %s\n", k, verdict(&s, old, n_old, nw, n_new));
    }
    budget = -1;
    memcpy(flash, base, sizeof flash);
    pdw_store_boot(&s);
    upload(&s, nw, n_new, 2u);
    pdw_store_boot(&s);
    printf("uncut: %s\n", verdict(&s, old, n_old, nw, n_new));
    return 0;
}
