/* pio test -e native: the Helmholtz controller on the host (Unity).
 * The full native suite is firmware/tests/test_fw_helmholtz.py (pytest + cffi, R-L coil model). */
#include <unity.h>

#include "helmholtz/helmholtz.h"

static fw_hh_t hh;

void setUp(void)
{
    fw_hh_cal_t cal;
    fw_hh_cal_default(&cal);
    fw_hh_init(&hh, &cal);
}

void tearDown(void) {}

static void test_setpoint_to_current(void)
{
    const float B[3] = {1e-4f, -0.5e-4f, 0.0f};
    TEST_ASSERT_EQUAL_INT(FW_HH_OK, fw_hh_setpoint(&hh, B, 0));
    TEST_ASSERT_FLOAT_WITHIN(1e-5f, 1.0f, hh.i_target[0]);
    TEST_ASSERT_FLOAT_WITHIN(1e-5f, -0.5f, hh.i_target[1]);
}

static void test_watchdog_zeroes_duty_within_100ms(void)
{
    const float B[3] = {2e-4f, 2e-4f, 2e-4f};
    const uint16_t adc[3] = {512, 512, 512};
    fw_hh_setpoint(&hh, B, 0);
    for (uint32_t t = 0; t <= 100000u; t += 1000u) fw_hh_step(&hh, adc, t, 1e-3f);
    TEST_ASSERT_TRUE(hh.faults & FW_HH_F_WATCHDOG);
    for (int i = 0; i < 3; i++) TEST_ASSERT_EQUAL_FLOAT(0.0f, hh.duty[i]);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_setpoint_to_current);
    RUN_TEST(test_watchdog_zeroes_duty_within_100ms);
    return UNITY_END();
}
