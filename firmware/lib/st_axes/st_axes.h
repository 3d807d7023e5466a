/* st_axes.h: the output-data block shared by ST's 3-axis sensors (prefix fw_st_).
 *
 * LIS3MDL and L3GD20H present a sample the same way: OUT_X_L..OUT_Z_H (6 bytes, 16-bit two's
 * complement, little-endian unless BLE is set), a STATUS register (bit 7 ZYXOR, 6 ZOR, 5 YOR,
 * 4 XOR, 3 ZYXDA, 2 ZDA, 1 YDA, 0 XDA) and block data update (BDU: the output registers are
 * not updated between the reading of an axis' LSB and MSB). This module holds that block:
 *  - a new sample sets the DA bit of each updated axis and ZYXDA; an axis whose DA bit was
 *    still set gets its overrun bit, and ZYXOR is set (new data overwrote unread data);
 *  - reading an axis' MSB clears its DA and OR bits; ZYXDA/ZYXOR clear once no axis has
 *    DA/OR set any more (a driver polling ZYXDA then bursting 6 bytes sees 1 then 0);
 *  - with BDU a sample arriving while an axis is half read is held and published when the
 *    other byte of that axis has been read (only the newest held sample is kept).
 */
#ifndef FW_ST_AXES_H
#define FW_ST_AXES_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define FW_ST_XDA 0x01
#define FW_ST_ZYXDA 0x08
#define FW_ST_XOR 0x10
#define FW_ST_ZYXOR 0x80

typedef struct {
    int16_t out[3];            /* published counts */
    int16_t held[3];           /* BDU: sample waiting for a half-read axis */
    uint8_t held_mask;         /* axes of the held sample (0 = none held) */
    uint8_t got_lo, got_hi;    /* bytes of each axis read since publication (bit i = axis i) */
    uint8_t status;            /* STATUS register */
} fw_st_axes_t;

void fw_st_axes_reset(fw_st_axes_t *a);

/* A new sample for the axes in mask (bit i = axis i); counts saturated to int16 already. */
void fw_st_axes_new_sample(fw_st_axes_t *a, const int32_t counts[3], uint8_t mask, int bdu);

/* The byte at OUT_X_L + offset (0..5), with read side effects; big-endian when ble. */
uint8_t fw_st_axes_read(fw_st_axes_t *a, uint8_t offset, int ble, int bdu);

#ifdef __cplusplus
}
#endif

#endif /* FW_ST_AXES_H */
