/* Reference frames (chl/frames.h): TEME, GCRS (ECI), ITRS (ECEF), geodetic, spherical, LVLH.
 * ERFA supplies every astronomical model (GMST 1982, IAU 2006/2000A, ERA, polar motion, WGS-84);
 * this file only chains the rotations and adds the Earth-rotation velocity terms. */
#include "chl/frames.h"

#include <erfa.h>
#include <erfam.h>
#include <math.h>
#include <string.h>

#include "chl/status.h"

/* d(ERA)/dt: ERA = 2 pi (0.7790572732640 + 1.00273781191135448 Tu), per SI second of UT1. */
static const double OMEGA_ERA = 2.0 * ERFA_DPI * 1.00273781191135448 / 86400.0;
/* d(GMST82)/dt, its dominant linear rate (the T^2 terms change it by < 1e-15 rad/s). */
static const double OMEGA_GMST82 = 2.0 * ERFA_DPI * 1.002737909350795 / 86400.0;

static const chl_eop_t EOP_ZERO = {0.0, 0.0, 0.0};
static const chl_eop_t *eop_or_zero(const chl_eop_t *eop) { return eop ? eop : &EOP_ZERO; }

static void nan3(double v[3])
{
    if (v)
        v[0] = v[1] = v[2] = NAN;
}

/* v_out = R v, R^T v (safe when v_out aliases v) */
static void mv(const double R[3][3], const double v[3], double out[3])
{
    double t[3];
    for (int i = 0; i < 3; i++)
        t[i] = R[i][0] * v[0] + R[i][1] * v[1] + R[i][2] * v[2];
    memcpy(out, t, sizeof t);
}
static void mtv(const double R[3][3], const double v[3], double out[3])
{
    double t[3];
    for (int i = 0; i < 3; i++)
        t[i] = R[0][i] * v[0] + R[1][i] * v[1] + R[2][i] * v[2];
    memcpy(out, t, sizeof t);
}

/* UTC -> TT and UT1; CHL_E_RANGE if ERFA rejects the date. */
static int tt_ut1(chl_jd_t utc, const chl_eop_t *eop, chl_jd_t *tt, chl_jd_t *ut1)
{
    if (chl_utc_to_tt(utc, tt) != CHL_OK || chl_utc_to_ut1(utc, eop->dut1_s, ut1) != CHL_OK)
        return CHL_E_RANGE;
    return CHL_OK;
}

/* ---- TEME ---------------------------------------------------------------------------------- */

/* TEME -> PEF is R3(GMST82); PEF -> ITRS is polar motion with s' = 0 (Vallado's teme2ecef,
 * astropy's teme_to_itrs_mat). The velocity loses the PEF's rotation: v_pef = R v - w x r_pef. */
static int teme_to_itrs_core(chl_jd_t utc, const chl_eop_t *eop, const double r[3], const double v[3],
                             double r_itrs[3], double v_itrs[3])
{
    chl_jd_t tt, ut1;
    if (tt_ut1(utc, eop, &tt, &ut1) != CHL_OK)
        return CHL_E_RANGE;
    double gmst = eraGmst82(ut1.jd1, ut1.jd2);
    double rz[3][3], pom[3][3];
    eraIr(rz);
    eraRz(gmst, rz);
    eraPom00(eop->xp_rad, eop->yp_rad, 0.0, pom);
    double rp[3];
    mv(rz, r, rp);
    if (v && v_itrs) {
        double vp[3];
        mv(rz, v, vp);
        vp[0] += OMEGA_GMST82 * rp[1];   /* - (w x r) with w = (0, 0, OMEGA) */
        vp[1] -= OMEGA_GMST82 * rp[0];
        mv(pom, vp, v_itrs);
    }
    mv(pom, rp, r_itrs);
    return CHL_OK;
}

