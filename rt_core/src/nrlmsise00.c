/* NRLMSISE-00 (chl/nrlmsise00.h): GTD7, GTD7D and their pieces.
 *
 * Written here after the reference Fortran (NRL, nrlmsise00_sub.for, 2001) and the structure of
 * Dominik Brodowski's public-domain C port (release 20041227); coefficient tables in
 * nrlmsise00_data.c. Function names are the reference's, so each one can be read against it.
 * The reference's COMMON blocks (gravity, Legendre polynomials, local-time harmonics, magnetic
 * activity functions, temperature nodes, the mixed N2 density) become a per-call context, msis_t.
 * Two reference behaviours are kept on purpose because the published values depend on them:
 * GLOB7S uses the F10.7/Ap functions of the most recent GLOBE7 call, and the model computes in
 * CGS units (converted to SI only on output). The model's printf warnings (DNET, SPLINT) become
 * the reference's fallback values, silently. */
#include "chl/nrlmsise00.h"

#include <math.h>
#include <string.h>

#include "nrlmsise00_data.h"

#define DGTR 1.74533e-2  /* degrees to radians, as the reference rounds it */
#define DR   1.72142e-2  /* day of year to radians (2 pi / 365) */
#define HR   0.2618      /* hours to radians */
#define SR   7.2722e-5   /* seconds to radians */
#define RGAS 831.4       /* gas constant in the model's units */

#define MAX_NODES 10

/* Bates temperature profile above the lower boundary zlb. */
typedef struct {
    double tinf, tlb, zlb, s;
} bates_t;

/* A temperature profile between spline nodes: the spline of inverse temperature in normalised
 * geopotential height, and the abscissa x of the point evaluated. */
typedef struct {
    double xs[MAX_NODES], ys[MAX_NODES], y2[MAX_NODES];
    double x, zgdif, z1, t1;
    int mn;
} node_spline_t;

typedef struct {
    double sw[CHL_MSIS_NSW], swc[CHL_MSIS_NSW]; /* TSELEC: main and cross-term switches */
    double gsurf, re;                           /* PARMB: gravity (cm/s^2) and effective radius (km) */
    double plg[4][9];                           /* LPOLY: associated Legendre polynomials of latitude */
    double ctloc, stloc, c2tloc, s2tloc, c3tloc, s3tloc;
    double clong, slong;                        /* cos, sin of longitude (the same for every GLOBE7) */
    double dfa, apdf, apt;                      /* F10.7A - 150, and the last GLOBE7's Ap functions */
    double zn1[5];                              /* TN1 node heights, km (zn1[0] = za, set by GTS7) */
    double tn1[5], tgn1[2], tn2[4], tgn2[2], tn3[5], tgn3[2];  /* MESO7: temperature spline nodes */
    double dm28;                                /* mixed N2 density at the altitude (CGS) */
    /* The TN1 spline depends only on the Bates profile (through its upper node), so DENSU builds it
     * once per profile instead of once per call (every species shares one profile). */
    node_spline_t tn1_sp;
    bates_t tn1_key;
    int tn1_valid;
} msis_t;

/* ------------------------------------------------------------------ small functions */

static void tselec(msis_t *m, const chl_msis_flags_t *f)
{
    for (int i = 0; i < CHL_MSIS_NSW; i++) {
        int v = f->switches[i];
        if (i == 9) {
            m->sw[i] = m->swc[i] = v;
        } else {
            m->sw[i] = (v == 1) ? 1.0 : 0.0;
            m->swc[i] = (v > 0) ? 1.0 : 0.0;
        }
    }
}

/* Latitude variation of gravity and the effective Earth radius. */
static void glatf(double lat, double *gv, double *reff)
{
    double c2 = cos(2.0 * DGTR * lat);
    *gv = 980.616 * (1.0 - 0.0026373 * c2);
    *reff = 2.0 * (*gv) / (3.085462e-6 + 2.27e-9 * c2) * 1.0e-5;
}

/* Chemistry/dissociation correction: r target ratio, h1 transition scale length, zh altitude of 1/2 r. */
static double ccor(double alt, double r, double h1, double zh)
{
    double e = (alt - zh) / h1;
    if (e > 70.0) return 1.0;
    if (e < -70.0) return exp(r);
    return exp(r / (1.0 + exp(e)));
}

/* The same with two transition scale lengths. */
static double ccor2(double alt, double r, double h1, double zh, double h2)
{
    double e1 = (alt - zh) / h1, e2 = (alt - zh) / h2;
    if (e1 > 70.0 || e2 > 70.0) return 1.0;
    if (e1 < -70.0 && e2 < -70.0) return exp(r);
    return exp(r / (1.0 + 0.5 * (exp(e1) + exp(e2))));
}

static double scalh(const msis_t *m, double alt, double xm, double temp)
{
    double g = m->gsurf / ((1.0 + alt / m->re) * (1.0 + alt / m->re));
    return RGAS * temp / (g * xm);
}

/* Turbopause correction: combines diffusive dd and fully mixed dm densities. */
static double dnet(double dd, double dm, double zhm, double xmm, double xm)
{
    double a = zhm / (xmm - xm);
    if (!(dm > 0.0 && dd > 0.0)) {
        if (dd == 0.0 && dm == 0.0) dd = 1.0;
        if (dm == 0.0) return dd;
        if (dd == 0.0) return dm;
    }
    double ylog = a * log(dm / dd);
    if (ylog < -10.0) return dd;
    if (ylog > 10.0) return dm;
    return dd * pow(1.0 + exp(ylog), 1.0 / a);
}

/* ------------------------------------------------------------------ cubic splines (Press et al.) */

