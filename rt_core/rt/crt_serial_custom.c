/* crt_serial_custom.c: rates that have no Bnnn constant (250000 baud, the Arduinos' exact rate at
 * 16 MHz) through Linux's termios2 and BOTHER. Kept apart from crt_serial.c because <asm/termbits.h>
 * and glibc's <termios.h> define the same names and cannot share a translation unit. */
#include <asm/termbits.h>
#include <sys/ioctl.h>

#include "crt_serial.h"

int crt_serial_set_custom(int fd, long baud)
{
    struct termios2 t2;
    if (ioctl(fd, TCGETS2, &t2) != 0)
        return -1;
    t2.c_cflag &= ~(tcflag_t)CBAUD;
    t2.c_cflag |= BOTHER;
    t2.c_cflag &= ~(tcflag_t)(CBAUD << IBSHIFT);
    t2.c_cflag |= (tcflag_t)(BOTHER << IBSHIFT);
    t2.c_ispeed = (speed_t)baud;
    t2.c_ospeed = (speed_t)baud;
    return ioctl(fd, TCSETS2, &t2);
}

long crt_serial_get_speed(int fd)
{
    struct termios2 t2;
    if (ioctl(fd, TCGETS2, &t2) != 0)
        return -1;
    return (long)t2.c_ospeed;
}
