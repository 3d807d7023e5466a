/* SGP4 (near-earth) and the driver of SDP4 (sgp4_deep.c): initialisation from mean elements and
 * propagation, after Hoots and Roehrich, Spacetrack Report #3 (1980) and Vallado, Crawford, Hujsak
 * and Kelso, AIAA 2006-6753. WGS-72 constants. Symbols follow the published code.
 *
 * Speed: everything that depends only on the epoch elements is computed in chl_sgp4_init() (the
 * drag and gravity coefficients, (xke/no)^(2/3), the sine and cosine of the epoch inclination), so a
 * near-earth call costs the unavoidable trigonometry of the Kepler solution and the orientation. */
#include "chl/sgp4.h"

#include <math.h>
#include <string.h>

#include "sgp4_deep.h"

#define RE CHL_SGP4_RE_KM
#define DEG2RAD (SGP4_PI / 180.0)
#define XPDOTP (1440.0 / (2.0 * SGP4_PI)) /* rev/day per rad/min */
#define TEMP4 1.5e-12                     /* divisor guard for 180 deg inclination */

double chl_sgp4_xke(void)
{
    return 60.0 / sqrt(RE * RE * RE / CHL_SGP4_MU_KM3S2);
}

/* Greenwich sidereal time at epoch (rad, 0..2 pi).
 * 'a': the AFSPC formula counted from 1970 January 0 h (Vallado 2006, initl).
 * 'i': the IAU-82 GMST polynomial (Vallado's gstime) evaluated on the one-double Julian date, UTC taken
 *      for UT1. This is the polynomial of ERFA's eraGmst82, but eraGmst82 keeps the two-part date
 *      precision, and that few-1e-9 rad difference moves resonant orbits by up to 7e-8 km against the
 *      reference output; SGP4 defines gsto this way, so it is evaluated exactly this way here. */
static double epoch_sidereal_time(double epoch1950, char opsmode)
{
    double gst;
    if (opsmode == 'a') {
        double ts70 = epoch1950 - 7305.0;
        double ds70 = floor(ts70 + 1.0e-8);
        double tfrac = ts70 - ds70;
        const double c1 = 1.72027916940703639e-2, thgr70 = 1.7321343856509374;
        const double fk5r = 5.07551419432269442e-15, c1p2p = c1 + SGP4_TWOPI;
        gst = fmod(thgr70 + c1 * ds70 + c1p2p * tfrac + ts70 * ts70 * fk5r, SGP4_TWOPI);
    } else {
        double tut1 = ((epoch1950 + 2433281.5) - 2451545.0) / 36525.0;
        double sec = -6.2e-6 * tut1 * tut1 * tut1 + 0.093104 * tut1 * tut1 +
                     (876600.0 * 3600 + 8640184.812866) * tut1 + 67310.54841;
        gst = fmod(sec * DEG2RAD / 240.0, SGP4_TWOPI); /* 360 deg / 86400 s = 1/240 deg per s */
    }
    return gst < 0.0 ? gst + SGP4_TWOPI : gst;
}

/* initl: recover the original (un-Kozai'd) mean motion and the epoch auxiliaries. */
typedef struct {
    double eccsq, omeosq, rteosq, cosio, cosio2, sinio, ao, con42, con41, posq, rp;
} epoch_aux_t;

static void unkozai(chl_sgp4_t *s, epoch_aux_t *x)
{
    double xke = chl_sgp4_xke();
    x->eccsq = s->ecco * s->ecco;
    x->omeosq = 1.0 - x->eccsq;
    x->rteosq = sqrt(x->omeosq);
    x->cosio = cos(s->inclo);
    x->cosio2 = x->cosio * x->cosio;
    double ak = pow(xke / s->no_kozai, SGP4_X2O3);
    double d1 = 0.75 * SGP4_J2 * (3.0 * x->cosio2 - 1.0) / (x->rteosq * x->omeosq);
    double del = d1 / (ak * ak);
    double adel = ak * (1.0 - del * del - del * (1.0 / 3.0 + 134.0 * del * del / 81.0));
    del = d1 / (adel * adel);
    s->no_unkozai = s->no_kozai / (1.0 + del);
    x->ao = pow(xke / s->no_unkozai, SGP4_X2O3);
    x->sinio = sin(s->inclo);
    double po = x->ao * x->omeosq;
    x->con42 = 1.0 - 5.0 * x->cosio2;
    x->con41 = -x->con42 - x->cosio2 - x->cosio2;
    x->posq = po * po;
    x->rp = x->ao * (1.0 - s->ecco);
}