/* Second derivatives of the interpolating spline; yp1/ypn >= 1e30 mean natural ends. */
static void spline(const double *x, const double *y, int n, double yp1, double ypn, double *y2)
{
    double u[MAX_NODES];
    if (yp1 > 0.99e30) {
        y2[0] = 0.0;
        u[0] = 0.0;
    } else {
        y2[0] = -0.5;
        u[0] = (3.0 / (x[1] - x[0])) * ((y[1] - y[0]) / (x[1] - x[0]) - yp1);
    }
    for (int i = 1; i < n - 1; i++) {
        double sig = (x[i] - x[i - 1]) / (x[i + 1] - x[i - 1]);
        double p = sig * y2[i - 1] + 2.0;
        y2[i] = (sig - 1.0) / p;
        u[i] = (6.0 * ((y[i + 1] - y[i]) / (x[i + 1] - x[i]) - (y[i] - y[i - 1]) / (x[i] - x[i - 1]))
                    / (x[i + 1] - x[i - 1])
                - sig * u[i - 1]) / p;
    }
    double qn = 0.0, un = 0.0;
    if (ypn <= 0.99e30) {
        qn = 0.5;
        un = (3.0 / (x[n - 1] - x[n - 2])) * (ypn - (y[n - 1] - y[n - 2]) / (x[n - 1] - x[n - 2]));
    }
    y2[n - 1] = (un - qn * u[n - 2]) / (qn * y2[n - 2] + 1.0);
    for (int k = n - 2; k >= 0; k--)
        y2[k] = y2[k] * y2[k + 1] + u[k];
}

static double splint(const double *xa, const double *ya, const double *y2a, int n, double x)
{
    int klo = 0, khi = n - 1;
    while (khi - klo > 1) {
        int k = (khi + klo) / 2;
        if (xa[k] > x) khi = k;
        else klo = k;
    }
    double h = xa[khi] - xa[klo];
    double a = (xa[khi] - x) / h, b = (x - xa[klo]) / h;
    return a * ya[klo] + b * ya[khi] + ((a * a * a - a) * y2a[klo] + (b * b * b - b) * y2a[khi]) * h * h / 6.0;
}

/* Integral of the spline from xa[0] to x. */
static double splini(const double *xa, const double *ya, const double *y2a, int n, double x)
{
    double yi = 0.0;
    for (int klo = 0, khi = 1; x > xa[klo] && khi < n; klo++, khi++) {
        double xx = (khi < n - 1 && x >= xa[khi]) ? xa[khi] : x;
        double h = xa[khi] - xa[klo];
        double a = (xa[khi] - xx) / h, b = (xx - xa[klo]) / h;
        double a2 = a * a, b2 = b * b;
        yi += ((1.0 - a2) * ya[klo] / 2.0 + b2 * ya[khi] / 2.0
               + ((-(1.0 + a2 * a2) / 4.0 + a2 / 2.0) * y2a[klo] + (b2 * b2 / 4.0 - b2 / 2.0) * y2a[khi]) * h * h / 6.0)
              * h;
    }
    return yi;
}

/* ------------------------------------------------------------------ temperature and density profiles */

/* Geopotential height difference between zz and zl. */
static double zeta(const msis_t *m, double zz, double zl)
{
    return (zz - zl) * (m->re + zl) / (m->re + zz);
}

/* A temperature profile between spline nodes zn[0] > ... > zn[mn-1] (inverse temperature splined in
 * geopotential height, end gradients tgn). Fills xs, ys, y2 and returns the normalised abscissa. */

static void node_spline(const msis_t *m, double z, int mn, const double *zn, const double *tn,
                        const double *tgn, node_spline_t *sp)
{
    double z1 = zn[0], z2 = zn[mn - 1], t1 = tn[0], t2 = tn[mn - 1];
    double zgdif = zeta(m, z2, z1);
    for (int k = 0; k < mn; k++) {
        sp->xs[k] = zeta(m, zn[k], z1) / zgdif;
        sp->ys[k] = 1.0 / tn[k];
    }
    double q = (m->re + z2) / (m->re + z1);
    double yd1 = -tgn[0] / (t1 * t1) * zgdif;
    double yd2 = -tgn[1] / (t2 * t2) * zgdif * q * q;
    spline(sp->xs, sp->ys, mn, yd1, yd2, sp->y2);
    sp->x = zeta(m, z, z1) / zgdif;
    sp->zgdif = zgdif;
    sp->z1 = z1;
    sp->t1 = t1;
    sp->mn = mn;
}

/* Hydrostatic integral term gamma * int(1/T dz') of the node profile (capped as the reference). */
static double node_expl(const msis_t *m, const node_spline_t *sp, double xm)
{
    double glb = m->gsurf / ((1.0 + sp->z1 / m->re) * (1.0 + sp->z1 / m->re));
    double gamm = xm * glb * sp->zgdif / RGAS;
    double expl = gamm * splini(sp->xs, sp->ys, sp->y2, sp->mn, sp->x);
    return expl > 50.0 ? 50.0 : expl;
}

/* DENSU: temperature (in *tz) and, for xm != 0, the density of mass xm at alt (CGS): the Bates
 * profile above zn1[0] = za, the spline through the TN1 nodes below it. As the reference, it
 * writes the Bates end values into tn1[0] and tgn1[0] (the spline's upper node). */
static double densu(msis_t *m, const bates_t *b, double alt, double dlb, double xm, double alpha, double *tz)
{
    double za = m->zn1[0];
    double zg2 = zeta(m, alt > za ? alt : za, b->zlb);
    double tt = b->tinf - (b->tinf - b->tlb) * exp(-b->s * zg2);   /* Bates temperature */
    node_spline_t sp;
    *tz = tt;
    if (alt < za) {
        double q = (m->re + b->zlb) / (m->re + za);
        m->tgn1[0] = (b->tinf - tt) * b->s * q * q;
        m->tn1[0] = tt;
        double z = alt > m->zn1[4] ? alt : m->zn1[4];
        const bates_t *k = &m->tn1_key;
        if (!(m->tn1_valid && k->tinf == b->tinf && k->tlb == b->tlb && k->zlb == b->zlb && k->s == b->s)) {
            node_spline(m, z, 5, m->zn1, m->tn1, m->tgn1, &m->tn1_sp);
            m->tn1_key = *b;
            m->tn1_valid = 1;
        }
        sp = m->tn1_sp;
        sp.x = zeta(m, z, sp.z1) / sp.zgdif;
        *tz = 1.0 / splint(sp.xs, sp.ys, sp.y2, sp.mn, sp.x);
    }
    if (xm == 0.0) return *tz;
    /* density above za */
    double glb = m->gsurf / ((1.0 + b->zlb / m->re) * (1.0 + b->zlb / m->re));
    double gamma = xm * glb / (b->s * RGAS * b->tinf);
    double expl = exp(-b->s * gamma * zg2);
    if (expl > 50.0 || tt <= 0.0) expl = 50.0;
    double densa = dlb * pow(b->tlb / tt, 1.0 + alpha + gamma) * expl;
    if (alt >= za) return densa;
    /* density below za: integrate the spline temperatures */
    expl = node_expl(m, &sp, xm);
    if (*tz <= 0.0) expl = 50.0;
    return densa * pow(sp.t1 / *tz, 1.0 + alpha) * exp(-expl);
}

