/* test_flat: the flat-configuration lexer (chl/flat.h): every value kind, every message, comments,
 * CRLF, table headers and a '#' inside a string. */
#include <stdio.h>
#include <string.h>
#include "chl/flat.h"

static int failed;

#define CHECK(cond, ...)                                   \
    do {                                                   \
        if (!(cond)) {                                     \
            printf("test_flat: FAIL %s:%d: ", __FILE__, __LINE__); \
            printf(__VA_ARGS__);                           \
            printf("\n");                                  \
            failed++;                                      \
        }                                                  \
    } while (0)

static const char *val(const char *text, chl_flat_value_t *v)
{
    return chl_flat_parse_value(text, text + strlen(text), v);
}

static void test_values(void)
{
    chl_flat_value_t v;
    CHECK(!val(" 0.005", &v) && v.type == CHL_FLAT_NUM && v.num[0] == 0.005, "number");
    CHECK(!val("-1.5e3 # comment", &v) && v.type == CHL_FLAT_NUM && v.num[0] == -1500.0, "number + comment");
    CHECK(!val("42", &v) && v.num[0] == 42.0, "integer");
    CHECK(!val("\"a # not a comment\" # a comment", &v) && v.type == CHL_FLAT_STR &&
          !strcmp(v.str, "a # not a comment"), "string with '#': got \"%s\"", v.str);
    CHECK(!val("\"\"", &v) && v.type == CHL_FLAT_STR && v.str[0] == 0, "empty string");
    CHECK(!val("true", &v) && v.type == CHL_FLAT_BOOL && v.num[0] == 1, "true");
    CHECK(!val("false#c", &v) && v.type == CHL_FLAT_BOOL && v.num[0] == 0, "false");
    CHECK(!val("[1, -2.5, 3e2]", &v) && v.type == CHL_FLAT_ARR && v.n == 3 && v.num[1] == -2.5 && v.num[2] == 300,
          "array");
    CHECK(!val("[ ]", &v) && v.type == CHL_FLAT_ARR && v.n == 0, "empty array");
    CHECK(!val("[1,2,]", &v) && v.n == 2, "trailing comma");
    /* the longest array the lexer holds, then one more */
    char buf[4 * CHL_FLAT_MAX_ARRAY + 8];
    size_t n = 0;
    buf[n++] = '[';
    for (int i = 0; i < CHL_FLAT_MAX_ARRAY; i++) n += (size_t)snprintf(buf + n, sizeof buf - n, "%d,", i % 10);
    buf[n - 1] = ']';
    buf[n] = 0;
    CHECK(!val(buf, &v) && v.n == CHL_FLAT_MAX_ARRAY && v.num[CHL_FLAT_MAX_ARRAY - 1] == 5, "full array");
    buf[n - 1] = ',';
    memcpy(buf + n, "1]", 3);
    const char *m = val(buf, &v);
    CHECK(m && !strcmp(m, "array too long"), "array too long: %s", m ? m : "(accepted)");
    /* a string of the maximum length, then one more */
    char s[CHL_FLAT_STR_MAX + 4];
    s[0] = '"';
    memset(s + 1, 'x', CHL_FLAT_STR_MAX);
    s[CHL_FLAT_STR_MAX + 1] = '"';
    s[CHL_FLAT_STR_MAX + 2] = 0;
    CHECK(!val(s, &v) && strlen(v.str) == CHL_FLAT_STR_MAX, "longest string");
    s[CHL_FLAT_STR_MAX + 1] = 'x';
    s[CHL_FLAT_STR_MAX + 2] = '"';
    s[CHL_FLAT_STR_MAX + 3] = 0;
    m = val(s, &v);
    CHECK(m && !strcmp(m, "string longer than 127 characters"), "string too long: %s", m ? m : "(accepted)");
    /* the value ends at eol even when the buffer goes on */
    const char *two = "7\nx = 1";
    CHECK(!chl_flat_parse_value(two, two + 1, &v) && v.num[0] == 7, "bounded by eol");
}

static void test_value_errors(void)
{
    static const struct { const char *text, *msg; } cases[] = {
        { "\"a\\tb\"", "escapes are not supported in strings" },
        { "\"abc", "unterminated string" },
        { "[1, x]", "expected a finite number in the array" },
        { "[1, nan]", "expected a finite number in the array" },
        { "[1 2]", "expected ',' or ']' in the array" },
        { "[1, 2", "expected ',' or ']' in the array" },
        { "nan", "expected a number, a \"string\", true/false or [numbers]" },
        { "inf", "expected a number, a \"string\", true/false or [numbers]" },
        { "-inf", "expected a number, a \"string\", true/false or [numbers]" },
        { "1e999", "expected a number, a \"string\", true/false or [numbers]" },
        { "yes", "expected a number, a \"string\", true/false or [numbers]" },
        { "", "expected a number, a \"string\", true/false or [numbers]" },
        { "0.005 junk", "unexpected text after the value" },
        { "\"a\" b", "unexpected text after the value" },
        { "truely", "unexpected text after the value" },
        { "[1] 2", "unexpected text after the value" },
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        chl_flat_value_t v;
        const char *m = val(cases[i].text, &v);
        CHECK(m && !strcmp(m, cases[i].msg), "'%s': expected \"%s\", got \"%s\"", cases[i].text, cases[i].msg,
              m ? m : "(accepted)");
    }
}

