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
        ps->S2d[i] = 2.0 * p[i].area_m2 * ps->r_diff3[i];
        ps->S2s[i] = 2.0 * p[i].area_m2 * p[i].r_spec;
        ps->S1s[i] = p[i].area_m2 * (1.0 - p[i].r_spec);
    }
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