void chl_teme_to_itrs(chl_jd_t utc, const chl_eop_t *eop, const double r_teme[3], const double v_teme[3],
                      double r_itrs[3], double v_itrs[3])
{
    if (teme_to_itrs_core(utc, eop_or_zero(eop), r_teme, v_teme, r_itrs, v_itrs) != CHL_OK) {
        nan3(r_itrs);
        nan3(v_itrs);
    }
}

void chl_teme_to_gcrs(chl_jd_t utc, const chl_eop_t *eop, const double r_teme[3], const double v_teme[3],
                      double r_gcrs[3], double v_gcrs[3])
{
    eop = eop_or_zero(eop);
    double r_e[3], v_e[3];
    int with_v = v_teme && v_gcrs;
    if (teme_to_itrs_core(utc, eop, r_teme, with_v ? v_teme : NULL, r_e, with_v ? v_e : NULL) != CHL_OK) {
        nan3(r_gcrs);
        nan3(v_gcrs);
        return;
    }
    chl_itrs_to_gcrs(utc, eop, r_e, with_v ? v_e : NULL, r_gcrs, with_v ? v_gcrs : NULL);
}

/* ---- GCRS <-> ITRS, full ------------------------------------------------------------------- */

/* The three factors of GCRS -> ITRS: C (GCRS -> CIRS), ERA (CIRS -> TIRS), W (TIRS -> ITRS). */
typedef struct {
    double c2i[3][3], era, pom[3][3];
} c2t_parts_t;

static int c2t_parts(chl_jd_t utc, const chl_eop_t *eop, c2t_parts_t *p)
{
    chl_jd_t tt, ut1;
    if (tt_ut1(utc, eop, &tt, &ut1) != CHL_OK)
        return CHL_E_RANGE;
    eraC2i06a(tt.jd1, tt.jd2, p->c2i);
    p->era = eraEra00(ut1.jd1, ut1.jd2);
    eraPom00(eop->xp_rad, eop->yp_rad, eraSp00(tt.jd1, tt.jd2), p->pom);
    return CHL_OK;
}

static void nan33(double R[3][3])
{
    for (int i = 0; i < 3; i++)
        nan3(R[i]);
}

void chl_gcrs_to_itrs_matrix_full(chl_jd_t utc, const chl_eop_t *eop, double R_ei[3][3])
{
    c2t_parts_t p;
    if (c2t_parts(utc, eop_or_zero(eop), &p) != CHL_OK) {
        nan33(R_ei);
        return;
    }
    eraC2tcio(p.c2i, p.era, p.pom, R_ei);
}

void chl_gcrs_to_itrs(chl_jd_t utc, const chl_eop_t *eop, const double r_eci[3], const double v_eci[3],
                      double r_ecef[3], double v_ecef[3])
{
    c2t_parts_t p;
    if (c2t_parts(utc, eop_or_zero(eop), &p) != CHL_OK) {
        nan3(r_ecef);
        nan3(v_ecef);
        return;
    }
    double rz[3][3], r_t[3];
    eraIr(rz);
    eraRz(p.era, rz);
    mv(p.c2i, r_eci, r_t);
    mv(rz, r_t, r_t);                     /* TIRS */
    if (v_eci && v_ecef) {
        double v_t[3];
        mv(p.c2i, v_eci, v_t);
        mv(rz, v_t, v_t);
        v_t[0] += OMEGA_ERA * r_t[1];     /* - w x r in the rotating TIRS */
        v_t[1] -= OMEGA_ERA * r_t[0];
        mv(p.pom, v_t, v_ecef);
    }
    mv(p.pom, r_t, r_ecef);
}

