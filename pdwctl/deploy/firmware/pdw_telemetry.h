/* pdwctl firmware: TELEMETRY frames (docs/protocol.md, cmd 0x90), packed from one sample of
 * the robot's state: unsolicited, their own seq counting up, no status byte. */
#ifndef PDW_TELEMETRY_H
#define PDW_TELEMETRY_H

#include <stdint.h>

#define PDW_TELEMETRY_CMD 0x90u
#define PDW_TELEMETRY_PAYLOAD 25u /* u32, u8, u8, 3 x i16, u8, 6 x i16 */
#define PDW_TELEMETRY_FRAME (8u + PDW_TELEMETRY_PAYLOAD)

typedef struct {
    uint32_t time_ms;       /* the device's clock */
    uint8_t phase;          /* 1, 2, 3 */
    uint8_t stance_leg;     /* 0 or 1 */
    int16_t phi[3];         /* phi1 stance hip, phi3 swing hip, phi4 swing knee, Q10 rad */
    uint8_t switches;       /* bit 0 leg 0's foot, bit 1 leg 1's */
    int16_t actuators[6];   /* k1, k3, k4 (Q10 N m/rad), phi1, phi3, phi4 bar (Q10 rad) */
} pdw_telemetry_sample;

/* The frame for a sample into out (PDW_TELEMETRY_FRAME bytes); returns its length. */
uint16_t pdw_telemetry_frame(uint8_t *out, uint8_t seq, const pdw_telemetry_sample *s);

#endif
