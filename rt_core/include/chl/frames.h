/* Reference frames of rt_core: TEME, ECI (= GCRS axes), ECEF (= ITRS), WGS-84 geodetic,
 * spherical LLA (mean radius 6371.2 km, as in the paper), LVLH, and helpers to move vectors and
 * rotations between them. IAU 2006/2000A precession-nutation and Earth rotation through ERFA.
 *
 * Conventions: a DCM R_ab maps frame-b components to frame-a components, v_a = R_ab v_b.
 * Positions in the functions taking "any consistent length unit" may be in m or km; velocities
 * are then in the same unit per second. */
#ifndef CHL_FRAMES_H
#define CHL_FRAMES_H

#include "chl/time.h"

/* Earth's nominal mean angular velocity (IERS Conventions 2010, rad/s), used for the wind of the
 * co-rotating atmosphere and velocity transforms. */
#define CHL_OMEGA_EARTH_RAD_S 7.292115e-5

/* ---- TEME (the SGP4 output frame) ---------------------------------------------------------- */

/* TEME -> GCRS (ECI): TEME -> PEF by GMST 1982 (eraGmst82 on UT1), PEF -> ITRS by polar motion
 * (eraPom00 with s' = 0, as Vallado and astropy), then ITRS -> GCRS by the full IAU 2006/2000A
 * CIO-based transform (eraC2i06a, eraEra00, eraSp00). The velocity carries the Earth-rotation
 * terms of both rotations. v_teme and v_gcrs may both be NULL (position only). */
void chl_teme_to_gcrs(chl_jd_t utc, const chl_eop_t *eop, const double r_teme[3], const double v_teme[3],
                      double r_gcrs[3], double v_gcrs[3]);
/* TEME -> ITRS (ECEF): the first two steps above. v may be NULL. */
void chl_teme_to_itrs(chl_jd_t utc, const chl_eop_t *eop, const double r_teme[3], const double v_teme[3],
                      double r_itrs[3], double v_itrs[3]);

/* ---- GCRS <-> ITRS, full accuracy (a few microseconds per call) ----------------------------- */

/* The full GCRS -> ITRS matrix at a UTC date: R = W(xp, yp, s') R3(ERA) C(X, Y, s), r_ecef = R r_eci. */
void chl_gcrs_to_itrs_matrix_full(chl_jd_t utc, const chl_eop_t *eop, double R_ei[3][3]);
/* Position and (optional, NULL) velocity, with the Earth-rotation term v_e = R v_i - omega x r_e. */
void chl_gcrs_to_itrs(chl_jd_t utc, const chl_eop_t *eop, const double r_eci[3], const double v_eci[3],
                      double r_ecef[3], double v_ecef[3]);
void chl_itrs_to_gcrs(chl_jd_t utc, const chl_eop_t *eop, const double r_ecef[3], const double v_ecef[3],
                      double r_eci[3], double v_eci[3]);

/* ---- GCRS <-> ITRS, per-step fast path ------------------------------------------------------
 * The slow part (bias-precession-nutation C(X, Y, s), polar motion) is evaluated at an epoch,
 * with its first time derivative; later calls apply only C0 + dt*Cdot, the Earth rotation angle
 * (eraEra00) and the cached polar-motion matrix. Against the full matrix the error grows as dt^2
 * (measured in rt_core/tests/test_frames_earth_rot.py: 0.02 mas at 1 h, 0.7 mas at 6 h, 11 mas at
 * 1 day); re-run chl_earth_rot_init every CHL_EARTH_ROT_REFRESH_S (bound asserted: 0.1 mas).
 * The init costs ~0.2 ms (three eraC2i06a), the per-step matrix ~0.1 us. */
#define CHL_EARTH_ROT_REFRESH_S 3600
typedef struct {
    chl_jd_t epoch_utc;      /* epoch of the cached slow part */
    double dut1_s;           /* UT1 - UTC used for the Earth rotation angle */
    double c2i[3][3];        /* GCRS -> CIRS at the epoch */
    double c2i_rate[3][3];   /* its derivative, per second */
    double pom[3][3];        /* TIRS -> ITRS (polar motion, s') */
} chl_earth_rot_t;

void chl_earth_rot_init(chl_earth_rot_t *er, chl_jd_t utc, const chl_eop_t *eop);
/* r_ecef = R_ei r_eci at a UTC date near the epoch (fast: one sin/cos pair and ~60 flops). */
void chl_gcrs_to_itrs_matrix(const chl_earth_rot_t *er, chl_jd_t utc, double R_ei[3][3]);
/* The same with the Earth rotation angle given as its cosine and sine, for a caller that advances
 * ERA itself (the simulation steps it from an anchor instead of calling eraEra00 every 5 ms). */
