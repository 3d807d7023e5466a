/* SDP4: the deep-space part of SGP4 (periods >= 225 min), after Hoots and Roehrich (1980) and
 * Vallado, Crawford, Hujsak and Kelso (AIAA 2006-6753):
 *   - dscom:  lunar and solar geometry at epoch and the coefficients of their long-period periodics;
 *   - dsinit: lunar-solar secular rates and the 12 h / 24 h geopotential resonance coefficients;
 *   - dspace: secular update and the Euler-Maclaurin resonance integration (720 min steps);
 *   - dpper:  the long-period periodics at time t, with the Lyddane choice below 0.2 rad.
 * The arithmetic follows the published code term by term (same grouping), so results agree with the
 * reference to rounding. */
#include <math.h>

#include "sgp4_deep.h"

/* Solar and lunar constants (Spacetrack Report #3) */
#define ZES 0.01675          /* solar eccentricity */
#define ZEL 0.05490          /* lunar eccentricity */
#define ZNS 1.19459e-5       /* solar mean motion, rad/min */
#define ZNL 1.5835218e-4     /* lunar mean motion, rad/min */
#define C1SS 2.9864797e-6
#define C1L 4.7968065e-7
#define ZSINIS 0.39785416    /* sine and cosine of the ecliptic obliquity */
#define ZCOSIS 0.91744867
#define ZCOSGS 0.1945905
#define ZSINGS (-0.98088458)
#define RPTIM 4.37526908801129966e-3 /* earth rotation, rad/min */

/* Orientation of one perturbing body (sun or moon) relative to the orbit. */
typedef struct {
    double cosg, sing, cosi, sini, cosh, sinh, cc;
} body_t;

/* The s and z terms of one body (Vallado's s1..s7, z1..z33; ss/sz for the sun). */
typedef struct {
    double s1, s2, s3, s4, s5, s6, s7;
    double z1, z2, z3, z11, z12, z13, z21, z22, z23, z31, z32, z33;
} body_terms_t;

/* The satellite's epoch orbit as dscom sees it. */
typedef struct {
    double sinim, cosim, sinomm, cosomm, em, emsq, rtemsq, xnoi;
} orbit_trig_t;

/* One pass of dscom's sun/moon loop: direction cosines a1..a10, x1..x8 and the s, z terms. */
static body_terms_t body_terms(const body_t *b, const orbit_trig_t *o)
{
    body_terms_t k;
    double a1 = b->cosg * b->cosh + b->sing * b->cosi * b->sinh;
    double a3 = -b->sing * b->cosh + b->cosg * b->cosi * b->sinh;
    double a7 = -b->cosg * b->sinh + b->sing * b->cosi * b->cosh;
    double a8 = b->sing * b->sini;
    double a9 = b->sing * b->sinh + b->cosg * b->cosi * b->cosh;
    double a10 = b->cosg * b->sini;
    double a2 = o->cosim * a7 + o->sinim * a8;
    double a4 = o->cosim * a9 + o->sinim * a10;
    double a5 = -o->sinim * a7 + o->cosim * a8;
    double a6 = -o->sinim * a9 + o->cosim * a10;

    double x1 = a1 * o->cosomm + a2 * o->sinomm;
    double x2 = a3 * o->cosomm + a4 * o->sinomm;
    double x3 = -a1 * o->sinomm + a2 * o->cosomm;
    double x4 = -a3 * o->sinomm + a4 * o->cosomm;
    double x5 = a5 * o->sinomm;
    double x6 = a6 * o->sinomm;
    double x7 = a5 * o->cosomm;
    double x8 = a6 * o->cosomm;
    double emsq = o->emsq, betasq = 1.0 - emsq;

    k.z31 = 12.0 * x1 * x1 - 3.0 * x3 * x3;
    k.z32 = 24.0 * x1 * x2 - 6.0 * x3 * x4;
    k.z33 = 12.0 * x2 * x2 - 3.0 * x4 * x4;
    k.z1 = 3.0 * (a1 * a1 + a2 * a2) + k.z31 * emsq;
    k.z2 = 6.0 * (a1 * a3 + a2 * a4) + k.z32 * emsq;
    k.z3 = 3.0 * (a3 * a3 + a4 * a4) + k.z33 * emsq;
    k.z11 = -6.0 * a1 * a5 + emsq * (-24.0 * x1 * x7 - 6.0 * x3 * x5);
    k.z12 = -6.0 * (a1 * a6 + a3 * a5) + emsq * (-24.0 * (x2 * x7 + x1 * x8) - 6.0 * (x3 * x6 + x4 * x5));
    k.z13 = -6.0 * a3 * a6 + emsq * (-24.0 * x2 * x8 - 6.0 * x4 * x6);
    k.z21 = 6.0 * a2 * a5 + emsq * (24.0 * x1 * x5 - 6.0 * x3 * x7);
    k.z22 = 6.0 * (a4 * a5 + a2 * a6) + emsq * (24.0 * (x2 * x5 + x1 * x6) - 6.0 * (x4 * x7 + x3 * x8));
    k.z23 = 6.0 * a4 * a6 + emsq * (24.0 * x2 * x6 - 6.0 * x4 * x8);
    k.z1 = k.z1 + k.z1 + betasq * k.z31;
    k.z2 = k.z2 + k.z2 + betasq * k.z32;
    k.z3 = k.z3 + k.z3 + betasq * k.z33;
    k.s3 = b->cc * o->xnoi;
    k.s2 = -0.5 * k.s3 / o->rtemsq;
    k.s4 = k.s3 * o->rtemsq;
    k.s1 = -15.0 * o->em * k.s4;
    k.s5 = x1 * x3 + x2 * x4;
    k.s6 = x2 * x3 + x1 * x4;
    k.s7 = x2 * x4 - x1 * x3;
    return k;
}

