/* tests/fuzz_scene.c: libFuzzer target for the scene parser (make fuzz-run).
 *
 * Any bytes go to scene_file_parse as a scene file; every plyFile it names is a
 * small tetrahedron. A rejection must be a DIAG_E* code with a message. An
 * accepted scene is committed (transforms, baking, BVHs) and one pixel of each
 * camera (at most FUZZ_SCENE_CAMERAS) is rendered, so that a scene the parser
 * lets through cannot crash the tracer or make it run away (the recursion
 * depth, the image size and every number were checked on the way in):
 * AddressSanitizer and UndefinedBehaviorSanitizer watch, and libFuzzer's
 * -timeout catches a hang. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "core/integrator.h"
#include "core/mesh.h"
#include "core/ply.h"
#include "core/scene.h"
#include "core/scene_file.h"

#define FUZZ_SCENE_CAMERAS 4

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static const char s_tetra[] = "ply\nformat ascii 1.0\nelement vertex 4\n"
                              "property float x\nproperty float y\nproperty float z\n"
                              "element face 4\nproperty list uchar int vertex_indices\n"
                              "end_header\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n"
                              "3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";

static struct mesh *s_ply(void *ctx, const char *rel_path, struct diag *d)
{
    (void)ctx;
    (void)rel_path;
    struct ply_mesh pm;
    if (ply_parse(s_tetra, sizeof s_tetra - 1, "tetra.ply", &pm, d) != 0)
        abort(); /* the fixture itself is valid */
    return mesh_from_ply(&pm);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    struct diag d;
    diag_clear(&d);
    struct scene *s = scene_file_parse((const char *)data, size, "fuzz.xml", s_ply, NULL, &d);
    if (!s) {
        if (d.code >= 0 || d.msg[0] == '\0')
            abort(); /* a rejection: a code and a message */
        return 0;
    }
    if (scene_commit(s, 1, &d) == 0) {
        for (int c = 0; c < s->ncameras && c < FUZZ_SCENE_CAMERAS; c++) {
            const struct camera *cam = &s->cameras[c];
            struct integrator_tile t = {c, cam->width / 2,      cam->height / 2, 1,
                                        1, INTEGRATOR_CULL_BACK};
            float rgb[3];
            struct integrator_stats st;
            memset(&st, 0, sizeof st);
            integrator_render_tile(s, &t, rgb, &st);
            if (!(rgb[0] >= 0.0f && rgb[1] >= 0.0f && rgb[2] >= 0.0f && isfinite(rgb[0]) &&
                  isfinite(rgb[1]) && isfinite(rgb[2])))
                abort(); /* radiance is never negative or NaN (PROTOCOL.md's RESULT) */
        }
    } else if (d.code >= 0 || d.msg[0] == '\0') {
        abort();
    }
    scene_destroy(&s);
    return 0;
}
