/* cage_app.c: the app's side of the Helmholtz cage (cage.h): the checks of a configuration being loaded,
 * and HELMHOLTZ_CAL to the helmholtz links whenever they are configured (crt_app_link_configure). */
#include "app.h"

#include <stdio.h>
#include <string.h>

int crt_app_cage_check(const crt_opts_t *o, const chl_sim_config_t *cfg, char *err, size_t errlen)
{
    int has_link = 0;
    for (int i = 0; i < o->n_serial; i++)
        has_link |= o->serial[i].role == CHP_ROLE_HELMHOLTZ;
    return crt_cage_check(&o->cage, has_link, cfg->dt_s, o->truth_every, err, errlen);
}

int crt_app_cage_configure(crt_app_t *a, int conn, const char *why)
{
    const crt_cage_opts_t *c = &a->o->cage;
    if (!a->configured || !c->have_k || conn < 0 || conn >= CRT_MAX_CONN)
        return 0;
    const crt_conn_t *l = &a->io.c[conn];
    if (!l->used || l->is_tcp || !(l->roles & CRT_DEST_ROLE(CHP_ROLE_HELMHOLTZ)))
        return 0;
    chp_helmholtz_cal_t m;
    for (int i = 0; i < 9; i++)
        m.K[i] = (float)c->k_t_per_a[i];
    for (int i = 0; i < 3; i++)
        m.B_offset[i] = (float)c->b_offset_t[i];
    uint8_t out[CHP_HELMHOLTZ_CAL_FRAME_MAX];
    int len = chp_helmholtz_cal_encode(&m, a->io.seq++, crt_app_sim_now_us(a), out, sizeof out);
    if (len <= 0)
        return 0;
    crt_io_send_to(&a->io, conn, out, (size_t)len);
    crt_app_info(a, "link %s: cage calibration sent (HELMHOLTZ_CAL) %s", l->name, why);
    return 1;
}