void chl_itrs_to_gcrs(chl_jd_t utc, const chl_eop_t *eop, const double r_ecef[3], const double v_ecef[3],
                      double r_eci[3], double v_eci[3])
{
    c2t_parts_t p;
    if (c2t_parts(utc, eop_or_zero(eop), &p) != CHL_OK) {
        nan3(r_eci);
        nan3(v_eci);
        return;
    }
    double rz[3][3], r_t[3];
    eraIr(rz);
    eraRz(p.era, rz);
    mtv(p.pom, r_ecef, r_t);              /* TIRS */
    if (v_ecef && v_eci) {
        double v_t[3];
        mtv(p.pom, v_ecef, v_t);
        v_t[0] -= OMEGA_ERA * r_t[1];     /* + w x r: back to non-rotating axes */
        v_t[1] += OMEGA_ERA * r_t[0];
        mtv(rz, v_t, v_t);
        mtv(p.c2i, v_t, v_eci);
    }
    mtv(rz, r_t, r_t);
    mtv(p.c2i, r_t, r_eci);
}

/* ---- GCRS -> ITRS, fast path --------------------------------------------------------------- */

/* Half-width of the central difference giving dC/dt: short enough that the curvature of the
 * 9- and 14-day nutation terms does not bias the rate, long enough to stay far above rounding. */
#define RATE_STEP_S 3600.0

void chl_earth_rot_init(chl_earth_rot_t *er, chl_jd_t utc, const chl_eop_t *eop)
{
    eop = eop_or_zero(eop);
    memset(er, 0, sizeof *er);
    er->epoch_utc = utc;
    er->dut1_s = eop->dut1_s;
    chl_jd_t tt;
    if (chl_utc_to_tt(utc, &tt) != CHL_OK) {
        nan33(er->c2i);
        return;
    }
    double cm[3][3], cp[3][3];
    eraC2i06a(tt.jd1, tt.jd2, er->c2i);
    chl_jd_t a = chl_jd_add_seconds(tt, -RATE_STEP_S), b = chl_jd_add_seconds(tt, RATE_STEP_S);
    eraC2i06a(a.jd1, a.jd2, cm);
    eraC2i06a(b.jd1, b.jd2, cp);
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            er->c2i_rate[i][j] = (cp[i][j] - cm[i][j]) / (2.0 * RATE_STEP_S);
    eraPom00(eop->xp_rad, eop->yp_rad, eraSp00(tt.jd1, tt.jd2), er->pom);
}

void chl_gcrs_to_itrs_matrix(const chl_earth_rot_t *er, chl_jd_t utc, double R_ei[3][3])
{
    double era = eraEra00(utc.jd1, utc.jd2 + er->dut1_s / CHL_SECONDS_PER_DAY);
    chl_gcrs_to_itrs_from_era(er, utc, cos(era), sin(era), R_ei);
}

void chl_gcrs_to_itrs_from_era(const chl_earth_rot_t *er, chl_jd_t utc, double c, double s, double R_ei[3][3])
{
    double dt = chl_jd_diff_seconds(utc, er->epoch_utc), C[3][3], M[3][3];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            C[i][j] = er->c2i[i][j] + dt * er->c2i_rate[i][j];
    for (int j = 0; j < 3; j++) {         /* M = R3(era) C */
        M[0][j] = c * C[0][j] + s * C[1][j];
        M[1][j] = -s * C[0][j] + c * C[1][j];
        M[2][j] = C[2][j];
    }
    for (int i = 0; i < 3; i++)           /* R = W M */
        for (int j = 0; j < 3; j++)
            R_ei[i][j] = er->pom[i][0] * M[0][j] + er->pom[i][1] * M[1][j] + er->pom[i][2] * M[2][j];
}

/* ---- geodetic and spherical ---------------------------------------------------------------- */

/* eraGc2gd (Fukushima 2006) is exact at the surface but its latitude error grows with height to
 * ~2e-11 rad (1 mm) at GEO; one step of the fixed-point iteration tan(lat) = (z + e^2 N sin(lat)) / p,
 * which contracts by ~e^2 N / (N + h) < 0.007, takes it to rounding level at any height. */
