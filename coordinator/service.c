/* coordinator/service.c: see service.h and proto/PROTOCOL.md ("Clients of a
 * service"). */
#include "coordinator/service.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <jansson.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/file.h>
#include <sys/random.h>
#include <sys/stat.h>
#include <sys/time.h>
#include <unistd.h>

#include "base/fileio.h"
#include "base/hashmap.h"
#include "base/log.h"
#include "base/xmalloc.h"
#include "coordinator/farm.h"
#include "coordinator/layout.h"
#include "coordinator/status.h"
#include "coordinator/store.h"
#include "core/film.h"
#include "proto/link.h"

/* snprintf for paths: a path too long for its buffer is cut (and then not found). */
static void s_fmt(char *out, size_t n, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(out, n, fmt, ap);
    va_end(ap);
}

/* Largest scene XML or PLY a service keeps. */
#define S_MAX_FILE ((size_t)PROTO_MAX_BLOB)

struct s_file {
    char *path;
    uint8_t hash[PROTO_HASH_SIZE];
};

struct s_job {
    uint64_t id;
    char *name, *owner;
    char owner_key[48]; /* "" without CURVE */
    uint8_t token[PROTO_HASH_SIZE];
    int priority;
    uint32_t tile, flags;
    uint64_t submitted_us;
    int state; /* enum proto_job_state */
    uint32_t nscenes, nfiles;
    char **scene_names;
    uint8_t (*xml)[PROTO_HASH_SIZE];
    uint32_t *first_file, *scene_files;
    struct s_file *files;
    struct farm_job *fj; /* in work: the farm's job */
    double accepted_ms;  /* when its SUBMIT was accepted (farm_now_ms; 0: before this start) */
    int first_said;      /* its first tile out has been logged */
    struct coord_report rep;
    /* its images once known (laid out, or recorded at its end): names, states */
    char **images;
    uint8_t *image_state;
    uint32_t nimages, images_done, images_failed;
    uint64_t tiles_done, tiles_total;
    char *dir; /* DIR/jobs/ID */
};

struct service {
    struct farm F;
    const struct service_opts *o;
    struct store *store;
    struct s_job **jobs;
    uint32_t njobs, cap;
    uint64_t next_id;
    struct coord_report frep; /* the farm's own figures */
};

static const char *s_state_word[] = {"?",    "queued", "running",  "paused",
                                     "done", "failed", "cancelled"};

static uint64_t s_now_us(void)
{
    struct timeval tv;
    gettimeofday(&tv, NULL);
    return (uint64_t)tv.tv_sec * 1000000u + (uint64_t)tv.tv_usec;
}

static int s_final(int state)
{
    return state == PROTO_JOB_DONE || state == PROTO_JOB_FAILED || state == PROTO_JOB_CANCELLED;
}

static void s_hex(const uint8_t *h, char out[2 * PROTO_HASH_SIZE + 1]) { msg_hash_hex(h, out); }

static int s_unhex(const char *s, uint8_t out[PROTO_HASH_SIZE])
{
    if (!s || strlen(s) != 2 * PROTO_HASH_SIZE)
        return -1;
    for (int i = 0; i < PROTO_HASH_SIZE; i++) {
        unsigned v;
        if (sscanf(s + 2 * i, "%2x", &v) != 1)
            return -1;
        out[i] = (uint8_t)v;
    }
    return 0;
}

/* ---- jobs on disk --------------------------------------------------------------- */

static json_t *s_job_json(const struct s_job *j)
{
    char hex[2 * PROTO_HASH_SIZE + 1];
    s_hex(j->token, hex);
    json_t *scenes = json_array();
    for (uint32_t i = 0; i < j->nscenes; i++) {
        json_t *files = json_array();
        for (uint32_t k = 0; k < j->scene_files[i]; k++) {
            const struct s_file *f = &j->files[j->first_file[i] + k];
            char fh[2 * PROTO_HASH_SIZE + 1];
            s_hex(f->hash, fh);
            json_array_append_new(files, json_pack("[ss]", f->path, fh));
        }
        char xh[2 * PROTO_HASH_SIZE + 1];
        s_hex(j->xml[i], xh);
        json_array_append_new(
            scenes, json_pack("{sssssO}", "name", j->scene_names[i], "xml", xh, "files", files));
        json_decref(files);
    }
    json_t *o = json_pack("{sIsssssssssIsIsIsI}", "id", (json_int_t)j->id, "token", hex, "name",
                          j->name, "owner", j->owner, "owner_key", j->owner_key, "tile",
                          (json_int_t)j->tile, "flags", (json_int_t)j->flags, "submitted_us",
                          (json_int_t)j->submitted_us, "priority", (json_int_t)j->priority);
    json_object_set_new(o, "scenes", scenes);
    return o;
}

/* Writes a JSON document to path by temporary name and rename. */
static int s_write_json(const char *path, json_t *doc, struct diag *d)
{
    struct fileio_tmp t;
    if (fileio_tmp_open(&t, path, d) != 0) {
        json_decref(doc);
        return d->code;
    }
    int bad = json_dumpf(doc, t.f, JSON_COMPACT) != 0 || fputc('\n', t.f) == EOF;
    json_decref(doc);
    if (bad) {
        fileio_tmp_abort(&t);
        return diag_set(d, DIAG_EIO, path, 0, "cannot write: %s", strerror(errno));
    }
    return fileio_tmp_commit(&t, d);
}

/* The job's state file: its state, priority and, once known, its images. */
static void s_save_state(struct s_job *j)
{
    char path[4200];
    s_fmt(path, sizeof path, "%s/state", j->dir);
    json_t *imgs = json_array();
    for (uint32_t i = 0; i < j->nimages; i++)
        json_array_append_new(imgs, json_pack("[si]", j->images[i], j->image_state[i]));
    json_t *o = json_pack("{sssIsIsIsIsIsO}", "state", s_state_word[j->state], "priority",
                          (json_int_t)j->priority, "images_done", (json_int_t)j->images_done,
                          "images_failed", (json_int_t)j->images_failed, "tiles_done",
                          (json_int_t)j->tiles_done, "tiles_total", (json_int_t)j->tiles_total,
                          "images", imgs);
    json_decref(imgs);
    struct diag d;
    diag_clear(&d);
    if (s_write_json(path, o, &d) != 0)
        farm_say(&d);
}

