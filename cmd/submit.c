/* cmd/submit.c: `tessera submit` (scenes to a service, tessera serve, as one
 * job; with --wait, its images back as they are written, and a video of them)
 * and `tessera fetch` (the images of a job written so far).
 *
 * A submission: every scene and the files it names, read and hashed before
 * anything is sent (bundle.h); SUBMIT with a random token; the blobs NEED
 * asks for, sent (transfer.h), and SUBMIT again with the same token, until
 * JOBS names the job. A retried SUBMIT is never a second job (the service
 * knows the token), and blobs the service has are never sent again. */
#include <pwd.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/random.h>
#include <unistd.h>

#include "base/diag.h"
#include "base/fileio.h"
#include "base/hashmap.h"
#include "base/log.h"
#include "base/xmalloc.h"
#include "cmd/bundle.h"
#include "cmd/cmd.h"
#include "cmd/inputs.h"
#include "cmd/jobview.h"
#include "cmd/progress.h"
#include "cmd/remote.h"
#include "cmd/remote_args.h"
#include "cmd/transfer.h"
#include "cmd/video.h"

/* --wait asks how the job is going this often (ms): a bar that moves four
 * times a second, and one small request and reply per tick. */
#define SUBMIT_POLL_MS 250
/* Times a NEED may ask for one blob: more means the service cannot keep it
 * (a restart between the upload and the SUBMIT is once). */
#define SUBMIT_MAX_ASKS 4
#define SUBMIT_MAX_FPS 240

struct s_opts {
    const char *name, *outdir, *video;
    long priority, tile, fps;
    int cull, wait, outdir_given, fps_given;
};

enum { O_NAME = 256, O_PRIORITY, O_TILE, O_BACKFACES, O_WAIT, O_VIDEO, O_FPS };

static const struct option s_submit_options[] = {
    {"name", required_argument, NULL, O_NAME},
    {"priority", required_argument, NULL, O_PRIORITY},
    {"tile", required_argument, NULL, O_TILE},
    {"backfaces", required_argument, NULL, O_BACKFACES},
    {"wait", no_argument, NULL, O_WAIT},
    {"output", required_argument, NULL, 'o'},
    {"video", required_argument, NULL, O_VIDEO},
    {"fps", required_argument, NULL, O_FPS},
    {NULL, 0, NULL, 0},
};

static void s_submit_help(FILE *f)
{
    fprintf(f,
            "usage: tessera submit [--name NAME] [--priority N] [--tile N]\n"
            "                      [--backfaces cull|keep] [--wait] [-o OUTDIR]\n"
            "                      [--video FILE [--fps N]] [--to EP] SCENE...\n"
            "\n"
            "Sends the scenes, and the PLY files they name, to a service (tessera serve)\n"
            "as one job, and prints its ID as the last line of stdout. Files the service\n"
            "already has (by content) are not sent again. A scene that cannot be read, or\n"
            "names a PLY file that cannot, is said with its file and line, and nothing is\n"
            "sent. SCENE is a file, a directory or a quoted glob, as for tessera render.\n"
            "\n"
            "options:\n"
            "      --name NAME    the job's name (default: the first scene's file name)\n"
            "      --priority N   -1000..1000, higher first (default 0)\n"
            "      --tile N       tile side in pixels, 1..%d (default %d)\n"
            "      --backfaces M  'cull' (default) or 'keep', as for tessera render\n"
            "      --wait         show the job's progress, fetch each image into OUTDIR as it\n"
            "                     is written, and exit when the job ends: 0 when it is done\n"
            "                     and every image is here, 1 when it failed or was cancelled.\n"
            "                     A service that goes away is waited for.\n"
            "  -o, --output DIR   where --wait puts the images (default: the current folder)\n"
            "      --video FILE   with --wait: the images, in order, as an H.264 video\n"
            "      --fps N        its frame rate (default 30)\n" REMOTE_ARGS_HELP "\n"
            "exit status: 0 submitted (with --wait: done, every image fetched), 2 bad input\n"
            "or usage, 1 other failure (no answer, refused, the job failed)\n",
            PROTO_MAX_TILE, CMD_DEFAULT_TILE);
}

