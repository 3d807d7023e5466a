/* Environmental torques in body axes, about the centre of mass (paper eq. 9-15).
 * Every function takes body-axis inputs so it can be evaluated at each RK4 stage. */
#ifndef CHL_TORQUES_H
#define CHL_TORQUES_H

#include "chl/spacecraft.h"
#include "chl/quat.h"

#define CHL_MU_EARTH    3.986004418e14   /* m^3/s^2 (EGM-96/WGS-84) */
#define CHL_C_LIGHT     299792458.0      /* m/s */
#define CHL_AU          1.495978707e11   /* m */
#define CHL_SOLAR_FLUX  1366.0           /* W/m^2 at 1 AU, the paper's value */

/* Gravity gradient (eq. 13): T = 3 mu / r^3 n x (J n), n the unit nadir in body axes, r_b the position
 * (Earth centre to satellite) in body axes, m. */
void chl_torque_gg(const double J[3][3], const double r_b[3], double T[3]);
/* The same with the unit nadir (or zenith) n_b and k = 3 mu / r^3 given: T = k n x (J n). The simulation
 * computes k once per step and calls this at each RK4 stage. */
static inline void chl_torque_gg_unit(const double J[3][3], const double n[3], double k, double T[3])
{
    double Jn[3];
    chl_mv3(J, n, Jn);
    chl_cross3(n, Jn, T);
    T[0] *= k; T[1] *= k; T[2] *= k;
}

/* Aerodynamic (eq. 9-11): per plate F_i = -1/2 rho C_D |v| v S_i max(cos th_i, 0), cos th_i = n_i.v/|v|,
 * T = sum r_cm->cp_i x F_i. v_rel_b = relative wind velocity of the satellite (v - omega_E x r) in body.
 * r_cp holds the plate centres of pressure relative to the centre of mass. F (may be NULL) gets the force. */
void chl_torque_aero(const chl_plate_t *p, const double (*r_cp)[3], int n, double rho, const double v_rel_b[3],
                     double T[3], double F[3]);
/* Plates prepared for fast per-stage evaluation (the simulation prepares them once): lever arms from the
 * centre of mass, r x n, and the per-plate constants. chl_torque_aero and chl_torque_srp prepare a copy and
 * call these, so there is one implementation of each model. */
typedef struct {
    int n;
    double n_b[CHL_MAX_PLATES][3], r[CHL_MAX_PLATES][3], rxn[CHL_MAX_PLATES][3];
    double half_cdS[CHL_MAX_PLATES];            /* 1/2 C_D S */
    double S[CHL_MAX_PLATES], r_spec[CHL_MAX_PLATES], r_diff3[CHL_MAX_PLATES];   /* S, R_spec, R_diff / 3 */
} chl_plates_t;
void chl_plates_prepare(chl_plates_t *ps, const chl_plate_t *p, const double (*r_cp)[3], int n);
void chl_plates_aero(const chl_plates_t *ps, double rho, const double v_rel_b[3], double T[3], double F[3]);
void chl_plates_srp(const chl_plates_t *ps, double P, const double s_b[3], double T[3], double F[3]);

/* Solar radiation pressure (eq. 14-15): F_i = -P S_i [2 (R_diff/3 + R_spec cos th) n_i + (1 - R_spec) s]
 * max(cos th, 0), cos th = n_i.s, with P = frac * flux / (c d^2), d the satellite-Sun distance in AU and
 * frac the illuminated fraction (1 sunlit, 0 umbra). s_b is the unit satellite->Sun vector in body.
 * (Eq. 14 as printed omits the leading minus; the force pushes away from the Sun.) */
double chl_srp_pressure(double flux_w_m2, double dist_sun_m, double frac);
void chl_torque_srp(const chl_plate_t *p, const double (*r_cp)[3], int n, double P, const double s_b[3],
                    double T[3], double F[3]);
/* Magnetic dipole torque (eq. 30): T = m x B. */
static inline void chl_torque_dipole(const double m[3], const double B[3], double T[3])
{
    chl_cross3(m, B, T);
}


#endif /* CHL_TORQUES_H */