/* Atmospheric drag coefficients C1..C5 (with the 156 km / 98 km adjustments of s and q0). Returns
 * tsi = 1/(a0 - s) and writes s (in earth radii + 1) to *sfour_out, for the higher-order terms. */
static double drag_coefficients(chl_sgp4_t *s, const epoch_aux_t *x, double *sfour_out)
{
    double ss = 78.0 / RE + 1.0;
    double qzms2ttemp = (120.0 - 78.0) / RE;
    double qzms24 = qzms2ttemp * qzms2ttemp * qzms2ttemp * qzms2ttemp;
    double sfour = ss;
    double perige = (x->rp - 1.0) * RE;
    if (perige < 156.0) {
        sfour = perige - 78.0;
        if (perige < 98.0)
            sfour = 20.0;
        double q = (120.0 - sfour) / RE;
        qzms24 = q * q * q * q;
        sfour = sfour / RE + 1.0;
    }
    double ao = x->ao, ecco = s->ecco;
    double tsi = 1.0 / (ao - sfour);
    s->eta = ao * ecco * tsi;
    double etasq = s->eta * s->eta;
    double eeta = ecco * s->eta;
    double psisq = fabs(1.0 - etasq);
    double coef = qzms24 * pow(tsi, 4.0);
    double coef1 = coef / pow(psisq, 3.5);
    double cc2 = coef1 * s->no_unkozai *
                 (ao * (1.0 + 1.5 * etasq + eeta * (4.0 + etasq)) +
                  0.375 * SGP4_J2 * tsi / psisq * x->con41 * (8.0 + 3.0 * etasq * (8.0 + etasq)));
    s->cc1 = s->bstar * cc2;
    double cc3 = 0.0;
    if (ecco > 1.0e-4)
        cc3 = -2.0 * coef * tsi * SGP4_J3OJ2 * s->no_unkozai * x->sinio / ecco;
    s->x1mth2 = 1.0 - x->cosio2;
    s->cc4 = 2.0 * s->no_unkozai * coef1 * ao * x->omeosq *
             (s->eta * (2.0 + 0.5 * etasq) + ecco * (0.5 + 2.0 * etasq) -
              SGP4_J2 * tsi / (ao * psisq) *
                  (-3.0 * x->con41 * (1.0 - 2.0 * eeta + etasq * (1.5 - 0.5 * eeta)) +
                   0.75 * s->x1mth2 * (2.0 * etasq - eeta * (1.0 + etasq)) * cos(2.0 * s->argpo)));
    s->cc5 = 2.0 * coef1 * ao * x->omeosq * (1.0 + 2.75 * (etasq + eeta) + eeta * etasq);
    s->omgcof = s->bstar * cc3 * cos(s->argpo);
    s->xmcof = 0.0;
    if (ecco > 1.0e-4)
        s->xmcof = -SGP4_X2O3 * coef * s->bstar / eeta;
    s->t2cof = 1.5 * s->cc1;
    double delmotemp = 1.0 + s->eta * cos(s->mo);
    s->delmo = delmotemp * delmotemp * delmotemp;
    s->sinmao = sin(s->mo);
    *sfour_out = sfour;
    return tsi;
}

