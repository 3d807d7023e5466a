/* arduino_mag: the Arduino emulates an ST LIS3MDL magnetometer on I2C (see ../README.md).
 * Thin glue: the chip is firmware/lib/lis3mdl, the link firmware/lib/fw_node, the shared
 * Arduino glue firmware/avr_common/sensor_sketch.h. */
#include <Arduino.h>

extern "C" {
#include "lis3mdl/lis3mdl.h"
}

#ifndef FW_SENSOR_ID
#define FW_SENSOR_ID 0
#endif
#define FW_CHIP_NAME "lis3mdl"

static fw_lis3mdl_t chip;

static int fw_chip_tick(uint64_t now_us) { return fw_lis3mdl_tick(&chip, now_us); }
static sm_state_t *fw_chip_model(void) { return fw_lis3mdl_model(&chip); }

#include "sensor_sketch.h"

void setup()
{
    uint8_t addr = fw_strap_high() ? FW_LIS3MDL_ADDR_HIGH : FW_LIS3MDL_ADDR_LOW;
    sm_config_t cfg;
    sm_config_default(&cfg, 1.0f, -32768, 32767);  /* LSB, range and ODR come from the registers */
    fw_lis3mdl_init(&chip, addr, &cfg);
    fw_lis3mdl_bind(&chip, &fw_node, FW_SENSOR_ID);
    fw_sensor_setup(fw_lis3mdl_regmap(&chip));
}

void loop() { fw_sensor_loop(); }