static void s_job_free(struct s_job *j)
{
    if (!j)
        return;
    free(j->name);
    free(j->owner);
    free(j->dir);
    for (uint32_t i = 0; i < j->nscenes; i++)
        free(j->scene_names[i]);
    for (uint32_t i = 0; i < j->nfiles; i++)
        free(j->files[i].path);
    for (uint32_t i = 0; i < j->nimages; i++)
        free(j->images[i]);
    free(j->images);
    free(j->image_state);
    free(j->scene_names);
    free(j->xml);
    free(j->first_file);
    free(j->scene_files);
    free(j->files);
    free(j->rep.scenes);
    coord_report_release(&j->rep);
    free(j);
}

static void s_set_images(struct s_job *j, uint32_t n)
{
    for (uint32_t i = 0; i < j->nimages; i++)
        free(j->images[i]);
    j->images = xreallocarray(j->images, n ? n : 1, sizeof *j->images);
    j->image_state = xreallocarray(j->image_state, n ? n : 1, 1);
    j->nimages = n;
}

static int s_state_of_word(const char *w)
{
    for (int i = 1; i <= PROTO_JOB_STATE_MAX; i++)
        if (w && !strcmp(w, s_state_word[i]))
            return i;
    return PROTO_JOB_QUEUED;
}

/* The job's state file, when there is one (a job without is queued). */
static void s_read_state(struct s_job *j)
{
    char path[4200];
    json_error_t err;
    s_fmt(path, sizeof path, "%s/state", j->dir);
    json_t *st = json_load_file(path, 0, &err);
    if (st) {
        const char *w = NULL;
        json_t *imgs = NULL;
        json_int_t p = j->priority, done = 0, failed = 0, td = 0, tt = 0;
        if (json_unpack(st, "{ss,sI,sI,sI,sI,sI,so}", "state", &w, "priority", &p, "images_done",
                        &done, "images_failed", &failed, "tiles_done", &td, "tiles_total", &tt,
                        "images", &imgs) == 0 &&
            json_is_array(imgs)) {
            j->state = s_state_of_word(w);
            if (p >= PROTO_PRIORITY_MIN && p <= PROTO_PRIORITY_MAX)
                j->priority = (int)p;
            j->images_done = (uint32_t)done, j->images_failed = (uint32_t)failed;
            j->tiles_done = (uint64_t)td, j->tiles_total = (uint64_t)tt;
            s_set_images(j, (uint32_t)json_array_size(imgs));
            for (uint32_t i = 0; i < j->nimages; i++) {
                const char *in = "?";
                json_int_t is = PROTO_IMAGE_PENDING;
                json_unpack(json_array_get(imgs, i), "[sI]", &in, &is);
                /* an image name is a file name of the job's images folder, nothing else */
                int ok = *in && !strchr(in, '/') && strcmp(in, ".") && strcmp(in, "..");
                j->images[i] = xstrdup(ok ? in : "?");
                j->image_state[i] = ok && is >= PROTO_IMAGE_PENDING && is <= PROTO_IMAGE_FAILED
                                        ? (uint8_t)is
                                        : PROTO_IMAGE_FAILED;
            }
        }
        json_decref(st);
    }
}

/* A job back from DIR/jobs/ID (job and state files); NULL if it is not one. */
static struct s_job *s_load_job(const char *dir)
{
    char path[4200];
    s_fmt(path, sizeof path, "%s/job", dir);
    json_error_t err;
    json_t *o = json_load_file(path, 0, &err);
    if (!o)
        return NULL;
    struct s_job *j = xcalloc(1, sizeof *j);
    j->dir = xstrdup(dir);
    json_int_t id = 0, tile = 0, flags = 0, sub = 0, prio = 0;
    const char *tok = NULL, *name = NULL, *owner = NULL, *okey = NULL;
    json_t *scenes = NULL;
    if (json_unpack(o, "{sI,ss,ss,ss,ss,sI,sI,sI,sI,so}", "id", &id, "token", &tok, "name", &name,
                    "owner", &owner, "owner_key", &okey, "tile", &tile, "flags", &flags,
                    "submitted_us", &sub, "priority", &prio, "scenes", &scenes) != 0 ||
        s_unhex(tok, j->token) != 0 || !json_is_array(scenes) || id < 1 || tile < 1 ||
        tile > SERVICE_MAX_TILE || (flags & ~(json_int_t)PROTO_TILE_FLAGS_ALL) ||
        prio < PROTO_PRIORITY_MIN || prio > PROTO_PRIORITY_MAX) {
        json_decref(o);
        s_job_free(j);
        return NULL;
    }
    j->id = (uint64_t)id, j->tile = (uint32_t)tile, j->flags = (uint32_t)flags;
    j->submitted_us = (uint64_t)sub, j->priority = (int)prio;
    j->name = xstrdup(name), j->owner = xstrdup(owner);
    snprintf(j->owner_key, sizeof j->owner_key, "%s", okey);
    j->nscenes = (uint32_t)json_array_size(scenes);
    j->scene_names = xcalloc(j->nscenes + 1, sizeof *j->scene_names);
    j->xml = xcalloc(j->nscenes + 1, sizeof *j->xml);
    j->first_file = xcalloc(j->nscenes + 1, sizeof *j->first_file);
    j->scene_files = xcalloc(j->nscenes + 1, sizeof *j->scene_files);
    int bad = 0;
    for (uint32_t i = 0; i < j->nscenes && !bad; i++) {
        json_t *sc = json_array_get(scenes, i), *files = NULL;
        const char *sn = NULL, *xh = NULL;
        bad = json_unpack(sc, "{ss,ss,so}", "name", &sn, "xml", &xh, "files", &files) != 0 ||
              s_unhex(xh, j->xml[i]) != 0 || !json_is_array(files);
        if (bad)
            break;
        j->scene_names[i] = xstrdup(sn);
        j->first_file[i] = j->nfiles;
        j->scene_files[i] = (uint32_t)json_array_size(files);
        j->files = xreallocarray(j->files, j->nfiles + j->scene_files[i] + 1, sizeof *j->files);
        for (uint32_t k = 0; k < j->scene_files[i] && !bad; k++) {
            const char *fp = NULL, *fh = NULL;
            struct s_file *f = &j->files[j->nfiles];
            bad = json_unpack(json_array_get(files, k), "[ss]", &fp, &fh) != 0 ||
                  s_unhex(fh, f->hash) != 0;
            if (!bad) {
                f->path = xstrdup(fp);
                j->nfiles++;
            }
        }
    }
    json_decref(o);
    if (bad) {
        s_job_free(j);
        return NULL;
    }
    j->state = PROTO_JOB_QUEUED;
    s_read_state(j);
    if (j->state == PROTO_JOB_RUNNING)
        j->state = PROTO_JOB_QUEUED; /* a restart: it starts again from its journal */
    return j;
}

