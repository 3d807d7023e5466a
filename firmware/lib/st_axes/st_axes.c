/* st_axes.c: see st_axes.h. */
#include "st_axes.h"

#include <string.h>

void fw_st_axes_reset(fw_st_axes_t *a) { memset(a, 0, sizeof *a); }

static void publish(fw_st_axes_t *a, const int16_t v[3], uint8_t mask)
{
    for (uint8_t i = 0; i < 3; i++) {
        if (!(mask >> i & 1u)) continue;
        a->out[i] = v[i];
        if (a->status & (FW_ST_XDA << i)) a->status |= (uint8_t)(FW_ST_XOR << i);
        a->status |= (uint8_t)(FW_ST_XDA << i);
    }
    if (a->status & 0x70u) a->status |= FW_ST_ZYXOR;
    if (a->status & 0x07u) a->status |= FW_ST_ZYXDA;
    a->got_lo = a->got_hi = 0;
}

void fw_st_axes_new_sample(fw_st_axes_t *a, const int32_t counts[3], uint8_t mask, int bdu)
{
    int16_t v[3];
    for (int i = 0; i < 3; i++) v[i] = (int16_t)(counts[i] > 32767 ? 32767 : counts[i] < -32768 ? -32768 : counts[i]);
    if (bdu && (a->got_lo ^ a->got_hi)) {  /* an axis is half read: hold the sample */
        memcpy(a->held, v, sizeof v);
        a->held_mask = mask;
        return;
    }
    publish(a, v, mask);
}

uint8_t fw_st_axes_read(fw_st_axes_t *a, uint8_t offset, int ble, int bdu)
{
    if (offset > 5) return 0;
    uint8_t axis = offset >> 1;
    int msb = (offset & 1u) ^ (ble ? 1 : 0);  /* LE: odd address = MSB; BLE swaps */
    uint16_t u = (uint16_t)a->out[axis];
    uint8_t v = msb ? (uint8_t)(u >> 8) : (uint8_t)(u & 0xFFu);
    if (msb) {
        a->got_hi |= (uint8_t)(1u << axis);
        a->status &= (uint8_t)~((FW_ST_XDA | FW_ST_XOR) << axis);
        if (!(a->status & 0x07u)) a->status &= (uint8_t)~FW_ST_ZYXDA;
        if (!(a->status & 0x70u)) a->status &= (uint8_t)~FW_ST_ZYXOR;
    } else {
        a->got_lo |= (uint8_t)(1u << axis);
    }
    uint8_t both = a->got_lo & a->got_hi;  /* fully read axes start afresh */
    a->got_lo &= (uint8_t)~both;
    a->got_hi &= (uint8_t)~both;
    if (bdu && a->held_mask && !(a->got_lo ^ a->got_hi)) {
        publish(a, a->held, a->held_mask);
        a->held_mask = 0;
    }
    return v;
}