/* DENSM: temperature (xm == 0) or density of the lower atmosphere below zn2[0], through the
 * stratosphere/mesosphere (TN2) and troposphere/stratosphere (TN3) node splines. */
#define MN2 4
#define MN3 5
static const double ZN2[MN2] = {72.5, 55.0, 45.0, 32.5};
static const double ZN3[MN3] = {32.5, 20.0, 15.0, 10.0, 0.0};

static double densm(const msis_t *m, double alt, double d0, double xm, double *tz)
{
    node_spline_t sp;
    double dens = d0;
    if (alt > ZN2[0]) return xm == 0.0 ? *tz : d0;
    node_spline(m, alt > ZN2[MN2 - 1] ? alt : ZN2[MN2 - 1], MN2, ZN2, m->tn2, m->tgn2, &sp);
    *tz = 1.0 / splint(sp.xs, sp.ys, sp.y2, sp.mn, sp.x);
    if (xm != 0.0) dens *= (sp.t1 / *tz) * exp(-node_expl(m, &sp, xm));
    if (alt > ZN3[0]) return xm == 0.0 ? *tz : dens;
    node_spline(m, alt, MN3, ZN3, m->tn3, m->tgn3, &sp);
    *tz = 1.0 / splint(sp.xs, sp.ys, sp.y2, sp.mn, sp.x);
    if (xm != 0.0) dens *= (sp.t1 / *tz) * exp(-node_expl(m, &sp, xm));
    return xm == 0.0 ? *tz : dens;
}

/* ------------------------------------------------------------------ GLOBE7: the G(L) expansion */

/* Legendre polynomials of latitude and harmonics of local solar time (LPOLY). */
static void lpoly(msis_t *m, double lat_deg, double lst_h)
{
    double c = sin(lat_deg * DGTR), s = cos(lat_deg * DGTR);
    double c2 = c * c, c4 = c2 * c2, s2 = s * s;
    double (*P)[9] = m->plg;
    P[0][1] = c;
    P[0][2] = 0.5 * (3.0 * c2 - 1.0);
    P[0][3] = 0.5 * (5.0 * c * c2 - 3.0 * c);
    P[0][4] = (35.0 * c4 - 30.0 * c2 + 3.0) / 8.0;
    P[0][5] = (63.0 * c2 * c2 * c - 70.0 * c2 * c + 15.0 * c) / 8.0;
    P[0][6] = (11.0 * c * P[0][5] - 5.0 * P[0][4]) / 6.0;
    P[1][1] = s;
    P[1][2] = 3.0 * c * s;
    P[1][3] = 1.5 * (5.0 * c2 - 1.0) * s;
    P[1][4] = 2.5 * (7.0 * c2 * c - 3.0 * c) * s;
    P[1][5] = 1.875 * (21.0 * c4 - 14.0 * c2 + 1.0) * s;
    P[1][6] = (11.0 * c * P[1][5] - 6.0 * P[1][4]) / 5.0;
    P[2][2] = 3.0 * s2;
    P[2][3] = 15.0 * s2 * c;
    P[2][4] = 7.5 * (7.0 * c2 - 1.0) * s2;
    P[2][5] = 3.0 * c * P[2][4] - 2.0 * P[2][3];
    P[2][6] = (11.0 * c * P[2][5] - 7.0 * P[2][4]) / 4.0;
    P[2][7] = (13.0 * c * P[2][6] - 8.0 * P[2][5]) / 5.0;
    P[3][3] = 15.0 * s2 * s;
    P[3][4] = 105.0 * s2 * s * c;
    P[3][5] = (9.0 * c * P[3][4] - 7.0 * P[3][3]) / 2.0;
    P[3][6] = (11.0 * c * P[3][5] - 8.0 * P[3][4]) / 3.0;
    m->stloc = sin(HR * lst_h);
    m->ctloc = cos(HR * lst_h);
    m->s2tloc = sin(2.0 * HR * lst_h);
    m->c2tloc = cos(2.0 * HR * lst_h);
    m->s3tloc = sin(3.0 * HR * lst_h);
    m->c3tloc = cos(3.0 * HR * lst_h);
}

static void longitude_harmonics(msis_t *m, double lon_deg)
{
    m->clong = cos(DGTR * lon_deg);
    m->slong = sin(DGTR * lon_deg);
}

/* Seasonal cosines of day of year shared by GLOBE7 and GLOB7S. */
typedef struct {
    double cd32, cd18, cd14, cd39;
} season_t;

static season_t seasons(const double *p, double doy)
{
    season_t c = {cos(DR * (doy - p[31])), cos(2.0 * DR * (doy - p[17])), cos(DR * (doy - p[13])),
                  cos(2.0 * DR * (doy - p[38]))};
    return c;
}

/* 3-hour magnetic activity functions (Eq. A24a-d). */
static double g0(double a, const double *p, double p25)
{
    return a - 4.0 + (p[25] - 1.0) * (a - 4.0 + (exp(-p25 * (a - 4.0)) - 1.0) / p25);
}

static double sumex(double ex)
{
    return 1.0 + (1.0 - pow(ex, 19.0)) / (1.0 - ex) * sqrt(ex);
}

static double sg0(double ex, const double *p, double p25, const double *ap)
{
    return (g0(ap[1], p, p25)
            + (g0(ap[2], p, p25) * ex + g0(ap[3], p, p25) * ex * ex + g0(ap[4], p, p25) * pow(ex, 3.0)
               + (g0(ap[5], p, p25) * pow(ex, 4.0) + g0(ap[6], p, p25) * pow(ex, 12.0)) * (1.0 - pow(ex, 8.0))
                     / (1.0 - ex)))
           / sumex(ex);
}

