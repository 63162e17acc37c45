/* tests/fuzz_json.c: libFuzzer target for the JSON form of scene files (make fuzz-run).
 *
 * Bytes that start as JSON go to scene_file_parse (the JSON reader, then the one scene
 * reader); a rejection must be a DIAG_E* code with a message. Then conversion: a
 * document that converts to JSON must convert on to XML and back to the very same
 * JSON text (the course layout is a fixed point), and every step either succeeds or
 * fails with a code and a message. AddressSanitizer and UndefinedBehaviorSanitizer
 * watch; libFuzzer's -timeout catches a hang. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "core/mesh.h"
#include "core/scene.h"
#include "core/scene_file.h"
#include "core/scene_json.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* Every plyFile is one triangle. */
static struct mesh *s_ply(void *ctx, const char *rel_path, struct diag *d)
{
    (void)ctx;
    (void)rel_path;
    (void)d;
    struct mesh *m = mesh_new(3, 1);
    m->pos[0] = vec3_make(0, 0, 0);
    m->pos[1] = vec3_make(1, 0, 0);
    m->pos[2] = vec3_make(0, 1, 0);
    m->tris[0] = 0, m->tris[1] = 1, m->tris[2] = 2;
    return m;
}

static void s_rejected(const struct diag *d)
{
    if (d->code >= 0 || d->msg[0] == '\0')
        abort(); /* a rejection: a code and a message */
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const char *text = (const char *)data;
    if (!scene_json_sniff(text, size))
        return 0;
    struct diag d;
    diag_clear(&d);
    struct scene *s = scene_file_parse(text, size, "fuzz.json", s_ply, NULL, &d);
    if (s)
        scene_destroy(&s);
    else
        s_rejected(&d);
    char *j1, *x1, *j2;
    size_t l1, l2, l3;
    diag_clear(&d);
    if (scene_file_convert(text, size, "fuzz.json", 1, &j1, &l1, &d) != 0) {
        s_rejected(&d);
        return 0;
    }
    diag_clear(&d);
    if (scene_file_convert(j1, l1, "j1.json", 0, &x1, &l2, &d) != 0) {
        s_rejected(&d); /* e.g. a key that is no XML name */
        free(j1);
        return 0;
    }
    diag_clear(&d);
    if (scene_file_convert(x1, l2, "x1.xml", 1, &j2, &l3, &d) != 0)
        abort(); /* XML that convert wrote must read back */
    if (l1 != l3 || memcmp(j1, j2, l1) != 0)
        abort(); /* JSON -> XML -> JSON must give the same text */
    free(j1);
    free(x1);
    free(j2);
    return 0;
}
