/* NRLMSISE-00 coefficient tables (nrlmsise00_data.c), private to nrlmsise00.c. The Fortran arrays
 * PD(150,9), PDL(25,2), PTL(100,4), PMA(100,10), PDM(10,8) are stored column-major, so here the
 * first C index is the Fortran's last: chl_msis_pd[j][i] = PD(i+1, j+1). */
#ifndef CHL_NRLMSISE00_DATA_H
#define CHL_NRLMSISE00_DATA_H

extern const double chl_msis_pt[150];      /* TINF */
extern const double chl_msis_pd[9][150];   /* He, O, N2, TLB, O2, Ar, H, N, anomalous O */
extern const double chl_msis_ps[150];      /* S (temperature gradient) */
extern const double chl_msis_pdl[2][25];   /* turbopause corrections */
extern const double chl_msis_ptl[4][100];  /* TN1(2..5): lower-thermosphere temperature nodes */
extern const double chl_msis_pma[10][100]; /* TN2, TN3 nodes and end gradients */
extern const double chl_msis_sam[100];     /* semiannual multiplier (unused by GTD7) */
extern const double chl_msis_ptm[10];      /* lower-boundary temperatures and heights */
extern const double chl_msis_pdm[8][10];   /* lower-boundary densities, turbopause parameters */
extern const double chl_msis_pavgm[10];    /* mean middle-atmosphere node temperatures */

#endif /* CHL_NRLMSISE00_DATA_H */