/* Diurnal, semidiurnal and terdiurnal tides: t[6], t[7], t[13]. */
static void globe7_tides(const msis_t *m, const double *p, double cd14, double f2, double *t)
{
    const double (*P)[9] = (const double (*)[9])m->plg;
    const double *swc = m->swc;
    if (m->sw[7]) {
        double t71 = p[11] * P[1][2] * cd14 * swc[5], t72 = p[12] * P[1][2] * cd14 * swc[5];
        t[6] = f2 * ((p[3] * P[1][1] + p[4] * P[1][3] + p[27] * P[1][5] + t71) * m->ctloc
                     + (p[6] * P[1][1] + p[7] * P[1][3] + p[28] * P[1][5] + t72) * m->stloc);
    }
    if (m->sw[8]) {
        double t81 = (p[23] * P[2][3] + p[35] * P[2][5]) * cd14 * swc[5];
        double t82 = (p[33] * P[2][3] + p[36] * P[2][5]) * cd14 * swc[5];
        t[7] = f2 * ((p[5] * P[2][2] + p[41] * P[2][4] + t81) * m->c2tloc
                     + (p[8] * P[2][2] + p[42] * P[2][4] + t82) * m->s2tloc);
    }
    if (m->sw[14]) {
        t[13] = f2 * ((p[39] * P[3][3] + (p[93] * P[3][4] + p[46] * P[3][6]) * cd14 * swc[5]) * m->s3tloc
                      + (p[40] * P[3][3] + (p[94] * P[3][4] + p[48] * P[3][6]) * cd14 * swc[5]) * m->c3tloc);
    }
}

/* Magnetic activity t[8]: daily Ap (switch 9 = 1) or the ap history (-1). Sets apdf or apt. */
static void globe7_magnetic(msis_t *m, const double *p, const chl_msis_input_t *in, double cd14, double *t)
{
    const double (*P)[9] = (const double (*)[9])m->plg;
    const double *swc = m->swc;
    double tloc = in->lst_h;
    if (m->sw[9] == -1.0) {
        if (p[51] == 0.0) return;
        double exp1 = exp(-10800.0 * fabs(p[51]) / (1.0 + p[138] * (45.0 - fabs(in->lat_deg))));
        if (exp1 > 0.99999) exp1 = 0.99999;
        double p25 = p[24] < 1.0e-4 ? 1.0e-4 : p[24];   /* the reference raises P(25) to 1e-4 */
        m->apt = sg0(exp1, p, p25, in->ap_a);
        t[8] = m->apt * (p[50] + p[96] * P[0][2] + p[54] * P[0][4]
                         + (p[125] * P[0][1] + p[126] * P[0][3] + p[127] * P[0][5]) * cd14 * swc[5]
                         + (p[128] * P[1][1] + p[129] * P[1][3] + p[130] * P[1][5]) * swc[7]
                               * cos(HR * (tloc - p[131])));
    } else {
        double apd = in->ap - 4.0, p44 = p[43] < 0.0 ? 1.0e-5 : p[43], p45 = p[44];
        m->apdf = apd + (p45 - 1.0) * (apd + (exp(-p44 * apd) - 1.0) / p44);
        if (m->sw[9])
            t[8] = m->apdf * (p[32] + p[45] * P[0][2] + p[34] * P[0][4]
                              + (p[100] * P[0][1] + p[101] * P[0][3] + p[102] * P[0][5]) * cd14 * swc[5]
                              + (p[121] * P[1][1] + p[122] * P[1][3] + p[123] * P[1][5]) * swc[7]
                                    * cos(HR * (tloc - p[124])));
    }
}

/* Longitudinal (t[10]), UT and mixed UT/longitude (t[11]), magnetic UT/longitude (t[12]). */
static void globe7_longitude(const msis_t *m, const double *p, const chl_msis_input_t *in, double cd14, double *t)
{
    const double (*P)[9] = (const double (*)[9])m->plg;
    const double *sw = m->sw, *swc = m->swc;
    double lon = in->lon_deg, sec = in->sec, dfa = m->dfa;
    if (!sw[10] || lon <= -1000.0) return;
    if (sw[11]) {
        t[10] = (1.0 + p[80] * dfa * swc[1])
                * ((p[64] * P[1][2] + p[65] * P[1][4] + p[66] * P[1][6] + p[103] * P[1][1] + p[104] * P[1][3]
                    + p[105] * P[1][5] + swc[5] * (p[109] * P[1][1] + p[110] * P[1][3] + p[111] * P[1][5]) * cd14)
                       * m->clong
                   + (p[90] * P[1][2] + p[91] * P[1][4] + p[92] * P[1][6] + p[106] * P[1][1] + p[107] * P[1][3]
                      + p[108] * P[1][5] + swc[5] * (p[112] * P[1][1] + p[113] * P[1][3] + p[114] * P[1][5]) * cd14)
                         * m->slong);
    }
    if (sw[12]) {
        t[11] = (1.0 + p[95] * P[0][1]) * (1.0 + p[81] * dfa * swc[1]) * (1.0 + p[119] * P[0][1] * swc[5] * cd14)
                * ((p[68] * P[0][1] + p[69] * P[0][3] + p[70] * P[0][5]) * cos(SR * (sec - p[71])));
        t[11] += swc[11] * (p[76] * P[2][3] + p[77] * P[2][5] + p[78] * P[2][7])
                 * cos(SR * (sec - p[79]) + 2.0 * DGTR * lon) * (1.0 + p[137] * dfa * swc[1]);
    }
    if (!sw[13]) return;
    if (sw[9] == -1.0) {
        if (p[51] == 0.0) return;
        double a = m->apt;
        t[12] = a * swc[11] * (1.0 + p[132] * P[0][1])
                    * ((p[52] * P[1][2] + p[98] * P[1][4] + p[67] * P[1][6]) * cos(DGTR * (lon - p[97])))
                + a * swc[11] * swc[5] * (p[133] * P[1][1] + p[134] * P[1][3] + p[135] * P[1][5]) * cd14
                      * cos(DGTR * (lon - p[136]))
                + a * swc[12] * (p[55] * P[0][1] + p[56] * P[0][3] + p[57] * P[0][5]) * cos(SR * (sec - p[58]));
    } else {
        double a = m->apdf;
        t[12] = a * swc[11] * (1.0 + p[120] * P[0][1])
                    * ((p[60] * P[1][2] + p[61] * P[1][4] + p[62] * P[1][6]) * cos(DGTR * (lon - p[63])))
                + a * swc[11] * swc[5] * (p[115] * P[1][1] + p[116] * P[1][3] + p[117] * P[1][5]) * cd14
                      * cos(DGTR * (lon - p[118]))
                + a * swc[12] * (p[83] * P[0][1] + p[84] * P[0][3] + p[85] * P[0][5]) * cos(SR * (sec - p[75]));
    }
}

