/* Strict TLE parser (chl/tle.h). Each field is read from its fixed columns; numbers are parsed here
 * (digits -> integer mantissa -> one correctly rounded division), so the result never depends on the
 * C locale and equals what strtod would give for the same digits. */
#include "chl/tle.h"

#include <erfa.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

typedef struct {
    const char *text; /* the line, at least CHL_TLE_LINE_LEN characters after the length check */
    int lineno;       /* 1 or 2 */
    char *err;
    size_t errlen;
} tle_line_t;

/* Writes "line L, columns A-B (field): message" into the error buffer and returns status. */
static int fail(const tle_line_t *l, int status, int c0, int c1, const char *field, const char *fmt, ...)
{
    if (l->err == NULL || l->errlen == 0)
        return status;
    int n;
    if (c0 == c1)
        n = snprintf(l->err, l->errlen, "line %d, column %d (%s): ", l->lineno, c0, field);
    else
        n = snprintf(l->err, l->errlen, "line %d, columns %d-%d (%s): ", l->lineno, c0, c1, field);
    if (n >= 0 && (size_t)n < l->errlen) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(l->err + n, l->errlen - (size_t)n, fmt, ap);
        va_end(ap);
    }
    return status;
}

/* Copies columns c0..c1 (1-based, inclusive) into buf (NUL-terminated). */
static void columns(const tle_line_t *l, int c0, int c1, char *buf)
{
    int n = c1 - c0 + 1;
    memcpy(buf, l->text + c0 - 1, (size_t)n);
    buf[n] = '\0';
}

static int is_digit(char c) { return c >= '0' && c <= '9'; }

int chl_tle_checksum(const char *line)
{
    int sum = 0;
    for (int i = 0; i < CHL_TLE_LINE_LEN - 1 && line[i] != '\0'; i++) {
        if (is_digit(line[i]))
            sum += line[i] - '0';
        else if (line[i] == '-')
            sum += 1;
    }
    return sum % 10;
}

/* Length (ignoring trailing blanks, CR, LF), printable characters, line number and checksum. */
static int check_line(const tle_line_t *l, unsigned flags)
{
    size_t len = strlen(l->text);
    while (len > 0 && (l->text[len - 1] == '\n' || l->text[len - 1] == '\r' || l->text[len - 1] == ' '))
        len--;
    if (len != CHL_TLE_LINE_LEN)
        return fail(l, CHL_E_PARSE, 1, CHL_TLE_LINE_LEN, "line length",
                    "%zu columns, expected %d", len, CHL_TLE_LINE_LEN);
    for (int i = 0; i < CHL_TLE_LINE_LEN; i++) {
        unsigned char c = (unsigned char)l->text[i];
        if (c < 0x20 || c > 0x7e)
            return fail(l, CHL_E_PARSE, i + 1, i + 1, "character", "non-printable byte 0x%02x", c);
    }
    if (l->text[0] != (char)('0' + l->lineno))
        return fail(l, CHL_E_PARSE, 1, 1, "line number", "expected '%d', found '%c'", l->lineno, l->text[0]);
    char c = l->text[CHL_TLE_LINE_LEN - 1];
    if (!is_digit(c))
        return fail(l, CHL_E_PARSE, 69, 69, "checksum", "'%c' is not a digit", c);
    int sum = chl_tle_checksum(l->text);
    if (!(flags & CHL_TLE_NO_CHECKSUM) && sum != c - '0')
        return fail(l, CHL_E_PARSE, 69, 69, "checksum", "found %c, computed %d", c, sum);
    return CHL_OK;
}

/* The separator columns must be blank. */
static int check_blanks(const tle_line_t *l, const int *cols, int n)
{
    for (int i = 0; i < n; i++)
        if (l->text[cols[i] - 1] != ' ')
            return fail(l, CHL_E_PARSE, cols[i], cols[i], "separator", "expected a blank, found '%c'",
                        l->text[cols[i] - 1]);
    return CHL_OK;
}

