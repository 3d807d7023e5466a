/* test_sgp4.c: TLE parsing and SGP4/SDP4 in C against rows of Vallado's tcppver.out (AIAA 2006-6753
 * verification output; the full file is checked in rt_core/tests/test_sgp4_vallado.py). */
#include "chl/sgp4.h"
#include "chl/tle.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

static int fails;
#define CHECK(c) do { if (!(c)) { fprintf(stderr, "%s:%d: CHECK(%s) failed\n", __FILE__, __LINE__, #c); fails++; } } while (0)

typedef struct {
    const char *l1, *l2;
    double t, r[3], v[3]; /* one row of tcppver.out */
} row_t;

static const row_t ROWS[] = {
    /* 00005: near earth, e = 0.186 */
    {"1 00005U 58002B   00179.78495062  .00000023  00000-0  28098-4 0  4753",
     "2 00005  34.2682 348.7242 1859667 331.7664  19.3264 10.82419157413667",
     360.0, {-7154.03120202, -3783.17682504, -3536.19412294}, {4.741887409, -4.151817765, -2.093935425}},
    /* 04632: deep space, Lyddane branch, negative times */
    {"1 04632U 70093B   04031.91070959 -.00000084  00000-0  10000-3 0  9955",
     "2 04632  11.4628 273.1101 1450506 207.6000 143.9350  1.20231981 44145",
     -5184.0, {-29020.02587128, 13819.84419063, -5713.33679183}, {-1.768068390, -3.235371192, -0.395206135}},
    /* 28129: GPS, deep space without resonance */
    {"1 28129U 03058A   06175.57071136 -.00000104  00000-0  10000-3 0   459",
     "2 28129  54.7298 324.8098 0048506 266.2640  93.1663  2.00562768 18443",
     240.0, {-3006.50596328, 18522.20742011, 18941.84078154}, {-3.375452789, 1.032680773, -1.559324534}},
};

static void check_rows(void)
{
    for (size_t k = 0; k < sizeof ROWS / sizeof ROWS[0]; k++) {
        chl_tle_t tle;
        chl_sgp4_t s;
        char err[128];
        double r[3], v[3];
        CHECK(chl_tle_parse(ROWS[k].l1, ROWS[k].l2, &tle, err, sizeof err) == CHL_OK);
        CHECK(chl_sgp4_init(&s, &tle, 'i') == 0);
        CHECK(chl_sgp4(&s, ROWS[k].t, r, v) == 0);
        for (int i = 0; i < 3; i++) {
            CHECK(fabs(r[i] - ROWS[k].r[i]) < 2e-7);
            CHECK(fabs(v[i] - ROWS[k].v[i]) < 2e-7);
        }
        /* the batch call gives the same bits */
        double ts[2] = {0.0, ROWS[k].t}, rr[6], vv[6];
        int code[2];
        CHECK(chl_sgp4_many(&s, ts, 2, rr, vv, code) == 0);
        CHECK(code[0] == 0 && code[1] == 0);
        CHECK(memcmp(rr + 3, r, sizeof r) == 0 && memcmp(vv + 3, v, sizeof v) == 0);
    }
}

static void check_errors(void)
{
    const row_t *a = &ROWS[0];
    chl_tle_t tle;
    char err[128];
    char bad[80];
    strcpy(bad, a->l1);
    bad[68] = '0';
    CHECK(chl_tle_parse(bad, a->l2, &tle, err, sizeof err) == CHL_E_PARSE);
    CHECK(strstr(err, "line 1, column 69 (checksum)") != NULL);
    CHECK(chl_tle_parse_flags(bad, a->l2, CHL_TLE_NO_CHECKSUM, &tle, err, sizeof err) == CHL_OK);
    CHECK(chl_tle_checksum(a->l1) == 3);
    CHECK(chl_tle_parse(NULL, a->l2, &tle, err, sizeof err) == CHL_E_ARG);
    CHECK(chl_tle_parse(a->l1, a->l2, &tle, NULL, 0) == CHL_OK);

    strcpy(bad, a->l2);
    memcpy(bad + 8, "190.0000", 8);
    bad[68] = (char)('0' + chl_tle_checksum(bad));
    CHECK(chl_tle_parse(a->l1, bad, &tle, err, sizeof err) == CHL_E_RANGE);
    CHECK(strstr(err, "line 2, columns 9-16 (inclination)") != NULL);

    chl_sgp4_t s;
    CHECK(chl_tle_parse(a->l1, a->l2, &tle, err, sizeof err) == CHL_OK);
    CHECK(chl_sgp4_init(&s, &tle, 'x') == CHL_E_ARG);
    /* a hyperbolic mean eccentricity: code 1 and a NaN state */
    double r[3], v[3];
    CHECK(chl_sgp4_init_elements(&s, tle.epoch_utc, 0.0, 1.2, 0.1, 0.5, 0.2, 0.05, 0.3, 'i') == 1);
    CHECK(chl_sgp4(&s, 10.0, r, v) == CHL_SGP4_E_MEAN_ECC && isnan(r[0]) && isnan(v[2]));
    CHECK(strcmp(chl_sgp4_error_text(6), "satellite has decayed") == 0);
}

int main(void)
{
    check_rows();
    check_errors();
    printf("test_sgp4: %s\n", fails ? "FAILED" : "ok");
    return fails != 0;
}
