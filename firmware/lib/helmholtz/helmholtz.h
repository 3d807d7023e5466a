/* helmholtz.h: three-axis Helmholtz cage current controller (prefix fw_hh_).
 *
 * Field model (HELMHOLTZ_CAL): B_cage = K i + B_offset, K in T/A (3x3, row-major, cage axes),
 * B_offset the ambient field in T. A setpoint B (T, cage axes) becomes the coil currents
 * i = K^-1 (B - B_offset), each clipped to +-i_max (flag SETPOINT_CLIPPED).
 * Each coil has its own loop, run at a fixed period by the sketch:
 *   i_ref   follows the target at most slew_max A/s (slew limit),
 *   e       = i_ref - i_meas, i_meas = (adc - adc_zero) * adc_a_per_count (current sensor),
 *   duty    = clamp(ff * i_ref + kp * e + I, -1, 1), I += ki * e * dt, I clamped to [-1, 1] and
 *             frozen while the output saturates in the same direction (anti-windup),
 *   |duty|  is the PWM, sign(duty) the H-bridge direction.
 * Watchdog: when no setpoint has come for wd_timeout_ms (also before the first one), the
 * target becomes 0 and every i_ref ramps to 0 at max(slew_max, i_max / wd_ramp_ms); once an
 * i_ref is 0 its duty is forced to 0 and the integrator cleared. With the defaults (50 ms +
 * 40 ms) every coil is driven to zero within 100 ms of the last setpoint.
 * Overcurrent: |i_meas| > 1.25 i_max turns that coil off (duty 0) until the next setpoint.
 * Driver fault (fw_hh_set_driver_fault, from the H-bridges' fault line): every coil off, the
 * references and integrators held at zero, so that the currents ramp up again when it clears.
 * Supply (fw_hh_set_supply, from a divider on the coil supply): SUPPLY_LOW while the measured supply
 * is below v_min, cleared once it is back at v_min + FW_HH_SUPPLY_HYST_V or more. The loops keep
 * running (they close on current and compensate as far as the duty allows); the flag tells classrt
 * that the setpoint currents may not be reached.
 * Status: currents, duties and the protocol's helmholtz_fault bits (FW_HH_F_*).
 * Calibration persists through fw_storage_t (the sketch maps it onto the EEPROM) as a record
 * with a magic, a version and a CRC-16 (chp_crc16, seed 0xFFFF); a bad record is refused and
 * the defaults stay. Times are a free-running microsecond clock (u32, wrap-safe differences).
 */
#ifndef FW_HELMHOLTZ_H
#define FW_HELMHOLTZ_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define FW_HH_OK 0
#define FW_HH_E_ARG (-1)        /* NULL or non-finite input */
#define FW_HH_E_SINGULAR (-2)   /* K cannot be inverted */
#define FW_HH_E_CHECKSUM (-3)   /* stored calibration: bad magic, version or CRC */
#define FW_HH_E_IO (-4)         /* storage read/write failed */
#define FW_HH_E_PARAM (-5)      /* limits or gains out of range */

/* fault bits, as the protocol's helmholtz_fault flags */
#define FW_HH_F_OVERCURRENT 0x01
#define FW_HH_F_DRIVER_FAULT 0x02
#define FW_HH_F_SUPPLY_LOW 0x04
#define FW_HH_F_SETPOINT_CLIPPED 0x08
#define FW_HH_F_WATCHDOG 0x10

#define FW_HH_SUPPLY_HYST_V 0.5f  /* V above v_min that clears SUPPLY_LOW */
#define FW_HH_WD_TIMEOUT_MS 50    /* default setpoint age that trips the watchdog (fw_hh_cal_default) */
#define FW_HH_WD_RAMP_MS 40       /* default ramp time to zero once tripped */

#define FW_HH_CAL_MAGIC 0x4843u  /* "HC" */
#define FW_HH_CAL_VERSION 1
#define FW_HH_CAL_RECORD_SIZE 109 /* bytes used in storage */

