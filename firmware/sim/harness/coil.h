/* coil.h: simulated Helmholtz coil behind an H-bridge, with its current sensor (prefix hs_coil_).
 *
 * The bridge applies V = V_supply * duty * dir, duty the PWM duty of the enable pin (OCR / 255
 * when the pin's compare output is connected, else the pin's logic level, as analogWrite(0)
 * and analogWrite(255) leave it) and dir = +1 / -1 from the direction pin (or from a second
 * PWM pin for a two-input bridge: V = V_supply * (duty_a - duty_b)). The coil is an R-L
 * circuit, di/dt = (V - R i) / L, integrated exactly over each step with V held (the PWM is
 * averaged: its period, 1-2 ms on an Uno, is much shorter than L / R in a cage coil and the
 * ripple is not what the loop regulates). The current sensor gives
 * V_adc = zero_mv + mv_per_a * i, clamped to 0..5000 mV, on the coil's ADC channel.
 */
#ifndef HS_COIL_H
#define HS_COIL_H

#include <stdint.h>

#define HS_MAX_COILS 3

typedef struct {
    int used;
    /* enable/PWM pin: its port register, bit and compare-output (OCR address, TCCRnA address,
     * COM bit mask); ocr == 0 if the pin has no PWM */
    uint8_t pwm_port, pwm_bit, pwm_ocr, pwm_tccr, pwm_com;
    int dir_mode;               /* 0 no direction pin, 1 direction pin, 2 second PWM pin */
    uint8_t dir_port, dir_bit, dir_ocr, dir_tccr, dir_com;
    int dir_invert;             /* 1: pin low means positive current */
    int adc_ch;
    double R, L, v_supply, mv_per_a, zero_mv;
    double i;                   /* A */
    double v_applied;           /* last applied voltage */
    double duty;                /* signed duty seen by the bridge */
} hs_coil_t;

struct hs;

/* Configure a pin by Arduino Uno name ("D9"); 0 or -1 if it is unknown (or has no PWM when
 * need_pwm). */
int hs_coil_pin(const char *name, int need_pwm, uint8_t *port, uint8_t *bit, uint8_t *ocr,
                uint8_t *tccr, uint8_t *com);
/* Signed duty the bridge applies now, from the pin registers. */
double hs_coil_duty(const struct hs *h, const hs_coil_t *c);
/* Advances the coil current by dt_s with the bridge's present output. */
void hs_coil_step(const struct hs *h, hs_coil_t *c, double dt_s);
/* The current sensor's output in millivolts. */
double hs_coil_sensor_mv(const hs_coil_t *c);

#endif /* HS_COIL_H */
