/* cage.c: see cage.h. */
#include "cage.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

/* |C C^T - I| per element and |det C - 1|: a hand-typed 4-decimal rotation (0.7071) passes, and its
 * error (1e-4 of the field) is far below the cage's own (a 10-bit ADC current loop: ~1 % of full scale). */
#define ROT_TOL 1e-4

void crt_cage_default(crt_cage_opts_t *c)
{
    memset(c, 0, sizeof *c);
    c->cage_from_body[0] = c->cage_from_body[4] = c->cage_from_body[8] = 1.0;
}

static const char *store_array(double *dst, int n, const chl_flat_value_t *v, const char *what)
{
    if (v->type != CHL_FLAT_ARR || v->n != n)
        return what;
    memcpy(dst, v->num, (size_t)n * sizeof *dst);
    return NULL;
}

const char *crt_cage_store_key(crt_cage_opts_t *c, const char *field, const chl_flat_value_t *v)
{
    if (!strcmp(field, "cage_from_body"))
        return store_array(c->cage_from_body, 9, v, "expected 9 numbers (3x3 rotation, row-major: rows = the "
                                                    "cage's x, y, z axes in body axes)");
    if (!strcmp(field, "k_t_per_a")) {
        c->have_k = 1;
        return store_array(c->k_t_per_a, 9, v, "expected 9 numbers (3x3 coil constants K, T/A, row-major)");
    }
    if (!strcmp(field, "b_offset_t")) {
        c->have_offset = 1;
        return store_array(c->b_offset_t, 3, v, "expected 3 numbers (ambient field in cage axes, T)");
    }
    return "unknown key (cage_from_body, k_t_per_a, b_offset_t)";
}

static double det3(const double m[9])
{
    return m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6]) +
           m[2] * (m[3] * m[7] - m[4] * m[6]);
}

static int is_rotation(const double C[9])
{
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            double d = C[3 * i] * C[3 * j] + C[3 * i + 1] * C[3 * j + 1] + C[3 * i + 2] * C[3 * j + 2];
            if (!(fabs(d - (i == j)) <= ROT_TOL))
                return 0;
        }
    return fabs(det3(C) - 1.0) <= ROT_TOL;
}

/* The board's own test (fw_hh_inv3, the firmware's code linked into classrt, in its float arithmetic), so
 * classrt refuses exactly the K the firmware would refuse (and then silently keep its old one). */
static int board_can_invert(const double k[9])
{
    float a[9], inv[9];
    for (int i = 0; i < 9; i++)
        a[i] = (float)k[i];
    return fw_hh_inv3(a, inv) == FW_HH_OK;
}

int crt_cage_check(const crt_cage_opts_t *c, int has_link, double dt_s, unsigned truth_every, char *err,
                   size_t errlen)
{
    if (!is_rotation(c->cage_from_body)) {
        snprintf(err, errlen, "helmholtz.cage_from_body: not a rotation (rows must be orthonormal to %g with "
                 "det +1: the cage's x, y, z axes in body axes, right-handed)", ROT_TOL);
        return -1;
    }
    if (c->have_k != c->have_offset) {
        snprintf(err, errlen, "%s: needs %s too (HELMHOLTZ_CAL replaces both K and B_offset on the board)",
                 c->have_k ? "helmholtz.k_t_per_a" : "helmholtz.b_offset_t",
                 c->have_k ? "helmholtz.b_offset_t" : "helmholtz.k_t_per_a");
        return -1;
    }
    if (c->have_k && !board_can_invert(c->k_t_per_a)) {
        snprintf(err, errlen, "helmholtz.k_t_per_a: singular (the board computes i = K^-1 (B - B_offset): "
                 "|det K| must exceed 1e-6 x the product of its row norms)");
        return -1;
    }
    double period_ms = dt_s * (double)truth_every * 1e3;
    if (has_link && period_ms > CRT_CAGE_SETPOINT_MAX_MS + 1e-9) {
        /* the key to change: the step when it alone is too long, else rt.truth_every */
        snprintf(err, errlen, "%s: HELMHOLTZ_SETPOINT every sim.dt_s x rt.truth_every = %g s x %u = %g ms; a "
                 "helmholtz link needs at most %d ms (the board's watchdog switches the coils off after %d ms "
                 "without a setpoint): lower rt.truth_every (or sim.dt_s) so that their product is at most "
                 "%d ms",
                 dt_s * 1e3 > CRT_CAGE_SETPOINT_MAX_MS + 1e-9 ? "sim.dt_s" : "rt.truth_every", dt_s, truth_every, period_ms,
                 CRT_CAGE_SETPOINT_MAX_MS, FW_HH_WD_TIMEOUT_MS, CRT_CAGE_SETPOINT_MAX_MS);
        return -1;
    }
    return 0;
}

void crt_cage_rotate(const double C[9], const double b_body[3], double b_cage[3])
{
    for (int i = 0; i < 3; i++)
        b_cage[i] = C[3 * i] * b_body[0] + C[3 * i + 1] * b_body[1] + C[3 * i + 2] * b_body[2];
}
