/* pdwctl firmware: the host port, what `pdwctl emulate --firmware` builds and runs.
 *
 *     pdw_host --flash FILE [--robot DIR] [--speed X] [--pty LINK]
 *
 * - UART: standard input and output (pdwctl's emulator puts its fault proxy there), or with
 *   --pty a pseudo-terminal of its own whose slave is symlinked at LINK, for a host to open.
 * - Flash: FILE holds the two 4096-byte sectors one after the other, as pdwctl's Python
 *   emulator keeps them (so either can boot what the other wrote). Erase writes 0xFF, a
 *   program ANDs into what is there, in place: killing the process at any moment leaves
 *   the file as a power cut leaves NOR flash.
 * - Millisecond tick: the monotonic clock, times --speed (device seconds per wall second).
 *   The line's clock (the inter-byte timeout) is the monotonic clock itself.
 * - Sensors: a recorded walk. When TELEMETRY starts, the robot walks the active image's
 *   policy, as in pdwctl's emulator: the walk is DIR/robot-XXXXXXXX.bin (the image's CRC-32
 *   in hex), which pdwctl writes from its simulator (pdwctl/deploy/telemetry.py,
 *   robot_table). Each row is one millisecond of stream time: phase, stance leg, switches,
 *   the event count and the phase it started, the joints in Q16 and the section state
 *   latched at the last event. The policy itself runs here, in pdw_fis.
 * - Servos: the last command is kept (there are none to drive).
 *
 * POSIX, not part of the core: it may allocate and use floating point.
 */
#define _XOPEN_SOURCE 600
#define _DEFAULT_SOURCE

#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/file.h>
#include <sys/select.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "pdw_device.h"
#include "pdw_hal.h"

#define ROW_BYTES 36u
#define SECTORS 2u

static int flash_fd = -1;
static int in_fd = 0, out_fd = 1;
static double speed = 1.0;
static struct timespec t0;
static const char *robot_dir = ".";
static uint8_t *rows;
static uint32_t n_rows;
static uint32_t rows_crc;
static int16_t servo_last[6];
static const char *pty_link;
static volatile sig_atomic_t stop;

/* --- flash */

static int flash_io(int write, uint8_t slot, uint32_t offset, uint8_t *buf, uint16_t n)
{
    off_t at = (off_t)slot * PDW_SLOT_BYTES + (off_t)offset;
    ssize_t done;
    if (slot >= SECTORS || offset + n > PDW_SLOT_BYTES) {
        return -1;
    }
    done = write ? pwrite(flash_fd, buf, n, at) : pread(flash_fd, buf, n, at);
    return done == (ssize_t)n ? 0 : -1;
}

int pdw_hal_flash_erase(uint8_t slot)
{
    uint8_t ff[PDW_SLOT_BYTES];
    memset(ff, 0xFF, sizeof ff);
    return flash_io(1, slot, 0, ff, (uint16_t)sizeof ff);
}

int pdw_hal_flash_program(uint8_t slot, uint32_t offset, const uint8_t *data, uint16_t n)
{
    uint8_t cell[PDW_SLOT_BYTES];
    uint16_t i;
    if (n > sizeof cell || flash_io(0, slot, offset, cell, n) != 0) {
        return -1;
    }
    for (i = 0; i < n; i++) {
        cell[i] &= data[i]; /* NOR: a program only clears bits */
    }
    return flash_io(1, slot, offset, cell, n);
}

int pdw_hal_flash_read(uint8_t slot, uint32_t offset, uint8_t *out, uint16_t n)
{
    return flash_io(0, slot, offset, out, n);
}

/* --- the serial line */

int pdw_hal_uart_getc(void)
{
    static uint8_t buf[256];
    static ssize_t have, at;
    if (at >= have) {
        have = read(in_fd, buf, sizeof buf);
        at = 0;
        if (have == 0 && !pty_link) {
            stop = 1; /* the proxy closed the line */
        }
        if (have < 0 && errno == EIO) { /* a pty with no host on it yet: wait, do not spin */
            struct timespec idle = {0, 20000000L};
            nanosleep(&idle, NULL);
        }
        if (have <= 0) {
            have = 0;
            return -1;
        }
    }
    return buf[at++];
}

void pdw_hal_uart_send(const uint8_t *data, uint16_t n)
{
    while (n) {
        ssize_t k = write(out_fd, data, n);
        if (k < 0) {
            if (errno == EINTR || errno == EAGAIN) {
                continue;
            }
            return; /* nobody listens: the bytes are lost, as on a cut line */
        }
        data += k;
        n = (uint16_t)(n - k);
    }
}

/* --- time */

static double elapsed(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)(t.tv_sec - t0.tv_sec) + 1e-9 * (double)(t.tv_nsec - t0.tv_nsec);
}

uint32_t pdw_hal_millis(void)
{
    return (uint32_t)(elapsed() * speed * 1000.0);
}

uint32_t pdw_hal_line_millis(void)
{
    return (uint32_t)(elapsed() * 1000.0); /* the line runs in real time, whatever --speed */
}

/* --- sensors and servos: the recorded walk */

static uint32_t le32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) |
           ((uint32_t)p[3] << 24);
}