/* Unsigned integer, right-justified (leading blanks allowed); an all-blank field is 0 if blank_ok. */
static int parse_uint(const tle_line_t *l, int c0, int c1, const char *name, int blank_ok, long *out)
{
    char buf[16];
    columns(l, c0, c1, buf);
    const char *p = buf;
    while (*p == ' ')
        p++;
    if (*p == '\0') {
        *out = 0;
        return blank_ok ? CHL_OK : fail(l, CHL_E_PARSE, c0, c1, name, "blank");
    }
    long v = 0;
    for (; *p; p++) {
        if (!is_digit(*p))
            return fail(l, CHL_E_PARSE, c0, c1, name, "'%s' is not an unsigned integer", buf);
        v = v * 10 + (*p - '0');
    }
    *out = v;
    return CHL_OK;
}

/* Decimal number "[blanks][sign]digits[.digits]" or "[sign].digits", right-justified. The value is
 * the integer mantissa divided by a power of ten: one rounding, like strtod. */
static int parse_fixed(const tle_line_t *l, int c0, int c1, const char *name, int signed_ok, double *out)
{
    char buf[16];
    columns(l, c0, c1, buf);
    const char *p = buf;
    while (*p == ' ')
        p++;
    double sign = 1.0;
    if (signed_ok && (*p == '-' || *p == '+')) {
        sign = (*p == '-') ? -1.0 : 1.0;
        p++;
    }
    long long mant = 0;
    int ndig = 0, nfrac = 0, seen_point = 0;
    for (; *p; p++) {
        if (is_digit(*p)) {
            mant = mant * 10 + (*p - '0');
            ndig++;
            nfrac += seen_point;
        } else if (*p == '.' && !seen_point) {
            seen_point = 1;
        } else {
            return fail(l, CHL_E_PARSE, c0, c1, name, "'%s' is not a decimal number", buf);
        }
    }
    if (ndig == 0)
        return fail(l, CHL_E_PARSE, c0, c1, name, "'%s' has no digits", buf);
    *out = sign * ((double)mant / pow(10.0, nfrac));
    return CHL_OK;
}

/* "Implied decimal point with exponent" fields such as " 28098-4" = 0.28098e-4: sign column
 * (blank, '+' or '-'), five mantissa digits (leading blanks read as zeros), exponent sign, one digit. */
static int parse_exp(const tle_line_t *l, int c0, const char *name, double *out)
{
    char buf[16];
    int c1 = c0 + 7;
    columns(l, c0, c1, buf);
    char s = buf[0];
    if (s != ' ' && s != '+' && s != '-')
        return fail(l, CHL_E_PARSE, c0, c1, name, "'%s': bad mantissa sign '%c'", buf, s);
    long mant = 0;
    int leading = 1;
    for (int i = 1; i <= 5; i++) {
        if (buf[i] == ' ' && leading)
            continue;
        leading = 0;
        if (!is_digit(buf[i]))
            return fail(l, CHL_E_PARSE, c0, c1, name, "'%s': the mantissa must be 5 digits", buf);
        mant = mant * 10 + (buf[i] - '0');
    }
    char es = buf[6], ed = buf[7];
    if ((es != '+' && es != '-' && es != ' ') || !is_digit(ed))
        return fail(l, CHL_E_PARSE, c0, c1, name, "'%s': the exponent must be a sign and a digit", buf);
    int e = (es == '-') ? -(ed - '0') : (ed - '0');
    double v = ((double)mant / 1.0e5) * pow(10.0, e);
    *out = (s == '-') ? -v : v;
    return CHL_OK;
}

