/* pio test -e native: the LIS3MDL model through its register map, on the host (Unity).
 * The full native suite is firmware/tests/test_fw_lis3mdl.py (pytest + cffi). */
#include <unity.h>

#include "lis3mdl/lis3mdl.h"

static fw_lis3mdl_t chip;

void setUp(void)
{
    sm_config_t cfg;
    sm_config_default(&cfg, 1.0f, -32768, 32767);
    fw_lis3mdl_init(&chip, FW_LIS3MDL_ADDR_HIGH, &cfg);
}

void tearDown(void) {}

static void write_reg(uint8_t reg, uint8_t v) { fw_regmap_master_write(fw_lis3mdl_regmap(&chip), reg, &v, 1); }

static void read_regs(uint8_t sub, uint8_t *out, uint8_t n) { fw_regmap_master_read(fw_lis3mdl_regmap(&chip), sub, out, n); }

static void test_who_am_i(void)
{
    uint8_t v;
    read_regs(FW_LIS3MDL_WHO_AM_I, &v, 1);
    TEST_ASSERT_EQUAL_HEX8(0x3D, v);
}

static void test_one_gauss_burst(void)
{
    const float b[3] = {1e-4f, -1e-4f, 0.0f};
    uint8_t out[6];
    write_reg(FW_LIS3MDL_CTRL_REG1, 0x1C);
    write_reg(FW_LIS3MDL_CTRL_REG3, 0x00);
    fw_lis3mdl_push_truth(&chip, 0, b);
    fw_lis3mdl_tick(&chip, 0);
    read_regs(FW_LIS3MDL_OUT_X_L | FW_REGMAP_AUTOINC, out, 6);
    TEST_ASSERT_EQUAL_INT16(6842, (int16_t)(out[0] | out[1] << 8));
    TEST_ASSERT_EQUAL_INT16(-6842, (int16_t)(out[2] | out[3] << 8));
}

static void test_negative_half_rounds_away(void)
{
    TEST_ASSERT_EQUAL_INT32(-3, sm_quantize(-0.625f, 0.25f, -32768, 32767));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_who_am_i);
    RUN_TEST(test_one_gauss_burst);
    RUN_TEST(test_negative_half_rounds_away);
    return UNITY_END();
}