/* Secular rates of M, argument of perigee and node from J2 and J4 (and the J3 long-period terms). */
static void gravity_rates(chl_sgp4_t *s, const epoch_aux_t *x)
{
    double pinvsq = 1.0 / x->posq;
    double cosio2 = x->cosio2, cosio4 = cosio2 * cosio2;
    double temp1 = 1.5 * SGP4_J2 * pinvsq * s->no_unkozai;
    double temp2 = 0.5 * temp1 * SGP4_J2 * pinvsq;
    double temp3 = -0.46875 * SGP4_J4 * pinvsq * pinvsq * s->no_unkozai;
    s->mdot = s->no_unkozai + 0.5 * temp1 * x->rteosq * x->con41 +
              0.0625 * temp2 * x->rteosq * (13.0 - 78.0 * cosio2 + 137.0 * cosio4);
    s->argpdot = -0.5 * temp1 * x->con42 + 0.0625 * temp2 * (7.0 - 114.0 * cosio2 + 395.0 * cosio4) +
                 temp3 * (3.0 - 36.0 * cosio2 + 49.0 * cosio4);
    double xhdot1 = -temp1 * x->cosio;
    s->nodedot = xhdot1 + (0.5 * temp2 * (4.0 - 19.0 * cosio2) + 2.0 * temp3 * (3.0 - 7.0 * cosio2)) * x->cosio;
    s->nodecf = 3.5 * x->omeosq * xhdot1 * s->cc1;
    if (fabs(x->cosio + 1.0) > TEMP4)
        s->xlcof = -0.25 * SGP4_J3OJ2 * x->sinio * (3.0 + 5.0 * x->cosio) / (1.0 + x->cosio);
    else
        s->xlcof = -0.25 * SGP4_J3OJ2 * x->sinio * (3.0 + 5.0 * x->cosio) / TEMP4;
    s->aycof = -0.5 * SGP4_J3OJ2 * x->sinio;
    s->x7thm1 = 7.0 * cosio2 - 1.0;
}

/* Higher-order drag terms D2..D4 (full drag model only). */
static void drag_higher_order(chl_sgp4_t *s, double ao, double tsi, double sfour)
{
    double cc1sq = s->cc1 * s->cc1;
    s->d2 = 4.0 * ao * tsi * cc1sq;
    double temp = s->d2 * tsi * s->cc1 / 3.0;
    s->d3 = (17.0 * ao + sfour) * temp;
    s->d4 = 0.5 * temp * ao * tsi * (221.0 * ao + 31.0 * sfour) * s->cc1;
    s->t3cof = s->d2 + 2.0 * cc1sq;
    s->t4cof = 0.25 * (3.0 * s->d3 + s->cc1 * (12.0 * s->d2 + 10.0 * cc1sq));
    s->t5cof = 0.2 * (3.0 * s->d4 + 12.0 * s->cc1 * s->d3 + 6.0 * s->d2 * s->d2 +
                      15.0 * cc1sq * (2.0 * s->d2 + cc1sq));
}

int chl_sgp4_init_elements(chl_sgp4_t *s, chl_jd_t epoch_utc, double bstar, double ecco, double argpo,
                           double inclo, double mo, double no_kozai, double nodeo, char opsmode)
{
    if (s == NULL || (opsmode != 'a' && opsmode != 'i'))
        return CHL_E_ARG;
    memset(s, 0, sizeof *s);
    s->opsmode = opsmode;
    s->epoch_utc = epoch_utc;
    s->bstar = bstar;
    s->ecco = ecco;
    s->argpo = argpo;
    s->inclo = inclo;
    s->mo = mo;
    s->no_kozai = no_kozai;
    s->nodeo = nodeo;
    /* days since 1949 December 31 0 h, summed as Vallado's twoline2rv does */
    double epoch1950 = (epoch_utc.jd1 + epoch_utc.jd2) - 2433281.5;

    epoch_aux_t x;
    unkozai(s, &x);
    s->ao = x.ao;
    s->sinio = x.sinio;
    s->cosio = x.cosio;
    s->con41 = x.con41;
    s->a_er = pow(s->no_unkozai / chl_sgp4_xke(), -SGP4_X2O3);
    s->alta_er = s->a_er * (1.0 + ecco) - 1.0;
    s->altp_er = s->a_er * (1.0 - ecco) - 1.0;
    s->ds.gsto = epoch_sidereal_time(epoch1950, opsmode);

    if ((x.omeosq >= 0.0) || (s->no_unkozai >= 0.0)) {
        s->isimp = (x.rp < (220.0 / RE + 1.0));
        double sfour;
        double tsi = drag_coefficients(s, &x, &sfour);
        gravity_rates(s, &x);
        if ((SGP4_TWOPI / s->no_unkozai) >= 225.0) {
            s->deep = 1;
            s->isimp = 1;
            sgp4_deep_epoch_t ep = {epoch1950, ecco, x.eccsq, inclo, argpo, nodeo, mo, s->no_unkozai,
                                    s->mdot, s->nodedot, s->argpdot + s->nodedot};
            chl_sgp4_deep_init(&s->ds, &ep);
        }
        if (!s->isimp)
            drag_higher_order(s, x.ao, tsi, sfour);
    }
    double r[3], v[3];
    s->init_error = chl_sgp4(s, 0.0, r, v);
    return s->init_error;
}

