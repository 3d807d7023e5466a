/* fault_plan.c: see chl_sensor_fault_plan in chl/config.h. */
#include "chl/config.h"

uint64_t chl_s_to_us(double t_s) { return (uint64_t)(t_s * 1e6 + 0.5); }

void chl_sensor_fault_plan(const chl_sensor_cfg_t *s, int n, uint8_t order[], uint64_t act_us[])
{
    for (int j = 0; j < n; j++) {
        uint64_t act = 0;   /* latest end among earlier windows of the same kind */
        for (int k = 0; k < n; k++) {
            const chl_sensor_fault_t *f = &s->fault[j], *g = &s->fault[k];
            if (k != j && g->kind == f->kind && g->t_start_s < f->t_start_s) {
                uint64_t e = chl_s_to_us(g->t_start_s + g->duration_s);
                if (e > act) act = e;
            }
        }
        int p = j;          /* insertion sort by activation time */
        while (p > 0 && act_us[p - 1] > act) {
            act_us[p] = act_us[p - 1];
            order[p] = order[p - 1];
            p--;
        }
        act_us[p] = act;
        order[p] = (uint8_t)j;
    }
}
