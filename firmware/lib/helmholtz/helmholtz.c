/* helmholtz.c: see helmholtz.h. */
#include "helmholtz/helmholtz.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

#include "chp.h"

#define OVERCURRENT_RATIO 1.25f

static int finite_f(float v) { return v == v && (v - v) == 0.0f; }

static float clampf(float v, float lo, float hi) { return v < lo ? lo : v > hi ? hi : v; }

void fw_hh_cal_default(fw_hh_cal_t *cal)
{
    memset(cal, 0, sizeof *cal);
    for (int i = 0; i < 3; i++) {
        cal->K[4 * i] = 1e-4f;
        cal->i_max[i] = 2.0f;
        cal->adc_a_per_count[i] = 5.0f / 512.0f;
        cal->adc_zero[i] = 512.0f;
    }
    cal->slew_max = 20.0f;
    cal->kp = 0.5f;
    cal->ki = 200.0f;
    cal->ff = 0.0f;
    cal->wd_timeout_ms = FW_HH_WD_TIMEOUT_MS;
    cal->wd_ramp_ms = FW_HH_WD_RAMP_MS;
}

int fw_hh_inv3(const float m[9], float out[9])
{
#define a(i, j) m[3 * (i) + (j)]
    float c[3][3];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            int i1 = (i + 1) % 3, i2 = (i + 2) % 3, j1 = (j + 1) % 3, j2 = (j + 2) % 3;
            c[i][j] = a(i1, j1) * a(i2, j2) - a(i1, j2) * a(i2, j1);  /* cofactor */
        }
    float det = a(0, 0) * c[0][0] + a(0, 1) * c[0][1] + a(0, 2) * c[0][2];
    float scale = 1.0f;  /* product of row norms: |det| <= scale, 1e-6 of it = nearly singular */
    for (int i = 0; i < 3; i++) scale *= sqrtf(a(i, 0) * a(i, 0) + a(i, 1) * a(i, 1) + a(i, 2) * a(i, 2));
    if (!finite_f(det) || !(fabsf(det) > 1e-6f * scale) || !(scale > 0.0f)) return FW_HH_E_SINGULAR;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) out[3 * i + j] = c[j][i] / det;
    return FW_HH_OK;
#undef a
}

int fw_hh_cal_check(const fw_hh_cal_t *cal)
{
    if (cal == NULL) return FW_HH_E_ARG;
    const float *f = cal->K;
    for (int i = 0; i < 9; i++)
        if (!finite_f(f[i])) return FW_HH_E_SINGULAR;
    for (int i = 0; i < 3; i++) {
        if (!finite_f(cal->B_offset[i]) || !finite_f(cal->adc_a_per_count[i]) || !finite_f(cal->adc_zero[i]))
            return FW_HH_E_PARAM;
        if (!(cal->i_max[i] > 0.0f) || !finite_f(cal->i_max[i])) return FW_HH_E_PARAM;
    }
    if (!(cal->slew_max > 0.0f) || !finite_f(cal->slew_max)) return FW_HH_E_PARAM;
    if (!finite_f(cal->kp) || !finite_f(cal->ki) || !finite_f(cal->ff) || cal->kp < 0 || cal->ki < 0)
        return FW_HH_E_PARAM;
    if (cal->wd_timeout_ms == 0 || cal->wd_ramp_ms == 0) return FW_HH_E_PARAM;
    float inv[9];
    return fw_hh_inv3(cal->K, inv);
}

int fw_hh_init(fw_hh_t *hh, const fw_hh_cal_t *cal)
{
    if (hh == NULL) return FW_HH_E_ARG;
    int rc = fw_hh_cal_check(cal);
    if (rc != FW_HH_OK) return rc;
    memset(hh, 0, sizeof *hh);
    hh->cal = *cal;
    (void)fw_hh_inv3(cal->K, hh->K_inv);
    hh->faults = FW_HH_F_WATCHDOG;  /* no setpoint yet */
    return FW_HH_OK;
}

int fw_hh_set_field_cal(fw_hh_t *hh, const float K[9], const float B_offset[3])
{
    if (hh == NULL || K == NULL || B_offset == NULL) return FW_HH_E_ARG;
    fw_hh_cal_t c = hh->cal;
    memcpy(c.K, K, sizeof c.K);
    memcpy(c.B_offset, B_offset, sizeof c.B_offset);
    int rc = fw_hh_cal_check(&c);
    if (rc != FW_HH_OK) return rc;
    hh->cal = c;
    (void)fw_hh_inv3(c.K, hh->K_inv);
    return FW_HH_OK;
}