/* Long-period periodic coefficients of the sun (ss, sz) and the moon (s, z). */
static void periodic_coefficients(chl_sgp4_deep_t *ds, const body_terms_t *sun, const body_terms_t *moon,
                                  double emsq)
{
    ds->se2 = 2.0 * sun->s1 * sun->s6;
    ds->se3 = 2.0 * sun->s1 * sun->s7;
    ds->si2 = 2.0 * sun->s2 * sun->z12;
    ds->si3 = 2.0 * sun->s2 * (sun->z13 - sun->z11);
    ds->sl2 = -2.0 * sun->s3 * sun->z2;
    ds->sl3 = -2.0 * sun->s3 * (sun->z3 - sun->z1);
    ds->sl4 = -2.0 * sun->s3 * (-21.0 - 9.0 * emsq) * ZES;
    ds->sgh2 = 2.0 * sun->s4 * sun->z32;
    ds->sgh3 = 2.0 * sun->s4 * (sun->z33 - sun->z31);
    ds->sgh4 = -18.0 * sun->s4 * ZES;
    ds->sh2 = -2.0 * sun->s2 * sun->z22;
    ds->sh3 = -2.0 * sun->s2 * (sun->z23 - sun->z21);

    ds->ee2 = 2.0 * moon->s1 * moon->s6;
    ds->e3 = 2.0 * moon->s1 * moon->s7;
    ds->xi2 = 2.0 * moon->s2 * moon->z12;
    ds->xi3 = 2.0 * moon->s2 * (moon->z13 - moon->z11);
    ds->xl2 = -2.0 * moon->s3 * moon->z2;
    ds->xl3 = -2.0 * moon->s3 * (moon->z3 - moon->z1);
    ds->xl4 = -2.0 * moon->s3 * (-21.0 - 9.0 * emsq) * ZEL;
    ds->xgh2 = 2.0 * moon->s4 * moon->z32;
    ds->xgh3 = 2.0 * moon->s4 * (moon->z33 - moon->z31);
    ds->xgh4 = -18.0 * moon->s4 * ZEL;
    ds->xh2 = -2.0 * moon->s2 * moon->z22;
    ds->xh3 = -2.0 * moon->s2 * (moon->z23 - moon->z21);
}