/* Removes a folder holding only files (a half-made job). */
static void s_remove_dir(const char *dir)
{
    fileio_remove_files(dir);
    rmdir(dir);
}

static void s_add_job(struct service *S, struct s_job *j)
{
    if (S->njobs == S->cap) {
        S->cap = S->cap ? 2 * S->cap : 64;
        S->jobs = xreallocarray(S->jobs, S->cap, sizeof *S->jobs);
    }
    S->jobs[S->njobs++] = j;
    if (j->id >= S->next_id)
        S->next_id = j->id + 1;
}

static int s_by_id(const void *a, const void *b)
{
    const struct s_job *x = *(struct s_job *const *)a, *y = *(struct s_job *const *)b;
    return x->id < y->id ? -1 : x->id > y->id;
}

/* Every job DIR/jobs holds; half-made ones (a submission cut off) go. */
static void s_load_jobs(struct service *S)
{
    char dir[4200];
    s_fmt(dir, sizeof dir, "%s/jobs", S->o->data);
    DIR *d = opendir(dir);
    if (!d)
        return;
    struct dirent *e;
    while ((e = readdir(d))) {
        if (e->d_name[0] == '.')
            continue;
        char p[4400];
        s_fmt(p, sizeof p, "%s/%s", dir, e->d_name);
        if (strstr(e->d_name, ".tmp")) {
            s_remove_dir(p);
            continue;
        }
        struct s_job *j = s_load_job(p);
        char *end;
        unsigned long long id = strtoull(e->d_name, &end, 10);
        if (!*end && id >= S->next_id)
            S->next_id = id + 1; /* never reused, even if unreadable */
        if (j)
            s_add_job(S, j);
        else
            log_msg(LOG_ERROR, "tessera: %s is not a job this service can read: left alone", p);
    }
    closedir(d);
    if (S->njobs)
        qsort(S->jobs, S->njobs, sizeof *S->jobs, s_by_id);
    uint32_t open = 0;
    for (uint32_t i = 0; i < S->njobs; i++)
        open += !s_final(S->jobs[i]->state);
    if (S->njobs)
        log_msg(LOG_ERROR, "tessera: %u job%s in %s, %u unfinished", S->njobs,
                S->njobs == 1 ? "" : "s", dir, open);
}

/* ---- jobs in work ------------------------------------------------------------- */

struct s_load_ctx {
    struct service *S;
    struct s_job *j;
    uint32_t scene;
};

static uint8_t *s_read_ply(void *ctx, const char *rel, size_t *len, struct diag *d)
{
    struct s_load_ctx *L = ctx;
    const struct s_job *j = L->j;
    for (uint32_t k = 0; k < j->scene_files[L->scene]; k++) {
        const struct s_file *f = &j->files[j->first_file[L->scene] + k];
        if (!strcmp(f->path, rel))
            return store_read(L->S->store, f->hash, S_MAX_FILE, len, d);
    }
    diag_set(d, DIAG_ENOENT, NULL, 0, "plyFile '%s' was not submitted with the scene", rel);
    return NULL;
}

static int s_load_scene(void *ctx, int i, struct assets *a, struct diag *d)
{
    struct s_load_ctx *L = ctx;
    L->scene = (uint32_t)i;
    size_t len;
    uint8_t *xml = store_read(L->S->store, L->j->xml[i], S_MAX_FILE, &len, d);
    if (!xml)
        return d->code;
    return assets_add_scene_bytes(a, L->j->scene_names[i], (char *)xml, len, s_read_ply, L, d);
}

static const char *s_base(const char *p)
{
    const char *b = strrchr(p, '/');
    return b ? b + 1 : p;
}

/* A job goes into work: laid out from its blobs, its journal taken back. */
static void s_activate(struct service *S, struct s_job *j)
{
    struct farm_job *J = xcalloc(1, sizeof *J);
    J->id = j->id;
    J->priority = j->priority;
    J->state = j->state == PROTO_JOB_PAUSED ? FARM_JOB_PAUSED : FARM_JOB_RUNNING;
    char out[4200];
    s_fmt(out, sizeof out, "%s/images", j->dir);
    memset(&j->rep, 0, sizeof j->rep);
    j->rep.scenes = xcalloc(j->nscenes + 1, sizeof *j->rep.scenes);
    J->rep = &j->rep;
    J->jo.outdir = xstrdup(out);
    J->jo.tile = (int)j->tile;
    J->jo.rounding = S->o->co->rounding;
    J->jo.tile_flags = j->flags;
    J->jo.resume = 1; /* a restarted service takes back the journal's tiles */
    struct s_load_ctx L = {S, j, 0};
    struct diag d;
    diag_clear(&d);
    if (farm_job_add(&S->F, J, j->scene_names, (int)j->nscenes, s_load_scene, &L, &d) != 0) {
        farm_say(&d);
        farm_job_free(J);
        free((char *)J->jo.outdir);
        free(J);
        j->state = PROTO_JOB_FAILED;
        s_save_state(j);
        return;
    }
    j->fj = J;
    s_set_images(j, (uint32_t)j->rep.nimages);
    for (uint32_t i = 0; i < j->nimages; i++) {
        j->images[i] = xstrdup(s_base(j->rep.images[i]));
        j->image_state[i] = PROTO_IMAGE_PENDING;
    }
    if (j->state == PROTO_JOB_QUEUED)
        j->state = PROTO_JOB_RUNNING;
    log_msg(LOG_INFO, "tessera: job %llu in work: %u images", (unsigned long long)j->id,
            j->nimages);
}

