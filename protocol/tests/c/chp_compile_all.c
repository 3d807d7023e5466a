/* Compile check for every target (host gcc, aarch64, avr-gcc): instantiates the generated code of every
 * message through chp_test_reencode, so warnings in any message's pack/unpack show up. */
#include "chp.h"
#include "chp_reencode.h"

int chp_compile_all_probe(const uint8_t *in, size_t n, uint8_t *out, size_t cap);

int chp_compile_all_probe(const uint8_t *in, size_t n, uint8_t *out, size_t cap)
{
    chp_decoder_t d;
    chp_frame_t f;
    size_t used;
    chp_decoder_init(&d);
    int r = chp_decoder_feed(&d, in, n, &used, &f);
    return r == CHP_FRAME ? chp_test_reencode(&f, out, cap) : r;
}