/* dscom: lunar orbit at epoch (node, inclination, argument) and the sun and moon terms. */
static void dscom(chl_sgp4_deep_t *ds, const sgp4_deep_epoch_t *ep, const orbit_trig_t *o,
                  body_terms_t *sun, body_terms_t *moon)
{
    double snodm = sin(ep->nodeo), cnodm = cos(ep->nodeo);
    double day = ep->epoch1950 + 18261.5; /* days since 2000 January 1.5 minus 0.5; tc = 0 */
    double xnodce = fmod(4.5236020 - 9.2422029e-4 * day, SGP4_TWOPI);
    double stem = sin(xnodce), ctem = cos(xnodce);
    double zcosil = 0.91375164 - 0.03568096 * ctem;
    double zsinil = sqrt(1.0 - zcosil * zcosil);
    double zsinhl = 0.089683511 * stem / zsinil;
    double zcoshl = sqrt(1.0 - zsinhl * zsinhl);
    double gam = 5.8351514 + 0.0019443680 * day;
    double zx = 0.39785416 * stem / zsinil;
    double zy = zcoshl * ctem + 0.91744867 * zsinhl * stem;
    zx = atan2(zx, zy);
    zx = gam + zx - xnodce;

    body_t b_sun = {ZCOSGS, ZSINGS, ZCOSIS, ZSINIS, cnodm, snodm, C1SS};
    body_t b_moon = {cos(zx), sin(zx), zcosil, zsinil, zcoshl * cnodm + zsinhl * snodm,
                     snodm * zcoshl - cnodm * zsinhl, C1L};
    *sun = body_terms(&b_sun, o);
    *moon = body_terms(&b_moon, o);

    ds->zmol = fmod(4.7199672 + 0.22997150 * day - gam, SGP4_TWOPI);
    ds->zmos = fmod(6.2565837 + 0.017201977 * day, SGP4_TWOPI);
    periodic_coefficients(ds, sun, moon, o->emsq);
}

/* dsinit, first part: secular rates of e, i, M, argument of perigee and node from sun and moon. */
static void lunar_solar_rates(chl_sgp4_deep_t *ds, const orbit_trig_t *o, const body_terms_t *sun,
                              const body_terms_t *moon, double inclm)
{
    double emsq = o->emsq;
    /* near 0 or 180 deg the node rate is undefined: Vallado's fix drops it */
    int polar_singular = (inclm < 5.2359877e-2) || (inclm > SGP4_PI - 5.2359877e-2);
    double ses = sun->s1 * ZNS * sun->s5;
    double sis = sun->s2 * ZNS * (sun->z11 + sun->z13);
    double sls = -ZNS * sun->s3 * (sun->z1 + sun->z3 - 14.0 - 6.0 * emsq);
    double sghs = sun->s4 * ZNS * (sun->z31 + sun->z33 - 6.0);
    double shs = -ZNS * sun->s2 * (sun->z21 + sun->z23);
    if (polar_singular)
        shs = 0.0;
    if (o->sinim != 0.0)
        shs = shs / o->sinim;
    double sgs = sghs - o->cosim * shs;

    ds->dedt = ses + moon->s1 * ZNL * moon->s5;
    ds->didt = sis + moon->s2 * ZNL * (moon->z11 + moon->z13);
    ds->dmdt = sls - ZNL * moon->s3 * (moon->z1 + moon->z3 - 14.0 - 6.0 * emsq);
    double sghl = moon->s4 * ZNL * (moon->z31 + moon->z33 - 6.0);
    double shll = -ZNL * moon->s2 * (moon->z21 + moon->z23);
    if (polar_singular)
        shll = 0.0;
    ds->domdt = sgs + sghl;
    ds->dnodt = shs;
    if (o->sinim != 0.0) {
        ds->domdt = ds->domdt - o->cosim / o->sinim * shll;
        ds->dnodt = ds->dnodt + shll / o->sinim;
    }
}

