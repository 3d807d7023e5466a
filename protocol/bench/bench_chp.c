/* STATE encode+decode throughput of the C library: encode a STATE frame, feed it to a streaming decoder,
 * unpack it into a struct. Prints "c_state_frames_per_s <rate> <frames> <seconds>". */
#include <stdio.h>
#include <time.h>

#include "chp.h"

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int main(void)
{
    chp_state_t s = {0}, back;
    for (int i = 0; i < 4; i++) s.q_ib[i] = 0.5;
    for (int i = 0; i < 3; i++) {
        s.r_eci[i] = 6.7e6 + i;
        s.v_eci[i] = 7.6e3 - i;
        s.B_b[i] = 2e-5f;
        s.omega_b[i] = 0.01f;
    }
    s.step_count = 12345;
    chp_decoder_t d;
    chp_decoder_init(&d);
    uint8_t out[CHP_MAX_FRAME];
    chp_frame_t f;
    size_t used;
    unsigned long frames = 0;
    double t0 = now_s(), t = t0;
    while (t - t0 < 1.0) {
        for (int k = 0; k < 10000; k++) {
            s.step_count++;
            int n = chp_state_encode(&s, (uint16_t)frames, frames * 10000u, out, sizeof out);
            if (n <= 0 || chp_decoder_feed(&d, out, (size_t)n, &used, &f) != CHP_FRAME ||
                chp_state_decode(&f, &back) != CHP_OK || back.step_count != s.step_count) {
                fprintf(stderr, "bench_chp: round trip failed\n");
                return 1;
            }
            frames++;
        }
        t = now_s();
    }
    printf("c_state_frames_per_s %.0f %lu %.3f\n", (double)frames / (t - t0), frames, t - t0);
    return 0;
}