static int s_submit_opt(void *ctx, int c, const char *arg)
{
    struct s_opts *o = ctx;
    switch (c) {
    case O_NAME:
        if (strlen(arg) > PROTO_MAX_STRING)
            return cmd_usage_error("submit", "--name takes at most %d bytes", PROTO_MAX_STRING);
        o->name = arg;
        return -1;
    case O_PRIORITY:
        if (cmd_parse_int(arg, PROTO_PRIORITY_MIN, PROTO_PRIORITY_MAX, &o->priority))
            return cmd_usage_error("submit", "--priority takes %d..%d, not '%s'",
                                   PROTO_PRIORITY_MIN, PROTO_PRIORITY_MAX, arg);
        return -1;
    case O_TILE:
        if (cmd_parse_int(arg, 1, PROTO_MAX_TILE, &o->tile))
            return cmd_usage_error("submit", "--tile takes a size 1..%d, not '%s'", PROTO_MAX_TILE,
                                   arg);
        return -1;
    case O_BACKFACES:
        if (strcmp(arg, "cull") && strcmp(arg, "keep"))
            return cmd_usage_error("submit", "--backfaces takes 'cull' or 'keep', not '%s'", arg);
        o->cull = !strcmp(arg, "cull");
        return -1;
    case O_WAIT:
        o->wait = 1;
        return -1;
    case 'o':
        if (!*arg)
            return cmd_usage_error("submit", "-o takes a folder name, and '' is none");
        o->outdir = arg;
        o->outdir_given = 1;
        return -1;
    case O_VIDEO:
        if (!*arg)
            return cmd_usage_error("submit", "--video takes a file name, and '' is none");
        o->video = arg;
        return -1;
    case O_FPS:
        if (cmd_parse_int(arg, 1, SUBMIT_MAX_FPS, &o->fps))
            return cmd_usage_error("submit", "--fps takes a frame rate 1..%d, not '%s'",
                                   SUBMIT_MAX_FPS, arg);
        o->fps_given = 1;
        return -1;
    default: /* only the options of s_submit_options reach here */
        return -1;
    }
}

/* The rules between submit's options: -1 to go on or an exit status. */
static int s_submit_check(const struct s_opts *o)
{
    if (o->fps_given && !o->video)
        return cmd_usage_error("submit", "--fps is the frame rate of --video, which is not given");
    if (o->video && !o->wait)
        return cmd_usage_error("submit", "--video needs --wait (the video is made of the images "
                                         "--wait fetches)");
    if (o->outdir_given && !o->wait)
        return cmd_usage_error("submit", "-o is where --wait puts the images, and --wait is not "
                                         "given (tessera fetch ID -o DIR fetches them later)");
    return -1;
}

/* ---- the scenes ------------------------------------------------------------------ */

/* Every scene the arguments name, read with its files: NULL after saying why
 * (*status: the exit status). */
static struct bundle *s_bundle(const struct remote_args *a, int *status)
{
    struct diag d;
    diag_clear(&d);
    char **scenes = NULL;
    int n = 0, twins = 0;
    if (inputs_expand((char *const *)a->pos, a->npos, &scenes, &n, &twins, &d) != 0) {
        *status = remote_args_report(&d);
        return NULL;
    }
    if (twins)
        fprintf(stderr,
                "tessera: %d scene%s in a directory as both .xml and .json: submitting the "
                ".json, leaving out the .xml\n",
                twins, twins > 1 ? "s are" : " is");
    struct bundle *b = bundle_new();
    for (int i = 0; i < n && !d.code; i++)
        bundle_add_scene(b, scenes[i], &d);
    inputs_free(scenes, n);
    if (d.code) {
        *status = remote_args_report(&d);
        bundle_destroy(&b);
    }
    return b;
}