int fw_hh_setpoint(fw_hh_t *hh, const float B[3], uint32_t now_us)
{
    if (hh == NULL || B == NULL) return FW_HH_E_ARG;
    for (int i = 0; i < 3; i++)
        if (!finite_f(B[i])) return FW_HH_E_ARG;
    float dB[3];
    for (int i = 0; i < 3; i++) dB[i] = B[i] - hh->cal.B_offset[i];
    hh->faults &= (uint16_t)~(FW_HH_F_SETPOINT_CLIPPED | FW_HH_F_OVERCURRENT);
    for (int i = 0; i < 3; i++) {
        float cur = hh->K_inv[3 * i] * dB[0] + hh->K_inv[3 * i + 1] * dB[1] + hh->K_inv[3 * i + 2] * dB[2];
        float lim = hh->cal.i_max[i];
        if (cur > lim || cur < -lim) hh->faults |= FW_HH_F_SETPOINT_CLIPPED;
        hh->i_target[i] = clampf(cur, -lim, lim);
    }
    hh->tripped = 0;
    hh->last_setpoint_us = now_us;
    hh->have_setpoint = 1;
    return FW_HH_OK;
}

static int watchdog_tripped(const fw_hh_t *hh, uint32_t now_us)
{
    if (!hh->have_setpoint) return 1;
    return (uint32_t)(now_us - hh->last_setpoint_us) >= (uint32_t)hh->cal.wd_timeout_ms * 1000u;
}

/* Moves ref toward target by at most step. */
static float slew(float ref, float target, float step)
{
    if (target > ref + step) return ref + step;
    if (target < ref - step) return ref - step;
    return target;
}

void fw_hh_step(fw_hh_t *hh, const uint16_t adc[3], uint32_t now_us, float dt_s)
{
    const fw_hh_cal_t *c = &hh->cal;
    const int wd = watchdog_tripped(hh, now_us);
    if (wd) hh->faults |= FW_HH_F_WATCHDOG;
    else hh->faults &= (uint16_t)~FW_HH_F_WATCHDOG;
    for (int i = 0; i < 3; i++) {
        hh->i_meas[i] = ((float)adc[i] - c->adc_zero[i]) * c->adc_a_per_count[i];
        if (fabsf(hh->i_meas[i]) > OVERCURRENT_RATIO * c->i_max[i]) {
            hh->tripped |= (uint8_t)(1u << i);
            hh->faults |= FW_HH_F_OVERCURRENT;
        }
        float rate = c->slew_max;
        float target = hh->i_target[i];
        if (wd) {
            float ramp = c->i_max[i] * 1000.0f / (float)c->wd_ramp_ms;
            if (ramp > rate) rate = ramp;
            target = 0.0f;
        }
        hh->i_ref[i] = hh->driver_fault ? 0.0f : slew(hh->i_ref[i], target, rate * dt_s);
        if (hh->driver_fault || (hh->tripped >> i & 1u) || (wd && hh->i_ref[i] == 0.0f)) {
            hh->duty[i] = 0.0f;  /* coil off */
            hh->integ[i] = 0.0f;
            continue;
        }
        float e = hh->i_ref[i] - hh->i_meas[i];
        float u_p = c->ff * hh->i_ref[i] + c->kp * e;
        float integ = clampf(hh->integ[i] + c->ki * e * dt_s, -1.0f, 1.0f);
        float u = u_p + integ;
        /* anti-windup: keep the old integrator while the output saturates in e's direction */
        if ((u > 1.0f && e > 0.0f) || (u < -1.0f && e < 0.0f)) u = u_p + hh->integ[i];
        else hh->integ[i] = integ;
        hh->duty[i] = clampf(u, -1.0f, 1.0f);
    }
}

void fw_hh_set_driver_fault(fw_hh_t *hh, int fault)
{
    hh->driver_fault = fault ? 1u : 0u;
    if (fault) hh->faults |= FW_HH_F_DRIVER_FAULT;
    else hh->faults &= (uint16_t)~FW_HH_F_DRIVER_FAULT;
}

