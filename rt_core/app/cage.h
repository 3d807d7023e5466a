/* cage.h: the Helmholtz cage as a configured part of a run (links of role helmholtz, firmware/helmholtz).
 *
 * The satellite sits in the cage with some orientation, and HELMHOLTZ_SETPOINT is in cage axes, so the
 * engine sends B_cage = C B_b with C = helmholtz.cage_from_body (3x3 row-major rotation: its rows are the
 * cage's x, y, z axes in body axes; default identity; checked orthonormal with det +1).
 *
 * Calibration (optional): helmholtz.k_t_per_a (K, 9 values, T/A, row-major) and helmholtz.b_offset_t
 * (B_offset, 3 values, T, the ambient field in cage axes), given together: B_cage = K i + B_offset. When
 * given, every helmholtz link gets HELMHOLTZ_CAL whenever it is configured (crt_app_link_configure: at open
 * with a configuration loaded, after a CONFIG upload, after a hang-up and reopen, after the board's HELLO).
 * When not given nothing is sent and the board keeps the calibration in its EEPROM.
 *
 * Watchdog: the board switches its coils off after FW_HH_WD_TIMEOUT_MS without a setpoint
 * (firmware/lib/helmholtz), so with a helmholtz link the setpoint period sim.dt_s * rt.truth_every must be
 * at most CRT_CAGE_SETPOINT_MAX_MS: CRT_CAGE_MARGIN_MS are kept for the frame on the line (~1 ms at
 * 250 kbaud), the USB-serial bridge (a 1 ms USB frame), the board's 1 ms control period and the release
 * jitter of the real-time thread. */
#ifndef CRT_CAGE_H
#define CRT_CAGE_H

#include <stddef.h>

#include "chl/config.h"
#include "chl/flat.h"

#include "helmholtz/helmholtz.h" /* FW_HH_WD_TIMEOUT_MS and fw_hh_inv3: the board's own constant and code */

#define CRT_CAGE_MARGIN_MS 10
#define CRT_CAGE_SETPOINT_MAX_MS (FW_HH_WD_TIMEOUT_MS - CRT_CAGE_MARGIN_MS)

typedef struct {
    double cage_from_body[9];  /* C, row-major */
    int have_k, have_offset;   /* which calibration keys were given */
    double k_t_per_a[9];       /* K, row-major, T/A */
    double b_offset_t[3];      /* T, cage axes */
} crt_cage_opts_t;

/* Identity, no calibration (each configuration load starts from here). */
void crt_cage_default(crt_cage_opts_t *c);
/* Stores one helmholtz.* key (field = the part after "helmholtz."): NULL or the reason. */
const char *crt_cage_store_key(crt_cage_opts_t *c, const char *field, const chl_flat_value_t *v);
/* The checks across keys, after the whole text is read: C a rotation, K invertible (the firmware inverts
 * it, fw_hh_inv3), K and B_offset together; with a helmholtz link (has_link) the setpoint period
 * dt_s * truth_every within CRT_CAGE_SETPOINT_MAX_MS. 0 or -1 with err naming the key. */
int crt_cage_check(const crt_cage_opts_t *c, int has_link, double dt_s, unsigned truth_every, char *err,
                   size_t errlen);
/* B_cage = C B_b (no allocation: the real-time thread calls it in emit_truth). */
void crt_cage_rotate(const double C[9], const double b_body[3], double b_cage[3]);

#endif