/* Columns 3-7: up to five digits (leading blanks allowed) or alpha-5 (letter + four digits). */
static int parse_satnum(const tle_line_t *l, long *num, char str[6])
{
    char buf[8];
    columns(l, 3, 7, buf);
    char c = buf[0];
    if (c >= 'A' && c <= 'Z') {
        if (c == 'I' || c == 'O')
            return fail(l, CHL_E_PARSE, 3, 7, "satellite number", "'%s': alpha-5 does not use I or O", buf);
        for (int i = 1; i < 5; i++)
            if (!is_digit(buf[i]))
                return fail(l, CHL_E_PARSE, 3, 7, "satellite number", "'%s': alpha-5 needs 4 digits", buf);
        /* A=10 .. H=17, J=18 .. N=22, P=23 .. Z=33: the letters skip I and O */
        int v = c - 'A' + 10 - (c > 'I') - (c > 'O');
        *num = v * 10000L + (buf[1] - '0') * 1000 + (buf[2] - '0') * 100 + (buf[3] - '0') * 10 + (buf[4] - '0');
    } else {
        int rc = parse_uint(l, 3, 7, "satellite number", 0, num);
        if (rc != CHL_OK)
            return rc;
    }
    for (int i = 0; i < 5; i++)
        str[i] = (buf[i] == ' ') ? '0' : buf[i];
    str[5] = '\0';
    return CHL_OK;
}

static int is_leap(int y) { return (y % 4 == 0 && y % 100 != 0) || y % 400 == 0; }

/* Columns 19-32: two-digit year and day of year "DDD.DDDDDDDD"; the fraction is kept exact. */
static int parse_epoch(const tle_line_t *l, chl_tle_t *t)
{
    long yy;
    int rc = parse_uint(l, 19, 20, "epoch year", 0, &yy);
    if (rc != CHL_OK)
        return rc;
    t->epoch_year = (int)(yy < 57 ? 2000 + yy : 1900 + yy);
    double day;
    rc = parse_fixed(l, 21, 32, "epoch day", 0, &day);
    if (rc != CHL_OK)
        return rc;
    char buf[16];
    columns(l, 21, 32, buf);
    const char *dot = strchr(buf, '.');
    long iday = 0;
    long long frac = 0;
    int nfrac = 0;
    for (const char *p = buf; *p && p != dot; p++)
        if (is_digit(*p))
            iday = iday * 10 + (*p - '0');
    for (const char *p = dot ? dot + 1 : buf + strlen(buf); *p; p++, nfrac++)
        frac = frac * 10 + (*p - '0');
    int ndays = is_leap(t->epoch_year) ? 366 : 365;
    if (iday < 1 || iday > ndays)
        return fail(l, CHL_E_RANGE, 21, 32, "epoch day", "%s is outside 1..%d for %d", buf, ndays,
                    t->epoch_year);
    t->epoch_day = day;
    /* jd1: 0 h of the epoch day (ERFA's calendar), exact; jd2: the day fraction from its digits */
    double djm0, djm;
    if (eraCal2jd(t->epoch_year, 1, 1, &djm0, &djm) != 0)
        return fail(l, CHL_E_RANGE, 19, 20, "epoch year", "%d is outside ERFA's calendar", t->epoch_year);
    t->epoch_utc.jd1 = (djm0 + djm) + (double)(iday - 1);
    t->epoch_utc.jd2 = (double)frac / pow(10.0, nfrac);
    return CHL_OK;
}

/* A decimal angle field within [lo, hi] degrees. */
static int parse_angle(const tle_line_t *l, int c0, int c1, const char *name, double lo, double hi, double *out)
{
    int rc = parse_fixed(l, c0, c1, name, 0, out);
    if (rc != CHL_OK)
        return rc;
    if (!(*out >= lo && *out <= hi)) {
        char buf[16];
        columns(l, c0, c1, buf);
        return fail(l, CHL_E_RANGE, c0, c1, name, "%s is outside %g..%g deg", buf, lo, hi);
    }
    return CHL_OK;
}

