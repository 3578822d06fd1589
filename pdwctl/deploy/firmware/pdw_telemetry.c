/* pdwctl firmware: TELEMETRY frames (pdw_telemetry.h). */
#include "pdw_telemetry.h"

#include "pdw_proto.h"

static uint8_t *put16(uint8_t *p, int16_t v)
{
    uint16_t u = (uint16_t)v;
    p[0] = (uint8_t)u;
    p[1] = (uint8_t)(u >> 8);
    return p + 2;
}

uint16_t pdw_telemetry_frame(uint8_t *out, uint8_t seq, const pdw_telemetry_sample *s)
{
    uint8_t payload[PDW_TELEMETRY_PAYLOAD];
    uint8_t *p = payload;
    int i;
    p[0] = (uint8_t)s->time_ms;
    p[1] = (uint8_t)(s->time_ms >> 8);
    p[2] = (uint8_t)(s->time_ms >> 16);
    p[3] = (uint8_t)(s->time_ms >> 24);
    p[4] = s->phase;
    p[5] = s->stance_leg;
    p += 6;
    for (i = 0; i < 3; i++) {
        p = put16(p, s->phi[i]);
    }
    *p++ = s->switches;
    for (i = 0; i < 6; i++) {
        p = put16(p, s->actuators[i]);
    }
    return pdw_frame(out, PDW_TELEMETRY_CMD, seq, payload, PDW_TELEMETRY_PAYLOAD);
}
