/* The two-part Julian date shared by every rt_core module (ERFA convention: jd = jd1 + jd2,
 * usually jd1 = the day part and jd2 = the fraction, which keeps ~20 us precision over centuries).
 * chl/time.h includes this header; it is separate so that modules needing only the type
 * (e.g. TLE epochs) do not depend on the time-scale functions. */
#ifndef CHL_JD_H
#define CHL_JD_H

typedef struct {
    double jd1, jd2;
} chl_jd_t;

#endif /* CHL_JD_H */
