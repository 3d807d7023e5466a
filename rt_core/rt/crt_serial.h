/* crt_serial.h: raw termios serial ports for the sensor emulators, the Helmholtz controller and the
 * flight computer: 8N1, no flow control, no line discipline, non-blocking, at the standard rates from 1200 baud and
 * the high ones up to 1 Mbaud (Linux B460800..B1000000). Works on pty pairs too (the rate is then
 * ignored by the kernel), which is how the tests drive it. */
#ifndef CRT_SERIAL_H
#define CRT_SERIAL_H

#include <stddef.h>

/* Termios speed constant for a rate in baud, or 0 when the rate is not supported. */
unsigned crt_serial_speed(long baud);
/* 1 when baud is one of the supported rates. */
int crt_serial_speed_ok(long baud);
/* Opens path raw at baud; returns the fd, or -1 with err naming the device and the reason. */
int crt_serial_open(const char *path, long baud, char *err, size_t errlen);

#endif
