/* coil.c: see coil.h. */
#include "coil.h"

#include <math.h>
#include <string.h>

#include "hil_sim.h"

/* ATmega328P data-space addresses (datasheet "Register Summary", I/O address + 0x20) */
enum { PORTB = 0x25, DDRB = 0x24, PORTC = 0x28, DDRC = 0x27, PORTD = 0x2B, DDRD = 0x2A,
       TCCR0A = 0x44, OCR0A = 0x47, OCR0B = 0x48, TCCR1A = 0x80, OCR1AL = 0x88, OCR1BL = 0x8A,
       TCCR2A = 0xB0, OCR2A = 0xB3, OCR2B = 0xB4 };

typedef struct {
    const char *name;
    uint8_t port, bit, ocr, tccr, com;   /* com: the COMnx1 bit analogWrite sets */
} pin_t;

/* Arduino Uno / Nano pin map (variants/standard/pins_arduino.h) */
static const pin_t pins[] = {
    {"D0", PORTD, 0, 0, 0, 0}, {"D1", PORTD, 1, 0, 0, 0}, {"D2", PORTD, 2, 0, 0, 0},
    {"D3", PORTD, 3, OCR2B, TCCR2A, 0x20}, {"D4", PORTD, 4, 0, 0, 0},
    {"D5", PORTD, 5, OCR0B, TCCR0A, 0x20}, {"D6", PORTD, 6, OCR0A, TCCR0A, 0x80},
    {"D7", PORTD, 7, 0, 0, 0}, {"D8", PORTB, 0, 0, 0, 0},
    {"D9", PORTB, 1, OCR1AL, TCCR1A, 0x80}, {"D10", PORTB, 2, OCR1BL, TCCR1A, 0x20},
    {"D11", PORTB, 3, OCR2A, TCCR2A, 0x80}, {"D12", PORTB, 4, 0, 0, 0}, {"D13", PORTB, 5, 0, 0, 0},
    {"A0", PORTC, 0, 0, 0, 0}, {"A1", PORTC, 1, 0, 0, 0}, {"A2", PORTC, 2, 0, 0, 0},
    {"A3", PORTC, 3, 0, 0, 0}, {"A4", PORTC, 4, 0, 0, 0}, {"A5", PORTC, 5, 0, 0, 0},
};

static const pin_t *find_pin(const char *name)
{
    for (size_t k = 0; k < sizeof pins / sizeof pins[0]; k++)
        if (strcmp(pins[k].name, name) == 0) return &pins[k];
    return NULL;
}

int hs_pin_lookup(const char *name, uint8_t *port_reg, uint8_t *bit)
{
    const pin_t *p = find_pin(name);
    if (!p) return -1;
    *port_reg = p->port;
    *bit = p->bit;
    return 0;
}

int hs_coil_pin(const char *name, int need_pwm, uint8_t *port, uint8_t *bit, uint8_t *ocr,
                uint8_t *tccr, uint8_t *com)
{
    const pin_t *p = find_pin(name);
    if (!p || (need_pwm && !p->ocr)) return -1;
    *port = p->port; *bit = p->bit; *ocr = p->ocr; *tccr = p->tccr; *com = p->com;
    return 0;
}

/* Output level of a pin: PORT bit if DDR makes it an output (DDRx is PORTx - 1), else 0. */
static int pin_level(const avr_t *avr, uint8_t port, uint8_t bit)
{
    return (avr->data[port - 1] >> bit & 1) && (avr->data[port] >> bit & 1);
}

/* 0..1 average of a pin: the PWM duty while its compare output is connected. */
static double pin_duty(const avr_t *avr, uint8_t port, uint8_t bit, uint8_t ocr, uint8_t tccr,
                       uint8_t com)
{
    if (ocr && (avr->data[tccr] & com) && (avr->data[port - 1] >> bit & 1)) {
        double v = avr->data[ocr];
        /* fast PWM (timer 0 on the Arduino core) is high for OCR + 1 of 256 counts,
         * phase-correct PWM (timers 1 and 2) for OCR of 255 */
        if (tccr == TCCR0A && (avr->data[TCCR0A] & 3) == 3) return (v + 1.0) / 256.0;
        return v / 255.0;
    }
    return pin_level(avr, port, bit) ? 1.0 : 0.0;
}

double hs_coil_duty(const hs_t *h, const hs_coil_t *c)
{
    const avr_t *avr = h->avr;
    double d = pin_duty(avr, c->pwm_port, c->pwm_bit, c->pwm_ocr, c->pwm_tccr, c->pwm_com);
    if (c->dir_mode == 1) {
        int lv = pin_level(avr, c->dir_port, c->dir_bit);
        if (c->dir_invert) lv = !lv;
        return lv ? d : -d;
    }
    if (c->dir_mode == 2)
        return d - pin_duty(avr, c->dir_port, c->dir_bit, c->dir_ocr, c->dir_tccr, c->dir_com);
    return d;
}

void hs_coil_step(const hs_t *h, hs_coil_t *c, double dt_s)
{
    c->duty = hs_coil_duty(h, c);
    c->v_applied = c->v_supply * c->duty;
    /* exact solution with V constant over the step: i -> V/R with time constant L/R */
    double i_inf = c->v_applied / c->R;
    c->i = i_inf + (c->i - i_inf) * exp(-c->R * dt_s / c->L);
}

double hs_coil_sensor_mv(const hs_coil_t *c)
{
    double mv = c->zero_mv + c->mv_per_a * c->i;
    if (mv < 0.0) mv = 0.0;
    if (mv > 5000.0) mv = 5000.0;
    return mv;
}