int pdw_hal_sensors_start(uint32_t image_crc)
{
    char path[4096];
    uint8_t head[16];
    FILE *f;
    uint32_t n;
    uint8_t *data;
    if (rows && rows_crc == image_crc) {
        return 0;
    }
    snprintf(path, sizeof path, "%s/robot-%08x.bin", robot_dir, (unsigned)image_crc);
    f = fopen(path, "rb");
    if (!f) {
        return 1; /* not written yet: pdwctl simulates the walk first */
    }
    if (fread(head, 1, sizeof head, f) != sizeof head || memcmp(head, "PDWR", 4) != 0 ||
        le32(head + 4) != 1u || le32(head + 8) != image_crc || le32(head + 12) == 0u) {
        fclose(f);
        fprintf(stderr, "pdw_host: %s: not a recorded walk of image %08x\n", path,
                (unsigned)image_crc);
        return 1;
    }
    n = le32(head + 12);
    data = malloc((size_t)n * ROW_BYTES);
    if (!data || fread(data, ROW_BYTES, n, f) != n) {
        free(data);
        fclose(f);
        return 1;
    }
    fclose(f);
    free(rows);
    rows = data;
    n_rows = n;
    rows_crc = image_crc;
    return 0;
}

void pdw_hal_sensors_read(uint32_t t_ms, pdw_hal_sensors *s)
{
    const uint8_t *r = rows + (size_t)(t_ms < n_rows ? t_ms : n_rows - 1u) * ROW_BYTES;
    uint8_t i;
    s->phase = r[0];
    s->stance_leg = r[1];
    s->switches = r[2];
    s->event_phase = r[3];
    s->event = le32(r + 4);
    for (i = 0; i < 3u; i++) {
        s->joints_q16[i] = (int32_t)le32(r + 8 + 4 * i);
    }
    for (i = 0; i < 4u; i++) {
        s->section_q16[i] = (int32_t)le32(r + 20 + 4 * i);
    }
}

void pdw_hal_servo(const int16_t action_q10[6])
{
    memcpy(servo_last, action_q10, sizeof servo_last);
}

/* --- start-up */

static void on_signal(int sig)
{
    (void)sig;
    stop = 1;
}

static int open_flash(const char *path)
{
    uint8_t ff[PDW_SLOT_BYTES];
    off_t size;
    flash_fd = open(path, O_RDWR | O_CREAT, 0644);
    if (flash_fd < 0) {
        return -1;
    }
    size = lseek(flash_fd, 0, SEEK_END);
    memset(ff, 0xFF, sizeof ff);
    while (size < (off_t)(SECTORS * PDW_SLOT_BYTES)) { /* new flash is erased */
        if (pwrite(flash_fd, ff, sizeof ff, size) != (ssize_t)sizeof ff) {
            return -1;
        }
        size += (off_t)sizeof ff;
    }
    return 0;
}

/* Whether LINK points at a pty a live emulator holds (locked, as open_pty and pdwctl's
 * emulator lock theirs): such a link is never taken over. */
static int served(const char *link)
{
    int fd = open(link, O_RDWR | O_NOCTTY | O_NONBLOCK), busy;
    if (fd < 0) {
        return 0;
    }
    busy = flock(fd, LOCK_EX | LOCK_NB) != 0 && errno == EWOULDBLOCK;
    close(fd);
    return busy;
}

static int open_pty(const char *link)
{
    struct termios raw;
    int master = posix_openpt(O_RDWR | O_NOCTTY), slave;
    const char *name;
    if (master < 0 || grantpt(master) != 0 || unlockpt(master) != 0) {
        return -1;
    }
    name = ptsname(master);
    if (!name || tcgetattr(master, &raw) != 0) {
        return -1;
    }
    cfmakeraw(&raw);
    tcsetattr(master, TCSANOW, &raw);
    if (served(link)) {
        errno = EBUSY; /* another emulator's live link */
        return -1;
    }
    slave = open(name, O_RDWR | O_NOCTTY); /* kept open and locked while this one serves */
    if (slave < 0 || flock(slave, LOCK_EX | LOCK_NB) != 0) {
        return -1;
    }
    unlink(link);
    if (symlink(name, link) != 0) {
        return -1;
    }
    in_fd = out_fd = master;
    return 0;
}

int main(int argc, char **argv)
{
    static pdw_device dev;
    const char *flash = NULL;
    int i;
    for (i = 1; i + 1 < argc; i += 2) {
        if (strcmp(argv[i], "--flash") == 0) {
            flash = argv[i + 1];
        } else if (strcmp(argv[i], "--robot") == 0) {
            robot_dir = argv[i + 1];
        } else if (strcmp(argv[i], "--speed") == 0) {
            speed = atof(argv[i + 1]);
        } else if (strcmp(argv[i], "--pty") == 0) {
            pty_link = argv[i + 1];
        } else {
            break;
        }
    }
    if (!flash || i != argc || !(speed > 0.0)) {
        fprintf(stderr, "usage: pdw_host --flash FILE [--robot DIR] [--speed X] [--pty LINK]\n");
        return 2;
    }
    if (open_flash(flash) != 0) {
        fprintf(stderr, "pdw_host: %s: %s\n", flash, strerror(errno));
        return 1;
    }
    if (pty_link && open_pty(pty_link) != 0) {
        fprintf(stderr, "pdw_host: %s: could not open a pty: %s\n", pty_link,
                errno == EBUSY ? "a running emulator serves it" : strerror(errno));
        return 1;
    }
    fcntl(in_fd, F_SETFL, fcntl(in_fd, F_GETFL) | O_NONBLOCK);
    signal(SIGTERM, on_signal);
    signal(SIGINT, on_signal);
    signal(SIGPIPE, SIG_IGN);
    clock_gettime(CLOCK_MONOTONIC, &t0);
    pdw_device_init(&dev);
    while (!stop) {
        fd_set ready;
        struct timeval wait = {0, 1000}; /* the millisecond tick */
        pdw_device_poll(&dev);
        FD_ZERO(&ready);
        FD_SET(in_fd, &ready);
        select(in_fd + 1, &ready, NULL, NULL, &wait);
    }
    if (pty_link) {
        unlink(pty_link);
    }
    free(rows);
    return 0;
}
