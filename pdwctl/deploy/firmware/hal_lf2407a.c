/* pdwctl firmware: the port to the TMS320LF2407A, a SKELETON.
 *
 * Nobody on this project has TI's C2000 code generation tools or the robot's board, so this
 * file has never been built for the DSP nor run on it. It shows where the portable core
 * (pdw_store, pdw_proto, pdw_telemetry, pdw_fis) meets the part, and compiles on a host
 * against lf2407a_board.h's stub (tests/deploy/test_firmware.py builds it with -Werror).
 * Everything marked FILL IN is the port's work:
 *
 * - Flash (pdw_hal.h): the 2407A's 32 K words of flash are erased by sector and programmed
 *   through TI's flash algorithms for the 'LF240x, run from SARAM. Put each slot in its own
 *   sector of at least PDW_SLOT_BYTES; the core's bytes pack two to a 16-bit word (low byte
 *   first), so byte offset k is word k / 2. Programming must only clear bits, as the store
 *   assumes; erase sets every bit.
 * - SCI (the UART): receive each byte in the SCI receive interrupt and hand it to
 *   pdw_proto_feed; send the reply it returns from the transmit interrupt or by polling.
 * - A millisecond tick (an event-manager general-purpose timer): paces TELEMETRY at the period
 *   the host asked for (pdw_proto.telemetry_ms) and stamps its frames.
 * - Encoders (the event managers' QEP circuits): the joint angles in Q16 for pdw_offsets, and
 *   in Q10 for TELEMETRY; foot switches on capture or I/O pins.
 * - Servos (the event managers' PWM outputs): each actuator's k and phi-bar as the MACCEPA's
 *   pretension and equilibrium servo pulses, from the image's CALIBRATION record.
 */
#include "lf2407a_board.h"
#include "pdw_hal.h"
#include "pdw_proto.h"
#include "pdw_telemetry.h"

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

static pdw_proto device;
static uint8_t telemetry_seq;

/* FILL IN: call from the SCI receive interrupt with each byte received. */
void lf2407a_sci_received(uint8_t byte)
{
    const uint8_t *reply;
    uint16_t n = pdw_proto_feed(&device, byte, &reply);
    if (n) {
        board_sci_send(reply, n);
    }
}

/* FILL IN: call from the 1 ms timer interrupt. */
void lf2407a_millisecond(uint32_t now_ms)
{
    pdw_telemetry_sample s;
    uint8_t frame[PDW_TELEMETRY_FRAME];
    if (!device.telemetry_ms || now_ms % device.telemetry_ms) {
        return;
    }
    board_read_sample(now_ms, &s); /* FILL IN: phase, stance leg, QEP angles, switches, servos */
    board_sci_send(frame, pdw_telemetry_frame(frame, telemetry_seq++, &s));
}

/* FILL IN: the reset vector's C entry, after the board's clock, watchdog and pins are set. */
void lf2407a_start(void)
{
    pdw_proto_init(&device); /* boots the newest committed, valid image */
}
