/* lis3mdl.h: register-exact model of the ST LIS3MDL magnetometer (DocID024204), prefix fw_lis3mdl_.
 *
 * Implemented: I2C addresses 0x1C (SDO/SA1 low) and 0x1E (high); WHO_AM_I (0x0F) = 0x3D;
 * CTRL_REG1..5 (0x20..0x24) with their reset values and writable bits; STATUS_REG (0x27);
 * OUT_X_L..OUT_Z_H (0x28..0x2D), little-endian, big-endian with CTRL_REG4.BLE; TEMP_OUT
 * (0x2E/0x2F, 8 LSB/degC, 0 = 25 degC, reads the fixed die temperature); INT_CFG, INT_SRC,
 * INT_THS (0x30..0x33) as storage. Full scale CTRL_REG2.FS = 4/8/12/16 gauss ->
 * 6842/3421/2281/1711 LSB/gauss; ODR from CTRL_REG1.DO (0.625..80 Hz) or FAST_ODR (1000, 560,
 * 300, 155 Hz by OM); operating mode CTRL_REG3.MD: continuous, single (one sample, then MD
 * reads 11, idle) and power-down (reset state: MD = 11, no new data); BDU (CTRL_REG5 bit 6);
 * FAST_READ (CTRL_REG5 bit 7: auto-increment skips the LSBs); SOFT_RST (CTRL_REG2 bit 2)
 * restores the reset values. Reserved addresses read 0x00 and ignore writes.
 * Not implemented: self-test, interrupt generation and the INT pin, DRDY pin, low-power noise
 * change, SPI (the emulator is I2C only), temperature sensing.
 *
 * The measurement is the shared sensor model (sensor_model.h) in SI: truth in tesla, the
 * chip's LSB in tesla (1e-4 / 6842 T at 4 gauss), counts -32768..32767; the chip's registers
 * set the model's LSB and ODR; the caller's config gives bias, scale, misalignment, noise,
 * latency and seed.
 */
#ifndef FW_LIS3MDL_H
#define FW_LIS3MDL_H

#include <stdint.h>

#include "fw_node/fw_node.h"
#include "fw_regmap/fw_regmap.h"
#include "sensor_model/sensor_model.h"
#include "st_axes/st_axes.h"

#ifdef __cplusplus
extern "C" {
#endif

#define FW_LIS3MDL_ADDR_LOW 0x1C
#define FW_LIS3MDL_ADDR_HIGH 0x1E
#define FW_LIS3MDL_WHO_AM_I 0x0F
#define FW_LIS3MDL_WHO_AM_I_VALUE 0x3D
#define FW_LIS3MDL_CTRL_REG1 0x20
#define FW_LIS3MDL_CTRL_REG2 0x21
#define FW_LIS3MDL_CTRL_REG3 0x22
#define FW_LIS3MDL_CTRL_REG4 0x23
#define FW_LIS3MDL_CTRL_REG5 0x24
#define FW_LIS3MDL_STATUS_REG 0x27
#define FW_LIS3MDL_OUT_X_L 0x28
#define FW_LIS3MDL_TEMP_OUT_L 0x2E
#define FW_LIS3MDL_INT_CFG 0x30
#define FW_LIS3MDL_INT_SRC 0x31
#define FW_LIS3MDL_INT_THS_L 0x32
#define FW_LIS3MDL_INT_THS_H 0x33

typedef struct {
    fw_regmap_t rm;
    sm_state_t sm;
    fw_st_axes_t axes;
    uint8_t i2c_addr;
    uint32_t applied_key;      /* controlling registers last applied to the model */
    uint8_t single_armed;      /* single conversion: 1 requested (I2C), 2 waiting for a sample */
    uint64_t armed_after_us;   /* single conversion: only samples taken at or after this */
    uint64_t now_us;           /* time of the last tick */
} fw_lis3mdl_t;

/* i2c_addr 0x1C or 0x1E; model: error model (lsb, range and ODR are the chip's). 0 or SM_E_*. */
int fw_lis3mdl_init(fw_lis3mdl_t *d, uint8_t i2c_addr, const sm_config_t *model);
/* A new error model (SENSOR_CONFIG), keeping the registers. 0 or SM_E_*. */
int fw_lis3mdl_configure(fw_lis3mdl_t *d, const sm_config_t *model);
/* B in body/sensor axes, tesla, valid from t_us. 0 or SM_E_*. */
int fw_lis3mdl_push_truth(fw_lis3mdl_t *d, uint64_t t_us, const float b_t[3]);
/* Runs the chip up to now_us: new samples reach the output registers as the mode says.
 * Returns the sm_sample status of this tick (SM_NEW when the registers got a sample). */
int fw_lis3mdl_tick(fw_lis3mdl_t *d, uint64_t now_us);
/* The chip's current LSB in tesla and ODR period in microseconds, from its registers. */
float fw_lis3mdl_lsb_t(const fw_lis3mdl_t *d);
uint32_t fw_lis3mdl_odr_period_us(const fw_lis3mdl_t *d);
/* The register map (for the I2C glue) and the sensor model (for faults) of the chip. */
fw_regmap_t *fw_lis3mdl_regmap(fw_lis3mdl_t *d);
sm_state_t *fw_lis3mdl_model(fw_lis3mdl_t *d);
/* Connects a protocol node (sensor id, kind _magnetometer) to this chip. */
void fw_lis3mdl_bind(fw_lis3mdl_t *d, fw_node_t *n, uint8_t sensor_id);

#ifdef __cplusplus
}
#endif

#endif /* FW_LIS3MDL_H */
