/* crt_link.h: link supervision. Each link (serial or TCP) records when it last delivered a valid
 * frame; one that stays silent longer than its timeout is reported once (the caller raises an
 * EVENT), and again when it comes back. Actuator commands hold for a limited time: past the
 * timeout they fall to zero, so a dead flight computer cannot leave a coil or wheel driven.
 * The caller chooses the clock: classrt supervises links on wall time (a lockstep controller may jump
 * minutes of simulated time between two frames) and holds actuator commands on simulation time, so both
 * modes zero the actuators at the same step. */
#ifndef CRT_LINK_H
#define CRT_LINK_H

#include <stdint.h>

typedef enum { CRT_LINK_QUIET = 0, CRT_LINK_WENT_SILENT = 1, CRT_LINK_CAME_BACK = 2 } crt_link_change_t;

typedef struct {
    uint64_t timeout_us;  /* 0: never supervised */
    uint64_t last_rx_us;
    int silent;
    int ever_heard;
    uint64_t frames_ok;
    uint64_t silences;    /* times it went silent */
} crt_link_sup_t;

void crt_link_sup_init(crt_link_sup_t *s, uint64_t timeout_us, uint64_t now_us);
/* A valid frame arrived; returns CRT_LINK_CAME_BACK when the link had been silent. */
crt_link_change_t crt_link_sup_rx(crt_link_sup_t *s, uint64_t now_us);
/* Periodic check; returns CRT_LINK_WENT_SILENT once per silence. */
crt_link_change_t crt_link_sup_check(crt_link_sup_t *s, uint64_t now_us);

typedef struct {
    uint64_t timeout_us;  /* 0: commands hold forever */
    uint64_t last_cmd_us;
    int active;           /* a non-zero command is being held */
    uint64_t expiries;
} crt_cmd_hold_t;

void crt_cmd_hold_init(crt_cmd_hold_t *h, uint64_t timeout_us);
void crt_cmd_hold_set(crt_cmd_hold_t *h, uint64_t now_us);
/* Returns 1 once when the held command has expired (the caller zeroes the actuators). */
int crt_cmd_hold_expired(crt_cmd_hold_t *h, uint64_t now_us);

#endif