typedef struct {
    float K[9];             /* T/A */
    float B_offset[3];         /* T */
    float i_max[3];            /* A, current limit per coil (> 0) */
    float slew_max;            /* A/s, slew limit of the reference (> 0) */
    float kp;                  /* duty per A */
    float ki;                  /* duty per (A s) */
    float ff;                  /* feed-forward duty per A of reference (R / V_supply) */
    float adc_a_per_count[3];  /* current sensor gain, A per ADC count */
    float adc_zero[3];         /* ADC counts at zero current */
    uint16_t wd_timeout_ms;    /* setpoint age that trips the watchdog */
    uint16_t wd_ramp_ms;       /* ramp time from i_max to zero once tripped */
} fw_hh_cal_t;

typedef struct {
    fw_hh_cal_t cal;
    float K_inv[9];         /* A/T */
    float i_target[3];         /* A, from the setpoint, clipped */
    float i_ref[3];            /* A, slew-limited */
    float i_meas[3];           /* A */
    float integ[3];            /* integrator, duty */
    float duty[3];             /* -1..1 */
    uint32_t last_setpoint_us;
    uint8_t have_setpoint;
    uint8_t tripped;           /* bit i: coil i off after overcurrent */
    uint8_t driver_fault;      /* the H-bridges report a fault: all coils off */
    uint16_t faults;           /* FW_HH_F_* */
} fw_hh_t;

/* Storage the sketch provides (EEPROM on the Arduino); functions return 0 on success. */
typedef struct {
    int (*read)(void *ctx, uint16_t addr, uint8_t *buf, uint16_t n);
    int (*write)(void *ctx, uint16_t addr, const uint8_t *buf, uint16_t n);
    void *ctx;
} fw_storage_t;

/* Defaults: K = 1e-4 T/A diagonal, no offset, 2 A, 20 A/s, kp 0.5, ki 200, ff 0, a 10-bit ADC
 * with 512 counts at 0 A and 5 A full scale each way, watchdog 50 ms + 40 ms. */
void fw_hh_cal_default(fw_hh_cal_t *cal);
int fw_hh_cal_check(const fw_hh_cal_t *cal);     /* 0, FW_HH_E_PARAM or FW_HH_E_SINGULAR */

int fw_hh_init(fw_hh_t *hh, const fw_hh_cal_t *cal);  /* 0 or FW_HH_E_*; hh off, watchdog state */
/* HELMHOLTZ_CAL: a new K (row-major 9) and B_offset; the loops keep running. 0 or FW_HH_E_*. */
int fw_hh_set_field_cal(fw_hh_t *hh, const float K[9], const float B_offset[3]);
/* HELMHOLTZ_SETPOINT: B in T, cage axes, received at now_us. 0 or FW_HH_E_ARG. */
int fw_hh_setpoint(fw_hh_t *hh, const float B[3], uint32_t now_us);
/* One control period of dt_s seconds with the three ADC readings, at now_us; updates duty. */
void fw_hh_step(fw_hh_t *hh, const uint16_t adc[3], uint32_t now_us, float dt_s);
/* The H-bridges' fault input (1 = fault); applied from the next fw_hh_step. */
void fw_hh_set_driver_fault(fw_hh_t *hh, int fault);
/* The coil supply measured now (V) against its minimum v_min (V): sets or clears SUPPLY_LOW with
 * FW_HH_SUPPLY_HYST_V of hysteresis; a non-finite reading counts as low. */
void fw_hh_set_supply(fw_hh_t *hh, float v_supply, float v_min);
/* Status frame content. */
void fw_hh_status(const fw_hh_t *hh, float current[3], float duty[3], uint16_t *faults);

int fw_hh_cal_save(const fw_storage_t *s, uint16_t addr, const fw_hh_cal_t *cal);
int fw_hh_cal_load(const fw_storage_t *s, uint16_t addr, fw_hh_cal_t *cal);  /* cal untouched on error */

/* 3x3 inverse (row-major); FW_HH_E_SINGULAR if the rows are nearly dependent. */
int fw_hh_inv3(const float a[9], float inv[9]);

#ifdef __cplusplus
}
#endif

#endif /* FW_HELMHOLTZ_H */
