/* Scheduled sensor faults (sensors.<name>_fault_*) are applied inside chl_sim_step without the heap: the
 * allocator is interposed as in test_sim_noalloc.c and the calls made while chl_sim_step runs are counted,
 * over 40 000 steps of 5 ms crossing 16 fault activations (every kind, back-to-back windows of one kind, a
 * window ending between two steps), with both software sensors noisy. Also checks that every fault was
 * commanded (fault_next reaches n_faults). */
#include <stdio.h>
#include <stdlib.h>
#include "chl/sim.h"

#include "alloc_counter.h"

#define FAULTS(s) \
    "sensors." s "_fault_kind = [1, 1, 2, 3, 4, 2, 4, 1]\n" \
    "sensors." s "_fault_axes = [1, 2, 7, 3, 7, 4, 7, 7]\n" \
    "sensors." s "_fault_t_start_s = [10, 20.0025, 30, 40, 50, 60, 120, 150]\n" \
    "sensors." s "_fault_duration_s = [10.0025, 5, 10, 30, 20, 5, 1, 0]\n" \
    "sensors." s "_fault_value = [1e-6,0,0, 0,2e-6,0, 1e-7,1e-7,1e-7, 0,0,0, 0,0,0, 0,0,3e-7, 0,0,0, 0,0,0]\n" \
    "sensors." s "_fault_factor = [1, 1, 1, 5, 1, 1, 1, 1]\n" \
    "sensors." s "_fault_hold = [0, 0, 0, 0, 0, 0, 0, 1]\n"

static const char *TEXT =
    "orbit.tle_line1 = \"1 25544U 98067A   20045.18587073  .00000950  00000-0  25302-4 0  9990\"\n"
    "orbit.tle_line2 = \"2 25544  51.6443 242.7420 0004615 225.0295 296.6842 15.49163961209246\"\n"
    "sensors.mag_enabled = true\nsensors.gyro_enabled = true\n"
    "sensors.mag_noise_std = [3e-8, 3e-8, 3e-8]\nsensors.gyro_noise_std = [1e-4, 1e-4, 1e-4]\n"
    FAULTS("mag") FAULTS("gyro");

static chl_sim_t sim;

int main(void)
{
    char err[256];
    chl_sim_config_t cfg;
    counting = 1;
    void *p = malloc(16);   /* the counter must see this one */
    counting = 0;
    free(p);
    if (n_calls != 1) {
        printf("test_config_faults_noalloc: FAILED: the malloc counter does not work (%lu)\n", n_calls);
        return 1;
    }
    if (chl_config_parse(TEXT, &cfg, err, sizeof err) || chl_sim_init(&sim, &cfg, err, sizeof err)) {
        printf("test_config_faults_noalloc: FAILED: setup: %s\n", err);
        return 1;
    }
    n_calls = 0;
    counting = 1;
    for (int k = 0; k < 40; k++) {
        chl_sim_step(&sim, 1000);
        int32_t c[3];
        uint64_t t;
        chl_sim_sensor_read(&sim, CHL_SENSOR_MAG, c, &t);   /* reads between steps, as classrt does */
        chl_sim_sensor_read(&sim, CHL_SENSOR_GYRO, c, &t);
    }
    counting = 0;
    int done = sim.fault_next[0] == 8 && sim.fault_next[1] == 8;
    int bad = n_calls != 0 || !done || chl_sim_status(&sim) != 0;
    printf("test_config_faults_noalloc: %s steps=40000 faults commanded = %d + %d of 16, heap calls inside "
           "chl_sim_step = %lu (t = %.0f s)\n", bad ? "FAILED" : "ok", sim.fault_next[0], sim.fault_next[1], n_calls,
           sim.st.t_s);
    return bad;
}
