/* Bulk reading of a framed telemetry log (the run directory's telemetry.chp) into a table of STATE rows.
 *
 * A log is the frames as they went over the wire, one after another. The scan runs the streaming decoder
 * (chp_decoder_t: COBS, header, CRC; rejected frames counted by reason in dec.rejected[], accepted ones in
 * dec.frames, exactly as on a live link) over a buffer and unpacks every STATE frame into one row of
 * CHP_LOG_ROW_LEN doubles: time_us, seq, then STATE's fields in spec order (chp_state_to_doubles, generated).
 * Frames of the ids marked with chp_log_scan_pass() stop the scan and are handed back raw, for the caller
 * to decode (a few EVENTs among millions of STATEs); all other frames are checked, counted and skipped.
 * A frame cut at the end of one buffer continues in the next. No allocation; all memory is the caller's.
 * Host only (not built for the AVR, where double is 32 bits and no log is ever read).
 *
 *   chp_log_scan_t s; chp_log_scan_init(&s); chp_log_scan_pass(&s, CHP_EVENT_ID);
 *   per chunk of the file: for (size_t off = 0, used; off < n; off += used) {
 *       int r = chp_log_scan(&s, chunk + off, n - off, &used, rows, cap, &nrows);
 *       if (r == CHP_LOG_PASS) decode s.raw[0 .. s.raw_len);  if (r == CHP_LOG_FULL) make room (nrows = 0 or grow);
 *   }
 */
#ifndef CHP_LOG_SCAN_H
#define CHP_LOG_SCAN_H
#include "chp.h"

#if !defined(__AVR__)
#define CHP_LOG_ROW_LEN (2 + CHP_STATE_N_DOUBLES)   /* time_us, seq, STATE fields */

enum {
    CHP_LOG_DONE = 0,   /* the buffer is used up */
    CHP_LOG_FULL = 1,   /* the row array is full: *used bytes consumed, call again with room */
    CHP_LOG_PASS = 2    /* a frame of a passed id was accepted: raw[0 .. raw_len) is its decoded frame */
};

typedef struct {
    chp_decoder_t dec;          /* framing state and the accepted / rejected counters */
    uint8_t pass[32];           /* bit id: frames of this id are handed back (CHP_LOG_PASS) */
    uint16_t raw_len;           /* the last passed frame: header, payload and CRC, COBS-decoded */
    uint8_t raw[CHP_MAX_RAW];
    uint64_t states;            /* STATE rows written since init */
} chp_log_scan_t;

void chp_log_scan_init(chp_log_scan_t *s);
/* Hands frames of this id back to the caller instead of skipping them. */
void chp_log_scan_pass(chp_log_scan_t *s, uint8_t id);
/* Scans data[0 .. n): STATE rows go to rows[*nrows ..] (cap rows of CHP_LOG_ROW_LEN doubles in all;
 * *nrows is the count written so far and is advanced). *used: bytes of data consumed.
 * -> CHP_LOG_DONE, CHP_LOG_FULL or CHP_LOG_PASS; CHP_E_ARG for a NULL pointer or *nrows > cap. */
int chp_log_scan(chp_log_scan_t *s, const uint8_t *data, size_t n, size_t *used, double *rows, size_t cap,
                 size_t *nrows);
#endif /* !__AVR__ */

#endif /* CHP_LOG_SCAN_H */