/* 12 h resonance (Molniya-like orbits, e >= 0.5): the ten d coefficients. */
static void half_day_resonance(chl_sgp4_deep_t *ds, const orbit_trig_t *o, const sgp4_deep_epoch_t *ep,
                               double aonv, double theta)
{
    double cosim = o->cosim, sinim = o->sinim, cosisq = cosim * cosim;
    double em = ep->ecco, emsq = ep->eccsq, eoc = em * emsq;
    double g201 = -0.306 - (em - 0.64) * 0.440;
    double g211, g310, g322, g410, g422, g520, g521, g532, g533;
    if (em <= 0.65) {
        g211 = 3.616 - 13.2470 * em + 16.2900 * emsq;
        g310 = -19.302 + 117.3900 * em - 228.4190 * emsq + 156.5910 * eoc;
        g322 = -18.9068 + 109.7927 * em - 214.6334 * emsq + 146.5816 * eoc;
        g410 = -41.122 + 242.6940 * em - 471.0940 * emsq + 313.9530 * eoc;
        g422 = -146.407 + 841.8800 * em - 1629.014 * emsq + 1083.4350 * eoc;
        g520 = -532.114 + 3017.977 * em - 5740.032 * emsq + 3708.2760 * eoc;
    } else {
        g211 = -72.099 + 331.819 * em - 508.738 * emsq + 266.724 * eoc;
        g310 = -346.844 + 1582.851 * em - 2415.925 * emsq + 1246.113 * eoc;
        g322 = -342.585 + 1554.908 * em - 2366.899 * emsq + 1215.972 * eoc;
        g410 = -1052.797 + 4758.686 * em - 7193.992 * emsq + 3651.957 * eoc;
        g422 = -3581.690 + 16178.110 * em - 24462.770 * emsq + 12422.520 * eoc;
        if (em > 0.715)
            g520 = -5149.66 + 29936.92 * em - 54087.36 * emsq + 31324.56 * eoc;
        else
            g520 = 1464.74 - 4664.75 * em + 3763.64 * emsq;
    }
    if (em < 0.7) {
        g533 = -919.22770 + 4988.6100 * em - 9064.7700 * emsq + 5542.21 * eoc;
        g521 = -822.71072 + 4568.6173 * em - 8491.4146 * emsq + 5337.524 * eoc;
        g532 = -853.66600 + 4690.2500 * em - 8624.7700 * emsq + 5341.4 * eoc;
    } else {
        g533 = -37995.780 + 161616.52 * em - 229838.20 * emsq + 109377.94 * eoc;
        g521 = -51752.104 + 218913.95 * em - 309468.16 * emsq + 146349.42 * eoc;
        g532 = -40023.880 + 170470.89 * em - 242699.48 * emsq + 115605.82 * eoc;
    }

    double sini2 = sinim * sinim;
    double f220 = 0.75 * (1.0 + 2.0 * cosim + cosisq);
    double f221 = 1.5 * sini2;
    double f321 = 1.875 * sinim * (1.0 - 2.0 * cosim - 3.0 * cosisq);
    double f322 = -1.875 * sinim * (1.0 + 2.0 * cosim - 3.0 * cosisq);
    double f441 = 35.0 * sini2 * f220;
    double f442 = 39.3750 * sini2 * sini2;
    double f522 = 9.84375 * sinim * (sini2 * (1.0 - 2.0 * cosim - 5.0 * cosisq) +
                                     0.33333333 * (-2.0 + 4.0 * cosim + 6.0 * cosisq));
    double f523 = sinim * (4.92187512 * sini2 * (-2.0 - 4.0 * cosim + 10.0 * cosisq) +
                           6.56250012 * (1.0 + 2.0 * cosim - 3.0 * cosisq));
    double f542 = 29.53125 * sinim * (2.0 - 8.0 * cosim + cosisq * (-12.0 + 8.0 * cosim + 10.0 * cosisq));
    double f543 = 29.53125 * sinim * (-2.0 - 8.0 * cosim + cosisq * (12.0 + 8.0 * cosim - 10.0 * cosisq));

    /* Gravity-field root coefficients (Spacetrack Report #3) */
    const double root22 = 1.7891679e-6, root32 = 3.7393792e-7, root44 = 7.3636953e-9;
    const double root52 = 1.1428639e-7, root54 = 2.1765803e-9;
    double xno2 = ep->no * ep->no, ainv2 = aonv * aonv;
    double temp1 = 3.0 * xno2 * ainv2;
    double temp = temp1 * root22;
    ds->d2201 = temp * f220 * g201;
    ds->d2211 = temp * f221 * g211;
    temp1 = temp1 * aonv;
    temp = temp1 * root32;
    ds->d3210 = temp * f321 * g310;
    ds->d3222 = temp * f322 * g322;
    temp1 = temp1 * aonv;
    temp = 2.0 * temp1 * root44;
    ds->d4410 = temp * f441 * g410;
    ds->d4422 = temp * f442 * g422;
    temp1 = temp1 * aonv;
    temp = temp1 * root52;
    ds->d5220 = temp * f522 * g520;
    ds->d5232 = temp * f523 * g532;
    temp = 2.0 * temp1 * root54;
    ds->d5421 = temp * f542 * g521;
    ds->d5433 = temp * f543 * g533;
    ds->xlamo = fmod(ep->mo + ep->nodeo + ep->nodeo - theta - theta, SGP4_TWOPI);
    ds->xfact = ep->mdot + ds->dmdt + 2.0 * (ep->nodedot + ds->dnodt - RPTIM) - ep->no;
}