static const char *const OWNED[] = { "sim", "rt" };

/* Runs the iterator over text; fills keys[] ("line:key=value" each) and returns the result of the last call. */
static int collect(const char *text, char out[][64], int *n, char *err, size_t errlen)
{
    chl_flat_iter_t it;
    chl_flat_entry_t e;
    int rc;
    *n = 0;
    chl_flat_iter_init(&it, text, OWNED, 2);
    while ((rc = chl_flat_next(&it, &e, err, errlen)) > 0)
        snprintf(out[(*n)++], 64, "%d:%.*s=%.*s", e.line, (int)e.key_len, e.key, (int)(e.value_end - e.value), e.value);
    return rc;
}

static void test_lines(void)
{
    char out[16][64], err[160];
    int n;
    const char *text = "# a comment\r\n"
                       "sim.dt_s = 0.005 # step\r\n"
                       "\r\n"
                       "   \t\n"
                       "  rt.policy=\"fifo\"  \r\n"
                       "tcp.address = \"a#b\"\n"
                       "[telemetry]\n"
                       "rate = 5\n"
                       "[[other.list]]\n"
                       "x = 1\n";
    int rc = collect(text, out, &n, err, sizeof err);
    CHECK(rc == 0 && n == 3, "rc %d, %d entries", rc, n);
    CHECK(n > 0 && !strcmp(out[0], "2:sim.dt_s= 0.005 # step"), "entry 0: %s", out[0]);
    CHECK(n > 1 && !strcmp(out[1], "5:rt.policy=\"fifo\""), "entry 1 (CRLF, blanks trimmed): %s", out[1]);
    CHECK(n > 2 && !strcmp(out[2], "6:tcp.address= \"a#b\""), "entry 2: %s", out[2]);
    chl_flat_value_t v;
    chl_flat_iter_t it;
    chl_flat_entry_t e;
    chl_flat_iter_init(&it, "tcp.address = \"a#b\" # c\r\n", OWNED, 2);
    CHECK(chl_flat_next(&it, &e, err, sizeof err) == 1 && !chl_flat_parse_value(e.value, e.value_end, &v) &&
          !strcmp(v.str, "a#b"), "string with '#' through the iterator");
    CHECK(collect("", out, &n, err, sizeof err) == 0 && n == 0, "empty text");
    CHECK(collect("sim.a = 1", out, &n, err, sizeof err) == 0 && n == 1 && !strcmp(out[0], "1:sim.a= 1"),
          "no final newline");

    static const struct { const char *text, *msg; } bad[] = {
        { "sim.dt_s = 1\njust words\n", "line 2: expected `section.key = value`" },
        { "sim.dt_s\n", "line 1: expected `section.key = value`" },
        { "= 3\n", "line 1: expected `section.key = value`" },
        { "[other]\nnot a key\n", "line 2: expected `section.key = value`" },
        { "\n[]\n", "line 2: malformed table header" },
        { "[sim]\ndt_s = 1\n", "line 1: [sim]: table headers are not part of the flat form (write sim.key = value)" },
        { "[[rt.x]]\n", "line 1: [rt.x]: table headers are not part of the flat form (write rt.x.key = value)" },
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        err[0] = 0;
        rc = collect(bad[i].text, out, &n, err, sizeof err);
        CHECK(rc == -1 && !strcmp(err, bad[i].msg), "'%s': rc %d, expected \"%s\", got \"%s\"", bad[i].text, rc,
              bad[i].msg, err);
    }
    /* a malformed line still names what was read as its key */
    chl_flat_iter_init(&it, "\nrt.priority 5\n", OWNED, 2);
    CHECK(chl_flat_next(&it, &e, err, sizeof err) == -1 && e.line == 2 && e.key_len == 11 &&
          !strncmp(e.key, "rt.priority", 11), "key of a malformed line");
    /* ownership is by the section before the first '.' */
    CHECK(chl_flat_owned("sim.dt_s", 8, OWNED, 2) && chl_flat_owned("rt", 2, OWNED, 2) &&
          !chl_flat_owned("simx.a", 6, OWNED, 2) && !chl_flat_owned("tcp.port", 8, OWNED, 2), "owned");
}

int main(void)
{
    test_values();
    test_value_errors();
    test_lines();
    if (failed) {
        printf("test_flat: %d failed checks\n", failed);
        return 1;
    }
    printf("test_flat: ok\n");
    return 0;
}