int chl_sgp4_init(chl_sgp4_t *s, const chl_tle_t *tle, char opsmode)
{
    if (s == NULL || tle == NULL)
        return CHL_E_ARG;
    return chl_sgp4_init_elements(s, tle->epoch_utc, tle->bstar, tle->ecc, tle->argp_deg * DEG2RAD,
                                  tle->incl_deg * DEG2RAD, tle->mean_anomaly_deg * DEG2RAD,
                                  tle->mean_motion_revday / XPDOTP, tle->raan_deg * DEG2RAD, opsmode);
}

/* Mean elements at t after the secular gravity, drag and (deep-space) lunar-solar and resonance terms. */
typedef struct {
    double am, em, inclm, nodem, argpm, mm, nm;
} mean_elements_t;

static int secular_update(chl_sgp4_t *s, double t, mean_elements_t *m)
{
    double xmdf = s->mo + s->mdot * t;
    double argpdf = s->argpo + s->argpdot * t;
    double nodedf = s->nodeo + s->nodedot * t;
    double argpm = argpdf, mm = xmdf;
    double t2 = t * t;
    double nodem = nodedf + s->nodecf * t2;
    double tempa = 1.0 - s->cc1 * t;
    double tempe = s->bstar * s->cc4 * t;
    double templ = s->t2cof * t2;
    if (!s->isimp) {
        double delomg = s->omgcof * t;
        double delmtemp = 1.0 + s->eta * cos(xmdf);
        double delm = s->xmcof * (delmtemp * delmtemp * delmtemp - s->delmo);
        double temp = delomg + delm;
        mm = xmdf + temp;
        argpm = argpdf - temp;
        double t3 = t2 * t, t4 = t3 * t;
        tempa = tempa - s->d2 * t2 - s->d3 * t3 - s->d4 * t4;
        tempe = tempe + s->bstar * s->cc5 * (sin(mm) - s->sinmao);
        templ = templ + s->t3cof * t3 + t4 * (s->t4cof + t * s->t5cof);
    }
    double nm = s->no_unkozai, em = s->ecco, inclm = s->inclo;
    double am0 = s->ao; /* (xke / nm)^(2/3), exact while nm is the epoch mean motion */
    if (s->deep) {
        chl_sgp4_deep_secular(&s->ds, t, s->argpo, s->argpdot, s->no_unkozai, &em, &argpm, &inclm, &mm,
                              &nodem, &nm);
        if (nm <= 0.0)
            return CHL_SGP4_E_MEAN_MOTION;
        am0 = pow(chl_sgp4_xke() / nm, SGP4_X2O3);
    } else if (nm <= 0.0) {
        return CHL_SGP4_E_MEAN_MOTION;
    }
    double am = am0 * tempa * tempa;
    nm = chl_sgp4_xke() / (am * sqrt(am));
    em = em - tempe;
    if ((em >= 1.0) || (em < -0.001))
        return CHL_SGP4_E_MEAN_ECC;
    if (em < 1.0e-6)
        em = 1.0e-6; /* avoids a division by zero */
    mm = mm + s->no_unkozai * templ;
    double xlm = mm + argpm + nodem;
    m->nodem = fmod(nodem, SGP4_TWOPI);
    m->argpm = fmod(argpm, SGP4_TWOPI);
    xlm = fmod(xlm, SGP4_TWOPI);
    m->mm = fmod(xlm - m->argpm - m->nodem, SGP4_TWOPI);
    m->am = am;
    m->em = em;
    m->inclm = inclm;
    m->nm = nm;
    return 0;
}