/* GLOBE7: the upper-thermosphere expansion G(L) for parameter set p; returns p[30] + sum of terms. */
static double globe7(msis_t *m, const double *p, const chl_msis_input_t *in)
{
    const double (*P)[9] = (const double (*)[9])m->plg;
    const double *swc = m->swc;
    double t[15] = {0};
    season_t c = seasons(p, in->doy);
    double df = in->f107 - in->f107a;
    double dfa = m->dfa = in->f107a - 150.0;
    /* F10.7 effect */
    t[0] = p[19] * df * (1.0 + p[59] * dfa) + p[20] * df * df + p[21] * dfa + p[29] * dfa * dfa;
    double f1 = 1.0 + (p[47] * dfa + p[19] * df + p[20] * df * df) * swc[1];
    double f2 = 1.0 + (p[49] * dfa + p[19] * df + p[20] * df * df) * swc[1];
    /* time independent; symmetrical and asymmetrical annual and semiannual */
    t[1] = (p[1] * P[0][2] + p[2] * P[0][4] + p[22] * P[0][6]) + (p[14] * P[0][2]) * dfa * swc[1] + p[26] * P[0][1];
    t[2] = p[18] * c.cd32;
    t[3] = (p[15] + p[16] * P[0][2]) * c.cd18;
    t[4] = f1 * (p[9] * P[0][1] + p[10] * P[0][3]) * c.cd14;
    t[5] = p[37] * P[0][1] * c.cd39;
    globe7_tides(m, p, c.cd14, f2, t);
    globe7_magnetic(m, p, in, c.cd14, t);
    globe7_longitude(m, p, in, c.cd14, t);
    double tinf = p[30];   /* parameters 82, 89, 99, 139-149 are not used */
    for (int i = 0; i < 14; i++)
        tinf += fabs(m->sw[i + 1]) * t[i];
    return tinf;
}

/* GLOB7S: the version of GLOBE7 for the lower atmosphere (temperature nodes). Uses the F10.7 and
 * Ap functions (dfa, apdf, apt) of the latest GLOBE7 call, as the reference does. */
static double glob7s(const msis_t *m, const double *p, const chl_msis_input_t *in)
{
    const double (*P)[9] = (const double (*)[9])m->plg;
    const double *sw = m->sw, *swc = m->swc;
    double t[14] = {0};
    double doy = in->doy, lon = in->lon_deg;
    season_t c = seasons(p, doy);
    t[0] = p[21] * m->dfa;
    t[1] = p[1] * P[0][2] + p[2] * P[0][4] + p[22] * P[0][6] + p[26] * P[0][1] + p[14] * P[0][3] + p[59] * P[0][5];
    t[2] = (p[18] + p[47] * P[0][2] + p[29] * P[0][4]) * c.cd32;
    t[3] = (p[15] + p[16] * P[0][2] + p[30] * P[0][4]) * c.cd18;
    t[4] = (p[9] * P[0][1] + p[10] * P[0][3] + p[20] * P[0][5]) * c.cd14;
    t[5] = (p[37] * P[0][1]) * c.cd39;
    if (sw[7]) {
        double t71 = p[11] * P[1][2] * c.cd14 * swc[5], t72 = p[12] * P[1][2] * c.cd14 * swc[5];
        t[6] = (p[3] * P[1][1] + p[4] * P[1][3] + t71) * m->ctloc + (p[6] * P[1][1] + p[7] * P[1][3] + t72) * m->stloc;
    }
    if (sw[8]) {
        double t81 = (p[23] * P[2][3] + p[35] * P[2][5]) * c.cd14 * swc[5];
        double t82 = (p[33] * P[2][3] + p[36] * P[2][5]) * c.cd14 * swc[5];
        t[7] = (p[5] * P[2][2] + p[41] * P[2][4] + t81) * m->c2tloc + (p[8] * P[2][2] + p[42] * P[2][4] + t82) * m->s2tloc;
    }
    if (sw[14])
        t[13] = p[39] * P[3][3] * m->s3tloc + p[40] * P[3][3] * m->c3tloc;
    if (sw[9] == 1.0)
        t[8] = m->apdf * (p[32] + p[45] * P[0][2] * swc[2]);
    else if (sw[9] == -1.0)
        t[8] = p[50] * m->apt + p[96] * P[0][2] * m->apt * swc[2];
    if (sw[10] != 0.0 && sw[11] != 0.0 && lon > -1000.0) {
        t[10] = (1.0 + P[0][1] * (p[80] * swc[5] * cos(DR * (doy - p[81])) + p[85] * swc[6] * cos(2.0 * DR * (doy - p[86])))
                 + p[83] * swc[3] * cos(DR * (doy - p[84])) + p[87] * swc[4] * cos(2.0 * DR * (doy - p[88])))
                * ((p[64] * P[1][2] + p[65] * P[1][4] + p[66] * P[1][6] + p[74] * P[1][1] + p[75] * P[1][3] + p[76] * P[1][5])
                       * m->clong
                   + (p[90] * P[1][2] + p[91] * P[1][4] + p[92] * P[1][6] + p[77] * P[1][1] + p[78] * P[1][3] + p[79] * P[1][5])
                         * m->slong);
    }
    double tt = 0.0;
    for (int i = 0; i < 14; i++)
        tt += fabs(sw[i + 1]) * t[i];
    return tt;
}