void chl_ecef_to_geodetic(const double r_m[3], double *lat_rad, double *lon_rad, double *h_m)
{
    double xyz[3] = {r_m[0], r_m[1], r_m[2]}, elong, phi, height, a, f;
    if (eraGc2gd(ERFA_WGS84, xyz, &elong, &phi, &height) != 0 || eraEform(ERFA_WGS84, &a, &f) != 0) {
        *lat_rad = *lon_rad = *h_m = NAN;
        return;
    }
    double e2 = f * (2.0 - f), p = hypot(r_m[0], r_m[1]);
    double w = sqrt(1.0 - e2 * sin(phi) * sin(phi));
    phi = atan2(r_m[2] + e2 * (a / w) * sin(phi), p);
    w = sqrt(1.0 - e2 * sin(phi) * sin(phi));
    *lat_rad = phi;
    *lon_rad = elong;
    *h_m = p * cos(phi) + r_m[2] * sin(phi) - a * w;   /* well conditioned at the poles too */
}

void chl_geodetic_to_ecef(double lat_rad, double lon_rad, double h_m, double r_m[3])
{
    if (eraGd2gc(ERFA_WGS84, lon_rad, lat_rad, h_m, r_m) != 0)
        nan3(r_m);
}

void chl_ecef_to_spherical(const double r_m[3], double *lat_rad, double *lon_rad, double *alt_m)
{
    double p = hypot(r_m[0], r_m[1]);
    *lat_rad = atan2(r_m[2], p);
    *lon_rad = atan2(r_m[1], r_m[0]);
    *alt_m = hypot(p, r_m[2]) - CHL_MEAN_EARTH_RADIUS_M;
}

void chl_spherical_to_ecef(double lat_rad, double lon_rad, double alt_m, double r_m[3])
{
    double r = CHL_MEAN_EARTH_RADIUS_M + alt_m;
    r_m[0] = r * cos(lat_rad) * cos(lon_rad);
    r_m[1] = r * cos(lat_rad) * sin(lon_rad);
    r_m[2] = r * sin(lat_rad);
}

/* ---- LVLH ---------------------------------------------------------------------------------- */

int chl_lvlh_dcm(const double r_eci[3], const double v_eci[3], double R_il[3][3])
{
    double z[3], y[3], x[3], h[3];
    double rn = sqrt(r_eci[0] * r_eci[0] + r_eci[1] * r_eci[1] + r_eci[2] * r_eci[2]);
    eraPxp((double *)r_eci, (double *)v_eci, h);
    double hn = sqrt(h[0] * h[0] + h[1] * h[1] + h[2] * h[2]);
    /* r parallel to v (or either zero) leaves the orbit plane undefined. */
    if (!(rn > 0.0) || !(hn > 1e-12 * rn * sqrt(v_eci[0] * v_eci[0] + v_eci[1] * v_eci[1] + v_eci[2] * v_eci[2]))) {
        eraIr(R_il);
        return CHL_E_ARG;
    }
    for (int i = 0; i < 3; i++) {
        z[i] = -r_eci[i] / rn;
        y[i] = -h[i] / hn;
    }
    eraPxp(y, z, x);                      /* unit: y and z are orthonormal */
    for (int i = 0; i < 3; i++) {
        R_il[i][0] = x[i];
        R_il[i][1] = y[i];
        R_il[i][2] = z[i];
    }
    return CHL_OK;
}

/* ---- helpers ------------------------------------------------------------------------------- */

void chl_frame_apply(const double R_ab[3][3], const double v_b[3], double v_a[3]) { mv(R_ab, v_b, v_a); }
void chl_frame_apply_t(const double R_ab[3][3], const double v_a[3], double v_b[3]) { mtv(R_ab, v_a, v_b); }

void chl_frame_compose(const double R_ab[3][3], const double R_bc[3][3], double R_ac[3][3])
{
    double t[3][3];
    eraRxr((double(*)[3])R_ab, (double(*)[3])R_bc, t);
    eraCr(t, R_ac);
}

void chl_frame_similarity(const double R_ab[3][3], const double X_b[3][3], double X_a[3][3])
{
    double t[3][3], rt[3][3];
    eraRxr((double(*)[3])R_ab, (double(*)[3])X_b, t);
    eraTr((double(*)[3])R_ab, rt);
    eraRxr(t, rt, X_a);
}

