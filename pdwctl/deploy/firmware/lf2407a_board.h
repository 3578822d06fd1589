/* pdwctl firmware: what hal_lf2407a.c needs from the robot's board, declared for the port to
 * define. On the host these are a STUB (nothing here is TI's API): they let the skeleton
 * compile, and every call fails, so nothing pretends to work. */
#ifndef LF2407A_BOARD_H
#define LF2407A_BOARD_H

#include <stdint.h>

#include "pdw_hal.h"

/* The flash sector that holds image slot 0 or 1. */
static inline uint16_t board_slot_sector(uint8_t slot)
{
    return (uint16_t)(2u + slot); /* FILL IN: the sectors the port reserves for the slots */
}

static inline int board_flash_erase_sector(uint16_t sector)
{
    (void)sector;
    return -1; /* FILL IN */
}

static inline int board_flash_program_bytes(uint16_t sector, uint32_t offset,
                                            const uint8_t *data, uint16_t n)
{
    (void)sector;
    (void)offset;
    (void)data;
    (void)n;
    return -1; /* FILL IN */
}

static inline int board_flash_read_bytes(uint16_t sector, uint32_t offset, uint8_t *out,
                                         uint16_t n)
{
    (void)sector;
    (void)offset;
    (void)out;
    (void)n;
    return -1; /* FILL IN */
}

static inline void board_sci_send(const uint8_t *data, uint16_t n)
{
    (void)data;
    (void)n; /* FILL IN: queue for the SCI transmitter */
}

static inline void board_read_sensors(pdw_hal_sensors *s)
{
    uint8_t i;
    s->phase = 1u; /* FILL IN: from the ADC or QEP, the switches and the event latches */
    s->stance_leg = 0u;
    s->switches = 0u;
    s->event = 0u;
    s->event_phase = 1u;
    for (i = 0; i < 3u; i++) {
        s->joints_q16[i] = 0;
    }
    for (i = 0; i < 4u; i++) {
        s->section_q16[i] = 0;
    }
}

static inline void board_servo(const int16_t action_q10[6])
{
    (void)action_q10; /* FILL IN: the PWM compare registers */
}

#endif
