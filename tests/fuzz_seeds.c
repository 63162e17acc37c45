/* tests/fuzz_seeds.c: writes one small valid encoding of every message type into DIR
 * (the seed corpus of fuzz_msg: make fuzz-run). Usage: fuzz_seeds DIR. Exit 1 on error. */
#include <stdio.h>
#include <string.h>

#include "proto/msg.h"

static void s_hash(uint8_t h[PROTO_HASH_SIZE], unsigned seed)
{
    for (unsigned i = 0; i < PROTO_HASH_SIZE; i++)
        h[i] = (uint8_t)(seed * 97u + i * 37u);
}

static struct msg_str s_str(const char *p)
{
    struct msg_str s = {p, (uint16_t)strlen(p)};
    return s;
}

static int s_write(const char *dir, const struct msg *m, int n)
{
    struct wire_w w;
    char path[4096];
    wire_w_init(&w);
    msg_encode(m, &w);
    snprintf(path, sizeof path, "%s/seed_%02d_%s", dir, n, msg_type_name(m->type));
    FILE *f = fopen(path, "wb");
    int ok = f && fwrite(w.buf, 1, w.len, f) == w.len;
    if (f && fclose(f) != 0)
        ok = 0;
    if (!ok)
        fprintf(stderr, "fuzz_seeds: cannot write %s\n", path);
    wire_w_free(&w);
    return ok ? 0 : -1;
}

int main(int argc, char **argv)
{
    static const float px[3 * 2 * 2] = {0.0f, 1.0f,  0.5f, 2.0f, 0.25f, 100.0f,
                                        3.0f, 1e-3f, 7.5f, 0.0f, 9.0f,  1e9f};
    static const uint8_t blob[] = "ply\nformat binary_little_endian 1.0\nend_header\n";
    struct msg_file files[3];
    struct msg m[14];
    int n = 0, rc = 0;
    if (argc != 2) {
        fprintf(stderr, "usage: fuzz_seeds DIR\n");
        return 1;
    }
    memset(m, 0, sizeof m);
    m[n].type = MSG_HELLO;
    m[n].u.hello.version_min = 1;
    m[n].u.hello.version_max = 1;
    m[n].u.hello.threads = 8;
    m[n++].u.hello.name = s_str("worker-1");
    m[n].type = MSG_WELCOME;
    m[n].u.welcome.version = 1;
    m[n].u.welcome.heartbeat_ms = 2000;
    m[n].u.welcome.timeout_ms = 10000;
    m[n++].u.welcome.session = 0x0123456789abcdefu;
    m[n].type = MSG_CREDIT;
    m[n++].u.credit.tiles = 16;
    m[n].type = MSG_TILE;
    m[n].u.tile.lease = (uint64_t)1 << 32 | 5;
    s_hash(m[n].u.tile.scene, 1);
    m[n].u.tile.x = 64;
    m[n].u.tile.w = 64;
    m[n].u.tile.h = 32;
    m[n].u.tile.image_w = 800;
    m[n].u.tile.image_h = 600;
    m[n++].u.tile.flags = PROTO_TILE_CULL;
    m[n].type = MSG_FETCH;
    s_hash(m[n++].u.fetch.hash, 2);
    m[n].type = MSG_BLOB;
    s_hash(m[n].u.blob.hash, 3);
    m[n].u.blob.size = sizeof blob - 1;
    m[n++].u.blob.data = blob;
    m[n].type = MSG_RESULT;
    m[n].u.result.lease = (uint64_t)1 << 32 | 5;
    m[n].u.result.x = 10;
    m[n].u.result.y = 20;
    m[n].u.result.w = 2;
    m[n].u.result.h = 2;
    m[n].u.result.rays = 4096;
    m[n].u.result.render_us = 1500;
    m[n++].u.result.pixels = px;
    m[n++].type = MSG_HEARTBEAT;
    m[n].type = MSG_GOODBYE;
    m[n++].u.goodbye.reason = s_str("job done");
    m[n].type = MSG_ERROR;
    m[n].u.error.lease = (uint64_t)2 << 32 | 9;
    m[n].u.error.code = (uint32_t)-DIAG_ENOENT;
    m[n++].u.error.text = s_str("unknown blob");
    files[0].path = s_str("ply/dragon.ply");
    files[1].path = s_str("../x/mesh_1.ply");
    files[2].path = s_str("a");
    for (int i = 0; i < 3; i++)
        s_hash(files[i].hash, 10 + (unsigned)i);
    m[n].type = MSG_MANIFEST;
    s_hash(m[n].u.manifest.scene, 4);
    s_hash(m[n].u.manifest.xml, 5);
    m[n].u.manifest.name = s_str("dragon.xml");
    m[n].u.manifest.count = 3;
    m[n++].u.manifest.files = files;
    m[n].type = MSG_LOADED;
    s_hash(m[n].u.loaded.scene, 6);
    m[n].u.loaded.build_us = 250000;
    m[n++].u.loaded.triangles = 871414;
    for (int i = 0; i < n; i++)
        rc |= s_write(argv[1], &m[i], i);
    return rc ? 1 : 0;
}