/* ------------------------------------------------------------------ GTS7: the thermosphere (z > 72.5 km) */

#define PD(s) (chl_msis_pd[s])   /* parameter sets: 0 He, 1 O, 2 N2, 3 TLB, 4 O2, 5 Ar, 6 H, 7 N, 8 hot O */
#define PDM chl_msis_pdm
#define PDL chl_msis_pdl

static const double ALPHA[9] = {-0.38, 0.0, 0.0, 0.0, 0.17, 0.0, -0.38, 0.0, 0.0};  /* thermal diffusion */
static const double ALTL[8] = {200.0, 300.0, 160.0, 250.0, 240.0, 450.0, 320.0, 450.0}; /* mixing tops */

/* What every species of GTS7 shares: the temperature profile, the altitude, and the N2 mixed
 * density b28 at zlb (the reference for the others' ground mixing ratios). */
typedef struct {
    bates_t bt;
    double z, xmm, zhm28, b28;
    double fa;   /* F10.7A factor of the O and O2 corrections */
} thermo_t;

/* Diffusive density of species k (PDM row k, parameter set ip) at zlb, with its G(L) variation. */
static double lower_boundary_density(msis_t *m, const chl_msis_input_t *in, int k, int ip)
{
    double g = m->sw[21] * globe7(m, PD(ip), in);
    return PDM[k][0] * exp(g) * PD(ip)[0];
}

/* Turbopause: combines the diffusive density d (mass xm) with the fully mixed profile that starts
 * at zh; returns the net density and, in *b, the mixed density at zlb. */
static double mixed(msis_t *m, const thermo_t *th, double d, double db, double xm, double alpha, double zh,
                    double *b)
{
    double tz;
    *b = densu(m, &th->bt, zh, db, xm - th->xmm, alpha - 1.0, &tz);
    double dm = densu(m, &th->bt, th->z, *b, th->xmm, 0.0, &tz);
    return dnet(d, dm, th->zhm28, th->xmm, xm);
}

/* TINF, TLB and the gradient S of the Bates profile (variations not important below za for TINF,
 * below zn1[4] for the gradient). */
static bates_t bates_profile(msis_t *m, const chl_msis_input_t *in, double alt)
{
    const double *ptm = chl_msis_ptm, *sw = m->sw;
    double tinf = ptm[0] * chl_msis_pt[0] * (alt > m->zn1[0] ? 1.0 + sw[16] * globe7(m, chl_msis_pt, in) : 1.0);
    double g0v = ptm[3] * chl_msis_ps[0] * (alt > m->zn1[4] ? 1.0 + sw[19] * globe7(m, chl_msis_ps, in) : 1.0);
    double tlb = ptm[1] * (1.0 + sw[17] * globe7(m, PD(3), in)) * PD(3)[0];
    bates_t b = {tinf, tlb, ptm[5], g0v / (tinf - tlb)};
    return b;
}

/* TN1 node temperatures and the lower gradient: their variations matter for density below 300 km. */
static void tn1_nodes(msis_t *m, const chl_msis_input_t *in, double alt)
{
    const double *ptm = chl_msis_ptm;
    double v = alt < 300.0 ? 1.0 : 0.0;
    double sw18 = m->sw[18], sw20 = m->sw[20];
    m->tn1[1] = ptm[6] * chl_msis_ptl[0][0] / (1.0 - (v ? sw18 * glob7s(m, chl_msis_ptl[0], in) : 0.0));
    m->tn1[2] = ptm[2] * chl_msis_ptl[1][0] / (1.0 - (v ? sw18 * glob7s(m, chl_msis_ptl[1], in) : 0.0));
    m->tn1[3] = ptm[7] * chl_msis_ptl[2][0] / (1.0 - (v ? sw18 * glob7s(m, chl_msis_ptl[2], in) : 0.0));
    m->tn1[4] = ptm[4] * chl_msis_ptl[3][0] / (1.0 - (v ? sw18 * sw20 * glob7s(m, chl_msis_ptl[3], in) : 0.0));
    double ref = ptm[4] * chl_msis_ptl[3][0];
    m->tn1_valid = 0;   /* new nodes: the cached TN1 spline is stale */
    m->tgn1[1] = ptm[8] * chl_msis_pma[8][0] * (1.0 + (v ? sw18 * sw20 * glob7s(m, chl_msis_pma[8], in) : 0.0))
                 * m->tn1[4] * m->tn1[4] / (ref * ref);
}

/* N2: diffusive, mixed below the turbopause (height varying with latitude and season). Sets b28
 * and the mixed N2 density m->dm28 (GTD7 continues it below 72.5 km). */
static double species_n2(msis_t *m, const chl_msis_input_t *in, thermo_t *th)
{
    double tz, db28 = lower_boundary_density(m, in, 2, 2);
    double zhf = PDL[1][24] * (1.0 + m->sw[5] * PDL[0][24] * sin(DGTR * in->lat_deg)
                                         * cos(DR * (in->doy - chl_msis_pt[13])));
    double d = densu(m, &th->bt, th->z, db28, 28.0, ALPHA[2], &tz);
    th->b28 = densu(m, &th->bt, PDM[2][2] * zhf, db28, 28.0 - th->xmm, ALPHA[2] - 1.0, &tz);
    m->dm28 = densu(m, &th->bt, th->z, th->b28, th->xmm, ALPHA[2], &tz);   /* always (the reference
                                              only where it mixes, keeping a stale value elsewhere) */
    if (m->sw[15] && th->z <= ALTL[2]) d = dnet(d, m->dm28, th->zhm28, th->xmm, 28.0);
    return d;
}

static double species_he(msis_t *m, const chl_msis_input_t *in, const thermo_t *th)
{
    double tz, b, db04 = lower_boundary_density(m, in, 0, 0);
    double d = densu(m, &th->bt, th->z, db04, 4.0, ALPHA[0], &tz);
    if (!(m->sw[15] && th->z < ALTL[0])) return d;
    d = mixed(m, th, d, db04, 4.0, ALPHA[0], PDM[0][2], &b);
    return d * ccor(th->z, log(th->b28 * PDM[0][1] / b), PDM[0][5] * PDL[1][1], PDM[0][4] * PDL[1][0]);
}