/* The job's name by default: the first scene's file name without its
 * extension. */
static void s_default_name(struct msg_str first, char *out, size_t n)
{
    size_t len = first.len;
    for (size_t i = len; i-- > 1;)
        if (first.p[i] == '.') {
            len = i;
            break;
        }
    snprintf(out, n, "%.*s", (int)len, first.p);
}

/* The SUBMIT of the bundle, named `name` (NULL: s_default_name, into the
 * caller's buf of PROTO_MAX_STRING + 1 bytes) and owned by `owner`. */
static int s_make_submit(const struct s_opts *o, const struct bundle *b, const char *owner,
                         char *buf, struct msg *m, struct diag *d)
{
    memset(m, 0, sizeof *m);
    m->type = MSG_SUBMIT;
    if (getrandom(m->u.submit.token, PROTO_HASH_SIZE, 0) != PROTO_HASH_SIZE)
        return diag_set(d, DIAG_EIO, NULL, 0, "cannot draw a random token (getrandom)");
    bundle_submit(b, m);
    if (o->name)
        snprintf(buf, PROTO_MAX_STRING + 1, "%s", o->name);
    else
        s_default_name(m->u.submit.scenes[0].name, buf, PROTO_MAX_STRING + 1);
    m->u.submit.name = (struct msg_str){buf, (uint16_t)strlen(buf)};
    m->u.submit.owner = (struct msg_str){owner, (uint16_t)strlen(owner)};
    m->u.submit.priority = (int32_t)o->priority;
    m->u.submit.tile = (uint32_t)o->tile;
    m->u.submit.flags = o->cull ? PROTO_TILE_CULL : 0;
    return 0;
}

/* The user this process runs as ("uid 1000" when it has no name). */
static void s_owner(char *out, size_t n)
{
    struct passwd *pw = getpwuid(getuid());
    if (pw && pw->pw_name && *pw->pw_name)
        snprintf(out, n, "%s", pw->pw_name);
    else
        snprintf(out, n, "uid %u", (unsigned)getuid());
}

/* ---- submitting ------------------------------------------------------------------ */

struct s_sent {
    uint32_t blobs; /* distinct blobs sent */
    uint64_t bytes; /* their sizes */
};

/* Sends the blobs a NEED lists. 0, or a code (*d) as remote_call's. */
static int s_send_needed(struct remote *r, struct bundle *b, const struct msg *need,
                         struct s_sent *sent, struct diag *d)
{
    for (uint32_t i = 0; i < need->u.need.count; i++) {
        const uint8_t *h = need->u.need.hashes + (size_t)i * PROTO_HASH_SIZE;
        struct bundle_blob *bb = bundle_find(b, h);
        char hex[2 * PROTO_HASH_SIZE + 1];
        msg_hash_hex(h, hex);
        if (!bb)
            return diag_set(d, DIAG_EIO, NULL, 0, "%s asks for blob %.16s, which no scene names",
                            remote_endpoint(r), hex);
        if (bb->sent >= SUBMIT_MAX_ASKS)
            return diag_set(d, DIAG_EIO, NULL, 0, "%s asked for blob %.16s %u times: giving up",
                            remote_endpoint(r), hex, bb->sent + 1);
        int rc = transfer_put(r, bb->hash, bb->data, bb->size, d);
        if (rc)
            return rc;
        if (bb->sent++ == 0) {
            sent->blobs++;
            sent->bytes += bb->size;
        }
    }
    return 0;
}

/* SUBMIT, the blobs it needs, SUBMIT again until the job is there: 0 with
 * its JOBS reply in *jobs, or a code (*d) as remote_call's. */
