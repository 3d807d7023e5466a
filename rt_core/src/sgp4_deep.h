/* Internal interface between the SGP4 core (sgp4.c) and the deep-space part SDP4 (sgp4_deep.c).
 * Names follow Vallado's code (dscom, dpper, dsinit, dspace) so the published equations can be
 * checked line by line. Not a public header: it lives in src/ and is not part of the cffi module. */
#ifndef CHL_SGP4_DEEP_H
#define CHL_SGP4_DEEP_H

#include "chl/sgp4.h"

#define SGP4_PI 3.14159265358979323846
#define SGP4_TWOPI (2.0 * SGP4_PI)
#define SGP4_X2O3 (2.0 / 3.0)

/* WGS-72 */
#define SGP4_J2 0.001082616
#define SGP4_J3 (-0.00000253881)
#define SGP4_J4 (-0.00000165597)
#define SGP4_J3OJ2 (SGP4_J3 / SGP4_J2)

/* 1 / time unit in minutes: sqrt(mu / re^3) * 60 */
double chl_sgp4_xke(void);

/* Epoch quantities dsinit needs from sgp4init. */
typedef struct {
    double epoch1950;                 /* days since 1949 December 31 0 h */
    double ecco, eccsq, inclo, argpo, nodeo, mo, no;  /* no: un-Kozai'd mean motion, rad/min */
    double mdot, nodedot, xpidot;     /* secular rates of SGP4, rad/min */
} sgp4_deep_epoch_t;

/* Deep-space initialisation (dscom + dsinit): fills s->ds (gsto must already be set). */
void chl_sgp4_deep_init(chl_sgp4_deep_t *ds, const sgp4_deep_epoch_t *ep);

/* Secular lunar-solar rates and resonance integration (dspace) at t minutes: updates the mean
 * elements em, argpm, inclm, mm, nodem and the mean motion nm in place. */
void chl_sgp4_deep_secular(chl_sgp4_deep_t *ds, double t, double argpo, double argpdot, double no,
                           double *em, double *argpm, double *inclm, double *mm, double *nodem, double *nm);

/* Lunar-solar long-period periodics (dpper, init = 'n') at t minutes: updates ep, inclp, nodep,
 * argpp, mp in place. */
void chl_sgp4_deep_periodics(const chl_sgp4_deep_t *ds, double t, char opsmode, double *ep, double *inclp,
                             double *nodep, double *argpp, double *mp);

#endif /* CHL_SGP4_DEEP_H */