/* 24 h resonance (geosynchronous orbits): del1, del2, del3. */
static void one_day_resonance(chl_sgp4_deep_t *ds, const orbit_trig_t *o, const sgp4_deep_epoch_t *ep,
                              double aonv, double theta)
{
    const double q22 = 1.7891679e-6, q31 = 2.1460748e-6, q33 = 2.2123015e-7;
    double emsq = o->emsq, cosim = o->cosim, sinim = o->sinim;
    double g200 = 1.0 + emsq * (-2.5 + 0.8125 * emsq);
    double g310 = 1.0 + 2.0 * emsq;
    double g300 = 1.0 + emsq * (-6.0 + 6.60937 * emsq);
    double f220 = 0.75 * (1.0 + cosim) * (1.0 + cosim);
    double f311 = 0.9375 * sinim * sinim * (1.0 + 3.0 * cosim) - 0.75 * (1.0 + cosim);
    double f330 = 1.0 + cosim;
    f330 = 1.875 * f330 * f330 * f330;
    double nm = ep->no;
    double del1 = 3.0 * nm * nm * aonv * aonv;
    ds->del2 = 2.0 * del1 * f220 * g200 * q22;
    ds->del3 = 3.0 * del1 * f330 * g300 * q33 * aonv;
    ds->del1 = del1 * f311 * g310 * q31 * aonv;
    ds->xlamo = fmod(ep->mo + ep->nodeo + ep->argpo - theta, SGP4_TWOPI);
    ds->xfact = ep->mdot + ep->xpidot - RPTIM + ds->dmdt + ds->domdt + ds->dnodt - ep->no;
}

void chl_sgp4_deep_init(chl_sgp4_deep_t *ds, const sgp4_deep_epoch_t *ep)
{
    orbit_trig_t o;
    o.sinim = sin(ep->inclo);
    o.cosim = cos(ep->inclo);
    o.sinomm = sin(ep->argpo);
    o.cosomm = cos(ep->argpo);
    o.em = ep->ecco;
    o.emsq = ep->ecco * ep->ecco;
    o.rtemsq = sqrt(1.0 - o.emsq);
    o.xnoi = 1.0 / ep->no;

    body_terms_t sun, moon;
    dscom(ds, ep, &o, &sun, &moon);
    lunar_solar_rates(ds, &o, &sun, &moon, ep->inclo);

    double nm = ep->no, em = ep->ecco;
    ds->irez = 0;
    if ((nm < 0.0052359877) && (nm > 0.0034906585))
        ds->irez = 1;
    if ((nm >= 8.26e-3) && (nm <= 9.24e-3) && (em >= 0.5))
        ds->irez = 2;
    if (ds->irez != 0) {
        double theta = fmod(ds->gsto, SGP4_TWOPI);
        double aonv = pow(nm / chl_sgp4_xke(), SGP4_X2O3);
        if (ds->irez == 2)
            half_day_resonance(ds, &o, ep, aonv, theta);
        else
            one_day_resonance(ds, &o, ep, aonv, theta);
        ds->xli = ds->xlamo;
        ds->xni = ep->no;
        ds->atime = 0.0;
    }
}