static int s_submit(struct remote *r, struct bundle *b, const struct msg *submit,
                    struct link_in *jobs, struct s_sent *sent, struct diag *d)
{
    for (;;) {
        struct msg m = *submit;
        unsigned replies = REMOTE_REPLY(MSG_NEED) | REMOTE_REPLY(MSG_JOBS);
        int rc = remote_call(r, &m, replies, jobs, d);
        if (rc)
            return rc;
        if (jobs->m.type == MSG_JOBS) {
            if (jobs->m.u.jobs.count == 1)
                return 0;
            link_in_release(jobs);
            return diag_set(d, DIAG_EIO, NULL, 0, "%s answered a SUBMIT with %u jobs",
                            remote_endpoint(r), jobs->m.u.jobs.count);
        }
        rc = s_send_needed(r, b, &jobs->m, sent, d);
        link_in_release(jobs);
        if (rc)
            return rc;
    }
}

/* ---- fetching images --------------------------------------------------------------- */

/* The images of one job fetched into one folder. */
struct s_fetch {
    struct remote *r;
    uint64_t job;
    const char *outdir;
    struct hashmap *seen; /* image names tried: 1 fetched, 2 could not be */
    uint32_t fetched, failed;
    char **frames; /* the fetched images' paths in the job's order (s_fetch_all) */
    int nframes;
};

static void s_fetch_init(struct s_fetch *F, struct remote *r, uint64_t job, const char *outdir)
{
    memset(F, 0, sizeof *F);
    F->r = r;
    F->job = job;
    F->outdir = outdir;
    F->seen = hashmap_new();
}

static void s_fetch_release(struct s_fetch *F)
{
    hashmap_destroy(&F->seen);
    inputs_free(F->frames, F->nframes);
    F->frames = NULL;
}

/* One written image, unless tried before. 0, or a code that ends fetching. */
static int s_fetch_one(struct s_fetch *F, const struct msg_image *im, struct diag *d)
{
    char name[PROTO_MAX_STRING + 1], path[PROTO_MAX_STRING + 4096];
    memcpy(name, im->name.p, im->name.len);
    name[im->name.len] = '\0';
    if (hashmap_get(F->seen, name, im->name.len, NULL))
        return 0;
    snprintf(path, sizeof path, "%s/%s", F->outdir, name);
    uint64_t bytes = 0;
    struct diag gd;
    diag_clear(&gd);
    int rc = transfer_get(F->r, F->job, name, im->size, path, &bytes, &gd);
    if (rc < 0) {
        *d = gd;
        return rc;
    }
    if (rc == 1)
        remote_args_report(&gd); /* this one only: the others may still come */
    hashmap_put(F->seen, name, im->name.len, rc == 0 ? 1 : 2);
    if (rc == 0)
        F->fetched++;
    else
        F->failed++;
    return 0;
}

/* Fetches every image of the job written and not tried yet; with `order`,
 * lists the fetched ones in the job's order in F->frames. 0 or a code. */
static int s_fetch_all(struct s_fetch *F, int order, struct diag *d)
{
    struct msg m;
    memset(&m, 0, sizeof m);
    m.type = MSG_QUERY;
    m.u.query.what = PROTO_QUERY_IMAGES;
    m.u.query.job = F->job;
    struct link_in in;
    int rc = remote_call(F->r, &m, REMOTE_REPLY(MSG_IMAGES), &in, d);
    if (rc)
        return rc;
    const struct msg_image *im = in.m.u.images.images;
    for (uint32_t i = 0; i < in.m.u.images.count && !rc; i++)
        if (im[i].state == PROTO_IMAGE_WRITTEN)
            rc = s_fetch_one(F, &im[i], d);
    for (uint32_t i = 0; i < in.m.u.images.count && !rc && order; i++) {
        uint64_t got;
        if (!hashmap_get(F->seen, im[i].name.p, im[i].name.len, &got) || got != 1)
            continue;
        char path[PROTO_MAX_STRING + 4096];
        snprintf(path, sizeof path, "%s/%.*s", F->outdir, (int)im[i].name.len, im[i].name.p);
        F->frames = xreallocarray(F->frames, (size_t)F->nframes + 1, sizeof *F->frames);
        F->frames[F->nframes++] = xstrdup(path);
    }
    link_in_release(&in);
    return rc;
}