/* ---- any frame to any frame ---------------------------------------------------------------- */

/* R_{teme, eci} = (W R3(GMST82))^T R_{itrs, eci}: the same chain as chl_teme_to_gcrs, as a matrix. */
static int teme_from_eci(chl_jd_t utc, const chl_eop_t *eop, double R[3][3])
{
    chl_jd_t tt, ut1;
    if (tt_ut1(utc, eop, &tt, &ut1) != CHL_OK)
        return CHL_E_RANGE;
    double rz[3][3], pom[3][3], it[3][3], ei[3][3];
    eraIr(rz);
    eraRz(eraGmst82(ut1.jd1, ut1.jd2), rz);
    eraPom00(eop->xp_rad, eop->yp_rad, 0.0, pom);
    eraRxr(pom, rz, it);                  /* R_{itrs, teme} */
    chl_gcrs_to_itrs_matrix_full(utc, eop, ei);
    double itT[3][3];
    eraTr(it, itT);
    eraRxr(itT, ei, R);                   /* R_{teme, itrs} R_{itrs, eci} */
    return isfinite(R[0][0]) ? CHL_OK : CHL_E_RANGE;
}

/* R_{ned, eci}: the geodetic NED rows (in ECEF) at the position, times R_{ecef, eci}. */
static int ned_from_eci(chl_jd_t utc, const chl_eop_t *eop, const double r_eci_m[3], double R[3][3])
{
    double ei[3][3], r_e[3], lat, lon, h;
    chl_gcrs_to_itrs_matrix_full(utc, eop, ei);
    if (!isfinite(ei[0][0]))
        return CHL_E_RANGE;
    mv(ei, r_eci_m, r_e);
    chl_ecef_to_geodetic(r_e, &lat, &lon, &h);
    if (!isfinite(lat))
        return CHL_E_ARG;
    double sl = sin(lat), cl = cos(lat), so = sin(lon), co = cos(lon);
    double ne[3][3] = {{-sl * co, -sl * so, cl}, {-so, co, 0.0}, {-cl * co, -cl * so, -sl}};
    eraRxr(ne, ei, R);
    return CHL_OK;
}

static int from_eci(chl_ref_frame_t f, chl_jd_t utc, const chl_eop_t *eop, const double r[3], const double v[3],
                    double R[3][3])
{
    switch (f) {
    case CHL_RF_ECI:
        eraIr(R);
        return CHL_OK;
    case CHL_RF_ECEF:
        chl_gcrs_to_itrs_matrix_full(utc, eop, R);
        return isfinite(R[0][0]) ? CHL_OK : CHL_E_RANGE;
    case CHL_RF_TEME:
        return teme_from_eci(utc, eop, R);
    case CHL_RF_LVLH: {
        double R_il[3][3];
        if (!r || !v || chl_lvlh_dcm(r, v, R_il) != CHL_OK)
            return CHL_E_ARG;
        eraTr(R_il, R);
        return CHL_OK;
    }
    case CHL_RF_NED:
        return r ? ned_from_eci(utc, eop, r, R) : CHL_E_ARG;
    }
    return CHL_E_ARG;
}

int chl_frame_dcm(chl_ref_frame_t to, chl_ref_frame_t from, chl_jd_t utc, const chl_eop_t *eop,
                  const double r_eci_m[3], const double v_eci_ms[3], double R_to_from[3][3])
{
    double a[3][3], b[3][3], bT[3][3];
    eop = eop_or_zero(eop);
    int st = from_eci(to, utc, eop, r_eci_m, v_eci_ms, a);
    if (st == CHL_OK)
        st = from_eci(from, utc, eop, r_eci_m, v_eci_ms, b);
    if (st != CHL_OK) {
        eraIr(R_to_from);
        return st;
    }
    eraTr(b, bT);
    eraRxr(a, bT, R_to_from);             /* R_{to,eci} R_{eci,from} */
    return CHL_OK;
}
