/* selftest.c: classrt --selftest. Runs the physics two simulated minutes in lockstep through the same
 * engine and lockstep scheduler as a run, and checks invariants that hold whatever the orbit:
 *  1. torque-free: inertial angular momentum and rotational energy conserved (RK4 at 5 ms),
 *     |q_ib| = 1;
 *  2. a commanded inertial torque pulse (EXT_TORQUE, ECI, 1 s from t = 60 s) changes h_inertial by
 *     exactly T * 1 s, and not before its time stamp;
 *  3. the clock: t_us = steps * dt;
 *  4. determinism: the same run advanced in irregular STEP chunks (lockstep) and in real-time style
 *     release batches gives bit-identical states;
 *  5. plausible environment: LEO radius and speed, |B| of the geomagnetic field, unit Sun vector,
 *     eclipse fraction in [0, 1];
 *  6. a STATE frame encodes and decodes back to the same state.
 * Prints one line per check; exit status 0 when all pass, 1 otherwise. */
#include "app.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

static const char SELFTEST_CONFIG[] =
    "sim.dt_s = 0.005\n"
    "orbit.tle_line1 = \"1 25544U 98067A   08264.51782528 -.00002182  00000-0 -11606-4 0  2927\"\n"
    "orbit.tle_line2 = \"2 25544  51.6416 247.4627 0006703 130.5360 325.0288 15.72125391563537\"\n"
    "torques.gravity_gradient = false\n"
    "torques.aero = false\n"
    "torques.srp = false\n"
    "torques.residual_dipole = false\n"
    "attitude.q_ib = [0.836, -0.029, -0.52, -0.173]\n"
    "attitude.omega_b_rad_s = [0.0157, -0.00698, -0.0279]\n";

#define SIM_S 120.0
static int fails;

static void check(int ok, const char *what, double got, double limit)
{
    printf("selftest: %-58s %s (%.3g, limit %.3g)\n", what, ok ? "ok" : "FAIL", got, limit);
    if (!ok)
        fails++;
}

static void no_emit(void *ctx, unsigned dest, const uint8_t *frame, size_t len)
{
    (void)ctx, (void)dest, (void)frame, (void)len;
}

static chp_decoder_t dec;
static chp_state_t decoded;
static int n_decoded;
static void decode_emit(void *ctx, unsigned dest, const uint8_t *frame, size_t len)
{
    (void)ctx, (void)dest;
    chp_frame_t f;
    for (size_t i = 0; i < len; i++)
        if (chp_decoder_push(&dec, frame[i], &f) == CHP_FRAME && f.id == CHP_STATE_ID)
            n_decoded += chp_state_decode(&f, &decoded) == CHP_OK;
}