/* Resonance derivatives at the integrator state: dn/dt (xndt), dlambda/dt (xldot), d2n/dt2 (xnddt). */
static void resonance_rates(const chl_sgp4_deep_t *ds, double argpo, double argpdot, double *xndt,
                            double *xldot, double *xnddt)
{
    double xli = ds->xli;
    if (ds->irez != 2) {
        const double fasx2 = 0.13130908, fasx4 = 2.8843198, fasx6 = 0.37448087;
        *xndt = ds->del1 * sin(xli - fasx2) + ds->del2 * sin(2.0 * (xli - fasx4)) +
                ds->del3 * sin(3.0 * (xli - fasx6));
        *xldot = ds->xni + ds->xfact;
        *xnddt = ds->del1 * cos(xli - fasx2) + 2.0 * ds->del2 * cos(2.0 * (xli - fasx4)) +
                 3.0 * ds->del3 * cos(3.0 * (xli - fasx6));
        *xnddt = *xnddt * *xldot;
    } else {
        const double g22 = 5.7686396, g32 = 0.95240898, g44 = 1.8014998, g52 = 1.0508330, g54 = 4.4108898;
        double xomi = argpo + argpdot * ds->atime;
        double x2omi = xomi + xomi, x2li = xli + xli;
        *xndt = ds->d2201 * sin(x2omi + xli - g22) + ds->d2211 * sin(xli - g22) +
                ds->d3210 * sin(xomi + xli - g32) + ds->d3222 * sin(-xomi + xli - g32) +
                ds->d4410 * sin(x2omi + x2li - g44) + ds->d4422 * sin(x2li - g44) +
                ds->d5220 * sin(xomi + xli - g52) + ds->d5232 * sin(-xomi + xli - g52) +
                ds->d5421 * sin(xomi + x2li - g54) + ds->d5433 * sin(-xomi + x2li - g54);
        *xldot = ds->xni + ds->xfact;
        *xnddt = ds->d2201 * cos(x2omi + xli - g22) + ds->d2211 * cos(xli - g22) +
                 ds->d3210 * cos(xomi + xli - g32) + ds->d3222 * cos(-xomi + xli - g32) +
                 ds->d5220 * cos(xomi + xli - g52) + ds->d5232 * cos(-xomi + xli - g52) +
                 2.0 * (ds->d4410 * cos(x2omi + x2li - g44) + ds->d4422 * cos(x2li - g44) +
                        ds->d5421 * cos(xomi + x2li - g54) + ds->d5433 * cos(-xomi + x2li - g54));
        *xnddt = *xnddt * *xldot;
    }
}

void chl_sgp4_deep_secular(chl_sgp4_deep_t *ds, double t, double argpo, double argpdot, double no,
                           double *em, double *argpm, double *inclm, double *mm, double *nodem, double *nm)
{
    const double stepp = 720.0, stepn = -720.0, step2 = 259200.0; /* step2 = stepp^2 / 2 */
    *em = *em + ds->dedt * t;
    *inclm = *inclm + ds->didt * t;
    *argpm = *argpm + ds->domdt * t;
    *nodem = *nodem + ds->dnodt * t;
    *mm = *mm + ds->dmdt * t;
    if (ds->irez == 0)
        return;

    double theta = fmod(ds->gsto + t * RPTIM, SGP4_TWOPI);
    /* restart from epoch unless t continues the last integration in the same direction */
    if ((ds->atime == 0.0) || (t * ds->atime <= 0.0) || (fabs(t) < fabs(ds->atime))) {
        ds->atime = 0.0;
        ds->xni = no;
        ds->xli = ds->xlamo;
    }
    double delt = (t > 0.0) ? stepp : stepn;
    double xndt, xldot, xnddt, ft;
    for (;;) {
        resonance_rates(ds, argpo, argpdot, &xndt, &xldot, &xnddt);
        if (fabs(t - ds->atime) < stepp) {
            ft = t - ds->atime;
            break;
        }
        ds->xli = ds->xli + xldot * delt + xndt * step2;
        ds->xni = ds->xni + xndt * delt + xnddt * step2;
        ds->atime = ds->atime + delt;
    }
    double n = ds->xni + xndt * ft + xnddt * ft * ft * 0.5;
    double xl = ds->xli + xldot * ft + xndt * ft * ft * 0.5;
    if (ds->irez != 1)
        *mm = xl - 2.0 * *nodem + 2.0 * theta;
    else
        *mm = xl - *nodem - *argpm + theta;
    double dndt = n - no;
    *nm = no + dndt;
}