static int parse_line1(const tle_line_t *l, chl_tle_t *t)
{
    static const int blanks[] = {2, 9, 18, 33, 44, 53, 62, 64};
    int rc = check_blanks(l, blanks, (int)(sizeof blanks / sizeof blanks[0]));
    if (rc == CHL_OK)
        rc = parse_satnum(l, &t->satnum, t->satnum_str);
    if (rc != CHL_OK)
        return rc;
    char c = l->text[7];
    if (c != 'U' && c != 'C' && c != 'S' && c != ' ')
        return fail(l, CHL_E_PARSE, 8, 8, "classification", "'%c' is not U, C or S", c);
    t->classification = c;
    columns(l, 10, 17, t->intldesg);
    for (int i = 7; i >= 0 && t->intldesg[i] == ' '; i--)
        t->intldesg[i] = '\0';
    long v;
    if ((rc = parse_epoch(l, t)) != CHL_OK ||
        (rc = parse_fixed(l, 34, 43, "first derivative of mean motion", 1, &t->ndot_revday2)) != CHL_OK ||
        (rc = parse_exp(l, 45, "second derivative of mean motion", &t->nddot_revday3)) != CHL_OK ||
        (rc = parse_exp(l, 54, "bstar", &t->bstar)) != CHL_OK)
        return rc;
    if ((rc = parse_uint(l, 63, 63, "ephemeris type", 1, &v)) != CHL_OK)
        return rc;
    t->ephemeris_type = (int)v;
    if ((rc = parse_uint(l, 65, 68, "element set number", 1, &v)) != CHL_OK)
        return rc;
    t->element_number = (int)v;
    return CHL_OK;
}

static int parse_line2(const tle_line_t *l, chl_tle_t *t)
{
    static const int blanks[] = {2, 8, 17, 26, 34, 43, 52};
    int rc = check_blanks(l, blanks, (int)(sizeof blanks / sizeof blanks[0]));
    if (rc != CHL_OK)
        return rc;
    long num;
    char str[6];
    if ((rc = parse_satnum(l, &num, str)) != CHL_OK)
        return rc;
    if (num != t->satnum)
        return fail(l, CHL_E_PARSE, 3, 7, "satellite number", "%s differs from line 1's %s", str, t->satnum_str);
    long ecc_digits;
    if ((rc = parse_angle(l, 9, 16, "inclination", 0.0, 180.0, &t->incl_deg)) != CHL_OK ||
        (rc = parse_angle(l, 18, 25, "right ascension of ascending node", 0.0, 360.0, &t->raan_deg)) != CHL_OK ||
        (rc = parse_uint(l, 27, 33, "eccentricity", 0, &ecc_digits)) != CHL_OK ||
        (rc = parse_angle(l, 35, 42, "argument of perigee", 0.0, 360.0, &t->argp_deg)) != CHL_OK ||
        (rc = parse_angle(l, 44, 51, "mean anomaly", 0.0, 360.0, &t->mean_anomaly_deg)) != CHL_OK ||
        (rc = parse_fixed(l, 53, 63, "mean motion", 0, &t->mean_motion_revday)) != CHL_OK ||
        (rc = parse_uint(l, 64, 68, "revolution number", 1, &t->rev_number)) != CHL_OK)
        return rc;
    t->ecc = (double)ecc_digits / 1.0e7; /* 7 digits: always within 0..1 */
    if (!(t->mean_motion_revday > 0.0))
        return fail(l, CHL_E_RANGE, 53, 63, "mean motion", "%.8f rev/day must be positive", t->mean_motion_revday);
    return CHL_OK;
}

int chl_tle_parse_flags(const char *line1, const char *line2, unsigned flags, chl_tle_t *tle,
                        char *err, size_t errlen)
{
    if (err != NULL && errlen > 0)
        err[0] = '\0';
    if (line1 == NULL || line2 == NULL || tle == NULL) {
        if (err != NULL && errlen > 0)
            snprintf(err, errlen, "NULL argument");
        return CHL_E_ARG;
    }
    memset(tle, 0, sizeof *tle);
    tle_line_t l1 = {line1, 1, err, errlen}, l2 = {line2, 2, err, errlen};
    int rc = check_line(&l1, flags);
    if (rc == CHL_OK)
        rc = check_line(&l2, flags);
    if (rc == CHL_OK)
        rc = parse_line1(&l1, tle);
    if (rc == CHL_OK)
        rc = parse_line2(&l2, tle);
    return rc;
}

int chl_tle_parse(const char *line1, const char *line2, chl_tle_t *tle, char *err, size_t errlen)
{
    return chl_tle_parse_flags(line1, line2, 0u, tle, err, errlen);
}
