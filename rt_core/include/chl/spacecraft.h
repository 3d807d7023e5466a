/* The spacecraft: mass, inertia, centre of mass, surface plates and residual dipole, in body axes.
 * The default body frame follows the CubeSat Design Specification (CDS rev. 13): origin at the centre of
 * mass, -Z on the face with the deployment switch, +X on the face with the access port. */
#ifndef CHL_SPACECRAFT_H
#define CHL_SPACECRAFT_H

#define CHL_MAX_PLATES 32

typedef struct {
    double area_m2;     /* S_i */
    double n_b[3];      /* outward unit normal, body axes */
    double r_cp_b[3];   /* centre of pressure, body axes, from the body-frame origin (m) */
    double cd;          /* drag coefficient C_D */
    double r_spec;      /* specular reflectivity R_spec */
    double r_diff;      /* diffuse reflectivity R_diff */
} chl_plate_t;

typedef struct {
    double mass_kg;
    double J_b[3][3];            /* inertia about the centre of mass, body axes (kg m^2) */
    double com_b[3];             /* centre of mass in body axes, from the body-frame origin (m) */
    double residual_dipole_b[3]; /* A m^2 */
    int n_plates;
    chl_plate_t plate[CHL_MAX_PLATES];
} chl_spacecraft_t;

/* The default 3U CubeSat: 0.1 x 0.1 x 0.3405 m, 4 kg, uniform-box inertia, six plates with C_D 2.2,
 * R_spec 0.1, R_diff 0.2, centres of pressure at the face centres; origin at the centre of mass. */
void chl_spacecraft_default_3u(chl_spacecraft_t *sc);
/* Regenerates the six box plates for an a x b x c box (m) centred on the origin (keeps the optical
 * and drag coefficients of plate 0 if present, else the defaults). */
void chl_spacecraft_box_plates(chl_spacecraft_t *sc, double ax, double ay, double az);
/* Re-expresses the spacecraft in a user body frame: v_user = C (v_cds - origin_cds), C a proper rotation.
 * Inertia J' = C J C^T; plate normals and centres of pressure, centre of mass and dipole are transformed.
 * Returns 0, or CHL_E_ARG if C is not orthonormal with det +1 (to 1e-9). */
int chl_spacecraft_change_frame(chl_spacecraft_t *sc, const double C[3][3], const double origin_b[3]);
/* Physical checks: mass > 0, inertia symmetric positive definite (Cholesky), triangle inequalities,
 * plate areas >= 0, unit normals, 0 <= R_spec + R_diff <= 1. Returns 0 or CHL_E_RANGE with err naming the
 * configuration key (e.g. "spacecraft.inertia"). */
int chl_spacecraft_check(const chl_spacecraft_t *sc, char *err, unsigned long errlen);

#endif /* CHL_SPACECRAFT_H */