/* O: mixing-ratio and chemistry corrections. */
static double species_o(msis_t *m, const chl_msis_input_t *in, const thermo_t *th)
{
    double tz, b, z = th->z, db16 = lower_boundary_density(m, in, 1, 1);
    double d = densu(m, &th->bt, z, db16, 16.0, ALPHA[1], &tz);
    if (!(m->sw[15] && z <= ALTL[1])) return d;
    d = mixed(m, th, d, db16, 16.0, ALPHA[1], PDM[1][2], &b);
    d *= ccor2(z, PDM[1][1] * PDL[1][16] * th->fa, PDM[1][5] * PDL[1][3], PDM[1][4] * PDL[1][2], PDM[1][5] * PDL[1][4]);
    return d * ccor(z, PDM[1][3] * PDL[1][14], PDM[1][7] * PDL[1][13], PDM[1][6] * PDL[1][12]);
}

/* O2: also a general departure from diffusive equilibrium above zlb. */
static double species_o2(msis_t *m, const chl_msis_input_t *in, const thermo_t *th)
{
    double tz, b, z = th->z, db32 = lower_boundary_density(m, in, 3, 4);
    double d = densu(m, &th->bt, z, db32, 32.0, ALPHA[3], &tz);
    if (!m->sw[15]) return d;
    if (z <= ALTL[3]) {
        d = mixed(m, th, d, db32, 32.0, ALPHA[3], PDM[3][2], &b);
        d *= ccor(z, log(th->b28 * PDM[3][1] / b), PDM[3][5] * PDL[1][7], PDM[3][4] * PDL[1][6]);
    }
    return d * ccor2(z, PDM[3][3] * PDL[1][23] * th->fa, PDM[3][7] * PDL[1][22], PDM[3][6] * PDL[1][21],
                     PDM[3][7] * PDL[0][22]);
}

static double species_ar(msis_t *m, const chl_msis_input_t *in, const thermo_t *th)
{
    double tz, b, db40 = lower_boundary_density(m, in, 4, 5);
    double d = densu(m, &th->bt, th->z, db40, 40.0, ALPHA[4], &tz);
    if (!(m->sw[15] && th->z <= ALTL[4])) return d;
    d = mixed(m, th, d, db40, 40.0, ALPHA[4], PDM[4][2], &b);
    return d * ccor(th->z, log(th->b28 * PDM[4][1] / b), PDM[4][5] * PDL[1][9], PDM[4][4] * PDL[1][8]);
}

static double species_h(msis_t *m, const chl_msis_input_t *in, const thermo_t *th)
{
    double tz, b, z = th->z, db01 = lower_boundary_density(m, in, 5, 6);
    double d = densu(m, &th->bt, z, db01, 1.0, ALPHA[6], &tz);
    if (!(m->sw[15] && z <= ALTL[6])) return d;
    d = mixed(m, th, d, db01, 1.0, ALPHA[6], PDM[5][2], &b);
    d *= ccor(z, log(th->b28 * PDM[5][1] * fabs(PDL[1][17]) / b), PDM[5][5] * PDL[1][11], PDM[5][4] * PDL[1][10]);
    return d * ccor(z, PDM[5][3] * PDL[1][20], PDM[5][7] * PDL[1][19], PDM[5][6] * PDL[1][18]);
}

static double species_n(msis_t *m, const chl_msis_input_t *in, const thermo_t *th)
{
    double tz, b, z = th->z, db14 = lower_boundary_density(m, in, 6, 7);
    double d = densu(m, &th->bt, z, db14, 14.0, ALPHA[7], &tz);
    if (!(m->sw[15] && z <= ALTL[7])) return d;
    d = mixed(m, th, d, db14, 14.0, ALPHA[7], PDM[6][2], &b);
    d *= ccor(z, log(th->b28 * PDM[6][1] * fabs(PDL[0][2]) / b), PDM[6][5] * PDL[0][1], PDM[6][4] * PDL[0][0]);
    return d * ccor(z, PDM[6][3] * PDL[0][5], PDM[6][7] * PDL[0][4], PDM[6][6] * PDL[0][3]);
}

/* Anomalous (hot) O: a Bates profile at its own temperature tho, then an exponential tail. */
static double species_hot_o(msis_t *m, const chl_msis_input_t *in, const thermo_t *th)
{
    double tz, db16h = lower_boundary_density(m, in, 7, 8);
    double tho = PDM[7][9] * PDL[0][6];
    bates_t bth = {tho, tho, th->bt.zlb, th->bt.s};
    double dd = densu(m, &bth, th->z, db16h, 16.0, ALPHA[8], &tz);
    double zsht = PDM[7][5], zmho = PDM[7][4], zsho = scalh(m, zmho, 16.0, tho);
    return dd * exp(-zsht / zsho * (exp(-(th->z - zmho) / zsht) - 1.0));
}

/* GTS7 for alt >= 72.5 km: densities (CGS: cm^-3, and g/cm^3 in d[5] without hot O), temperatures.
 * The species are evaluated in the reference's order (GLOB7S reads the last GLOBE7's Ap functions). */
static void gts7(msis_t *m, const chl_msis_input_t *in, double alt, chl_msis_output_t *out)
{
    const double zn1[5] = {PDL[1][15], 110.0, 100.0, 90.0, 72.5};
    double *d = out->d, tz;
    memcpy(m->zn1, zn1, sizeof zn1);
    thermo_t th = {bates_profile(m, in, alt), alt, PDM[2][4], PDM[2][3] * PDL[1][5], 0.0,
                   1.0 + m->sw[1] * PDL[0][23] * (in->f107a - 150.0)};
    tn1_nodes(m, in, alt);
    d[2] = species_n2(m, in, &th);
    d[0] = species_he(m, in, &th);
    d[1] = species_o(m, in, &th);
    d[3] = species_o2(m, in, &th);
    d[4] = species_ar(m, in, &th);
    d[6] = species_h(m, in, &th);
    d[7] = species_n(m, in, &th);
    d[8] = species_hot_o(m, in, &th);
    d[5] = 1.66e-24 * (4.0 * d[0] + 16.0 * d[1] + 28.0 * d[2] + 32.0 * d[3] + 40.0 * d[4] + d[6] + 14.0 * d[7]);
    out->t[0] = th.bt.tinf;
    out->t[1] = densu(m, &th.bt, fabs(alt), 1.0, 0.0, 0.0, &tz);
}

