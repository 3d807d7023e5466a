/* Upper-atmosphere density and the wind of the co-rotating atmosphere.
 *  - CHL_ATM_EXPONENTIAL: Vallado, Fundamentals of Astrodynamics and Applications, Table 8-4
 *    (base altitudes 0..1000 km, nominal density, scale height): rho = rho0 exp(-(h - h0)/H).
 *  - CHL_ATM_HARRIS_PRIESTER: Montenbruck & Gill, Satellite Orbits, 3.5.2 and Table 3.8 (mean
 *    solar activity, 100..1000 km), diurnal bulge lagging the Sun by 30 deg, exponent hp_n
 *    (2 for low inclination .. 6 for polar orbits). See atmosphere.c for the F10.7 dependence. */
#ifndef CHL_ATMOSPHERE_H
#define CHL_ATMOSPHERE_H

typedef enum { CHL_ATM_EXPONENTIAL = 0, CHL_ATM_HARRIS_PRIESTER = 1 } chl_atm_model_t;
typedef struct {
    chl_atm_model_t model;
    double f107;   /* 10.7 cm solar flux (sfu), used by Harris-Priester; <= 0 means the mean table */
    int hp_n;      /* Harris-Priester exponent n (2..6); <= 0 means 4 */
} chl_atm_t;

/* Density in kg/m^3 at altitude alt_m (m, above the ellipsoid). r_eci_m and r_sun_eci_m (m, ECI)
 * orient the diurnal bulge for Harris-Priester and may be NULL for the exponential model. */
double chl_atm_density(const chl_atm_t *a, const double r_eci_m[3], const double r_sun_eci_m[3], double alt_m);

/* The two models directly. */
double chl_atm_exponential(double alt_m);
double chl_atm_harris_priester(const double r_eci_m[3], const double r_sun_eci_m[3], double alt_m,
                               int n, double f107);

/* Velocity relative to the co-rotating atmosphere: v_rel = v - omega_E x r (omega_E along ECI z). */
void chl_atm_vrel(const double r_eci_m[3], const double v_eci_ms[3], double v_rel_ms[3]);

#endif /* CHL_ATMOSPHERE_H */
