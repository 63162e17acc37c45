/* cmd/jobview.c: see jobview.h. */
#include "cmd/jobview.h"

#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "base/xmalloc.h"
#include "cmd/remote.h"

/* A cell of a table: a cleaned name or a number, at most this many bytes. */
#define S_CELL (4 * JOBVIEW_MAX_CELL + 8)

const char *jobview_job_state(int state)
{
    static const char *const words[] = {"unknown", "queued", "running",  "paused",
                                        "done",    "failed", "cancelled"};
    return state >= 1 && state <= PROTO_JOB_STATE_MAX ? words[state] : words[0];
}

const char *jobview_worker_state(int state)
{
    static const char *const words[] = {"unknown", "idle", "busy", "silent"};
    return state >= 1 && state <= PROTO_WORKER_SILENT ? words[state] : words[0];
}

const char *jobview_image_state(int state)
{
    static const char *const words[] = {"unknown", "pending", "written", "failed"};
    return state >= 1 && state <= PROTO_IMAGE_FAILED ? words[state] : words[0];
}

int jobview_finished(int state)
{
    return state == PROTO_JOB_DONE || state == PROTO_JOB_FAILED || state == PROTO_JOB_CANCELLED;
}

void jobview_time(uint64_t us, char *out, size_t n)
{
    time_t t = (time_t)(us / 1000000u);
    struct tm tm;
    if (!gmtime_r(&t, &tm) || !strftime(out, n, "%Y-%m-%dT%H:%M:%SZ", &tm))
        snprintf(out, n, "-");
}

void jobview_duration(double s, char *out, size_t n)
{
    if (s < 60)
        snprintf(out, n, "%.1fs", s);
    else if (s < 3600)
        snprintf(out, n, "%dm%02ds", (int)(s / 60), (int)s % 60);
    else
        snprintf(out, n, "%lluh%02llum", (unsigned long long)s / 3600,
                 (unsigned long long)s % 3600 / 60);
}

/* ---- tables ------------------------------------------------------------------- */

/* Characters of UTF-8 text (bytes that do not continue one). */
static size_t s_width(const char *s)
{
    size_t w = 0;
    for (; *s; s++)
        w += ((unsigned char)*s & 0xc0) != 0x80;
    return w;
}

/* A name for a cell: cleaned, cut to JOBVIEW_MAX_CELL characters. */
static void s_name_cell(struct msg_str s, char out[S_CELL])
{
    char all[PROTO_MAX_STRING + 1];
    size_t len = remote_clean(s.p, s.len, all, sizeof all), chars = 0, cut = len;
    for (size_t i = 0; i < len; i++)
        if (((unsigned char)all[i] & 0xc0) != 0x80 && chars++ == JOBVIEW_MAX_CELL - 3)
            cut = i; /* where "..." goes if the name is too long */
    if (chars > JOBVIEW_MAX_CELL) {
        memcpy(out, all, cut);
        memcpy(out + cut, "...", 4);
    } else {
        memcpy(out, all, len + 1); /* 4 bytes a character at most: it fits */
    }
}

/* Rows of ncols cells, the first the header, in columns two spaces apart. */
static void s_print_table(FILE *f, char (*cells)[S_CELL], int ncols, uint32_t nrows)
{
    size_t width[16] = {0};
    for (uint32_t r = 0; r < nrows; r++)
        for (int c = 0; c < ncols; c++) {
            size_t w = s_width(cells[r * ncols + c]);
            width[c] = w > width[c] ? w : width[c];
        }
    for (uint32_t r = 0; r < nrows; r++) {
        for (int c = 0; c < ncols; c++) {
            const char *s = cells[r * ncols + c];
            if (c + 1 == ncols)
                fprintf(f, "%s\n", s);
            else
                fprintf(f, "%s%*s", s, (int)(width[c] - s_width(s) + 2), "");
        }
    }
}