static double norm3(const double v[3])
{
    return sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

static crt_engine_t e1, e2;

static int submit_pulse(crt_engine_t *e)
{
    chp_ext_torque_t x = {{1e-4f, 0, 0}, CHP_TORQUE_FRAME_ECI, 1000000};
    uint8_t p[CHP_EXT_TORQUE_LEN];
    chp_ext_torque_pack(&x, p);
    return crt_engine_submit(e, 60000000, CHP_EXT_TORQUE_ID, p, sizeof p);
}

int crt_selftest(void)
{
    static chl_sim_config_t cfg;
    char err[256];
    if (chl_config_parse(SELFTEST_CONFIG, &cfg, err, sizeof err) != 0) {
        printf("selftest: configuration: FAIL: %s\n", err);
        return 1;
    }
    if (crt_engine_init(&e1, &cfg, 1, 1, 0, no_emit, NULL, err, sizeof err) != 0 ||
        crt_engine_init(&e2, &cfg, 1, 1, 0, decode_emit, NULL, err, sizeof err) != 0) {
        printf("selftest: init: FAIL: %s\n", err);
        return 1;
    }
    const chl_sim_state_t *s1 = chl_sim_state(&e1.sim), *s2 = chl_sim_state(&e2.sim);
    double h0[3], E0 = s1->energy_j;
    memcpy(h0, s1->h_inertial, sizeof h0);
    submit_pulse(&e1);
    submit_pulse(&e2);

    /* e1 up to 59 s: real-time style batches of 1..7 releases */
    uint64_t k = 0;
    while (e1.ls.t_us < 59000000) {
        uint64_t n = 1 + (k++ % 7);
        if (e1.ls.t_us + n * e1.dt_us > 59000000)
            n = (59000000 - e1.ls.t_us) / e1.dt_us;
        crt_engine_advance_steps(&e1, n);
    }
    double dh = 0, qn = 0;
    for (int i = 0; i < 3; i++)
        dh = fmax(dh, fabs(s1->h_inertial[i] - h0[i]));
    qn = fabs(sqrt(s1->q_ib[0] * s1->q_ib[0] + s1->q_ib[1] * s1->q_ib[1] + s1->q_ib[2] * s1->q_ib[2] +
                   s1->q_ib[3] * s1->q_ib[3]) - 1.0);
    double hn = norm3(h0);
    check(dh / hn < 1e-9, "torque-free: |h_I drift| / |h_I| over 59 s", dh / hn, 1e-9);
    check(fabs(s1->energy_j - E0) / E0 < 1e-9, "torque-free: energy drift (relative) over 59 s",
          fabs(s1->energy_j - E0) / E0, 1e-9);
    check(qn < 1e-12, "| |q_ib| - 1 |", qn, 1e-12);
    /* e1 to the end: the pulse applies at 60 s for 1 s */
    while (e1.ls.t_us < (uint64_t)(SIM_S * 1e6))
        crt_engine_advance_steps(&e1, 200);
    double dpulse = fabs(s1->h_inertial[0] - h0[0] - (double)1e-4f); /* the wire carries f32 */
    double dother = fmax(fabs(s1->h_inertial[1] - h0[1]), fabs(s1->h_inertial[2] - h0[2]));
    check(dpulse < 1e-12 && dother < 1e-12,
          "EXT_TORQUE 1e-4 N m ECI for 1 s: h_I,x change - 1e-4 N m s", dpulse, 1e-12);
    check(e1.ls.t_us == e1.ls.steps * e1.dt_us && e1.ls.t_us == s1->t_us, "clock: t_us == steps * dt",
          (double)e1.ls.t_us - (double)(e1.ls.steps * e1.dt_us), 0);

    /* e2: lockstep STEPs of irregular size (off-grid targets round down) */
    uint64_t t = 0, reached = 0;
    for (k = 0; t < (uint64_t)(SIM_S * 1e6); k++) {
        t += 1237 + (k % 13) * 5000;
        if (t > (uint64_t)(SIM_S * 1e6))
            t = (uint64_t)(SIM_S * 1e6);
        crt_engine_advance_to(&e2, t, &reached);
        crt_engine_emit_state(&e2, CRT_DEST_TELEMETRY);
    }
    int same = memcmp(s1->q_ib, s2->q_ib, sizeof s1->q_ib) == 0 &&
               memcmp(s1->omega_b, s2->omega_b, sizeof s1->omega_b) == 0 &&
               memcmp(s1->r_eci, s2->r_eci, sizeof s1->r_eci) == 0 && e1.ls.steps == e2.ls.steps;
    check(same, "determinism: lockstep chunks == real-time batches (bitwise)", same ? 0 : 1, 0);

    double r = norm3(s1->r_eci) / 1e3, v = norm3(s1->v_eci) / 1e3, b = norm3(s1->b_body) * 1e9;
    check(r > 6500 && r < 6900, "orbit radius km (ISS-like TLE)", r, 6900);
    check(v > 7.5 && v < 7.9, "orbit speed km/s", v, 7.9);
    check(b > 18000 && b < 66000, "|B_b| nT in LEO", b, 66000);
    check(fabs(norm3(s1->sun_body) - 1) < 1e-9, "| |s_b| - 1 |", fabs(norm3(s1->sun_body) - 1), 1e-9);
    check(s1->eclipse >= 0 && s1->eclipse <= 1, "eclipse fraction in [0, 1]", s1->eclipse, 1);
    int rt = n_decoded > 0 && memcmp(decoded.q_ib, s2->q_ib, sizeof decoded.q_ib) == 0 &&
             decoded.step_count == (uint32_t)s2->step;
    check(rt, "STATE frame encode -> decode round trip", (double)n_decoded, 1);
    printf("selftest: %s (%d failed)\n", fails ? "FAIL" : "PASS", fails);
    return fails ? 1 : 0;
}
