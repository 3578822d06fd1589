/* pdwctl firmware: the port to the TMS320LF2407A, a SKELETON.
 *
 * Nobody on this project has TI's C2000 code generation tools or the robot's board, so this
 * file has never been built for the DSP nor run on it. It shows where the portable core
 * (pdw_device, pdw_store, pdw_proto, pdw_telemetry, pdw_fis) meets the part, and compiles
 * on a host against lf2407a_board.h's stub (tests/deploy/test_firmware.py builds it with
 * -Werror).
 * Everything marked FILL IN is the port's work:
 *
 * - Flash (pdw_hal.h): the 2407A's 32 K words of flash are erased by sector and programmed
 *   through TI's flash algorithms for the 'LF240x, run from SARAM. Put each slot in its own
 *   sector of at least PDW_SLOT_BYTES; the core's bytes pack two to a 16-bit word (low byte
 *   first), so byte offset k is word k / 2. Programming must only clear bits, as the store
 *   assumes; erase sets every bit.
 * - SCI (the UART): the receive interrupt puts each byte in a ring that pdw_device_poll
 *   empties (the SCI has no FIFO); replies and TELEMETRY go out by polling TXRDY.
 * - A millisecond tick (an event-manager general-purpose timer): pdw_hal_millis, which paces
 *   TELEMETRY at the period the host asked for and stamps its frames.
 * - Sensors: the joint potentiometers (ADC) or encoders (QEP) in Q16, the foot switches, and
 *   the events C, M and F detected in their interrupts with the section state latched there
 *   (pdw_hal_sensors); the core evaluates the policy at each new event.
 * - Servos (the event managers' PWM outputs): each actuator's k and phi-bar as the MACCEPA's
 *   pretension and equilibrium servo pulses, from the image's CALIBRATION record.
 * The main loop is the core's: pdw_device_init, then pdw_device_poll for ever.
 */
#include "lf2407a_board.h"
#include "pdw_device.h"
#include "pdw_hal.h"

int pdw_hal_flash_erase(uint8_t slot)
{
    /* FILL IN: erase the slot's sector with TI's flash algorithm. */
    return board_flash_erase_sector(board_slot_sector(slot));
}

int pdw_hal_flash_program(uint8_t slot, uint32_t offset, const uint8_t *data, uint16_t n)
{
    /* FILL IN: program the bytes, two per word; a word the core writes in two calls (an odd
     * offset) is programmed again with its other byte, which only clears bits. */
    return board_flash_program_bytes(board_slot_sector(slot), offset, data, n);
}

int pdw_hal_flash_read(uint8_t slot, uint32_t offset, uint8_t *out, uint16_t n)
{
    /* FILL IN: read the words back from program space and unpack them. */
    return board_flash_read_bytes(board_slot_sector(slot), offset, out, n);
}

/* --- the serial line: the SCI has no FIFO, so its receive interrupt fills a ring */

#define RX_RING 64u
static volatile uint8_t rx_ring[RX_RING];
static volatile uint8_t rx_head, rx_tail;

/* FILL IN: the SCI receive interrupt, with the byte read from SCIRXBUF. */
void lf2407a_sci_received(uint8_t byte)
{
    uint8_t next = (uint8_t)((rx_head + 1u) % RX_RING);
    if (next != rx_tail) { /* a full ring drops the byte: the host's CRC and retry see to it */
        rx_ring[rx_head] = byte;
        rx_head = next;
    }
}

int pdw_hal_uart_getc(void)
{
    uint8_t byte;
    if (rx_tail == rx_head) {
        return -1;
    }
    byte = rx_ring[rx_tail];
    rx_tail = (uint8_t)((rx_tail + 1u) % RX_RING);
    return byte;
}

void pdw_hal_uart_send(const uint8_t *data, uint16_t n)
{
    board_sci_send(data, n); /* FILL IN: SCITXBUF, polling TXRDY, or a transmit ring */
}

/* --- the millisecond tick */

static volatile uint32_t millis;

/* FILL IN: the GP timer's period interrupt, every millisecond. */
void lf2407a_millisecond(void)
{
    millis++;
}

uint32_t pdw_hal_millis(void)
{
    return millis; /* FILL IN: read it with the timer interrupt masked (32 bits, 16-bit CPU) */
}

uint32_t pdw_hal_line_millis(void)
{
    return pdw_hal_millis();
}

/* --- sensors and servos */

int pdw_hal_sensors_start(uint32_t image_crc)
{
    (void)image_crc;
    return 0; /* the robot's sensors are always there */
}

void pdw_hal_sensors_read(uint32_t t_ms, pdw_hal_sensors *s)
{
    (void)t_ms;
    board_read_sensors(s); /* FILL IN: ADC or QEP in Q16, switches, the event latches */
}

void pdw_hal_servo(const int16_t action_q10[6])
{
    board_servo(action_q10); /* FILL IN: CALIBRATION's pulse widths on the PWM compares */
}

/* --- start-up */

static pdw_device device;

/* FILL IN: the reset vector's C entry, after the board's clock, watchdog and pins are set,
 * and the SCI and timer interrupts enabled; it never returns on the part. */
void lf2407a_start(uint32_t polls)
{
    pdw_device_init(&device); /* boots the newest committed, valid image */
    while (polls == 0u || polls-- > 1u) {
        pdw_device_poll(&device);
    }
}