/* ---- --wait ------------------------------------------------------------------------ */

/* Waits ms, dropping what comes (late answers). 0, or a negative code. */
static int s_idle(struct remote *r, long ms, struct diag *d)
{
    double until = remote_now_ms() + (double)ms;
    for (double now = remote_now_ms(); now < until; now = remote_now_ms()) {
        struct link_in in;
        int got = remote_next(r, (long)(until - now) + 1, &in, d);
        if (got < 0)
            return got;
        if (got == 1)
            link_in_release(&in);
    }
    return 0;
}

/* The job's record now, into *in (released first if `held`). */
static int s_job_now(struct remote *r, uint64_t job, struct link_in *in, int *held, struct diag *d)
{
    struct msg m;
    memset(&m, 0, sizeof m);
    m.type = MSG_QUERY;
    m.u.query.what = PROTO_QUERY_JOB;
    m.u.query.job = job;
    struct link_in now;
    int rc = remote_call(r, &m, REMOTE_REPLY(MSG_JOBS), &now, d);
    if (rc)
        return rc;
    if (now.m.u.jobs.count != 1 || now.m.u.jobs.jobs[0].id != job) {
        link_in_release(&now);
        return diag_set(d, DIAG_EIO, NULL, 0, "%s answered with %u jobs, not job %llu",
                        remote_endpoint(r), now.m.u.jobs.count, (unsigned long long)job);
    }
    if (*held)
        link_in_release(in);
    *in = now;
    *held = 1;
    return 0;
}

/* Until the job ends: its progress, and its images as they are written.
 * 0 with the job's last record in *last (held), or a code. */
static int s_wait(struct s_fetch *F, struct link_in *last, int *held, struct diag *d)
{
    double t0 = remote_now_ms();
    for (;;) {
        int rc = s_job_now(F->r, F->job, last, held, d);
        if (rc)
            return rc;
        const struct msg_job *j = &last->m.u.jobs.jobs[0];
        progress_show_job(j, (remote_now_ms() - t0) / 1e3);
        int end = jobview_finished(j->state);
        if (end || j->images_done > F->fetched + F->failed)
            rc = s_fetch_all(F, end, d);
        if (rc || end)
            return rc;
        if ((rc = s_idle(F->r, SUBMIT_POLL_MS, d)) != 0)
            return rc;
    }
}

/* The exit status of a job that ended, said in a line when not 0. */
static int s_outcome(const struct s_fetch *F, const struct msg_job *j)
{
    unsigned long long id = (unsigned long long)j->id;
    if (j->state == PROTO_JOB_DONE && F->fetched == j->images_total && !F->failed) {
        fprintf(stderr, "tessera: job %llu is done: %u images in %s\n", id, F->fetched, F->outdir);
        return 0;
    }
    if (j->state == PROTO_JOB_DONE)
        log_msg(LOG_ERROR, "tessera: job %llu is done, but only %u of its %u images are in %s", id,
                F->fetched, j->images_total, F->outdir);
    else if (j->state == PROTO_JOB_FAILED)
        log_msg(LOG_ERROR, "tessera: job %llu failed: %u of its %u images failed (%u in %s)", id,
                j->images_failed, j->images_total, F->fetched, F->outdir);
    else
        log_msg(LOG_ERROR, "tessera: job %llu was cancelled (%u of its %u images in %s)", id,
                F->fetched, j->images_total, F->outdir);
    return 1;
}

/* --wait after the submission: 0 or 1 as s_outcome, or a failure's status.
 * The job's last record in *last (held). */
