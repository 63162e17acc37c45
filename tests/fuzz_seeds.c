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

/* Storage for the client seeds' lists (the caller's, so that they outlive the messages). */
struct s_client {
    struct msg_file *files;   /* 3, filled by the caller */
    struct msg_scene *scenes; /* 2 */
    struct msg_job *job;
    struct msg_worker *worker;
    struct msg_image *images; /* 2 */
    uint8_t *need;            /* 2 hashes */
    const uint8_t *chunk;     /* 16 bytes */
};

/* One seed of each client message (types 13-23) at m[*n ...]. */
static void s_client_seeds(struct msg *m, int *pn, const struct s_client *c)
{
    int n = *pn;
    s_hash(c->scenes[0].xml, 20);
    c->scenes[0].name = s_str("dragon.xml");
    c->scenes[0].first_file = 0;
    c->scenes[0].nfiles = 2;
    s_hash(c->scenes[1].xml, 21);
    c->scenes[1].name = s_str("bunny.xml");
    c->scenes[1].first_file = 2;
    c->scenes[1].nfiles = 1;
    m[n].type = MSG_SUBMIT;
    m[n].u.submit.request = 1;
    s_hash(m[n].u.submit.token, 22);
    m[n].u.submit.name = s_str("nightly");
    m[n].u.submit.owner = s_str("ann");
    m[n].u.submit.priority = -5;
    m[n].u.submit.tile = 64;
    m[n].u.submit.flags = PROTO_TILE_CULL;
    m[n].u.submit.nscenes = 2;
    m[n].u.submit.nfiles = 3;
    m[n].u.submit.scenes = c->scenes;
    m[n++].u.submit.files = c->files;
    s_hash(c->need, 23);
    s_hash(c->need + PROTO_HASH_SIZE, 24);
    m[n].type = MSG_NEED;
    m[n].u.need.request = 1;
    m[n].u.need.count = 2;
    m[n++].u.need.hashes = c->need;
    m[n].type = MSG_PUT;
    s_hash(m[n].u.put.hash, 23);
    m[n].u.put.total = 40;
    m[n].u.put.offset = 24;
    m[n].u.put.len = 16;
    m[n++].u.put.data = c->chunk;
    m[n].type = MSG_STORED;
    s_hash(m[n].u.stored.hash, 23);
    m[n++].u.stored.have = 40;
    m[n].type = MSG_QUERY;
    m[n].u.query.request = 2;
    m[n].u.query.what = PROTO_QUERY_JOB;
    m[n++].u.query.job = 7;
    *c->job = (struct msg_job){.id = 7,
                               .name = s_str("nightly"),
                               .owner = s_str("ann"),
                               .state = PROTO_JOB_RUNNING,
                               .priority = -5,
                               .images_done = 2,
                               .images_failed = 1,
                               .images_total = 10,
                               .tiles_done = 300,
                               .tiles_total = 1200,
                               .eta_s = 42,
                               .submitted_us = 1700000000000000u,
                               .tile = 64};
    m[n].type = MSG_JOBS;
    m[n].u.jobs.request = 2;
    m[n].u.jobs.count = 1;
    m[n++].u.jobs.jobs = c->job;
    *c->worker = (struct msg_worker){.name = s_str("render-07"),
                                     .threads = 16,
                                     .state = PROTO_WORKER_BUSY,
                                     .job = 7,
                                     .tiles_per_s = 1250,
                                     .heard_ms = 300};
    m[n].type = MSG_WORKERS;
    m[n].u.workers.request = 3;
    m[n].u.workers.count = 1;
    m[n++].u.workers.workers = c->worker;
    c->images[0] = (struct msg_image){s_str("frame_0001.png"), PROTO_IMAGE_WRITTEN, 40};
    c->images[1] = (struct msg_image){s_str("frame_0002.png"), PROTO_IMAGE_PENDING, 0};
    m[n].type = MSG_IMAGES;
    m[n].u.images.request = 4;
    m[n].u.images.job = 7;
    m[n].u.images.count = 2;
    m[n++].u.images.images = c->images;
    m[n].type = MSG_CONTROL;
    m[n].u.control.request = 5;
    m[n].u.control.job = 7;
    m[n].u.control.action = PROTO_ACT_PRIORITY;
    m[n++].u.control.value = -20;
    m[n].type = MSG_GET;
    m[n].u.get.request = 6;
    m[n].u.get.job = 7;
    m[n].u.get.name = s_str("frame_0001.png");
    m[n++].u.get.offset = 24;
    m[n].type = MSG_DATA;
    m[n].u.data.request = 6;
    m[n].u.data.total = 40;
    m[n].u.data.offset = 24;
    m[n].u.data.len = 16;
    m[n++].u.data.data = c->chunk;
    *pn = n;
}

int main(int argc, char **argv)
{
    static const float px[3 * 2 * 2] = {0.0f, 1.0f,  0.5f, 2.0f, 0.25f, 100.0f,
                                        3.0f, 1e-3f, 7.5f, 0.0f, 9.0f,  1e9f};
    static const uint8_t blob[] = "ply\nformat binary_little_endian 1.0\nend_header\n";
    static const uint8_t chunk[] = "0123456789abcdef";
    struct msg_file files[3];
    struct msg_scene scenes[2];
    struct msg_job job;
    struct msg_worker worker;
    struct msg_image images[2];
    uint8_t need[2 * PROTO_HASH_SIZE];
    struct msg m[25];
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
    m[n].u.welcome.version = PROTO_VERSION;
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
    s_client_seeds(m, &n, &(struct s_client){files, scenes, &job, &worker, images, need, chunk});
    for (int i = 0; i < n; i++)
        rc |= s_write(argv[1], &m[i], i);
    return rc ? 1 : 0;
}
