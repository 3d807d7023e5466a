/* Spacecraft geometry and mass properties; the default CDS 3U CubeSat. */
#include <stdio.h>
#include <string.h>
#include "chl/spacecraft.h"
#include "chl/attitude.h"
#include "chl/quat.h"
#include "chl/status.h"

#define CDS_3U_X 0.1
#define CDS_3U_Y 0.1
#define CDS_3U_Z 0.3405
#define CDS_3U_MASS 4.0

void chl_spacecraft_box_plates(chl_spacecraft_t *sc, double ax, double ay, double az)
{
    double cd = 2.2, rs = 0.1, rd = 0.2;
    if (sc->n_plates > 0) { cd = sc->plate[0].cd; rs = sc->plate[0].r_spec; rd = sc->plate[0].r_diff; }
    const double half[3] = { ax / 2, ay / 2, az / 2 };
    const double area[3] = { ay * az, ax * az, ax * ay };
    sc->n_plates = 6;
    for (int k = 0; k < 6; k++) {      /* +X, +Y, +Z, -X, -Y, -Z */
        int axis = k % 3;
        double sgn = k < 3 ? 1.0 : -1.0;
        chl_plate_t *p = &sc->plate[k];
        memset(p, 0, sizeof *p);
        p->area_m2 = area[axis];
        p->n_b[axis] = sgn;
        p->r_cp_b[axis] = sgn * half[axis];
        p->cd = cd; p->r_spec = rs; p->r_diff = rd;
    }
}

void chl_spacecraft_default_3u(chl_spacecraft_t *sc)
{
    memset(sc, 0, sizeof *sc);
    sc->mass_kg = CDS_3U_MASS;
    /* uniform box about its centre: J = m/12 (b^2 + c^2), ... */
    sc->J_b[0][0] = CDS_3U_MASS / 12.0 * (CDS_3U_Y * CDS_3U_Y + CDS_3U_Z * CDS_3U_Z);
    sc->J_b[1][1] = CDS_3U_MASS / 12.0 * (CDS_3U_X * CDS_3U_X + CDS_3U_Z * CDS_3U_Z);
    sc->J_b[2][2] = CDS_3U_MASS / 12.0 * (CDS_3U_X * CDS_3U_X + CDS_3U_Y * CDS_3U_Y);
    chl_spacecraft_box_plates(sc, CDS_3U_X, CDS_3U_Y, CDS_3U_Z);
}

static void m3_mul(const double A[3][3], const double B[3][3], double C[3][3])
{
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            C[i][j] = A[i][0] * B[0][j] + A[i][1] * B[1][j] + A[i][2] * B[2][j];
}

static void xform_point(const double C[3][3], const double o[3], double v[3])
{
    double d[3] = { v[0] - o[0], v[1] - o[1], v[2] - o[2] };
    chl_mv3(C, d, v);
}

int chl_spacecraft_change_frame(chl_spacecraft_t *sc, const double C[3][3], const double origin[3])
{
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            double s = chl_dot3(C[i], C[j]);
            if (fabs(s - (i == j)) > 1e-9) return CHL_E_ARG;
        }
    double det = C[0][0] * (C[1][1] * C[2][2] - C[1][2] * C[2][1]) - C[0][1] * (C[1][0] * C[2][2] - C[1][2] * C[2][0])
               + C[0][2] * (C[1][0] * C[2][1] - C[1][1] * C[2][0]);
    if (fabs(det - 1.0) > 1e-9) return CHL_E_ARG;
    static const double zero[3] = { 0, 0, 0 };
    double Ct[3][3], tmp[3][3];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) Ct[i][j] = C[j][i];
    m3_mul(C, sc->J_b, tmp);          /* inertia about the CoM: only the axes change */
    m3_mul(tmp, Ct, sc->J_b);
    xform_point(C, origin, sc->com_b);
    xform_point(C, zero, sc->residual_dipole_b);
    for (int k = 0; k < sc->n_plates; k++) {
        xform_point(C, origin, sc->plate[k].r_cp_b);
        xform_point(C, zero, sc->plate[k].n_b);
    }
    return CHL_OK;
}

int chl_spacecraft_check(const chl_spacecraft_t *sc, char *err, unsigned long errlen)
{
    double Ji[3][3];
    const double (*J)[3] = sc->J_b;
    if (!(sc->mass_kg > 0)) {
        snprintf(err, errlen, "spacecraft.mass_kg: must be > 0 kg (got %g)", sc->mass_kg);
        return CHL_E_RANGE;
    }
    if (chl_spd_inverse3(sc->J_b, Ji) != 0) {
        snprintf(err, errlen, "spacecraft.inertia_kg_m2: must be symmetric positive definite (kg m^2)");
        return CHL_E_RANGE;
    }
    /* Principal moments of a real body obey the triangle inequality; check on the diagonal too. */
    if (J[0][0] > J[1][1] + J[2][2] + 1e-12 || J[1][1] > J[0][0] + J[2][2] + 1e-12 || J[2][2] > J[0][0] + J[1][1] + 1e-12) {
        snprintf(err, errlen, "spacecraft.inertia_kg_m2: diagonal violates the triangle inequality (not a physical body)");
        return CHL_E_RANGE;
    }
    if (sc->n_plates < 0 || sc->n_plates > CHL_MAX_PLATES) {
        snprintf(err, errlen, "plates.area_m2: 0..%d plates allowed", CHL_MAX_PLATES);
        return CHL_E_RANGE;
    }
    for (int k = 0; k < sc->n_plates; k++) {
        const chl_plate_t *p = &sc->plate[k];
        if (!(p->area_m2 >= 0)) { snprintf(err, errlen, "plates.area_m2[%d]: must be >= 0 m^2", k); return CHL_E_RANGE; }
        if (fabs(chl_norm3(p->n_b) - 1.0) > 1e-6) {
            snprintf(err, errlen, "plates.normal[%d]: must be a unit vector (|n| = %g)", k, chl_norm3(p->n_b));
            return CHL_E_RANGE;
        }
        if (!(p->cd >= 0)) { snprintf(err, errlen, "plates.cd[%d]: must be >= 0", k); return CHL_E_RANGE; }
        if (!(p->r_spec >= 0 && p->r_diff >= 0 && p->r_spec + p->r_diff <= 1.0 + 1e-12)) {
            snprintf(err, errlen, "plates.r_spec[%d], plates.r_diff[%d]: each >= 0 and r_spec + r_diff <= 1", k, k);
            return CHL_E_RANGE;
        }
    }
    return CHL_OK;
}