/* Osculating-ready elements after the long-period periodics, with the inclination-dependent
 * coefficients they need (epoch values for SGP4; re-evaluated at the perturbed inclination for SDP4). */
typedef struct {
    double ep, xincp, nodep, argpp, mp, sinip, cosip;
    double aycof, xlcof, con41, x1mth2, x7thm1;
} periodic_elements_t;

static int long_periodics(const chl_sgp4_t *s, double t, const mean_elements_t *m, periodic_elements_t *p)
{
    p->ep = m->em;
    p->xincp = m->inclm;
    p->nodep = m->nodem;
    p->argpp = m->argpm;
    p->mp = m->mm;
    if (!s->deep) {
        p->sinip = s->sinio;
        p->cosip = s->cosio;
        p->aycof = s->aycof;
        p->xlcof = s->xlcof;
        p->con41 = s->con41;
        p->x1mth2 = s->x1mth2;
        p->x7thm1 = s->x7thm1;
        return 0;
    }
    chl_sgp4_deep_periodics(&s->ds, t, s->opsmode, &p->ep, &p->xincp, &p->nodep, &p->argpp, &p->mp);
    if (p->xincp < 0.0) {
        p->xincp = -p->xincp;
        p->nodep = p->nodep + SGP4_PI;
        p->argpp = p->argpp - SGP4_PI;
    }
    if ((p->ep < 0.0) || (p->ep > 1.0))
        return CHL_SGP4_E_PERT_ECC;
    p->sinip = sin(p->xincp);
    p->cosip = cos(p->xincp);
    p->aycof = -0.5 * SGP4_J3OJ2 * p->sinip;
    if (fabs(p->cosip + 1.0) > TEMP4)
        p->xlcof = -0.25 * SGP4_J3OJ2 * p->sinip * (3.0 + 5.0 * p->cosip) / (1.0 + p->cosip);
    else
        p->xlcof = -0.25 * SGP4_J3OJ2 * p->sinip * (3.0 + 5.0 * p->cosip) / TEMP4;
    double cosisq = p->cosip * p->cosip;
    p->con41 = 3.0 * cosisq - 1.0;
    p->x1mth2 = 1.0 - cosisq;
    p->x7thm1 = 7.0 * cosisq - 1.0;
    return 0;
}

/* Kepler's equation for the eccentric longitude E + omega (Newton, steps limited to 0.95 rad). */
static void solve_kepler(double u, double axnl, double aynl, double *sineo1, double *coseo1)
{
    double eo1 = u, tem5 = 9999.9, s = 0.0, c = 1.0;
    for (int ktr = 1; fabs(tem5) >= 1.0e-12 && ktr <= 10; ktr++) {
        s = sin(eo1);
        c = cos(eo1);
        tem5 = 1.0 - c * axnl - s * aynl;
        tem5 = (u - aynl * c + axnl * s - eo1) / tem5;
        if (fabs(tem5) >= 0.95)
            tem5 = tem5 > 0.0 ? 0.95 : -0.95;
        eo1 = eo1 + tem5;
    }
    *sineo1 = s;
    *coseo1 = c;
}

