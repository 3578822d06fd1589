/* Reads samples as text lines "seq time phase leg phi1 phi3 phi4 switches a1 .. a6" (the
 * integers of docs/protocol.md) and writes each one's TELEMETRY frame as hex. */
#include <stdio.h>

#include "pdw_telemetry.h"

int main(void)
{
    unsigned seq, phase, leg, sw;
    unsigned long t;
    int v[9];
    while (scanf("%u %lu %u %u %d %d %d %u %d %d %d %d %d %d", &seq, &t, &phase, &leg, &v[0],
                 &v[1], &v[2], &sw, &v[3], &v[4], &v[5], &v[6], &v[7], &v[8]) == 14) {
        pdw_telemetry_sample s;
        uint8_t out[PDW_TELEMETRY_FRAME];
        uint16_t n, i;
        s.time_ms = (uint32_t)t;
        s.phase = (uint8_t)phase;
        s.stance_leg = (uint8_t)leg;
        s.switches = (uint8_t)sw;
        for (i = 0; i < 3; i++) {
            s.phi[i] = (int16_t)v[i];
        }
        for (i = 0; i < 6; i++) {
            s.actuators[i] = (int16_t)v[3 + i];
        }
        n = pdw_telemetry_frame(out, (uint8_t)seq, &s);
        for (i = 0; i < n; i++) {
            printf("%02x", out[i]);
        }
        printf("\n");
    }
    return 0;
}
