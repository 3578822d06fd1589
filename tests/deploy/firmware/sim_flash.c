/* A simulated NOR flash for the host harnesses: pdw_hal.h's flash calls over two sectors in
 * memory, whose power can be cut after ``budget`` operations (an erase, or one byte
 * programmed); with no power a call does nothing and fails. */
#include <string.h>

#include "sim_flash.h"

uint8_t flash[2][PDW_SLOT_BYTES];
long budget = -1; /* operations left before the power goes; -1: no cut */

static int spend(void)
{
    if (budget == 0) {
        return 0; /* no power: nothing happens */
    }
    if (budget > 0) {
        budget--;
    }
    return 1;
}

int pdw_hal_flash_erase(uint8_t slot)
{
    if (slot > 1u) {
        return -1;
    }
    if (!spend()) {
        return -1;
    }
    memset(flash[slot], 0xFF, PDW_SLOT_BYTES);
    return 0;
}

int pdw_hal_flash_program(uint8_t slot, uint32_t offset, const uint8_t *data, uint16_t n)
{
    uint16_t i;
    if (slot > 1u || offset > PDW_SLOT_BYTES || n > PDW_SLOT_BYTES - offset) {
        return -1;
    }
    for (i = 0; i < n; i++) {
        if (!spend()) {
            return -1;
        }
        flash[slot][offset + i] &= data[i];
    }
    return 0;
}

int pdw_hal_flash_read(uint8_t slot, uint32_t offset, uint8_t *out, uint16_t n)
{
    if (slot > 1u || offset > PDW_SLOT_BYTES || n > PDW_SLOT_BYTES - offset) {
        return -1;
    }
    memcpy(out, flash[slot] + offset, n);
    return 0;
}