void chl_gcrs_to_itrs_from_era(const chl_earth_rot_t *er, chl_jd_t utc, double cos_era, double sin_era,
                               double R_ei[3][3]);

/* ---- ECEF <-> geodetic WGS-84 and spherical ------------------------------------------------ */

/* WGS-84 geodetic latitude, longitude (rad, east positive, -pi..pi) and ellipsoidal height (m)
 * of an ECEF position in m (eraGc2gd; exact closed form, valid at the poles and at any height). */
void chl_ecef_to_geodetic(const double r_m[3], double *lat_rad, double *lon_rad, double *h_m);
void chl_geodetic_to_ecef(double lat_rad, double lon_rad, double h_m, double r_m[3]);

/* Spherical (geocentric) latitude, longitude and altitude above the paper's mean radius. */
#define CHL_MEAN_EARTH_RADIUS_M 6371200.0
void chl_ecef_to_spherical(const double r_m[3], double *lat_rad, double *lon_rad, double *alt_m);
void chl_spherical_to_ecef(double lat_rad, double lon_rad, double alt_m, double r_m[3]);

/* ---- LVLH ------------------------------------------------------------------------------------
 * The paper's LVLH: z toward nadir, y opposite the orbit normal, x completing the right-handed
 * triad (x = y cross z, which is the velocity direction for a circular orbit):
 *   z = -r/|r|,  y = -(r x v)/|r x v|,  x = y x z.
 * R_il has the LVLH x, y, z axes (in ECI) as its columns, so v_eci = R_il v_lvlh.
 * Returns CHL_OK, or CHL_E_ARG (R_il set to identity) when r = 0 or r is parallel to v. */
int chl_lvlh_dcm(const double r_eci[3], const double v_eci[3], double R_il[3][3]);

/* ---- helpers to move vectors and rotations between frames ----------------------------------- */
/* Any of the frames, by name, for chl_frame_dcm. NED is the local WGS-84 north-east-down frame at the
 * satellite's geodetic position (the frame of igrf_geodetic's field). */
typedef enum {
    CHL_RF_ECI = 0,   /* GCRS axes */
    CHL_RF_ECEF = 1,  /* ITRS */
    CHL_RF_TEME = 2,  /* SGP4's true equator, mean equinox */
    CHL_RF_LVLH = 3,  /* the paper's LVLH at (r_eci, v_eci) */
    CHL_RF_NED = 4     /* geodetic north, east, down at r_eci */
} chl_ref_frame_t;
#define CHL_RF_COUNT 5
/* R_to_from with v_to = R v_from for any two frames (free vectors: directions, fields, torques; and
 * positions, since every frame here has its origin at the Earth's centre except LVLH and NED, whose
 * origin is the satellite). ECEF, TEME and NED need the UTC date (and eop, NULL = zero); LVLH needs
 * r_eci_m and v_eci_ms, NED needs r_eci_m (metres: its geodetic latitude is taken). Arguments a
 * frame does not need are ignored and may be NULL. Returns CHL_OK; CHL_E_ARG for an unknown frame,
 * a missing state or a degenerate LVLH (r parallel to v); CHL_E_RANGE for a date ERFA rejects;
 * R is the identity on error. A rotation R_{from,body} becomes R_{to,body} = R_to_from R_{from,body}
 * (chl_frame_compose); a velocity between ECI and ECEF also needs the transport term, which
 * chl_gcrs_to_itrs / chl_itrs_to_gcrs add. */
int chl_frame_dcm(chl_ref_frame_t to, chl_ref_frame_t from, chl_jd_t utc, const chl_eop_t *eop,
                  const double r_eci_m[3], const double v_eci_ms[3], double R_to_from[3][3]);
void chl_frame_apply(const double R_ab[3][3], const double v_b[3], double v_a[3]);    /* v_a = R v_b */
void chl_frame_apply_t(const double R_ab[3][3], const double v_a[3], double v_b[3]);  /* v_b = R^T v_a */
void chl_frame_compose(const double R_ab[3][3], const double R_bc[3][3], double R_ac[3][3]);
/* A tensor or rotation operator X given in frame b, expressed in frame a: X_a = R_ab X_b R_ab^T. */
void chl_frame_similarity(const double R_ab[3][3], const double X_b[3][3], double X_a[3][3]);

#endif /* CHL_FRAMES_H */
