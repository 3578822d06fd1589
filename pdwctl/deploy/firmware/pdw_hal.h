/* pdwctl firmware: the port boundary. Everything the portable core (pdw_store, pdw_proto,
 * pdw_fis, pdw_telemetry, pdw_device) needs from a board is declared here, and nothing else;
 * a port supplies these functions. Two ports are in the tree: hal_host.c (a pty or a pipe,
 * a file for the flash, a recorded walk for the sensors: what `pdwctl emulate --firmware`
 * runs) and hal_lf2407a.c (a skeleton for the robot's DSP).
 *
 * On the TMS320LF2407A (docs/protocol.md's device):
 * - flash: the 32 K-word on-chip flash, programmed through TI's flash algorithms (erase by
 *   sector, program clears bits, as NOR flash does). Each image slot is one sector of at
 *   least PDW_SLOT_BYTES; bytes are packed two per 16-bit word by the port.
 * - UART: the SCI, which has no FIFO: receive each byte in its interrupt into a small ring
 *   that pdw_hal_uart_getc empties, and send from the transmit interrupt or by polling.
 * - the millisecond tick: an event-manager general-purpose timer (GP timer 1, say).
 * - sensors: the joint potentiometers through the ADC (or encoders through the event
 *   managers' QEP circuits), read in Q16 rad; the foot switches on capture or I/O pins. The
 *   port detects the events C (a foot switch closes), M (theta3 passes theta1) and F (phi4
 *   reaches 0) in its interrupts and latches the section state there.
 * - servos: the event managers' PWM outputs, two RC servos per MACCEPA (docs/protocol.md's
 *   CALIBRATION record turns k and phi-bar into pulse widths).
 */
#ifndef PDW_HAL_H
#define PDW_HAL_H

#include <stdint.h>

#define PDW_SLOT_BYTES 4096u /* one flash sector per slot: the image, then the commit mark */

/* --- flash */

/* Erase a slot's sector: every byte reads 0xFF afterwards. 0 on success. */
int pdw_hal_flash_erase(uint8_t slot);

/* Program n bytes at offset: each byte becomes (old AND new), as NOR flash can only clear
 * bits. 0 on success. */
int pdw_hal_flash_program(uint8_t slot, uint32_t offset, const uint8_t *data, uint16_t n);

/* Read n bytes at offset. 0 on success. */
int pdw_hal_flash_read(uint8_t slot, uint32_t offset, uint8_t *out, uint16_t n);

/* --- the serial line */

/* The next byte received (0 ... 255), or -1 when none is waiting. Never blocks. */
int pdw_hal_uart_getc(void);

/* Send n bytes (a whole frame): returns once they are queued or sent. */
void pdw_hal_uart_send(const uint8_t *data, uint16_t n);

/* --- time */

/* Milliseconds since power-up (wraps after 49 days; the core only takes differences). */
uint32_t pdw_hal_millis(void);

/* Milliseconds of real time for the line's inter-byte timeout (PDW_GAP_MS). On a board the
 * same tick as pdw_hal_millis; the host port keeps it unscaled by its --speed, which speeds
 * up the device's clock, not the bytes on the line. */
uint32_t pdw_hal_line_millis(void);

/* --- sensors and servos */

typedef struct {
    uint8_t phase;          /* the phase running: 1, 2, 3 */
    uint8_t stance_leg;     /* the physical stance leg, 0 or 1 */
    uint8_t switches;       /* bit 0 leg 0's foot switch, bit 1 leg 1's */
    uint32_t event;         /* events so far (C, M and F): a new value is a new event */
    uint8_t event_phase;    /* the phase the last event started */
    int32_t joints_q16[3];  /* phi1 stance hip, phi3 swing hip, phi4 swing knee, Q16 rad */
    int32_t section_q16[4]; /* theta1, theta3, theta1 dot, theta3 dot latched at the last
                               event, Q16 rad and rad/s: the policy's input */
} pdw_hal_sensors;

/* Get the sensors ready when TELEMETRY starts, for the image whose CRC-32 is image_crc:
 * 0 when ready (on the robot: at once); nonzero to be asked again at the next poll (the
 * host port waits for the recorded walk of that image). */
int pdw_hal_sensors_start(uint32_t image_crc);

/* The sensors at stream time t_ms (ms since the TELEMETRY stream began): a port reads them
 * now and may ignore t_ms; the host port replays its recorded walk at t_ms. */
void pdw_hal_sensors_read(uint32_t t_ms, pdw_hal_sensors *s);

/* Command the actuators: k1, k3, k4 (Q10 N m/rad) and phi1, phi3, phi4 bar (Q10 rad), the
 * policy's action for the phase that just began. */
void pdw_hal_servo(const int16_t action_q10[6]);

#endif
