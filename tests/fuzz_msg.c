/* tests/fuzz_msg.c: libFuzzer target for the protocol codec (make fuzz-run).
 *
 * Any bytes go to msg_decode. A rejection is fine (it must not crash or read past the
 * input: AddressSanitizer and UndefinedBehaviorSanitizer watch). An acceptance must
 * re-encode to exactly the input bytes: the codec is canonical, so a decoder that accepts
 * something the encoder would never write (or loses a field) is caught here. */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "base/xmalloc.h"
#include "proto/msg.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    struct msg m;
    struct diag d;
    diag_clear(&d);
    if (msg_decode(data, size, &m, &d) != 0) {
        if (d.code != DIAG_EINPUT || d.msg[0] == '\0' || m.type != -1)
            abort(); /* a rejection is DIAG_EINPUT with a message and no type */
        return 0;
    }
    struct msg c = m;
    float *px = NULL;
    if (m.type == MSG_RESULT) { /* encode takes floats; decode leaves them in the frame */
        px = xmallocarray((size_t)3 * m.u.result.w * m.u.result.h, sizeof *px);
        msg_result_pixels(&m, px);
        c.u.result.pixels = px;
    }
    struct wire_w w;
    wire_w_init(&w);
    msg_encode(&c, &w);
    if (w.len != size || memcmp(w.buf, data, size) != 0) {
        fprintf(stderr, "fuzz_msg: accepted %s of %zu bytes re-encodes to %zu other bytes\n",
                msg_type_name(m.type), size, w.len);
        abort();
    }
    wire_w_free(&w);
    free(px);
    msg_release(&m);
    return 0;
}
