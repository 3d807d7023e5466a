/* SGP4/SDP4 orbit propagation from TLE mean elements (TEME frame, km, km/s, minutes).
 *
 * The published algorithm: Hoots and Roehrich, Spacetrack Report #3 (1980), as revised by Vallado,
 * Crawford, Hujsak and Kelso, "Revisiting Spacetrack Report #3", AIAA 2006-6753: SGP4 for periods
 * below 225 min, SDP4 (lunar-solar periodics and secular rates, 12 h and 24 h geopotential resonance,
 * the Lyddane modification below 0.2 rad of perturbed inclination) above. WGS-72 constants.
 *
 * opsmode 'i' ("improved"): Greenwich sidereal time at epoch from the IAU-82 GMST polynomial, as in
 * Vallado's code (and python-sgp4; Vallado's tcppver.out verification output is reproduced in 'i');
 * opsmode 'a' (AFSPC): the 1970-based sidereal time formula and the AFSPC node wrapping in the
 * Lyddane branch, as the 2006 paper describes the operational code.
 *
 * Error codes (Vallado), returned by chl_sgp4() and by chl_sgp4_init() for the epoch state:
 *   1 mean eccentricity >= 1 or < -0.001     4 semi-latus rectum < 0
 *   2 mean motion <= 0                       5 epoch elements sub-orbital (not raised; kept for API)
 *   3 perturbed eccentricity < 0 or > 1      6 satellite has decayed (radius < 1 earth radius)
 * For codes 1-4 the state is not computed; chl_sgp4() writes NaN. For 6 it is written (as Vallado). */
#ifndef CHL_SGP4_H
#define CHL_SGP4_H

#include <stddef.h>

#include "chl/jd.h"
#include "chl/status.h"
#include "chl/tle.h"

#define CHL_SGP4_E_MEAN_ECC      1
#define CHL_SGP4_E_MEAN_MOTION   2
#define CHL_SGP4_E_PERT_ECC      3
#define CHL_SGP4_E_SEMI_LATUS    4
#define CHL_SGP4_E_SUBORBITAL    5
#define CHL_SGP4_E_DECAYED       6

/* WGS-72 constants of SGP4 */
#define CHL_SGP4_RE_KM   6378.135
#define CHL_SGP4_MU_KM3S2 398600.8

/* Deep-space (SDP4) coefficients, set once by chl_sgp4_init(); the integrator state (atime, xli, xni)
 * is updated by each call so that successive calls in one direction continue the integration. */
typedef struct {
    /* lunar-solar long-period periodics (dpper) */
    double e3, ee2, se2, se3, sgh2, sgh3, sgh4, sh2, sh3, si2, si3, sl2, sl3, sl4;
    double xgh2, xgh3, xgh4, xh2, xh3, xi2, xi3, xl2, xl3, xl4, zmol, zmos;
    /* lunar-solar secular rates, rad/min (and 1/min for eccentricity) */
    double dedt, didt, dmdt, dnodt, domdt;
    /* geopotential resonance: 0 none, 1 one day (24 h), 2 half day (12 h) */
    int irez;
    double d2201, d2211, d3210, d3222, d4410, d4422, d5220, d5232, d5421, d5433;
    double del1, del2, del3, xfact, xlamo, gsto;
    /* resonance integrator state */
    double atime, xli, xni;
} chl_sgp4_deep_t;

typedef struct {
    char opsmode;            /* 'a' or 'i' */
    int deep;                /* 1: SDP4 (period >= 225 min) */
    int isimp;               /* 1: simplified drag (perigee < 220 km, or deep space) */
    int init_error;          /* the Vallado code of the epoch state (0 when fine) */
    chl_jd_t epoch_utc;
    /* mean elements at epoch: rad, rad/min */
    double bstar, ecco, argpo, inclo, mo, no_kozai, no_unkozai, nodeo;
    /* near-earth coefficients (Spacetrack Report #3 symbols as in Vallado's code) */
    double aycof, con41, cc1, cc4, cc5, d2, d3, d4, delmo, eta, argpdot, omgcof, sinmao;
    double t2cof, t3cof, t4cof, t5cof, x1mth2, x7thm1, mdot, nodedot, xlcof, xmcof, nodecf;
    /* precomputed for speed: (xke/no)^(2/3), sin and cos of the epoch inclination */
    double ao, sinio, cosio;
    double a_er, alta_er, altp_er; /* semi-major axis, apogee and perigee heights, earth radii */
    chl_sgp4_deep_t ds;
} chl_sgp4_t;

/* Initialises from a parsed TLE. Returns CHL_E_ARG (NULL, opsmode not 'a'/'i'), otherwise the Vallado
 * code of the epoch state (0 when fine; the record is usable in any case, as in Vallado). */
int chl_sgp4_init(chl_sgp4_t *s, const chl_tle_t *tle, char opsmode);

/* Initialises from mean elements (Vallado's sgp4init): angles in rad, no_kozai in rad/min,
 * bstar in 1/earth radii, epoch UTC. Same return as chl_sgp4_init(). */
int chl_sgp4_init_elements(chl_sgp4_t *s, chl_jd_t epoch_utc, double bstar, double ecco, double argpo,
                           double inclo, double mo, double no_kozai, double nodeo, char opsmode);

/* Position (km) and velocity (km/s) in TEME at tsince minutes from epoch. Returns 0 or a code 1..6. */
int chl_sgp4(chl_sgp4_t *s, double tsince_min, double r_km[3], double v_kms[3]);

/* n propagations in one call: r_km and v_kms are n x 3 (row-major), code[i] the result of each
 * (NaN state for codes 1..4). Returns the number of nonzero codes. */
size_t chl_sgp4_many(chl_sgp4_t *s, const double *tsince_min, size_t n, double *r_km, double *v_kms,
                     int *code);

/* Vallado's text for an error code ("satellite has decayed"); "" for 0. */
const char *chl_sgp4_error_text(int code);

#endif /* CHL_SGP4_H */
