/* NRLMSISE-00 empirical atmosphere model (Picone, Hedin, Drob & Aikin, J. Geophys. Res. 107(A12),
 * 1468, 2002), written here in C11 from the structure of NRL's reference Fortran (GTD7, GTD7D,
 * GTS7, GLOBE7, GLOB7S, DENSU, DENSM, TSELEC) and Dominik Brodowski's public-domain C port.
 * Coefficients: rt_core/src/nrlmsise00_data.c (the model's published BLOCK DATA GTD7BK).
 *
 * Inputs follow the model's own conventions (km, degrees, hours, sfu); outputs are SI.
 * Re-entrant: no static state (the reference keeps its intermediate values in COMMON blocks;
 * here they live in a per-call context). No allocation. */
#ifndef CHL_NRLMSISE00_H
#define CHL_NRLMSISE00_H

#define CHL_MSIS_NSW 24

typedef struct {
    int doy;            /* day of year, 1..366 (the model ignores the year) */
    double sec;         /* UT, seconds of the day */
    double alt_km;      /* geodetic altitude, km */
    double lat_deg;     /* geodetic latitude, deg */
    double lon_deg;     /* geodetic longitude, deg */
    double lst_h;       /* local apparent solar time, hours (the model's STL; usually sec/3600 + lon/15) */
    double f107a;       /* 81-day average of F10.7 centred on doy, sfu */
    double f107;        /* daily F10.7 of the previous day, sfu */
    double ap;          /* daily magnetic index Ap */
    /* ap array, used only when switch 9 is -1: [0] daily Ap, [1] 3-h ap now, [2] 3 h before,
     * [3] 6 h before, [4] 9 h before, [5] mean of the eight 3-h ap 12..33 h before,
     * [6] mean of the eight 3-h ap 36..57 h before */
    double ap_a[7];
} chl_msis_input_t;

/* The model's switches (TSELEC), indices as in the reference C port: [1..23] are Fortran SW(1..23)
 * (1 F10.7 effect, 2 time independent, 3 symmetric annual, 4 symmetric semiannual, 5 asymmetric
 * annual, 6 asymmetric semiannual, 7 diurnal, 8 semidiurnal, 9 daily Ap (-1: ap array),
 * 10 all UT/longitude effects, 11 longitudinal, 12 UT and mixed UT/longitude, 13 mixed Ap/UT/
 * longitude, 14 terdiurnal, 15 departures from diffusive equilibrium, 16 all TINF variations,
 * 17 all TLB variations, 18 all TN1 variations, 19 all S variations, 20 all TN2 variations,
 * 21 all NLB variations, 22 all TN3 variations, 23 turbopause-scale-height variations).
 * Value 1: on; 0: off; 2: main effect off but cross terms on. [0] is unused (output is SI). */
typedef struct {
    int switches[CHL_MSIS_NSW];
} chl_msis_flags_t;

typedef struct {
    /* number densities, m^-3: [0] He, [1] O, [2] N2, [3] O2, [4] Ar, [6] H, [7] N, [8] anomalous O;
     * [5] total mass density, kg/m^3 (GTD7: without anomalous O; GTD7D: with it) */
    double d[9];
    double t[2];        /* [0] exospheric temperature, [1] temperature at altitude, K */
} chl_msis_output_t;

/* All switches on (1), and switch 9 = 1 (daily Ap) or, with ap_array nonzero, -1 (ap history). */
void chl_msis_flags_default(chl_msis_flags_t *f, int ap_array);

/* GTD7: neutral densities and temperatures at one point (0..1000+ km). */
void chl_msis_gtd7(const chl_msis_input_t *in, const chl_msis_flags_t *f, chl_msis_output_t *out);

/* GTD7D: as GTD7, with d[5] the "effective" total mass density for drag, including anomalous
 * oxygen (the reference's recommendation above ~500 km, where it matters). */
void chl_msis_gtd7d(const chl_msis_input_t *in, const chl_msis_flags_t *f, chl_msis_output_t *out);

#endif /* CHL_NRLMSISE00_H */