void fw_hh_set_supply(fw_hh_t *hh, float v_supply, float v_min)
{
    int low = (hh->faults & FW_HH_F_SUPPLY_LOW) != 0;
    if (!(v_supply == v_supply) || v_supply < v_min) low = 1;        /* NaN counts as low */
    else if (v_supply >= v_min + FW_HH_SUPPLY_HYST_V) low = 0;       /* in between: unchanged */
    if (low) hh->faults |= FW_HH_F_SUPPLY_LOW;
    else hh->faults &= (uint16_t)~FW_HH_F_SUPPLY_LOW;
}

void fw_hh_status(const fw_hh_t *hh, float current[3], float duty[3], uint16_t *faults)
{
    if (current) memcpy(current, hh->i_meas, sizeof hh->i_meas);
    if (duty) memcpy(duty, hh->duty, sizeof hh->duty);
    if (faults) *faults = hh->faults;
}

/* Storage record: magic u16 | version u8 | 25 f32 | wd_timeout u16 | wd_ramp u16 | crc u16, LE. */
static void pack_cal(const fw_hh_cal_t *c, uint8_t *p)
{
    chp_put_u16(p, FW_HH_CAL_MAGIC);
    chp_put_u8(p + 2, FW_HH_CAL_VERSION);
    uint8_t *q = p + 3;
    const float *groups[] = {c->K, c->B_offset, c->i_max, &c->slew_max, &c->kp, &c->ki, &c->ff,
                             c->adc_a_per_count, c->adc_zero};
    const uint8_t sizes[] = {9, 3, 3, 1, 1, 1, 1, 3, 3};
    for (unsigned g = 0; g < sizeof sizes; g++)
        for (unsigned k = 0; k < sizes[g]; k++, q += 4) chp_put_f32(q, groups[g][k]);
    chp_put_u16(q, c->wd_timeout_ms);
    chp_put_u16(q + 2, c->wd_ramp_ms);
    chp_put_u16(q + 4, chp_crc16(0xFFFFu, p, (size_t)(q + 4 - p)));
}

static void unpack_cal(fw_hh_cal_t *c, const uint8_t *p)
{
    const uint8_t *q = p + 3;
    float *groups[] = {c->K, c->B_offset, c->i_max, &c->slew_max, &c->kp, &c->ki, &c->ff,
                       c->adc_a_per_count, c->adc_zero};
    const uint8_t sizes[] = {9, 3, 3, 1, 1, 1, 1, 3, 3};
    for (unsigned g = 0; g < sizeof sizes; g++)
        for (unsigned k = 0; k < sizes[g]; k++, q += 4) groups[g][k] = chp_get_f32(q);
    c->wd_timeout_ms = chp_get_u16(q);
    c->wd_ramp_ms = chp_get_u16(q + 2);
}

int fw_hh_cal_save(const fw_storage_t *s, uint16_t addr, const fw_hh_cal_t *cal)
{
    if (s == NULL || s->write == NULL || cal == NULL) return FW_HH_E_ARG;
    int rc = fw_hh_cal_check(cal);
    if (rc != FW_HH_OK) return rc;
    uint8_t rec[FW_HH_CAL_RECORD_SIZE];
    pack_cal(cal, rec);
    return s->write(s->ctx, addr, rec, sizeof rec) == 0 ? FW_HH_OK : FW_HH_E_IO;
}

int fw_hh_cal_load(const fw_storage_t *s, uint16_t addr, fw_hh_cal_t *cal)
{
    if (s == NULL || s->read == NULL || cal == NULL) return FW_HH_E_ARG;
    uint8_t rec[FW_HH_CAL_RECORD_SIZE];
    if (s->read(s->ctx, addr, rec, sizeof rec) != 0) return FW_HH_E_IO;
    const size_t body = sizeof rec - 2;
    if (chp_get_u16(rec) != FW_HH_CAL_MAGIC || rec[2] != FW_HH_CAL_VERSION ||
        chp_get_u16(rec + body) != chp_crc16(0xFFFFu, rec, body))
        return FW_HH_E_CHECKSUM;
    fw_hh_cal_t c;
    unpack_cal(&c, rec);
    if (fw_hh_cal_check(&c) != FW_HH_OK) return FW_HH_E_CHECKSUM;
    *cal = c;
    return FW_HH_OK;
}