/* Image states from the disk: written ones are there whole (renamed into place). */
static void s_refresh_images(struct s_job *j)
{
    uint32_t done = 0, failed = 0;
    for (uint32_t i = 0; i < j->nimages; i++) {
        char p[8400];
        struct stat st;
        s_fmt(p, sizeof p, "%s/images/%s", j->dir, j->images[i]);
        if (stat(p, &st) == 0 && S_ISREG(st.st_mode))
            j->image_state[i] = PROTO_IMAGE_WRITTEN;
        else if (!j->fj && s_final(j->state))
            j->image_state[i] = PROTO_IMAGE_FAILED;
        done += j->image_state[i] == PROTO_IMAGE_WRITTEN;
        failed += j->image_state[i] == PROTO_IMAGE_FAILED;
    }
    j->images_done = done;
    j->images_failed = failed;
    if (j->fj) {
        j->tiles_done = jobs_tiles_done(j->fj->jobs);
        j->tiles_total = jobs_tile_count(j->fj->jobs);
    }
}

/* A job leaves work: finished (done or failed), cancelled, or stopped with the
 * service (then it stays unfinished and resumes at the next start). */
static void s_deactivate(struct service *S, struct s_job *j, int state)
{
    struct farm_job *J = j->fj;
    farm_job_remove(&S->F, J);
    s_refresh_images(j);
    if (state == PROTO_JOB_DONE && (j->rep.status != 0 || j->images_done < j->nimages))
        state = PROTO_JOB_FAILED;
    j->fj = NULL;
    farm_job_free(J);
    free((char *)J->jo.outdir);
    free(J);
    if (state) {
        j->state = state;
        s_refresh_images(j);
    }
    s_save_state(j);
    free(j->rep.scenes);
    coord_report_release(&j->rep);
    memset(&j->rep, 0, sizeof j->rep);
    if (state)
        log_msg(LOG_ERROR, "tessera: job %llu %s: %u of %u images", (unsigned long long)j->id,
                s_state_word[j->state], j->images_done, j->nimages);
}

static void s_on_job_end(void *ctx, struct farm_job *J)
{
    struct service *S = ctx;
    for (uint32_t i = 0; i < S->njobs; i++)
        if (S->jobs[i]->fj == J)
            s_deactivate(S, S->jobs[i], PROTO_JOB_DONE);
}

/* The queue: jobs go into work by priority, then age, while fewer than
 * SERVICE_MAX_ACTIVE are; one of a higher priority than any in work goes in
 * anyway. */
static void s_schedule(struct service *S)
{
    for (;;) {
        struct s_job *best = NULL;
        int active = 0, lowest = PROTO_PRIORITY_MAX + 1;
        for (uint32_t i = 0; i < S->njobs; i++) {
            struct s_job *j = S->jobs[i];
            if (j->fj && j->state != PROTO_JOB_PAUSED) { /* a paused job holds no place */
                active++;
                lowest = j->priority < lowest ? j->priority : lowest;
            } else if (j->state == PROTO_JOB_QUEUED && (!best || j->priority > best->priority)) {
                best = j;
            }
        }
        if (!best || (active >= SERVICE_MAX_ACTIVE && best->priority <= lowest))
            return;
        s_activate(S, best);
    }
}

/* ---- answering clients --------------------------------------------------------- */

/* Who sent a request: its CURVE key ("" without) and whether it may submit,
 * and control every job. */
struct s_who {
    char key[48];
    const char *name;
    int may, admin;
};

static void s_who(const struct service *S, const struct link_in *in, struct s_who *w)
{
    memset(w, 0, sizeof *w);
    if (link_in_property(in, "User-Id", w->key, sizeof w->key) != 0 || !S->o->workers) {
        w->key[0] = '\0';
        w->may = w->admin = 1; /* plain text: local only (the rule of endpoints) */
        return;
    }
    for (int i = 0; i < S->o->nsubmitters; i++)
        if (!strcmp(S->o->submitters[i].key, w->key)) {
            w->may = 1;
            w->admin = S->o->submitters[i].admin;
            w->name = S->o->submitters[i].name;
        }
}

static void s_send(struct service *S, const struct link_in *in, const struct msg *m)
{
    struct diag d;
    diag_clear(&d);
    link_send(S->F.sock, in->peer, in->peer_len, m, &d);
}

static void s_error(struct service *S, const struct link_in *in, uint32_t request, int code,
                    const char *fmt, ...) __attribute__((format(printf, 5, 6)));