/* ------------------------------------------------------------------ GTD7 */

/* Lower mesosphere/upper stratosphere (TN2) and, below zn3[0], troposphere/stratosphere (TN3)
 * nodes: inverse temperatures linear in the spherical-harmonic expansion. */
static void lower_nodes(msis_t *m, const chl_msis_input_t *in, double alt)
{
    const double (*pma)[100] = chl_msis_pma, *pav = chl_msis_pavgm;
    double sw20 = m->sw[20], sw22 = m->sw[22];
    m->tgn2[0] = m->tgn1[1];
    m->tn2[0] = m->tn1[4];
    m->tn2[1] = pma[0][0] * pav[0] / (1.0 - sw20 * glob7s(m, pma[0], in));
    m->tn2[2] = pma[1][0] * pav[1] / (1.0 - sw20 * glob7s(m, pma[1], in));
    m->tn2[3] = pma[2][0] * pav[2] / (1.0 - sw20 * sw22 * glob7s(m, pma[2], in));
    double r2 = pma[2][0] * pav[2];
    m->tgn2[1] = pav[8] * pma[9][0] * (1.0 + sw20 * sw22 * glob7s(m, pma[9], in)) * m->tn2[3] * m->tn2[3] / (r2 * r2);
    m->tn3[0] = m->tn2[3];
    if (alt > ZN3[0]) return;   /* the reference uses "<"; at exactly zn3[0] the nodes do not matter */
    m->tgn3[0] = m->tgn2[1];
    for (int k = 1; k <= 4; k++)
        m->tn3[k] = pma[k + 2][0] * pav[k + 2] / (1.0 - sw22 * glob7s(m, pma[k + 2], in));
    double r6 = pma[6][0] * pav[6];
    m->tgn3[1] = pma[7][0] * pav[7] * (1.0 + sw22 * glob7s(m, pma[7], in)) * m->tn3[4] * m->tn3[4] / (r6 * r6);
}

/* Below zn2[0]: N2 from the mixed profile, the others in proportion, blending linearly into
 * GTS7's values between zmix and zn2[0]. */
static void gtd7_lower(msis_t *m, const chl_msis_input_t *in, const chl_msis_output_t *s, chl_msis_output_t *out)
{
    const double (*pdm)[10] = PDM;
    const double zmix = 62.5, alt = in->alt_km;
    double *d = out->d, tz = 0.0;
    lower_nodes(m, in, alt);
    double dmc = alt > zmix ? 1.0 - (ZN2[0] - alt) / (ZN2[0] - zmix) : 0.0;
    double dz28 = s->d[2];
    double dmr = s->d[2] / m->dm28 - 1.0;
    d[2] = densm(m, alt, m->dm28, pdm[2][4], &tz) * (1.0 + dmr * dmc);
    dmr = s->d[0] / (dz28 * pdm[0][1]) - 1.0;
    d[0] = d[2] * pdm[0][1] * (1.0 + dmr * dmc);
    dmr = s->d[3] / (dz28 * pdm[3][1]) - 1.0;
    d[3] = d[2] * pdm[3][1] * (1.0 + dmr * dmc);
    dmr = s->d[4] / (dz28 * pdm[4][1]) - 1.0;
    d[4] = d[2] * pdm[4][1] * (1.0 + dmr * dmc);
    d[1] = d[6] = d[7] = d[8] = 0.0;   /* no O, H, N, hot O below 72.5 km */
    d[5] = 1.66e-24 * (4.0 * d[0] + 16.0 * d[1] + 28.0 * d[2] + 32.0 * d[3] + 40.0 * d[4] + d[6] + 14.0 * d[7]);
    out->t[0] = s->t[0];
    densm(m, alt, 1.0, 0.0, &tz);
    out->t[1] = tz;
}

/* CGS (cm^-3, g/cm^3) to SI (m^-3, kg/m^3). */
static void to_si(chl_msis_output_t *out)
{
    for (int i = 0; i < 9; i++)
        out->d[i] *= (i == 5) ? 1.0e3 : 1.0e6;
}

static void gtd7_cgs(const chl_msis_input_t *in, const chl_msis_flags_t *f, chl_msis_output_t *out)
{
    msis_t m;
    memset(&m, 0, sizeof m);
    tselec(&m, f);
    glatf(m.sw[2] == 0.0 ? 45.0 : in->lat_deg, &m.gsurf, &m.re);   /* latitude variation of gravity */
    lpoly(&m, in->lat_deg, in->lst_h);
    longitude_harmonics(&m, in->lon_deg);
    chl_msis_output_t s;
    gts7(&m, in, in->alt_km > ZN2[0] ? in->alt_km : ZN2[0], &s);
    if (in->alt_km >= ZN2[0]) {
        *out = s;
        return;
    }
    gtd7_lower(&m, in, &s, out);
}

void chl_msis_flags_default(chl_msis_flags_t *f, int ap_array)
{
    for (int i = 0; i < CHL_MSIS_NSW; i++)
        f->switches[i] = 1;
    f->switches[9] = ap_array ? -1 : 1;
}

void chl_msis_gtd7(const chl_msis_input_t *in, const chl_msis_flags_t *f, chl_msis_output_t *out)
{
    gtd7_cgs(in, f, out);
    to_si(out);
}

void chl_msis_gtd7d(const chl_msis_input_t *in, const chl_msis_flags_t *f, chl_msis_output_t *out)
{
    gtd7_cgs(in, f, out);
    const double *d = out->d;
    out->d[5] = 1.66e-24 * (4.0 * d[0] + 16.0 * d[1] + 28.0 * d[2] + 32.0 * d[3] + 40.0 * d[4] + d[6] + 14.0 * d[7]
                            + 16.0 * d[8]);
    to_si(out);
}
