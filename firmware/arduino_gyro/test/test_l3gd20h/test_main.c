/* pio test -e native: the L3GD20H model through its register map, on the host (Unity).
 * The full native suite is firmware/tests/test_fw_l3gd20h.py (pytest + cffi). */
#include <unity.h>

#include "l3gd20h/l3gd20h.h"

static fw_l3gd20h_t chip;

void setUp(void)
{
    sm_config_t cfg;
    sm_config_default(&cfg, 1.0f, -32768, 32767);
    fw_l3gd20h_init(&chip, FW_L3GD20H_ADDR_HIGH, &cfg);
}

void tearDown(void) {}

static void write_reg(uint8_t reg, uint8_t v) { fw_regmap_master_write(fw_l3gd20h_regmap(&chip), reg, &v, 1); }

static void read_regs(uint8_t sub, uint8_t *out, uint8_t n) { fw_regmap_master_read(fw_l3gd20h_regmap(&chip), sub, out, n); }

static void test_who_am_i(void)
{
    uint8_t v;
    read_regs(FW_L3GD20H_WHO_AM_I, &v, 1);
    TEST_ASSERT_EQUAL_HEX8(0xD7, v);
}

static void test_one_gauss_burst(void)
{
    const float b[3] = {1.7453293f, -1.7453293f, 0.0f}; /* 100 dps */
    uint8_t out[6];
    write_reg(FW_L3GD20H_CTRL1, 0x0F);
    
    fw_l3gd20h_push_truth(&chip, 0, b);
    fw_l3gd20h_tick(&chip, 0);
    read_regs(FW_L3GD20H_OUT_X_L | FW_REGMAP_AUTOINC, out, 6);
    TEST_ASSERT_EQUAL_INT16(11429, (int16_t)(out[0] | out[1] << 8));
    TEST_ASSERT_EQUAL_INT16(-11429, (int16_t)(out[2] | out[3] << 8));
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
