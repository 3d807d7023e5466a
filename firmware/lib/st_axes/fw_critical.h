/* fw_critical.h: a section the I2C interrupt must not split (FW_CRITICAL_BEGIN/END).
 * On AVR it masks interrupts and restores SREG; natively it is empty (tests are single-threaded). */
#ifndef FW_CRITICAL_H
#define FW_CRITICAL_H

#if defined(__AVR__)
#include <avr/io.h>
#include <avr/interrupt.h>
#define FW_CRITICAL_BEGIN() do { uint8_t fw_sreg_ = SREG; cli()
#define FW_CRITICAL_END() SREG = fw_sreg_; } while (0)
#else
#define FW_CRITICAL_BEGIN() do {
#define FW_CRITICAL_END() } while (0)
#endif

#endif /* FW_CRITICAL_H */
