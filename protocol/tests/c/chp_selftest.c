/* Target self-test: decodes the frames of chp_selftest_frames.h (written by test_protocol_targets.py from the
 * golden vectors), decodes each into its message struct, encodes it again and prints the result as hex.
 * Runs on the ATmega328P under simavr (output on USART0) and on aarch64 under qemu-user (stdout), so
 * the library is checked on the targets themselves, not only compiled for them.
 * Output lines: "<i> <status>" then "<i> <hex of up to 32 bytes>" per piece of the re-encoded frame. */
#include "chp.h"
#include "chp_reencode.h"

#if defined(__AVR__)
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/pgmspace.h>
#include <avr/sleep.h>
#define FRAME_BYTE(p) pgm_read_byte(p)
#define FRAME_LEN(i) pgm_read_word(&selftest_len[i])
static void out_char(char c)
{
    while (!(UCSR0A & (1 << UDRE0)))
        ;
    UDR0 = (uint8_t)c;
}
static void out_init(void) { UBRR0 = 0; UCSR0B = (1 << TXEN0); }
static void out_end(void) { cli(); sleep_cpu(); }
#else
#include <stdio.h>
#define PROGMEM
#define FRAME_BYTE(p) (*(p))
#define FRAME_LEN(i) (selftest_len[i])
static void out_char(char c) { putchar(c); }
static void out_init(void) {}
static void out_end(void) { fflush(stdout); }
#endif

#include "chp_selftest_frames.h"   /* SELFTEST_N, selftest_len[], selftest_data[] (concatenated frames) */

static void out_uint(unsigned v)
{
    char b[6];
    int n = 0;
    do {
        b[n++] = (char)('0' + v % 10);
        v /= 10;
    } while (v);
    while (n)
        out_char(b[--n]);
}

static void out_hex(uint8_t v)
{
    static const char h[] = "0123456789abcdef";
    out_char(h[v >> 4]);
    out_char(h[v & 15]);
}

static chp_decoder_t dec;
static uint8_t enc[CHP_MAX_FRAME];

int main(void)
{
    out_init();
    chp_decoder_init(&dec);
    const uint8_t *p = selftest_data;
    for (unsigned i = 0; i < SELFTEST_N; i++) {
        chp_frame_t f;
        int r = CHP_NONE;
        for (uint16_t k = 0, n = FRAME_LEN(i); k < n; k++, p++)
            r = chp_decoder_push(&dec, FRAME_BYTE(p), &f);
        if (r == CHP_FRAME)
            r = chp_test_reencode(&f, enc, sizeof enc);
        out_uint(i);
        out_char(' ');
        if (r < 0) {
            out_char('-');
            out_uint((unsigned)-r);
        } else {
            out_uint((unsigned)r);
        }
        out_char('\n');
        for (int k = 0; k < r; k += 32) {
            out_uint(i);
            out_char(' ');
            for (int j = k; j < r && j < k + 32; j++)
                out_hex(enc[j]);
            out_char('\n');
        }
    }
    out_char('E');
    out_char('\n');
    out_end();
    return 0;
}
