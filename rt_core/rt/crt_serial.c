/* crt_serial.c: see crt_serial.h. */
#include "crt_serial.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <string.h>
#include <termios.h>
#include <unistd.h>

unsigned crt_serial_speed(long baud)
{
    static const struct { long baud; speed_t sp; } tab[] = {
        {1200, B1200},      {2400, B2400},      {4800, B4800},      {9600, B9600},
        {19200, B19200},    {38400, B38400},    {57600, B57600},    {115200, B115200},
        {230400, B230400},  {460800, B460800},  {500000, B500000},  {576000, B576000},
        {921600, B921600},  {1000000, B1000000},
    };
    for (size_t i = 0; i < sizeof tab / sizeof tab[0]; i++)
        if (tab[i].baud == baud)
            return (unsigned)tab[i].sp;
    return 0;
}

int crt_serial_speed_ok(long baud)
{
    return crt_serial_speed(baud) != 0 || (baud >= CRT_SERIAL_MIN_BAUD && baud <= CRT_SERIAL_MAX_BAUD);
}

int crt_serial_open(const char *path, long baud, char *err, size_t errlen)
{
    if (!crt_serial_speed_ok(baud)) {
        snprintf(err, errlen, "%s: unsupported baud rate %ld (%d..%d)", path, baud, CRT_SERIAL_MIN_BAUD,
                 CRT_SERIAL_MAX_BAUD);
        return -1;
    }
    /* A rate without a Bnnn constant is set afterwards through termios2; B38400 is a placeholder. */
    speed_t std = (speed_t)crt_serial_speed(baud);
    speed_t sp = std ? std : B38400;
    int fd = open(path, O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) {
        snprintf(err, errlen, "%s: open: %s", path, strerror(errno));
        return -1;
    }
    struct termios tio;
    if (tcgetattr(fd, &tio) != 0) {
        snprintf(err, errlen, "%s: not a serial port: %s", path, strerror(errno));
        close(fd);
        return -1;
    }
    cfmakeraw(&tio);
    tio.c_cflag |= CLOCAL | CREAD;
    tio.c_cflag &= ~(CSTOPB | CRTSCTS | PARENB);
    tio.c_cc[VMIN] = 0;
    tio.c_cc[VTIME] = 0;
    if (cfsetispeed(&tio, sp) != 0 || cfsetospeed(&tio, sp) != 0 || tcsetattr(fd, TCSANOW, &tio) != 0 ||
        (!std && crt_serial_set_custom(fd, baud) != 0)) {
        snprintf(err, errlen, "%s: cannot set %ld baud: %s", path, baud, strerror(errno));
        close(fd);
        return -1;
    }
    tcflush(fd, TCIOFLUSH);
    return fd;
}
