/* Two-line element sets (NORAD TLE), parsed strictly.
 *
 * Layout (columns are 1-based, as in the Space-Track/CelesTrak format documentation):
 *   line 1: 1 line number, 3-7 satellite number, 8 classification, 10-17 international designator,
 *           19-20 epoch year, 21-32 epoch day of year, 34-43 ndot/2, 45-52 nddot/6 (implied decimal
 *           point and exponent), 54-61 B*, 63 ephemeris type, 65-68 element set number, 69 checksum
 *   line 2: 1 line number, 3-7 satellite number, 9-16 inclination, 18-25 RAAN, 27-33 eccentricity
 *           (implied leading decimal point), 35-42 argument of perigee, 44-51 mean anomaly,
 *           53-63 mean motion, 64-68 revolution number, 69 checksum
 * Checks: the line numbers, length (69 columns; trailing blanks, CR and LF are ignored), the modulo-10
 * checksum (digits count their value, '-' counts 1), the blank separator columns, each field's syntax,
 * the satellite number being the same on both lines, and the ranges of the angles, the epoch day and
 * the mean motion. The satellite number may be alpha-5 ("A0000" = 100000; letters I and O unused).
 * On failure the message names the line, the columns and the field, e.g.
 *   "line 2, columns 9-16 (inclination): 181.0000 is outside 0..180 deg". */
#ifndef CHL_TLE_H
#define CHL_TLE_H

#include <stddef.h>

#include "chl/jd.h"
#include "chl/status.h"

#define CHL_TLE_LINE_LEN 69

/* Flags of chl_tle_parse_flags(). */
#define CHL_TLE_NO_CHECKSUM 1u /* accept a wrong checksum digit (verification files with edited lines) */

typedef struct {
    long satnum;             /* catalogue number; alpha-5 decoded */
    char satnum_str[6];      /* columns 3-7 as written, leading blanks turned into '0' */
    char classification;     /* 'U', 'C', 'S' or ' ' */
    char intldesg[9];        /* columns 10-17, trailing blanks removed */
    int epoch_year;          /* four digits: 57..99 -> 1957..1999, 00..56 -> 2000..2056 */
    double epoch_day;        /* day of the year with fraction, 1.0 = 1 January 0 h */
    chl_jd_t epoch_utc;      /* jd1 = 0 h of the epoch day (x.5), jd2 = fraction of the day, exact digits */
    double ndot_revday2;     /* first derivative of the mean motion divided by 2, rev/day^2 */
    double nddot_revday3;    /* second derivative of the mean motion divided by 6, rev/day^3 */
    double bstar;            /* B* drag term, 1/earth radii */
    int ephemeris_type;      /* column 63; 0 when blank */
    int element_number;      /* columns 65-68; 0 when blank */
    double incl_deg;         /* inclination, 0..180 */
    double raan_deg;         /* right ascension of the ascending node, 0..360 */
    double ecc;              /* eccentricity, 0..1 */
    double argp_deg;         /* argument of perigee, 0..360 */
    double mean_anomaly_deg; /* mean anomaly, 0..360 */
    double mean_motion_revday; /* Kozai mean motion, rev/day, > 0 */
    long rev_number;         /* revolution number at epoch; 0 when blank */
} chl_tle_t;

/* Parses two lines (NUL-terminated; a line may end in CR/LF). Returns CHL_OK, CHL_E_PARSE (syntax,
 * checksum, columns), CHL_E_RANGE (a value outside its range) or CHL_E_ARG (NULL argument). On failure
 * err (if not NULL, errlen > 0) holds a message naming the line, columns and field; *tle is then
 * unspecified. */
int chl_tle_parse(const char *line1, const char *line2, chl_tle_t *tle, char *err, size_t errlen);
int chl_tle_parse_flags(const char *line1, const char *line2, unsigned flags, chl_tle_t *tle,
                        char *err, size_t errlen);

/* The modulo-10 checksum of the first 68 columns of a line (columns past the end count as blanks). */
int chl_tle_checksum(const char *line);

#endif /* CHL_TLE_H */