static void s_error(struct service *S, const struct link_in *in, uint32_t request, int code,
                    const char *fmt, ...)
{
    char text[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(text, sizeof text, fmt, ap);
    va_end(ap);
    struct msg e;
    memset(&e, 0, sizeof e);
    e.type = MSG_ERROR;
    e.u.error.lease = request;
    e.u.error.code = (uint32_t)(-code);
    e.u.error.text.p = text;
    e.u.error.text.len = (uint16_t)strlen(text);
    s_send(S, in, &e);
}

static struct msg_str s_str(const char *p)
{
    size_t n = strlen(p);
    struct msg_str s = {p, (uint16_t)(n > PROTO_MAX_STRING ? PROTO_MAX_STRING : n)};
    return s;
}

static void s_record(struct s_job *j, struct msg_job *r)
{
    memset(r, 0, sizeof *r);
    if (j->fj)
        s_refresh_images(j);
    r->id = j->id;
    r->name = s_str(j->name);
    r->owner = s_str(j->owner);
    r->state = (uint8_t)j->state;
    if (j->state == PROTO_JOB_RUNNING && j->fj && j->fj->job_first_tile_ms == 0.0)
        r->state = PROTO_JOB_QUEUED; /* in work, but no tile of it out yet */
    r->priority = j->priority;
    r->images_total = j->nimages;
    r->images_done = j->images_done;
    r->images_failed = j->images_failed;
    r->tiles_total = j->tiles_total;
    r->tiles_done = j->tiles_done < j->tiles_total ? j->tiles_done : j->tiles_total;
    r->eta_s = PROTO_NO_ETA;
    if (j->fj && j->fj->job_first_tile_ms > 0.0) {
        double el = (farm_now_ms() - j->fj->job_first_tile_ms) / 1e3;
        double eta = status_eta_s(el, j->rep.tiles_restored, r->tiles_done, r->tiles_total);
        if (eta >= 0 && eta < 4e9)
            r->eta_s = (uint32_t)eta;
    } else if (s_final(j->state)) {
        r->eta_s = 0;
    }
    r->submitted_us = j->submitted_us;
    r->tile = j->tile;
}

static void s_reply_jobs(struct service *S, const struct link_in *in, uint32_t request,
                         struct s_job **js, uint32_t n)
{
    struct msg m;
    memset(&m, 0, sizeof m);
    m.type = MSG_JOBS;
    m.u.jobs.request = request;
    if (n > PROTO_MAX_LIST)
        js += n - PROTO_MAX_LIST, n = PROTO_MAX_LIST; /* the newest */
    m.u.jobs.count = n;
    m.u.jobs.jobs = xcalloc(n ? n : 1, sizeof *m.u.jobs.jobs);
    for (uint32_t i = 0; i < n; i++)
        s_record(js[i], &m.u.jobs.jobs[i]);
    s_send(S, in, &m);
    free(m.u.jobs.jobs);
}

static struct s_job *s_find(struct service *S, uint64_t id)
{
    for (uint32_t i = 0; i < S->njobs; i++)
        if (S->jobs[i]->id == id)
            return S->jobs[i];
    return NULL;
}

/* ---- SUBMIT ----------------------------------------------------------------------- */

static char *s_clean(const struct msg_str *m)
{
    char *t = xmalloc((size_t)m->len + 1);
    memcpy(t, m->p, m->len);
    t[m->len] = '\0';
    for (char *p = t; *p; p++)
        if ((unsigned char)*p < 0x20 || *p == 0x7f)
            *p = '?';
    return t;
}

/* The job a SUBMIT describes (not yet the service's). */
static struct s_job *s_job_of(const struct msg *m, const struct s_who *who)
{
    struct s_job *j = xcalloc(1, sizeof *j);
    memcpy(j->token, m->u.submit.token, PROTO_HASH_SIZE);
    j->name = s_clean(&m->u.submit.name);
    j->owner = who->name ? xstrdup(who->name) : s_clean(&m->u.submit.owner);
    snprintf(j->owner_key, sizeof j->owner_key, "%s", who->key);
    j->priority = m->u.submit.priority;
    j->tile = m->u.submit.tile;
    j->flags = m->u.submit.flags;
    j->submitted_us = s_now_us();
    j->state = PROTO_JOB_QUEUED;
    j->nscenes = m->u.submit.nscenes;
    j->scene_names = xcalloc(j->nscenes, sizeof *j->scene_names);
    j->xml = xcalloc(j->nscenes, sizeof *j->xml);
    j->first_file = xcalloc(j->nscenes, sizeof *j->first_file);
    j->scene_files = xcalloc(j->nscenes, sizeof *j->scene_files);
    j->nfiles = m->u.submit.nfiles;
    j->files = xcalloc(j->nfiles ? j->nfiles : 1, sizeof *j->files);
    for (uint32_t i = 0; i < j->nscenes; i++) {
        const struct msg_scene *sc = &m->u.submit.scenes[i];
        j->scene_names[i] = s_clean(&sc->name);
        memcpy(j->xml[i], sc->xml, PROTO_HASH_SIZE);
        j->first_file[i] = sc->first_file;
        j->scene_files[i] = sc->nfiles;
    }
    for (uint32_t k = 0; k < j->nfiles; k++) {
        const struct msg_file *f = &m->u.submit.files[k];
        j->files[k].path = xmalloc((size_t)f->path.len + 1);
        memcpy(j->files[k].path, f->path.p, f->path.len);
        j->files[k].path[f->path.len] = '\0';
        memcpy(j->files[k].hash, f->hash, PROTO_HASH_SIZE);
    }
    return j;
}

/* The blobs of a job the store lacks (into need, at most PROTO_MAX_NEED,
 * each once); the bytes of those it has in *bytes. */
static uint32_t s_missing(struct service *S, const struct s_job *j, uint8_t *need, uint64_t *bytes)
{
    struct hashmap *seen = hashmap_new();
    uint32_t n = 0;
    *bytes = 0;
    for (uint32_t i = 0; i < j->nscenes + j->nfiles; i++) {
        const uint8_t *h = i < j->nscenes ? j->xml[i] : j->files[i - j->nscenes].hash;
        if (hashmap_get(seen, h, PROTO_HASH_SIZE, NULL))
            continue;
        hashmap_put(seen, h, PROTO_HASH_SIZE, 1);
        uint64_t size;
        if (store_has(S->store, h, &size))
            *bytes += size;
        else if (n < PROTO_MAX_NEED)
            memcpy(need + (size_t)PROTO_HASH_SIZE * n++, h, PROTO_HASH_SIZE);
    }
    hashmap_destroy(&seen);
    return n;
}

/* Every scene of the job parses, with its meshes: else *d names the first
 * that does not. */
static int s_validate(struct service *S, struct s_job *j, struct diag *d)
{
    struct assets *a = assets_new();
    struct hashmap *names = hashmap_new();
    struct s_load_ctx L = {S, j, 0};
    int rc = 0;
    for (uint32_t i = 0; i < j->nscenes && rc >= 0; i++) {
        rc = s_load_scene(&L, (int)i, a, d);
        if (rc < 0)
            break;
        /* the images the job would write: none under a name Tessera keeps, none twice */
        const struct assets_scene *sc = assets_scene(a, rc);
        for (int c = 0; c < sc->ncameras && rc >= 0; c++) {
            const struct assets_camera *cam = &sc->cameras[c];
            if (layout_name_reserved(cam->image_name))
                rc = diag_set_at(d, DIAG_EINPUT, j->scene_names[i], cam->line, cam->col,
                                 "ImageName '%s' of Camera %d is a name Tessera keeps for its own "
                                 "files in the output folder (the journal, temporaries)",
                                 cam->image_name, cam->id);
            else if (hashmap_get(names, cam->image_name, strlen(cam->image_name) + 1, NULL))
                rc = diag_set_at(d, DIAG_EINPUT, j->scene_names[i], cam->line, cam->col,
                                 "ImageName '%s' of Camera %d is also written by an earlier scene",
                                 cam->image_name, cam->id);
            else
                hashmap_put(names, cam->image_name, strlen(cam->image_name) + 1, 1);
        }
    }
    hashmap_destroy(&names);
    assets_destroy(&a);
    return rc < 0 ? rc : 0;
}

/* The job on disk, whole: its folder made under a temporary name, then renamed. */
static int s_persist(struct service *S, struct s_job *j, struct diag *d)
{
    char tmp[4200], path[4300];
    char dir[4200];
    s_fmt(dir, sizeof dir, "%s/jobs/%llu", S->o->data, (unsigned long long)j->id);
    free(j->dir);
    j->dir = xstrdup(dir);
    s_fmt(tmp, sizeof tmp, "%s.tmp", j->dir);
    s_remove_dir(tmp);
    if (fileio_mkdirs(tmp, d) != 0)
        return d->code;
    s_fmt(path, sizeof path, "%s/job", tmp);
    if (s_write_json(path, s_job_json(j), d) != 0 || rename(tmp, j->dir) != 0) {
        if (!d->code)
            diag_set(d, DIAG_EIO, j->dir, 0, "cannot record the job: %s", strerror(errno));
        s_remove_dir(tmp);
        return d->code;
    }
    s_save_state(j);
    return 0;
}

static uint32_t s_unfinished_of(const struct service *S, const char *owner, const char *key)
{
    uint32_t n = 0;
    for (uint32_t i = 0; i < S->njobs; i++) {
        const struct s_job *j = S->jobs[i];
        n += !s_final(j->state) && !strcmp(j->owner_key, key) &&
             (key[0] || !strcmp(j->owner, owner));
    }
    return n;
}

static void s_on_submit(struct service *S, const struct link_in *in, const struct s_who *who)
{
    const struct msg *m = &in->m;
    uint32_t rq = m->u.submit.request;
    if (!who->may)
        return s_error(S, in, rq, DIAG_EAUTH, "this key may not submit jobs (--submitters)");
    for (uint32_t i = 0; i < S->njobs; i++)
        if (!memcmp(S->jobs[i]->token, m->u.submit.token, PROTO_HASH_SIZE))
            return s_reply_jobs(S, in, rq, &S->jobs[i], 1); /* a retried submission */
    if (m->u.submit.tile > SERVICE_MAX_TILE)
        return s_error(S, in, rq, DIAG_ELIMIT, "a tile of %u pixels: a service takes at most %d",
                       m->u.submit.tile, SERVICE_MAX_TILE);
    if ((uint64_t)m->u.submit.nscenes + m->u.submit.nfiles > S->o->max_files)
        return s_error(S, in, rq, DIAG_ELIMIT, "%u scenes and %u PLY files: at most %u files a job",
                       m->u.submit.nscenes, m->u.submit.nfiles, S->o->max_files);
    struct s_job *j = s_job_of(m, who);
    uint32_t open = s_unfinished_of(S, j->owner, j->owner_key);
    if (open >= S->o->max_queued) {
        s_error(S, in, rq, DIAG_ELIMIT, "%s has %u unfinished jobs: at most %u", j->owner, open,
                S->o->max_queued);
        return s_job_free(j);
    }
    uint8_t *need = xmalloc((size_t)PROTO_HASH_SIZE * PROTO_MAX_NEED);
    uint64_t bytes;
    uint32_t n = s_missing(S, j, need, &bytes);
    if (n) {
        struct msg r;
        memset(&r, 0, sizeof r);
        r.type = MSG_NEED;
        r.u.need.request = rq;
        r.u.need.count = n;
        r.u.need.hashes = need;
        s_send(S, in, &r);
        free(need);
        return s_job_free(j);
    }
    free(need);
    struct diag d;
    diag_clear(&d);
    if (bytes > S->o->max_submit_bytes)
        diag_set(&d, DIAG_ELIMIT, NULL, 0, "the job's files are %llu bytes: at most %llu",
                 (unsigned long long)bytes, (unsigned long long)S->o->max_submit_bytes);
    else if (s_validate(S, j, &d) == 0) {
        j->id = S->next_id;
        s_persist(S, j, &d);
    }
    if (d.code) {
        char line[DIAG_FILE_MAX + DIAG_MSG_MAX + 16];
        diag_format(&d, line, sizeof line);
        s_error(S, in, rq, d.code, "%s", line);
        return s_job_free(j);
    }
    s_add_job(S, j);
    j->accepted_ms = farm_now_ms();
    log_msg(LOG_ERROR, "tessera: job %llu submitted by %s: %u scene%s, priority %d",
            (unsigned long long)j->id, j->owner, j->nscenes, j->nscenes == 1 ? "" : "s",
            j->priority);
    s_schedule(S);
    s_reply_jobs(S, in, rq, &j, 1);
}

static void s_on_put(struct service *S, const struct link_in *in, const struct s_who *who)
{
    const struct msg *m = &in->m;
    if (!who->may)
        return s_error(S, in, 0, DIAG_EAUTH, "this key may not submit jobs (--submitters)");
    struct diag d;
    diag_clear(&d);
    int64_t have = store_put(S->store, m->u.put.hash, m->u.put.total, m->u.put.offset,
                             m->u.put.data, m->u.put.len, S->o->max_disk, &d);
    if (have < 0 && d.code == DIAG_EINPUT)
        have = 0; /* the bytes did not match the hash: dropped, sent again from 0 */
    else if (have < 0)
        return s_error(S, in, 0, d.code, "%s", d.msg);
    struct msg r;
    memset(&r, 0, sizeof r);
    r.type = MSG_STORED;
    memcpy(r.u.stored.hash, m->u.put.hash, PROTO_HASH_SIZE);
    r.u.stored.have = (uint32_t)have;
    s_send(S, in, &r);
}

/* ---- control, queries, images ------------------------------------------------------ */

static void s_on_control(struct service *S, const struct link_in *in, const struct s_who *who)
{
    const struct msg *m = &in->m;
    uint32_t rq = m->u.control.request;
    struct s_job *j = s_find(S, m->u.control.job);
    if (!j)
        return s_error(S, in, rq, DIAG_ENOENT, "no job %llu", (unsigned long long)m->u.control.job);
    if (!who->may || (who->key[0] && strcmp(j->owner_key, who->key) && !who->admin))
        return s_error(S, in, rq, DIAG_EAUTH, "job %llu belongs to %s", (unsigned long long)j->id,
                       j->owner);
    if (s_final(j->state))
        return s_error(S, in, rq, DIAG_EUSAGE, "job %llu is %s", (unsigned long long)j->id,
                       s_state_word[j->state]);
    switch (m->u.control.action) {
    case PROTO_ACT_PAUSE:
        j->state = PROTO_JOB_PAUSED;
        if (j->fj)
            farm_job_set(&S->F, j->fj, FARM_JOB_PAUSED, j->priority);
        break;
    case PROTO_ACT_RESUME:
        if (j->state == PROTO_JOB_PAUSED)
            j->state = j->fj ? PROTO_JOB_RUNNING : PROTO_JOB_QUEUED;
        if (j->fj)
            farm_job_set(&S->F, j->fj, FARM_JOB_RUNNING, j->priority);
        break;
    case PROTO_ACT_CANCEL:
        if (j->fj) {
            s_deactivate(S, j, PROTO_JOB_CANCELLED);
        } else {
            j->state = PROTO_JOB_CANCELLED;
            s_refresh_images(j);
        }
        break;
    case PROTO_ACT_PRIORITY:
        j->priority = m->u.control.value;
        if (j->fj)
            farm_job_set(&S->F, j->fj, j->fj->state, j->priority);
        break;
    }
    log_msg(LOG_ERROR, "tessera: job %llu: %s, priority %d", (unsigned long long)j->id,
            s_state_word[j->state], j->priority);
    s_save_state(j);
    s_schedule(S);
    s_reply_jobs(S, in, rq, &j, 1);
}

static void s_reply_workers(struct service *S, const struct link_in *in, uint32_t rq)
{
    struct registry *reg = S->F.reg;
    struct msg m;
    memset(&m, 0, sizeof m);
    m.type = MSG_WORKERS;
    m.u.workers.request = rq;
    uint32_t n = registry_count(reg);
    n = n < PROTO_MAX_LIST ? n : PROTO_MAX_LIST;
    m.u.workers.workers = xcalloc(n ? n : 1, sizeof *m.u.workers.workers);
    double now = farm_now_ms();
    for (uint32_t i = 0; i < n; i++) {
        const struct registry_worker *w = registry_at(reg, i);
        struct msg_worker *r = &m.u.workers.workers[m.u.workers.count];
        if (!w->heard)
            continue; /* unproven sessions are not workers yet */
        m.u.workers.count++;
        r->name = s_str(w->name);
        r->threads = w->threads ? w->threads : 1;
        r->state = w->silent      ? PROTO_WORKER_SILENT
                   : w->tiles_out ? PROTO_WORKER_BUSY
                                  : PROTO_WORKER_IDLE;
        r->job = w->job;
        double s = (now - w->welcomed_ms) / 1e3;
        r->tiles_per_s = s > 0 ? (uint32_t)(100.0 * (double)w->answered / s) : 0;
        r->heard_ms = (uint32_t)(now - w->last_recv);
    }
    s_send(S, in, &m);
    free(m.u.workers.workers);
}

static void s_reply_images(struct service *S, const struct link_in *in, uint32_t rq,
                           struct s_job *j)
{
    s_refresh_images(j);
    struct msg m;
    memset(&m, 0, sizeof m);
    m.type = MSG_IMAGES;
    m.u.images.request = rq;
    m.u.images.job = j->id;
    uint32_t n = j->nimages < PROTO_MAX_LIST ? j->nimages : PROTO_MAX_LIST;
    m.u.images.count = n;
    m.u.images.images = xcalloc(n ? n : 1, sizeof *m.u.images.images);
    for (uint32_t i = 0; i < n; i++) {
        struct msg_image *r = &m.u.images.images[i];
        r->name = s_str(j->images[i]);
        r->state = j->image_state[i];
        if (r->state == PROTO_IMAGE_WRITTEN) {
            char p[8400];
            struct stat st;
            s_fmt(p, sizeof p, "%s/images/%s", j->dir, j->images[i]);
            r->size = stat(p, &st) == 0 ? (uint64_t)st.st_size : 0;
            if (!r->size)
                r->state = PROTO_IMAGE_PENDING;
        }
    }
    s_send(S, in, &m);
    free(m.u.images.images);
}

static void s_on_query(struct service *S, const struct link_in *in)
{
    const struct msg *m = &in->m;
    uint32_t rq = m->u.query.request;
    if (m->u.query.what == PROTO_QUERY_JOBS)
        return s_reply_jobs(S, in, rq, S->jobs, S->njobs);
    if (m->u.query.what == PROTO_QUERY_WORKERS)
        return s_reply_workers(S, in, rq);
    struct s_job *j = s_find(S, m->u.query.job);
    if (!j)
        return s_error(S, in, rq, DIAG_ENOENT, "no job %llu", (unsigned long long)m->u.query.job);
    if (m->u.query.what == PROTO_QUERY_JOB)
        return s_reply_jobs(S, in, rq, &j, 1);
    s_reply_images(S, in, rq, j);
}

/* An image's bytes: its name is looked up among the job's images, never
 * joined to a path as given. */
static void s_on_get(struct service *S, const struct link_in *in)
{
    const struct msg *m = &in->m;
    uint32_t rq = m->u.get.request;
    struct s_job *j = s_find(S, m->u.get.job);
    if (!j)
        return s_error(S, in, rq, DIAG_ENOENT, "no job %llu", (unsigned long long)m->u.get.job);
    s_refresh_images(j);
    const char *name = NULL;
    for (uint32_t i = 0; i < j->nimages && !name; i++)
        if (strlen(j->images[i]) == m->u.get.name.len &&
            !memcmp(j->images[i], m->u.get.name.p, m->u.get.name.len) &&
            j->image_state[i] == PROTO_IMAGE_WRITTEN)
            name = j->images[i];
    if (!name)
        return s_error(S, in, rq, DIAG_ENOENT, "job %llu has no written image '%.*s'",
                       (unsigned long long)j->id, (int)m->u.get.name.len, m->u.get.name.p);
    char p[8400];
    s_fmt(p, sizeof p, "%s/images/%s", j->dir, name);
    int fd = open(p, O_RDONLY | O_CLOEXEC);
    struct stat st;
    if (fd < 0 || fstat(fd, &st) != 0) {
        if (fd >= 0)
            close(fd);
        return s_error(S, in, rq, DIAG_EIO, "cannot read image '%s': %s", name, strerror(errno));
    }
    uint64_t size = (uint64_t)st.st_size, off = m->u.get.offset;
    if (off > size) {
        close(fd);
        return s_error(S, in, rq, DIAG_EUSAGE, "offset %llu is past the image's %llu bytes",
                       (unsigned long long)off, (unsigned long long)size);
    }
    uint32_t len = size - off < PROTO_MAX_CHUNK ? (uint32_t)(size - off) : PROTO_MAX_CHUNK;
    uint8_t *buf = xmalloc(len ? len : 1);
    ssize_t got = len ? pread(fd, buf, len, (off_t)off) : 0;
    close(fd);
    if (got != (ssize_t)len) {
        free(buf);
        return s_error(S, in, rq, DIAG_EIO, "cannot read image '%s'", name);
    }
    struct msg r;
    memset(&r, 0, sizeof r);
    r.type = MSG_DATA;
    r.u.data.request = rq;
    r.u.data.total = size;
    r.u.data.offset = off;
    r.u.data.len = len;
    r.u.data.data = buf;
    s_send(S, in, &r);
    free(buf);
}

static int s_on_client(void *ctx, struct link_in *in)
{
    struct service *S = ctx;
    struct s_who who;
    s_who(S, in, &who);
    switch (in->m.type) {
    case MSG_SUBMIT:
        s_on_submit(S, in, &who);
        break;
    case MSG_PUT:
        s_on_put(S, in, &who);
        break;
    case MSG_QUERY:
        if (!who.may)
            s_error(S, in, in->m.u.query.request, DIAG_EAUTH,
                    "this key may not ask for jobs (--submitters)");
        else
            s_on_query(S, in);
        break;
    case MSG_CONTROL:
        s_on_control(S, in, &who);
        break;
    case MSG_GET:
        if (!who.may)
            s_error(S, in, in->m.u.get.request, DIAG_EAUTH,
                    "this key may not fetch images (--submitters)");
        else
            s_on_get(S, in);
        break;
    default:
        s_error(S, in, 0, DIAG_EUSAGE, "%s is not a request a service answers",
                msg_type_name(in->m.type));
        break;
    }
    return 0;
}

/* How long a job submitted to this service waited for its first tile, once
 * (-v: bench/serve.sh reads it). */
static void s_say_first_tiles(struct service *S)
{
    for (uint32_t i = 0; i < S->njobs; i++) {
        struct s_job *j = S->jobs[i];
        if (!j->fj || j->first_said || j->accepted_ms == 0.0 || j->fj->job_first_tile_ms == 0.0)
            continue;
        j->first_said = 1;
        uint64_t at_us = s_now_us() - (uint64_t)((farm_now_ms() - j->fj->job_first_tile_ms) * 1e3);
        log_msg(LOG_INFO,
                "tessera: job %llu: first tile out %.2f ms after its submission (at %llu us)",
                (unsigned long long)j->id, j->fj->job_first_tile_ms - j->accepted_ms,
                (unsigned long long)at_us);
    }
}

/* A worker's HELLO: with CURVE only worker keys take tiles. */
static int s_may_work(void *ctx, const char *key)
{
    const struct service *S = ctx;
    if (!S->o->workers)
        return 1;
    for (int i = 0; i < S->o->workers->n; i++)
        if (!strcmp(S->o->workers->keys[i], key))
            return 1;
    return 0;
}

int service_run(void *zctx, const struct service_opts *o, struct diag *d)
{
    struct service S;
    memset(&S, 0, sizeof S);
    S.o = o;
    S.next_id = 1;
    char dir[4200];
    s_fmt(dir, sizeof dir, "%s/jobs", o->data);
    if (fileio_mkdirs(dir, d) != 0)
        return d->code;
    /* one service on a data folder: a second would run its jobs twice */
    s_fmt(dir, sizeof dir, "%s/.lock", o->data);
    int lock = open(dir, O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (lock < 0 || flock(lock, LOCK_EX | LOCK_NB) != 0) {
        int err = errno;
        if (lock >= 0)
            close(lock);
        if (err == EWOULDBLOCK)
            return diag_set(d, DIAG_EUSAGE, o->data, 0, "another service runs on this data folder");
        return diag_set(d, DIAG_EIO, o->data, 0, "cannot lock the data folder: %s", strerror(err));
    }
    s_fmt(dir, sizeof dir, "%s/blobs", o->data);
    if (!(S.store = store_open(dir, d))) {
        close(lock);
        return d->code;
    }
    S.F.rep = &S.frep;
    S.F.service = 1;
    S.F.on_client = s_on_client;
    S.F.on_job_end = s_on_job_end;
    S.F.may_work = s_may_work;
    S.F.ctx = &S;
    size_t max_in = COORD_MAX_IN_MESSAGE(SERVICE_MAX_TILE);
    if (max_in < PROTO_MAX_CHUNK + 65536)
        max_in = PROTO_MAX_CHUNK + 65536;
    if (farm_open(&S.F, zctx, o->co, max_in, d) == 0) {
        s_load_jobs(&S);
        s_schedule(&S);
        while (!(o->stop && *o->stop)) {
            farm_turn(&S.F, 100);
            s_schedule(&S);
            s_say_first_tiles(&S);
        }
        for (uint32_t i = 0; i < S.njobs; i++)
            if (S.jobs[i]->fj)
                s_deactivate(&S, S.jobs[i], 0); /* unfinished: it resumes at the next start */
    }
    farm_close(&S.F, "shutting down");
    for (uint32_t i = 0; i < S.njobs; i++)
        s_job_free(S.jobs[i]);
    free(S.jobs);
    store_close(&S.store);
    close(lock);
    return d->code;
}