/* Short-period periodics and the TEME position and velocity. Returns 0, 4 or 6. */
static int position_velocity(const mean_elements_t *m, const periodic_elements_t *p, double r[3], double v[3])
{
    const double xke = chl_sgp4_xke(), vkmpersec = RE * xke / 60.0;
    double am = m->am, ep = p->ep;
    double axnl = ep * cos(p->argpp);
    double temp = 1.0 / (am * (1.0 - ep * ep));
    double aynl = ep * sin(p->argpp) + temp * p->aycof;
    double xl = p->mp + p->argpp + p->nodep + temp * p->xlcof * axnl;

    double sineo1, coseo1;
    solve_kepler(fmod(xl - p->nodep, SGP4_TWOPI), axnl, aynl, &sineo1, &coseo1);

    double ecose = axnl * coseo1 + aynl * sineo1;
    double esine = axnl * sineo1 - aynl * coseo1;
    double el2 = axnl * axnl + aynl * aynl;
    double pl = am * (1.0 - el2);
    if (pl < 0.0)
        return CHL_SGP4_E_SEMI_LATUS;
    double rl = am * (1.0 - ecose);
    double rdotl = sqrt(am) * esine / rl;
    double rvdotl = sqrt(pl) / rl;
    double betal = sqrt(1.0 - el2);
    temp = esine / (1.0 + betal);
    double sinu = am / rl * (sineo1 - aynl - axnl * temp);
    double cosu = am / rl * (coseo1 - axnl + aynl * temp);
    double su = atan2(sinu, cosu);
    double sin2u = (cosu + cosu) * sinu;
    double cos2u = 1.0 - 2.0 * sinu * sinu;
    temp = 1.0 / pl;
    double temp1 = 0.5 * SGP4_J2 * temp;
    double temp2 = temp1 * temp;

    double mrt = rl * (1.0 - 1.5 * temp2 * betal * p->con41) + 0.5 * temp1 * p->x1mth2 * cos2u;
    su = su - 0.25 * temp2 * p->x7thm1 * sin2u;
    double xnode = p->nodep + 1.5 * temp2 * p->cosip * sin2u;
    double xinc = p->xincp + 1.5 * temp2 * p->cosip * p->sinip * cos2u;
    double mvt = rdotl - m->nm * temp1 * p->x1mth2 * sin2u / xke;
    double rvdot = rvdotl + m->nm * temp1 * (p->x1mth2 * cos2u + 1.5 * p->con41) / xke;

    /* orientation: u along the radius, w in the orbit plane ahead of it */
    double sinsu = sin(su), cossu = cos(su), snod = sin(xnode), cnod = cos(xnode);
    double sini = sin(xinc), cosi = cos(xinc);
    double xmx = -snod * cosi, xmy = cnod * cosi;
    double ux = xmx * sinsu + cnod * cossu, uy = xmy * sinsu + snod * cossu, uz = sini * sinsu;
    double vx = xmx * cossu - cnod * sinsu, vy = xmy * cossu - snod * sinsu, vz = sini * cossu;
    r[0] = (mrt * ux) * RE;
    r[1] = (mrt * uy) * RE;
    r[2] = (mrt * uz) * RE;
    v[0] = (mvt * ux + rvdot * vx) * vkmpersec;
    v[1] = (mvt * uy + rvdot * vy) * vkmpersec;
    v[2] = (mvt * uz + rvdot * vz) * vkmpersec;
    return (mrt < 1.0) ? CHL_SGP4_E_DECAYED : 0;
}

int chl_sgp4(chl_sgp4_t *s, double tsince_min, double r_km[3], double v_kms[3])
{
    mean_elements_t m;
    periodic_elements_t p;
    int code = secular_update(s, tsince_min, &m);
    if (code == 0)
        code = long_periodics(s, tsince_min, &m, &p);
    if (code == 0)
        code = position_velocity(&m, &p, r_km, v_kms);
    if (code != 0 && code != CHL_SGP4_E_DECAYED) {
        for (int i = 0; i < 3; i++)
            r_km[i] = v_kms[i] = NAN;
    }
    return code;
}

size_t chl_sgp4_many(chl_sgp4_t *s, const double *tsince_min, size_t n, double *r_km, double *v_kms, int *code)
{
    size_t nerr = 0;
    for (size_t i = 0; i < n; i++) {
        code[i] = chl_sgp4(s, tsince_min[i], r_km + 3 * i, v_kms + 3 * i);
        nerr += (code[i] != 0);
    }
    return nerr;
}

const char *chl_sgp4_error_text(int code)
{
    switch (code) {
    case 0: return "";
    case CHL_SGP4_E_MEAN_ECC: return "mean eccentricity is outside the range 0 <= e < 1";
    case CHL_SGP4_E_MEAN_MOTION: return "mean motion has fallen below zero";
    case CHL_SGP4_E_PERT_ECC: return "perturbed eccentricity is outside the range 0 <= e <= 1";
    case CHL_SGP4_E_SEMI_LATUS: return "semilatus rectum is below zero";
    case CHL_SGP4_E_SUBORBITAL: return "mean elements are sub-orbital";
    case CHL_SGP4_E_DECAYED: return "satellite has decayed";
    default: return "unknown SGP4 error";
    }
}
