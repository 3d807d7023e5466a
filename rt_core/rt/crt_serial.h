/* crt_serial.h: raw termios serial ports for the sensor emulators, the Helmholtz controller and the
 * flight computer: 8N1, no flow control, no line discipline, non-blocking, at the standard rates from 1200 baud and
 * the high ones up to 1 Mbaud (Linux B460800..B1000000), and at any other whole rate from CRT_SERIAL_MIN_BAUD to
 * CRT_SERIAL_MAX_BAUD through termios2 (the firmware's 250000 baud has no Bnnn constant). Works on pty pairs too
 * (the rate is then ignored by the kernel), which is how the tests drive it. */
#ifndef CRT_SERIAL_H
#define CRT_SERIAL_H

#include <stddef.h>

#define CRT_SERIAL_MIN_BAUD 1200
#define CRT_SERIAL_MAX_BAUD 4000000
/* The firmware's line rate (firmware/README.md): exact on a 16 MHz ATmega328P, lossless there. */
#define CRT_DEFAULT_BAUD 250000

/* Termios speed constant for a standard rate in baud, or 0 when the rate has none. */
unsigned crt_serial_speed(long baud);
/* 1 when baud can be set: a standard rate, or any rate in CRT_SERIAL_MIN_BAUD..CRT_SERIAL_MAX_BAUD. */
int crt_serial_speed_ok(long baud);
/* Sets a rate without a Bnnn constant through termios2/BOTHER; 0 or -1 with errno (crt_serial_custom.c). */
int crt_serial_set_custom(int fd, long baud);
/* The output rate the port is set to, in baud, or -1 (termios2; for tests and diagnostics). */
long crt_serial_get_speed(int fd);
/* Opens path raw at baud; returns the fd, or -1 with err naming the device and the reason. */
int crt_serial_open(const char *path, long baud, char *err, size_t errlen);

#endif
