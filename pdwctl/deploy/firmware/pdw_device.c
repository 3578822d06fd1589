/* pdwctl firmware: the device's main loop (pdw_device.h). */
#include "pdw_device.h"

#include "pdw_telemetry.h"

void pdw_device_init(pdw_device *d)
{
    pdw_proto_init(&d->proto);
    d->streaming = 0u;
    d->start_ms = 0u;
    d->tick = 0u;
    d->event = 0u;
    d->acted = 0u;
}

/* Start a stream: the active image's tables, then the sensors; 0 once streaming. */
static int start_stream(pdw_device *d)
{
    uint8_t slot = d->proto.store.active;
    if (d->streaming == 0u) {
        if (slot == PDW_NO_SLOT || pdw_store_policy(slot, &d->policy) != PDW_OK) {
            d->proto.telemetry_ms = 0u; /* nothing to run: the stream ends */
            return -1;
        }
        d->streaming = 1u;
    }
    if (pdw_hal_sensors_start(d->proto.store.active_crc) != 0) {
        return -1; /* asked again at the next poll */
    }
    d->streaming = 2u;
    d->start_ms = pdw_hal_millis();
    d->tick = 0u;
    d->acted = 0u;
    return 0;
}

static void send_frame(pdw_device *d, uint32_t t_ms)
{
    pdw_hal_sensors s;
    pdw_telemetry_sample out;
    uint8_t frame[PDW_TELEMETRY_FRAME];
    uint8_t i;
    pdw_hal_sensors_read(t_ms, &s);
    if (!d->acted || s.event != d->event) { /* a new event: the policy, then the servos */
        pdw_tables t;
        pdw_policy_tables(&d->policy, &t);
        pdw_action(&t, s.event_phase, s.section_q16, d->action);
        pdw_hal_servo(d->action);
        d->event = s.event;
        d->acted = 1u;
    }
    out.time_ms = t_ms;
    out.phase = s.phase;
    out.stance_leg = s.stance_leg;
    for (i = 0; i < 3u; i++) {
        out.phi[i] = pdw_q10_of_q16(s.joints_q16[i]);
    }
    out.switches = s.switches;
    for (i = 0; i < 6u; i++) {
        out.actuators[i] = d->action[i];
    }
    pdw_hal_uart_send(frame, pdw_telemetry_frame(frame, (uint8_t)d->tick, &out));
}

void pdw_device_poll(pdw_device *d)
{
    int c;
    uint32_t now;
    while ((c = pdw_hal_uart_getc()) >= 0) {
        const uint8_t *reply;
        uint16_t n = pdw_proto_feed(&d->proto, (uint8_t)c, pdw_hal_line_millis(), &reply);
        if (n) {
            pdw_hal_uart_send(reply, n);
        }
    }
    if (!d->proto.telemetry_ms) {
        d->streaming = 0u;
        return;
    }
    if (d->streaming != 2u && start_stream(d) != 0) {
        return;
    }
    now = pdw_hal_millis() - d->start_ms;
    /* frames at exact multiples of the period from the stream's start, as the emulator */
    while (d->tick * (uint32_t)d->proto.telemetry_ms <= now) {
        send_frame(d, d->tick * (uint32_t)d->proto.telemetry_ms);
        d->tick++;
    }
}
