/* twi_bus.h: the I2C master of the harness, playing the ATmega328P TWI hardware (prefix hs_twi_).
 *
 * Why not simavr's own TWI model: Debian's simavr 1.6 cannot drive an Arduino Wire slave with
 * its avr_twi_irq_msg messages (the stop / repeated-start status 0xA0 never comes, multi-byte
 * reads stop after one byte). So the harness takes over the TWCR and TWDR write handlers and
 * does what the silicon does in slave mode (ATmega328P datasheet, 2-wire Serial Interface,
 * tables "Status codes for Slave Receiver / Slave Transmitter Mode"): after each bus event it
 * puts the status code in TWSR, sets TWINT (raising the TWI vector when TWIE is set) and holds
 * SCL low (clock stretching) by running the core until the firmware writes TWINT = 1; the
 * TWEA bit of that write is the slave's ACK for the next byte, the TWDR it left is the next
 * byte it transmits.
 *
 * Bus timing: each byte (8 data bits + ACK) takes 9 SCL periods, a start, repeated start or
 * stop one period, on top of the time the firmware stretches the clock.
 */
#ifndef HS_TWI_BUS_H
#define HS_TWI_BUS_H

#include <stdint.h>

struct hs;

/* TWI slave status codes (TWSR & 0xF8) */
#define HS_TW_SR_SLA_ACK 0x60
#define HS_TW_SR_GCALL_ACK 0x70
#define HS_TW_SR_DATA_ACK 0x80
#define HS_TW_SR_DATA_NACK 0x88
#define HS_TW_SR_STOP 0xA0
#define HS_TW_ST_SLA_ACK 0xA8
#define HS_TW_ST_DATA_ACK 0xB8
#define HS_TW_ST_DATA_NACK 0xC0
#define HS_TW_ST_LAST_DATA 0xC8

#define HS_TWI_OK 0
#define HS_TWI_NACK 1          /* the slave did not acknowledge (address or data) */
#define HS_TWI_E_STRETCH (-1)  /* the firmware held SCL longer than the stretch limit */
#define HS_TWI_E_CORE (-2)     /* the core crashed or stopped */

typedef struct hs_twi {
    struct hs *h;
    void *vector;               /* avr_int_vector_t of the TWI interrupt */
    uint64_t scl_cycles;        /* one SCL period */
    uint64_t stretch_limit_cycles;
    volatile int released;      /* set when the firmware writes TWINT = 1 */
    uint8_t last_twcr;          /* TWCR written with that release */
    uint8_t mode;               /* 0 idle, 1 slave receiver, 2 slave transmitter */
    uint8_t gcall;              /* addressed by the general call */
    uint32_t stretch_max_us;    /* longest clock stretch seen */
    uint32_t n_events;          /* TWINT events raised */
} hs_twi_t;

/* Takes over TWCR/TWDR of the core; scl_hz is the bus clock. 0 or -1 (no TWI module). */
int hs_twi_init(hs_twi_t *t, struct hs *h, uint32_t scl_hz);
void hs_twi_set_speed(hs_twi_t *t, uint32_t scl_hz);

/* Bus transactions, as a master: HS_TWI_OK, HS_TWI_NACK or HS_TWI_E_*. *nacked_at tells
 * which byte was not acknowledged (0 = the address). */
int hs_twi_write(hs_twi_t *t, uint8_t addr7, const uint8_t *data, int n, int *nacked_at);
/* Register read the way the ST drivers do it: START, SLA+W, sub-address, repeated START,
 * SLA+R, n bytes (ACK all but the last), STOP. With sub < 0 no write phase (plain read). */
int hs_twi_read(hs_twi_t *t, uint8_t addr7, int sub, uint8_t *out, int n, int *nacked_at);

#endif /* HS_TWI_BUS_H */