static int s_wait_job(struct remote *r, const struct s_opts *o, uint64_t job, const char *ffmpeg,
                      struct link_in *last, int *held)
{
    struct s_fetch F;
    s_fetch_init(&F, r, job, o->outdir);
    struct diag d;
    diag_clear(&d);
    int rc = s_wait(&F, last, held, &d), status;
    progress_clear();
    if (rc && remote_stopped(r))
        log_msg(LOG_ERROR,
                "tessera: interrupted: job %llu goes on at the service (tessera fetch %llu -o %s "
                "fetches its images)",
                (unsigned long long)job, (unsigned long long)job, o->outdir);
    if (rc)
        status = remote_stopped(r) ? 1 : remote_args_report(&d);
    else
        status = s_outcome(&F, &last->m.u.jobs.jobs[0]);
    if (!status && o->video && video_make(ffmpeg, F.frames, F.nframes, o->video, o->fps, &d))
        status = remote_args_report(&d);
    s_fetch_release(&F);
    return status;
}

/* ---- submit ------------------------------------------------------------------------ */

/* The summary line on stderr, and with `json` the job's object (with what
 * was sent) on stdout. */
static void s_print_submitted(const struct msg_job *j, const struct bundle *b,
                              const struct s_sent *sent, int json)
{
    size_t present = bundle_blob_count(b) - sent->blobs;
    fprintf(stderr,
            "submitted job %llu: %u images, %u blobs sent (%llu bytes), %zu already on "
            "the service\n",
            (unsigned long long)j->id, j->images_total, sent->blobs,
            (unsigned long long)sent->bytes, present);
    if (!json)
        return;
    json_t *o = jobview_job_json(j);
    json_object_set_new(o, "blobs_sent", json_integer(sent->blobs));
    json_object_set_new(o, "bytes_sent", json_integer((json_int_t)sent->bytes));
    json_object_set_new(o, "blobs_present", json_integer((json_int_t)present));
    jobview_print_json(stdout, o);
}

/* Connects, submits and (--wait) waits; returns the exit status. */
static int s_run_submit(const struct remote_args *a, const struct s_opts *o, struct bundle *b,
                        const char *ffmpeg)
{
    char name[PROTO_MAX_STRING + 1], owner[256];
    s_owner(owner, sizeof owner);
    struct diag d;
    diag_clear(&d);
    struct msg m;
    struct remote *r = NULL;
    if (s_make_submit(o, b, owner, name, &m, &d) != 0 ||
        !(r = remote_args_connect(a, o->wait, &cmd_stop, &d)))
        return remote_args_report(&d);
    struct link_in jobs;
    struct s_sent sent = {0, 0};
    int status = 0, held = 0;
    if (s_submit(r, b, &m, &jobs, &sent, &d) != 0) {
        status = remote_args_report(&d);
    } else {
        uint64_t id = jobs.m.u.jobs.jobs[0].id;
        s_print_submitted(&jobs.m.u.jobs.jobs[0], b, &sent, a->json && !o->wait);
        link_in_release(&jobs);
        if (!a->json) { /* now: a script reads it while --wait goes on */
            printf("%llu\n", (unsigned long long)id);
            fflush(stdout);
        }
        if (o->wait)
            status = s_wait_job(r, o, id, ffmpeg, &jobs, &held);
        if (held && a->json)
            jobview_print_json(stdout, jobview_job_json(&jobs.m.u.jobs.jobs[0]));
    }
    if (held)
        link_in_release(&jobs);
    remote_destroy(&r);
    return status;
}

