/* pdwctl firmware: the device's main loop, portable. A port's main is
 *
 *     static pdw_device dev;
 *     pdw_device_init(&dev);          (boots the newest committed, valid image)
 *     for (;;) pdw_device_poll(&dev);
 *
 * Each poll answers the bytes the UART has received (pdw_proto), and while TELEMETRY is on
 * sends the frames that are due, sampling the sensors at multiples of the period from the
 * stream's start; at each new event it evaluates the active image's policy (pdw_fis) for the
 * phase that event started and commands the servos. It behaves as pdwctl's emulator does
 * (pdwctl/deploy/emulator.py), so the two stream the same frames for the same image and walk
 * (tests/deploy/test_deploy.py records both).
 * C99, integers only, no allocation: about 700 bytes of state on x86-64, most of it the
 * protocol's buffers and the policy's tables.
 */
#ifndef PDW_DEVICE_H
#define PDW_DEVICE_H

#include <stdint.h>

#include "pdw_fis.h"
#include "pdw_hal.h"
#include "pdw_proto.h"

typedef struct {
    pdw_proto proto;
    pdw_policy policy;   /* the active image's tables, loaded when a stream starts */
    uint8_t streaming;   /* 0 off, 1 waiting for the sensors, 2 streaming */
    uint32_t start_ms;   /* pdw_hal_millis at the stream's start */
    uint32_t tick;       /* frames sent in this stream */
    uint32_t event;      /* the event the action below answers */
    uint8_t acted;       /* an action has been computed in this stream */
    int16_t action[6];   /* the action in force, Q10 */
} pdw_device;

void pdw_device_init(pdw_device *d);

/* Answer what has arrived and send the TELEMETRY frames that are due; never blocks. */
void pdw_device_poll(pdw_device *d);

#endif
