/* arduino_gyro: the Arduino emulates an ST L3GD20H gyroscope on I2C (see ../README.md).
 * Thin glue: the chip is firmware/lib/l3gd20h, the link firmware/lib/fw_node, the shared
 * Arduino glue firmware/avr_common/sensor_sketch.h. */
#include <Arduino.h>

extern "C" {
#include "l3gd20h/l3gd20h.h"
}

#ifndef FW_SENSOR_ID
#define FW_SENSOR_ID 1
#endif
#define FW_CHIP_NAME "l3gd20h"

static fw_l3gd20h_t chip;

static int fw_chip_tick(uint64_t now_us) { return fw_l3gd20h_tick(&chip, now_us); }
static sm_state_t *fw_chip_model(void) { return fw_l3gd20h_model(&chip); }

#include "sensor_sketch.h"

void setup()
{
    uint8_t addr = fw_strap_high() ? FW_L3GD20H_ADDR_HIGH : FW_L3GD20H_ADDR_LOW;
    sm_config_t cfg;
    sm_config_default(&cfg, 1.0f, -32768, 32767);  /* LSB, range and ODR come from the registers */
    fw_l3gd20h_init(&chip, addr, &cfg);
    fw_l3gd20h_bind(&chip, &fw_node, FW_SENSOR_ID);
    fw_sensor_setup(fw_l3gd20h_regmap(&chip));
}

void loop() { fw_sensor_loop(); }