int cmd_submit(int argc, char **argv)
{
    struct s_opts o = {NULL, ".", NULL, 0, CMD_DEFAULT_TILE, 30, 1, 0, 0, 0};
    struct remote_args_cmd cmd = {.name = "submit",
                                  .opts = s_submit_options,
                                  .shortopts = "o:",
                                  .fn = s_submit_opt,
                                  .ctx = &o,
                                  .help = s_submit_help,
                                  .min_pos = 1,
                                  .max_pos = -1,
                                  .pos_usage = "a SCENE (a file, a folder or a glob)"};
    struct remote_args a;
    int rc = remote_args_parse(&cmd, argc, argv, &a);
    if (rc >= 0)
        return rc;
    char ffmpeg[4096] = "";
    struct diag d;
    diag_clear(&d);
    if ((rc = s_submit_check(&o)) < 0 && o.video &&
        video_prepare(o.video, ffmpeg, sizeof ffmpeg, &d) != 0)
        rc = remote_args_report(&d);
    if (rc < 0 && o.wait && fileio_mkdirs(o.outdir, &d) != 0)
        rc = remote_args_report(&d);
    struct bundle *b = rc < 0 ? s_bundle(&a, &rc) : NULL;
    if (b) {
        if (o.wait) {
            cmd_catch_signals();
            progress_install(!a.json);
        }
        rc = s_run_submit(&a, &o, b, ffmpeg);
    }
    bundle_destroy(&b);
    remote_args_free(&a);
    return rc;
}

/* ---- fetch ------------------------------------------------------------------------- */

static const struct option s_fetch_options[] = {
    {"output", required_argument, NULL, 'o'},
    {NULL, 0, NULL, 0},
};

static void s_fetch_help(FILE *f)
{
    fprintf(f, "usage: tessera fetch [-o DIR] [--to EP] ID\n"
               "\n"
               "Fetches every image of job ID that the service has written so far into DIR\n"
               "(default: the current folder; made if missing), each under its own name and\n"
               "only once complete, and says how many.\n"
               "\n"
               "options:\n"
               "  -o, --output DIR   where the images go\n" REMOTE_ARGS_HELP "\n"
               "exit status: 0 every written image fetched, 2 bad usage or an ID the service\n"
               "does not know, 1 other failure\n");
}

static int s_fetch_opt(void *ctx, int c, const char *arg)
{
    (void)c; /* only -o */
    if (!*arg)
        return cmd_usage_error("fetch", "-o takes a folder name, and '' is none");
    *(const char **)ctx = arg;
    return -1;
}

static void s_print_fetched(const struct s_fetch *F, int json)
{
    if (!json) {
        printf("fetched %u images of job %llu into %s\n", F->fetched, (unsigned long long)F->job,
               F->outdir);
        return;
    }
    json_t *o = json_object();
    json_object_set_new(o, "job", json_integer((json_int_t)F->job));
    json_object_set_new(o, "fetched", json_integer(F->fetched));
    json_object_set_new(o, "failed", json_integer(F->failed));
    json_t *files = json_array();
    for (int i = 0; i < F->nframes; i++)
        json_array_append_new(files, json_string(F->frames[i]));
    json_object_set_new(o, "files", files);
    jobview_print_json(stdout, o);
}

int cmd_fetch(int argc, char **argv)
{
    const char *outdir = ".";
    struct remote_args_cmd cmd = {.name = "fetch",
                                  .opts = s_fetch_options,
                                  .shortopts = "o:",
                                  .fn = s_fetch_opt,
                                  .ctx = &outdir,
                                  .help = s_fetch_help,
                                  .min_pos = 1,
                                  .max_pos = 1,
                                  .pos_usage = "a job ID"};
    struct remote_args a;
    uint64_t job;
    int rc = remote_args_parse(&cmd, argc, argv, &a);
    if (rc >= 0)
        return rc;
    struct diag d;
    diag_clear(&d);
    struct remote *r = NULL;
    if ((rc = remote_args_job_id("fetch", a.pos[0], &job)) < 0 &&
        (fileio_mkdirs(outdir, &d) != 0 || !(r = remote_args_connect(&a, 0, &cmd_stop, &d))))
        rc = remote_args_report(&d);
    if (rc < 0) {
        cmd_catch_signals();
        struct s_fetch F;
        s_fetch_init(&F, r, job, outdir);
        rc = s_fetch_all(&F, 1, &d) ? remote_args_report(&d) : F.failed ? 1 : 0;
        if (rc == 0 || F.fetched)
            s_print_fetched(&F, a.json);
        s_fetch_release(&F);
    }
    remote_destroy(&r);
    remote_args_free(&a);
    return rc;
}