static void s_eta(const struct msg_job *j, char *out, size_t n)
{
    if (jobview_finished(j->state) || j->eta_s == PROTO_NO_ETA)
        snprintf(out, n, "-");
    else
        jobview_duration(j->eta_s, out, n);
}

static void s_images(const struct msg_job *j, char *out, size_t n)
{
    if (j->images_failed)
        snprintf(out, n, "%u/%u (%u failed)", j->images_done, j->images_total, j->images_failed);
    else
        snprintf(out, n, "%u/%u", j->images_done, j->images_total);
}

void jobview_jobs_table(FILE *f, const struct msg_job *jobs, uint32_t n)
{
    enum { NC = 7 };
    static const char *const head[NC] = {"ID",       "NAME",   "OWNER", "STATE",
                                         "PRIORITY", "IMAGES", "ETA"};
    char(*cells)[S_CELL] = xcalloc(((size_t)n + 1) * NC, S_CELL);
    for (int c = 0; c < NC; c++)
        snprintf(cells[c], S_CELL, "%s", head[c]);
    for (uint32_t i = 0; i < n; i++) {
        const struct msg_job *j = &jobs[i];
        char(*row)[S_CELL] = cells + (size_t)(i + 1) * NC;
        snprintf(row[0], S_CELL, "%llu", (unsigned long long)j->id);
        s_name_cell(j->name, row[1]);
        s_name_cell(j->owner, row[2]);
        snprintf(row[3], S_CELL, "%s", jobview_job_state(j->state));
        snprintf(row[4], S_CELL, "%d", (int)j->priority);
        s_images(j, row[5], S_CELL);
        s_eta(j, row[6], S_CELL);
    }
    s_print_table(f, cells, NC, n + 1);
    free(cells);
}

void jobview_workers_table(FILE *f, const struct msg_worker *w, uint32_t n)
{
    enum { NC = 6 };
    static const char *const head[NC] = {"NAME", "THREADS", "STATE",
                                         "JOB",  "TILES/S", "LAST-HEARD"};
    char(*cells)[S_CELL] = xcalloc(((size_t)n + 1) * NC, S_CELL);
    for (int c = 0; c < NC; c++)
        snprintf(cells[c], S_CELL, "%s", head[c]);
    for (uint32_t i = 0; i < n; i++) {
        char(*row)[S_CELL] = cells + (size_t)(i + 1) * NC;
        char ago[32];
        s_name_cell(w[i].name, row[0]);
        snprintf(row[1], S_CELL, "%u", w[i].threads);
        snprintf(row[2], S_CELL, "%s", jobview_worker_state(w[i].state));
        if (w[i].job)
            snprintf(row[3], S_CELL, "%llu", (unsigned long long)w[i].job);
        else
            snprintf(row[3], S_CELL, "-");
        snprintf(row[4], S_CELL, "%.2f", w[i].tiles_per_s / 100.0);
        jobview_duration(w[i].heard_ms / 1e3, ago, sizeof ago);
        snprintf(row[5], S_CELL, "%s ago", ago);
    }
    s_print_table(f, cells, NC, n + 1);
    free(cells);
}

/* ---- one job ------------------------------------------------------------------ */

