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
    /* SRP per plate without P: a_i / (-P c) = S2d + S2s c, b_i / (-P c) = S1s */
    double S2d[CHL_MAX_PLATES], S2s[CHL_MAX_PLATES], S1s[CHL_MAX_PLATES];  /* 2 S R_diff/3, 2 S R_spec, S (1 - R_spec) */
} chl_plates_t;
void chl_plates_prepare(chl_plates_t *ps, const chl_plate_t *p, const double (*r_cp)[3], int n);
/* The per-stage evaluations are inline: the caller's freshly rotated body vector then stays in registers
 * (an out-of-line call reloads it with one 16-byte load from two 8-byte stores, which stalls store
 * forwarding; that stall was ~a third of their cost). */
static inline void chl_plates_aero(const chl_plates_t *ps, double rho, const double v[3], double T[3], double F[3])
{
    /* F_i = k_i v with k_i = -1/2 rho C_D S_i max(n_i.v, 0)  (|v| v max(cos th, 0) = max(n.v, 0) v),
     * so T = sum r_i x (k_i v) = (sum k_i r_i) x v and F = (sum k_i) v: one cross product in all.
     * -rho is factored out of the sums (scalar accumulators: the loop runs at every RK4 stage). */
    double k0 = 0, k1 = 0, k2 = 0, ks = 0, v0 = v[0], v1 = v[1], v2 = v[2];
    for (int i = 0; i < ps->n; i++) {
        const double *nb = ps->n_b[i], *r = ps->r[i];
        double nv = nb[0] * v0 + nb[1] * v1 + nb[2] * v2;
        if (nv <= 0) continue;                        /* plate in the wake */
        double k = ps->half_cdS[i] * nv;
        ks += k;
        k0 += k * r[0]; k1 += k * r[1]; k2 += k * r[2];
    }
    T[0] = -rho * (k1 * v2 - k2 * v1);
    T[1] = -rho * (k2 * v0 - k0 * v2);
    T[2] = -rho * (k0 * v1 - k1 * v0);
    if (F) { ks *= -rho; F[0] = ks * v0; F[1] = ks * v1; F[2] = ks * v2; }
}

static inline void chl_plates_srp(const chl_plates_t *ps, double P, const double s[3], double T[3], double F[3])
{
    /* F_i = a_i n_i + b_i s with a_i = -P S c 2 (R_diff/3 + R_spec c), b_i = -P S c (1 - R_spec), c = n_i.s,
     * so T = sum a_i (r_i x n_i) + (sum b_i r_i) x s and F = sum a_i n_i + (sum b_i) s.
     * -P is factored out of the sums (scalar accumulators: the loop runs at every RK4 stage). */
    double t0 = 0, t1 = 0, t2 = 0, b0 = 0, b1 = 0, b2 = 0, f0 = 0, f1 = 0, f2 = 0, bs = 0;
    double s0 = s[0], s1 = s[1], s2 = s[2];
    if (!(P > 0)) {                                   /* umbra */
        T[0] = T[1] = T[2] = 0.0;
        if (F) F[0] = F[1] = F[2] = 0.0;
        return;
    }
    for (int i = 0; i < ps->n; i++) {
        const double *nb = ps->n_b[i], *r = ps->r[i], *rxn = ps->rxn[i];
        double c = nb[0] * s0 + nb[1] * s1 + nb[2] * s2;
        if (c <= 0) continue;                         /* plate facing away from the Sun */
        double a = c * (ps->S2d[i] + ps->S2s[i] * c), b = c * ps->S1s[i];
        t0 += a * rxn[0]; t1 += a * rxn[1]; t2 += a * rxn[2];
        b0 += b * r[0]; b1 += b * r[1]; b2 += b * r[2];
        if (F) { f0 += a * nb[0]; f1 += a * nb[1]; f2 += a * nb[2]; bs += b; }
    }
    T[0] = -P * (t0 + b1 * s2 - b2 * s1);
    T[1] = -P * (t1 + b2 * s0 - b0 * s2);
    T[2] = -P * (t2 + b0 * s1 - b1 * s0);
    if (F) { F[0] = -P * (f0 + bs * s0); F[1] = -P * (f1 + bs * s1); F[2] = -P * (f2 + bs * s2); }
}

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
