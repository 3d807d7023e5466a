/* International Geomagnetic Reference Field, generations 13 and 14, to degree 13 with secular variation.
 *
 * Coefficients come from the official IAGA .SHC files (rt_core/data/igrf/), turned into C tables by
 * rt_core/gen/igrf_gen.py. Between the 5-year epochs the main-field coefficients are interpolated
 * linearly; after the last main-field epoch the secular variation (degree 1..8) carries them to the end
 * of the model (IGRF-13: 1900..2025, IGRF-14: 1900..2030).
 *
 * Units follow the field's convention: radius in km, angles in rad, field in nT; the simulation's fast
 * path chl_igrf_eval_ecef() takes metres and returns tesla. Geocentric NED means X north = -B_theta,
 * Y east = B_phi, Z down = -B_r on the sphere through the point (reference radius 6371.2 km).
 */
#ifndef CHL_IGRF_H
#define CHL_IGRF_H

#include <stddef.h>

#define CHL_IGRF_RE_KM 6371.2  /* geomagnetic reference radius a */

typedef enum { CHL_IGRF13 = 13, CHL_IGRF14 = 14 } chl_igrf_model_t;

/* Schmidt semi-normalised Gauss coefficients g[n][m], h[n][m] (nT) at one date; nmax <= 13 may be
 * lowered by the caller to truncate the expansion. */
typedef struct { int nmax; double year; double g[14][14], h[14][14]; } chl_igrf_coef_t;

/* Coefficients of model m at decimal_year. Returns CHL_OK, CHL_E_RANGE for a date outside the model
 * (or NaN), CHL_E_ARG for an unknown model or a NULL pointer. */
int chl_igrf_coef_at(chl_igrf_model_t m, double decimal_year, chl_igrf_coef_t *c);

/* First and last decimal year of model m; CHL_E_ARG for an unknown model. */
int chl_igrf_span(chl_igrf_model_t m, double *first_year, double *last_year);

/* Field at geocentric radius r_km, colatitude and east longitude (rad), as geocentric N, E, D (nT).
 * Finite at the poles (there the north direction is taken along the meridian of lon_rad). */
void chl_igrf_eval_geocentric(const chl_igrf_coef_t *c, double r_km, double colat_rad, double lon_rad,
                              double b_ned_nt[3]);

/* Field at an ECEF position (m) as an ECEF vector (T). No trigonometric calls: the simulation's
 * per-step path. On the polar axis the field is the limit along the prime meridian. */
void chl_igrf_eval_ecef(const chl_igrf_coef_t *c, const double r_ecef_m[3], double b_ecef_t[3]);

/* Field at WGS-84 geodetic latitude, longitude (rad) and height alt_km, as geodetic N, E, D (nT):
 * converted to geocentric, evaluated, and the vector rotated back to the ellipsoid's local frame
 * (as the IAGA/BGS reference code does). CHL_E_RANGE for a date outside the model or an invalid
 * position, CHL_E_ARG for an unknown model. */
int chl_igrf_geodetic(chl_igrf_model_t m, double year, double lat_rad, double lon_rad, double alt_km,
                      double b_ned_nt[3]);

/* Array forms for Python (loops in C; coefficients recomputed only when the year changes).
 * b_ned_nt holds 3*n values. On a failure returns its code and sets *bad_index (if not NULL) to the
 * first failing element; the elements before it are filled. */
int chl_igrf_geocentric_array(chl_igrf_model_t m, size_t n, const double *year, const double *r_km,
                              const double *colat_rad, const double *lon_rad, double *b_ned_nt,
                              size_t *bad_index);
int chl_igrf_geodetic_array(chl_igrf_model_t m, size_t n, const double *year, const double *lat_rad,
                            const double *lon_rad, const double *alt_km, double *b_ned_nt, size_t *bad_index);
int chl_igrf_ecef_array(chl_igrf_model_t m, size_t n, const double *year, const double *r_ecef_m,
                        double *b_ecef_t, size_t *bad_index);

#endif /* CHL_IGRF_H */