void jobview_job_lines(FILE *f, const struct msg_job *j, const struct msg_image *images, uint32_t n)
{
    char name[PROTO_MAX_STRING + 1], owner[PROTO_MAX_STRING + 1], when[64], eta[32];
    remote_clean(j->name.p, j->name.len, name, sizeof name);
    remote_clean(j->owner.p, j->owner.len, owner, sizeof owner);
    jobview_time(j->submitted_us, when, sizeof when);
    s_eta(j, eta, sizeof eta);
    fprintf(f,
            "id: %llu\nname: %s\nowner: %s\nstate: %s\npriority: %d\n"
            "images: %u done, %u failed, %u in all\ntiles: %llu of %llu\neta: %s\n"
            "submitted: %s\ntile: %u\n",
            (unsigned long long)j->id, name, owner, jobview_job_state(j->state), (int)j->priority,
            j->images_done, j->images_failed, j->images_total, (unsigned long long)j->tiles_done,
            (unsigned long long)j->tiles_total, eta, when, j->tile);
    for (uint32_t i = 0; i < n; i++) {
        remote_clean(images[i].name.p, images[i].name.len, name, sizeof name);
        if (images[i].state == PROTO_IMAGE_WRITTEN)
            fprintf(f, "image %s: written, %llu bytes\n", name, (unsigned long long)images[i].size);
        else
            fprintf(f, "image %s: %s\n", name, jobview_image_state(images[i].state));
    }
}

void jobview_state_line(FILE *f, const struct msg_job *j)
{
    char name[S_CELL];
    s_name_cell(j->name, name);
    fprintf(f, "job %llu %s: %s (priority %d, %u/%u images)\n", (unsigned long long)j->id,
            name[0] ? name : "-", jobview_job_state(j->state), (int)j->priority, j->images_done,
            j->images_total);
}

/* ---- JSON --------------------------------------------------------------------- */

static json_t *s_json_str(struct msg_str s)
{
    char buf[PROTO_MAX_STRING + 1];
    remote_clean(s.p, s.len, buf, sizeof buf);
    return json_string(buf); /* valid UTF-8: remote_clean made it so */
}

json_t *jobview_job_json(const struct msg_job *j)
{
    char when[64];
    jobview_time(j->submitted_us, when, sizeof when);
    json_t *o = json_object();
    json_object_set_new(o, "id", json_integer((json_int_t)j->id));
    json_object_set_new(o, "name", s_json_str(j->name));
    json_object_set_new(o, "owner", s_json_str(j->owner));
    json_object_set_new(o, "state", json_string(jobview_job_state(j->state)));
    json_object_set_new(o, "priority", json_integer(j->priority));
    json_object_set_new(o, "images_done", json_integer(j->images_done));
    json_object_set_new(o, "images_failed", json_integer(j->images_failed));
    json_object_set_new(o, "images_total", json_integer(j->images_total));
    json_object_set_new(o, "tiles_done", json_integer((json_int_t)j->tiles_done));
    json_object_set_new(o, "tiles_total", json_integer((json_int_t)j->tiles_total));
    json_object_set_new(o, "eta_s",
                        j->eta_s == PROTO_NO_ETA ? json_null() : json_integer(j->eta_s));
    json_object_set_new(o, "submitted", json_string(when));
    json_object_set_new(o, "tile", json_integer(j->tile));
    return o;
}

json_t *jobview_worker_json(const struct msg_worker *w)
{
    json_t *o = json_object();
    json_object_set_new(o, "name", s_json_str(w->name));
    json_object_set_new(o, "threads", json_integer(w->threads));
    json_object_set_new(o, "state", json_string(jobview_worker_state(w->state)));
    json_object_set_new(o, "job", w->job ? json_integer((json_int_t)w->job) : json_null());
    json_object_set_new(o, "tiles_per_s", json_real(w->tiles_per_s / 100.0));
    json_object_set_new(o, "heard_ms", json_integer(w->heard_ms));
    return o;
}

json_t *jobview_image_json(const struct msg_image *im)
{
    json_t *o = json_object();
    json_object_set_new(o, "name", s_json_str(im->name));
    json_object_set_new(o, "state", json_string(jobview_image_state(im->state)));
    json_object_set_new(o, "size", json_integer((json_int_t)im->size));
    return o;
}

int jobview_print_json(FILE *f, json_t *v)
{
    int rc = v ? json_dumpf(v, f, JSON_INDENT(2) | JSON_PRESERVE_ORDER) : -1;
    if (rc == 0)
        fputc('\n', f);
    json_decref(v);
    return rc;
}