/* The long-period periodic perturbations of one body at mean anomaly zm of that body. */
static void body_periodics(double zm, double ecc, double *f2, double *f3, double *sinzf)
{
    double zf = zm + 2.0 * ecc * sin(zm);
    *sinzf = sin(zf);
    *f2 = 0.5 * *sinzf * *sinzf - 0.25;
    *f3 = -0.5 * *sinzf * cos(zf);
}

void chl_sgp4_deep_periodics(const chl_sgp4_deep_t *ds, double t, char opsmode, double *ep, double *inclp,
                             double *nodep, double *argpp, double *mp)
{
    double f2, f3, sinzf;
    body_periodics(ds->zmos + ZNS * t, ZES, &f2, &f3, &sinzf);
    double ses = ds->se2 * f2 + ds->se3 * f3;
    double sis = ds->si2 * f2 + ds->si3 * f3;
    double sls = ds->sl2 * f2 + ds->sl3 * f3 + ds->sl4 * sinzf;
    double sghs = ds->sgh2 * f2 + ds->sgh3 * f3 + ds->sgh4 * sinzf;
    double shs = ds->sh2 * f2 + ds->sh3 * f3;
    body_periodics(ds->zmol + ZNL * t, ZEL, &f2, &f3, &sinzf);
    double sel = ds->ee2 * f2 + ds->e3 * f3;
    double sil = ds->xi2 * f2 + ds->xi3 * f3;
    double sll = ds->xl2 * f2 + ds->xl3 * f3 + ds->xl4 * sinzf;
    double sghl = ds->xgh2 * f2 + ds->xgh3 * f3 + ds->xgh4 * sinzf;
    double shll = ds->xh2 * f2 + ds->xh3 * f3;
    /* the epoch values (Vallado's peo, pinco, ...) are zero by construction: nothing to subtract */
    double pe = ses + sel, pinc = sis + sil, pl = sls + sll, pgh = sghs + sghl, ph = shs + shll;

    *inclp = *inclp + pinc;
    *ep = *ep + pe;
    double sinip = sin(*inclp), cosip = cos(*inclp);
    if (*inclp >= 0.2) {
        /* apply the periodics directly */
        ph = ph / sinip;
        pgh = pgh - cosip * ph;
        *argpp = *argpp + pgh;
        *nodep = *nodep + ph;
        *mp = *mp + pl;
        return;
    }
    /* Lyddane modification: perturb the non-singular (sin i sin node, sin i cos node) pair */
    double sinop = sin(*nodep), cosop = cos(*nodep);
    double alfdp = sinip * sinop, betdp = sinip * cosop;
    double dalf = ph * cosop + pinc * cosip * sinop;
    double dbet = -ph * sinop + pinc * cosip * cosop;
    alfdp = alfdp + dalf;
    betdp = betdp + dbet;
    *nodep = fmod(*nodep, SGP4_TWOPI);
    if ((*nodep < 0.0) && (opsmode == 'a'))
        *nodep = *nodep + SGP4_TWOPI;
    double xls = *mp + *argpp + cosip * *nodep;
    double dls = pl + pgh - pinc * *nodep * sinip;
    xls = xls + dls;
    double xnoh = *nodep;
    *nodep = atan2(alfdp, betdp);
    if ((*nodep < 0.0) && (opsmode == 'a'))
        *nodep = *nodep + SGP4_TWOPI;
    if (fabs(xnoh - *nodep) > SGP4_PI) {
        if (*nodep < xnoh)
            *nodep = *nodep + SGP4_TWOPI;
        else
            *nodep = *nodep - SGP4_TWOPI;
    }
    *mp = *mp + pl;
    *argpp = xls - *mp - cosip * *nodep;
}
