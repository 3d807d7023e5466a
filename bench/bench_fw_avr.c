/* bench_fw_avr.c: cost of the shared sensor model on the ATmega328P, cycle-accurate under simavr.
 *
 * Two programs in one file:
 *  - built with avr-gcc (-DBENCH_AVR -DCASE=n): runs one operation N times between two marks
 *    written to GPIOR0 (1 = start, 2 = stop), then sleeps with interrupts off;
 *  - built with host gcc against libsimavr: loads such an ELF, runs it to the end and prints the
 *    cycles between the marks divided by N.
 * CASE 0 is sm_gauss (ziggurat), CASE 1 the Box-Muller reference the model used before (two normals
 * per logf/sqrtf/sinf/cosf), CASE 2..4 one sm_sample producing a sample: perfect sensor, with
 * misalignment and scale, and with noise too. `make bench-firmware` runs them all and prints the
 * ratio ziggurat / Box-Muller measured in the same run.
 */
#ifdef BENCH_AVR
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>
#include <math.h>

#include "sensor_model/sensor_model.h"

#ifndef N
#define N 200
#endif

static sm_state_t st;
volatile float sinkf;
volatile int32_t sinki;

/* Box-Muller with the spare kept, as in the first version of sensor_model.c */
static float spare;
static uint8_t have_spare;
static float box_muller(void)
{
    if (have_spare) {
        have_spare = 0;
        return spare;
    }
    float u1 = (float)((sm_rng_next(&st) >> 8) + 1u) * (1.0f / 16777216.0f);
    float u2 = (float)(sm_rng_next(&st) >> 8) * (1.0f / 16777216.0f);
    float r = sqrtf(-2.0f * logf(u1)), th = 6.2831853f * u2;
    spare = r * sinf(th);
    have_spare = 1;
    return r * cosf(th);
}

int main(void)
{
    sm_config_t c;
    sm_config_default(&c, 1e-4f / 6842, -32768, 32767);
    c.odr_period_us = 1000;
    if (CASE >= 3) {
        c.misalign[0][1] = 0.01f;
        c.scale[0] = 0.01f;
        c.bias[2] = 1e-6f;
    }
    if (CASE == 4) c.noise_std[0] = c.noise_std[1] = c.noise_std[2] = 3e-7f;
    sm_init(&st, &c);
    const float b[3] = {2e-5f, -1e-5f, 4e-5f};
    sm_push_truth(&st, 0, b);
    int32_t counts[3];
    GPIOR0 = 1;
    for (uint16_t k = 1; k <= N; k++) {
        if (CASE == 0) sinkf = sm_gauss(&st);
        else if (CASE == 1) sinkf = box_muller();
        else { sm_sample(&st, (uint64_t)k * 1000u, counts, 0); sinki = counts[0]; }
    }
    GPIOR0 = 2;
    cli();
    sleep_mode();
    return 0;
}

#else /* host runner */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sim_avr.h"
#include "sim_elf.h"
#include "sim_io.h"

#define GPIOR0_ADDR 0x3E
static avr_cycle_count_t mark[3];

static void on_gpior0(struct avr_t *avr, avr_io_addr_t addr, uint8_t v, void *param)
{
    (void)param;
    avr->data[addr] = v;
    if (v < 3) mark[v] = avr->cycle;
}

int main(int argc, char **argv)
{
    if (argc != 3) {
        fprintf(stderr, "usage: bench_fw_avr ELF N\n");
        return 1;
    }
    elf_firmware_t fw;
    memset(&fw, 0, sizeof fw);
    if (elf_read_firmware(argv[1], &fw)) return 1;
    avr_t *avr = avr_make_mcu_by_name("atmega328p");
    if (!avr) return 1;
    avr_init(avr);
    avr_load_firmware(avr, &fw);
    avr->frequency = 16000000;
    avr->log = 0;
    avr_register_io_write(avr, GPIOR0_ADDR, on_gpior0, NULL);
    int state;
    do state = avr_run(avr);
    while (state != cpu_Done && state != cpu_Crashed && avr->cycle < 16000000ull * 60);
    if (!mark[1] || !mark[2]) {
        fprintf(stderr, "bench_fw_avr: %s did not reach its marks\n", argv[1]);
        return 1;
    }
    double per = (double)(mark[2] - mark[1]) / atof(argv[2]);
    printf("%.0f %.1f\n", per, per / 16.0);  /* cycles, microseconds at 16 MHz */
    return 0;
}
#endif
