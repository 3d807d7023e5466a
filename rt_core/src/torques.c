/* Environmental and magnetic torques in body axes (paper eq. 9-15, 30). */
#include "chl/torques.h"
#include "chl/quat.h"

void chl_torque_gg(const double J[3][3], const double r_b[3], double T[3])
{
    double r2 = chl_dot3(r_b, r_b);
    double r = sqrt(r2);
    if (!(r > 0)) { T[0] = T[1] = T[2] = 0; return; }
    /* n = -r/|r|; the torque is quadratic in n, so r/|r| gives the same result. */
    double n[3] = { r_b[0] / r, r_b[1] / r, r_b[2] / r };
    chl_torque_gg_unit(J, n, 3.0 * CHL_MU_EARTH / (r2 * r), T);
}

void chl_plates_prepare(chl_plates_t *ps, const chl_plate_t *p, const double (*r_cp)[3], int n)
{
    ps->n = n;
    for (int i = 0; i < n; i++) {
        for (int j = 0; j < 3; j++) { ps->n_b[i][j] = p[i].n_b[j]; ps->r[i][j] = r_cp[i][j]; }
        chl_cross3(r_cp[i], p[i].n_b, ps->rxn[i]);
        ps->half_cdS[i] = 0.5 * p[i].cd * p[i].area_m2;
        ps->S[i] = p[i].area_m2;
        ps->r_spec[i] = p[i].r_spec;
        ps->r_diff3[i] = p[i].r_diff / 3.0;
    }
}

void chl_plates_aero(const chl_plates_t *ps, double rho, const double v[3], double T[3], double F[3])
{
    /* F_i = k_i v with k_i = -1/2 rho C_D S_i max(n_i.v, 0)  (|v| v max(cos th, 0) = max(n.v, 0) v),
     * so T = sum r_i x (k_i v) = (sum k_i r_i) x v and F = (sum k_i) v: one cross product in all. */
    double kr[3] = { 0, 0, 0 }, ks = 0;
    for (int i = 0; i < ps->n; i++) {
        double nv = chl_dot3(ps->n_b[i], v);
        if (nv <= 0) continue;                        /* plate in the wake */
        double k = -rho * ps->half_cdS[i] * nv;
        ks += k;
        kr[0] += k * ps->r[i][0]; kr[1] += k * ps->r[i][1]; kr[2] += k * ps->r[i][2];
    }
    chl_cross3(kr, v, T);
    if (F) for (int j = 0; j < 3; j++) F[j] = ks * v[j];
}

void chl_plates_srp(const chl_plates_t *ps, double P, const double s[3], double T[3], double F[3])
{
    /* F_i = a_i n_i + b_i s with a_i = -P S c 2 (R_diff/3 + R_spec c), b_i = -P S c (1 - R_spec), c = n_i.s,
     * so T = sum a_i (r_i x n_i) + (sum b_i r_i) x s and F = sum a_i n_i + (sum b_i) s. */
    double Tn[3] = { 0, 0, 0 }, br[3] = { 0, 0, 0 }, Fn[3] = { 0, 0, 0 }, bs = 0;
    if (P > 0) {
        for (int i = 0; i < ps->n; i++) {
            double c = chl_dot3(ps->n_b[i], s);
            if (c <= 0) continue;                     /* plate facing away from the Sun */
            double pc = -P * ps->S[i] * c;
            double a = pc * 2.0 * (ps->r_diff3[i] + ps->r_spec[i] * c);
            double b = pc * (1.0 - ps->r_spec[i]);
            for (int j = 0; j < 3; j++) { Tn[j] += a * ps->rxn[i][j]; br[j] += b * ps->r[i][j]; }
            if (F) for (int j = 0; j < 3; j++) Fn[j] += a * ps->n_b[i][j];
            bs += b;
        }
    }
    chl_cross3(br, s, T);
    for (int j = 0; j < 3; j++) T[j] += Tn[j];
    if (F) for (int j = 0; j < 3; j++) F[j] = Fn[j] + bs * s[j];
}

void chl_torque_aero(const chl_plate_t *p, const double (*r_cp)[3], int n, double rho, const double v[3],
                     double T[3], double F[3])
{
    chl_plates_t ps;
    chl_plates_prepare(&ps, p, r_cp, n);
    chl_plates_aero(&ps, rho, v, T, F);
}

double chl_srp_pressure(double flux, double dist_sun_m, double frac)
{
    double d_au = dist_sun_m / CHL_AU;
    if (!(d_au > 0)) return 0.0;
    return frac * flux / (CHL_C_LIGHT * d_au * d_au);   /* eq. 15 with the distance in AU */
}

void chl_torque_srp(const chl_plate_t *p, const double (*r_cp)[3], int n, double P, const double s[3],
                    double T[3], double F[3])
{
    chl_plates_t ps;
    chl_plates_prepare(&ps, p, r_cp, n);
    chl_plates_srp(&ps, P, s, T, F);
}
