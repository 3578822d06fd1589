/* pdwctl firmware: the port boundary. Everything the portable core (pdw_store, pdw_fis)
 * needs from a board is declared here, and nothing else; a port supplies these functions.
 *
 * On the TMS320LF2407A (docs/protocol.md's device):
 * - flash: the 32 K-word on-chip flash, programmed through TI's flash API (erase by sector,
 *   program clears bits, as NOR flash does). Each image slot is one sector of at least
 *   PDW_SLOT_BYTES; bytes are packed two per 16-bit word by the port.
 * This first part of the boundary is the flash alone; the UART (SCI), the millisecond tick
 * (an event-manager timer), the encoders (QEP, in Q16) and the servo commands (the event
 * managers' PWM outputs) join it with the protocol core.
 *
 * Host build: tests/deploy/firmware/ supplies a file-free simulated NOR flash that can lose
 * power after any program call (the power-cut test), compiled with the system C compiler.
 */
#ifndef PDW_HAL_H
#define PDW_HAL_H

#include <stdint.h>

#define PDW_SLOT_BYTES 4096u /* one flash sector per slot: the image, then the commit mark */

/* Erase a slot's sector: every byte reads 0xFF afterwards. 0 on success. */
int pdw_hal_flash_erase(uint8_t slot);

/* Program n bytes at offset: each byte becomes (old AND new), as NOR flash can only clear
 * bits. 0 on success. */
int pdw_hal_flash_program(uint8_t slot, uint32_t offset, const uint8_t *data, uint16_t n);

/* Read n bytes at offset. 0 on success. */
int pdw_hal_flash_read(uint8_t slot, uint32_t offset, uint8_t *out, uint16_t n);

#endif
