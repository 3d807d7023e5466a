/* Bulk reading of a framed telemetry log into STATE rows; see chp_log_scan.h. */
#include "chp_log_scan.h"

#if !defined(__AVR__)
void chp_log_scan_init(chp_log_scan_t *s)
{
    memset(s, 0, sizeof *s);
    chp_decoder_init(&s->dec);
}

void chp_log_scan_pass(chp_log_scan_t *s, uint8_t id)
{
    s->pass[id >> 3] = (uint8_t)(s->pass[id >> 3] | (1u << (id & 7u)));
}

static void state_row(const chp_frame_t *f, double *row)
{
    chp_state_t m;
    chp_state_unpack(&m, f->payload);
    row[0] = (double)f->time_us;
    row[1] = (double)f->seq;
    chp_state_to_doubles(&m, row + 2);
}

int chp_log_scan(chp_log_scan_t *s, const uint8_t *data, size_t n, size_t *used, double *rows, size_t cap,
                 size_t *nrows)
{
    if (!s || !used || !nrows || (n && !data) || (cap && !rows) || *nrows > cap)
        return CHP_E_ARG;
    size_t i = 0;
    int status = CHP_LOG_DONE;
    while (i < n) {
        if (*nrows == cap) {            /* checked before each frame: a STATE always finds a free row */
            status = CHP_LOG_FULL;
            break;
        }
        size_t k;
        chp_frame_t f;
        int r = chp_decoder_feed(&s->dec, data + i, n - i, &k, &f);
        i += k;
        if (r != CHP_FRAME)
            continue;                   /* data used up, or a rejected frame (counted by the decoder) */
        if (f.id == CHP_STATE_ID) {
            state_row(&f, rows + *nrows * CHP_LOG_ROW_LEN);
            (*nrows)++;
            s->states++;
        } else if (s->pass[f.id >> 3] & (1u << (f.id & 7u))) {
            s->raw_len = (uint16_t)(CHP_HEADER_SIZE + f.len + CHP_CRC_SIZE);
            memcpy(s->raw, f.payload - CHP_HEADER_SIZE, s->raw_len);  /* the decoder buffer holds the frame */
            status = CHP_LOG_PASS;
            break;
        }
    }
    *used = i;
    return status;
}
#endif /* !__AVR__ */
