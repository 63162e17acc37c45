/* tests/fuzz_ply.c: libFuzzer target for the PLY reader (make fuzz-run).
 *
 * Any bytes go to ply_parse. A rejection must be a DIAG_E* code with a message
 * and leave the mesh empty; an acceptance must hold what core/ply.h promises:
 * counts within the limits, every index below the vertex count, every
 * coordinate finite. AddressSanitizer and UndefinedBehaviorSanitizer watch for
 * reads outside the input and for overflows on the way. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#include "core/ply.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    struct ply_mesh m;
    struct diag d;
    diag_clear(&d);
    if (ply_parse(data, size, "fuzz.ply", &m, &d) != 0) {
        if (d.code >= 0 || d.msg[0] == '\0' || m.pos || m.tris || m.nverts || m.ntris)
            abort(); /* a rejection: a code, a message, nothing kept */
        return 0;
    }
    if (m.nverts > PLY_MAX_VERTICES || m.ntris > PLY_MAX_TRIANGLES)
        abort();
    for (size_t i = 0; i < (size_t)3 * m.nverts; i++)
        if (!isfinite(m.pos[i]))
            abort();
    for (size_t i = 0; i < (size_t)3 * m.ntris; i++)
        if (m.tris[i] >= m.nverts) {
            fprintf(stderr, "fuzz_ply: index %u of %u vertices accepted\n", m.tris[i], m.nverts);
            abort();
        }
    ply_mesh_release(&m);
    return 0;
}
