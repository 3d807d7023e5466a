/* crt_link.c: see crt_link.h. */
#include "crt_link.h"

void crt_link_sup_init(crt_link_sup_t *s, uint64_t timeout_us, uint64_t now_us)
{
    s->timeout_us = timeout_us;
    s->last_rx_us = now_us;
    s->silent = 0;
    s->ever_heard = 0;
    s->frames_ok = 0;
    s->silences = 0;
}

crt_link_change_t crt_link_sup_rx(crt_link_sup_t *s, uint64_t now_us)
{
    s->last_rx_us = now_us;
    s->frames_ok++;
    s->ever_heard = 1;
    if (s->silent) {
        s->silent = 0;
        return CRT_LINK_CAME_BACK;
    }
    return CRT_LINK_QUIET;
}

crt_link_change_t crt_link_sup_check(crt_link_sup_t *s, uint64_t now_us)
{
    if (!s->timeout_us || s->silent || now_us < s->last_rx_us)
        return CRT_LINK_QUIET;
    if (now_us - s->last_rx_us > s->timeout_us) {
        s->silent = 1;
        s->silences++;
        return CRT_LINK_WENT_SILENT;
    }
    return CRT_LINK_QUIET;
}

void crt_cmd_hold_init(crt_cmd_hold_t *h, uint64_t timeout_us)
{
    h->timeout_us = timeout_us;
    h->last_cmd_us = 0;
    h->active = 0;
    h->expiries = 0;
}

void crt_cmd_hold_set(crt_cmd_hold_t *h, uint64_t now_us)
{
    h->last_cmd_us = now_us;
    h->active = 1;
}

int crt_cmd_hold_expired(crt_cmd_hold_t *h, uint64_t now_us)
{
    if (!h->active || !h->timeout_us || now_us < h->last_cmd_us)
        return 0;
    if (now_us - h->last_cmd_us >= h->timeout_us) {
        h->active = 0;
        h->expiries++;
        return 1;
    }
    return 0;
}
