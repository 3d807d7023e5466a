/* unity.h: the few Unity assertions the sketches' `pio test -e native` suites use, so that CI
 * (where PlatformIO cannot download Unity) still compiles and runs those suites on the host:
 * firmware/tests/test_fw_pio_native.py. A failed assertion prints file:line and the test counts as
 * failed; UNITY_END() returns the number of failed tests (the process exit status). */
#ifndef FW_UNITY_SHIM_H
#define FW_UNITY_SHIM_H

#include <math.h>
#include <stdio.h>

static int unity_failed_tests, unity_tests, unity_cur_failed;

void setUp(void);
void tearDown(void);

#define UNITY_FAIL_(msg, a, b)                                                              \
    do {                                                                                    \
        printf("%s:%d: %s (%g vs %g)\n", __FILE__, __LINE__, msg, (double)(a), (double)(b)); \
        unity_cur_failed = 1;                                                               \
        return;                                                                             \
    } while (0)
#define UNITY_EQ_(a, b, T)                                                                  \
    do {                                                                                    \
        T ua_ = (T)(a), ub_ = (T)(b);                                                       \
        if (ua_ != ub_) UNITY_FAIL_("expected " #a " == " #b, ua_, ub_);                    \
    } while (0)

#define TEST_ASSERT_TRUE(c) do { if (!(c)) UNITY_FAIL_("expected true: " #c, 0, 1); } while (0)
#define TEST_ASSERT_EQUAL_INT(e, a) UNITY_EQ_(e, a, long)
#define TEST_ASSERT_EQUAL_INT16(e, a) UNITY_EQ_(e, a, short)
#define TEST_ASSERT_EQUAL_INT32(e, a) UNITY_EQ_(e, a, long)
#define TEST_ASSERT_EQUAL_HEX8(e, a) UNITY_EQ_(e, a, unsigned char)
#define TEST_ASSERT_EQUAL_FLOAT(e, a) TEST_ASSERT_FLOAT_WITHIN(1e-5f * fabsf((float)(e)) + 1e-37f, e, a)
#define TEST_ASSERT_FLOAT_WITHIN(d, e, a)                                                   \
    do {                                                                                    \
        float ud_ = (float)(d), ue_ = (float)(e), ua_ = (float)(a);                         \
        if (!(fabsf(ua_ - ue_) <= ud_)) UNITY_FAIL_("expected " #a " within " #d " of " #e, ua_, ue_); \
    } while (0)

#define UNITY_BEGIN() (unity_failed_tests = unity_tests = 0)
#define RUN_TEST(fn)                                        \
    do {                                                    \
        unity_cur_failed = 0;                               \
        setUp();                                            \
        fn();                                               \
        tearDown();                                         \
        unity_tests++;                                      \
        unity_failed_tests += unity_cur_failed;             \
        printf("%s: %s\n", #fn, unity_cur_failed ? "FAIL" : "PASS"); \
    } while (0)
#define UNITY_END() (printf("%d tests, %d failures\n", unity_tests, unity_failed_tests), unity_failed_tests)

#endif /* FW_UNITY_SHIM_H */
