/* cmd/jobs.c: `tessera jobs`, `job`, `workers` (what a service, tessera
 * serve, has) and `cancel`, `pause`, `resume`, `priority` (changing a job).
 * Each is one request and its reply, shown as a table or lines for people
 * or as JSON (--json), and exits 0; an ERROR reply is one line and its exit
 * status (remote_args_report). */
#include <stdio.h>
#include <string.h>

#include "base/diag.h"
#include "cmd/cmd.h"
#include "cmd/jobview.h"
#include "cmd/remote.h"
#include "cmd/remote_args.h"

static void s_help(FILE *f, const char *usage, const char *what)
{
    fprintf(f,
            "usage: tessera %s [--to EP] [--key FILE --server-key KEY] [--insecure]\n"
            "       [--timeout-ms N] [--json]\n"
            "\n"
            "%s\n"
            "\n"
            "options:\n" REMOTE_ARGS_HELP "\n"
            "exit status: 0 done; 2 bad usage, an ID the service does not know, or a\n"
            "change a job cannot take (it has ended); 1 any other failure (no answer, a\n"
            "job of another user's)\n",
            usage, what);
}

static void s_jobs_help(FILE *f)
{
    s_help(f, "jobs",
           "Lists the service's jobs, oldest first: ID NAME OWNER STATE PRIORITY IMAGES\n"
           "(done/total) ETA. With --json, an array of objects with the fields id, name,\n"
           "owner, state, priority, images_done, images_failed, images_total, tiles_done,\n"
           "tiles_total, eta_s (null when none), submitted (ISO 8601 UTC) and tile.");
}

static void s_job_help(FILE *f)
{
    s_help(f, "job ID",
           "Shows one job as \"key: value\" lines and its images with their states\n"
           "(pending, written, failed). With --json, the job's object (as tessera jobs\n"
           "--json) with an \"images\" array of {name, state, size}.");
}

static void s_workers_help(FILE *f)
{
    s_help(f, "workers",
           "Lists the service's workers: NAME THREADS STATE (idle, busy, silent) JOB (of its\n"
           "latest tiles) TILES/S (over the last minute) LAST-HEARD. With --json, an array of\n"
           "{name, threads, state, job, tiles_per_s, heard_ms}.");
}

static void s_cancel_help(FILE *f)
{
    s_help(f, "cancel ID",
           "Cancels a job: no more of its tiles are rendered; images already written stay.\n"
           "Prints the job's new state.");
}

static void s_pause_help(FILE *f)
{
    s_help(f, "pause ID",
           "Pauses a job: no more of its tiles go out until it is resumed (tiles being\n"
           "rendered finish). Prints the job's new state.");
}

static void s_resume_help(FILE *f)
{
    s_help(f, "resume ID", "Resumes a paused job. Prints the job's new state.");
}

static void s_priority_help(FILE *f)
{
    s_help(f, "priority ID N",
           "Sets a job's priority, -1000..1000 (higher goes first; 0 is the default).\n"
           "Prints the job's new state.");
}

/* Connects as the arguments say: -1 to go on (then s_close), or an exit
 * status with *a freed. */
static int s_connect(struct remote_args *a, struct remote **r)
{
    struct diag d;
    diag_clear(&d);
    if (!(*r = remote_args_connect(a, 0, NULL, &d))) {
        remote_args_free(a);
        return remote_args_report(&d);
    }
    return -1;
}

/* Parses arguments that need no more checks, and connects. */
static int s_open(const struct remote_args_cmd *cmd, int argc, char **argv, struct remote_args *a,
                  struct remote **r)
{
    int rc = remote_args_parse(cmd, argc, argv, a);
    return rc >= 0 ? rc : s_connect(a, r);
}

static int s_close(struct remote_args *a, struct remote **r, int status)
{
    remote_destroy(r);
    remote_args_free(a);
    return status;
}

/* Asks `what` (of `job`) and waits for a reply of type `reply`. */
static int s_query(struct remote *r, int what, uint64_t job, int reply, struct link_in *in,
                   struct diag *d)
{
    struct msg m;
    memset(&m, 0, sizeof m);
    m.type = MSG_QUERY;
    m.u.query.what = (uint8_t)what;
    m.u.query.job = job;
    return remote_call(r, &m, REMOTE_REPLY(reply), in, d);
}

/* A JOBS reply that should be the one job `id`: 0, or DIAG_EIO. */
static int s_one_job(const struct remote *r, const struct link_in *in, uint64_t id, struct diag *d)
{
    if (in->m.u.jobs.count != 1 || in->m.u.jobs.jobs[0].id != id)
        return diag_set(d, DIAG_EIO, NULL, 0, "%s answered with %u jobs, not job %llu",
                        remote_endpoint(r), in->m.u.jobs.count, (unsigned long long)id);
    return 0;
}

int cmd_jobs(int argc, char **argv)
{
    struct remote_args_cmd cmd = {
        .name = "jobs", .help = s_jobs_help, .min_pos = 0, .max_pos = 0, .pos_usage = ""};
    struct remote_args a;
    struct remote *r = NULL;
    int rc = s_open(&cmd, argc, argv, &a, &r);
    if (rc >= 0)
        return rc;
    struct diag d;
    diag_clear(&d);
    struct link_in in;
    if (s_query(r, PROTO_QUERY_JOBS, 0, MSG_JOBS, &in, &d) != 0)
        return s_close(&a, &r, remote_args_report(&d));
    if (a.json) {
        json_t *arr = json_array();
        for (uint32_t i = 0; i < in.m.u.jobs.count; i++)
            json_array_append_new(arr, jobview_job_json(&in.m.u.jobs.jobs[i]));
        rc = jobview_print_json(stdout, arr) ? 1 : 0;
    } else {
        jobview_jobs_table(stdout, in.m.u.jobs.jobs, in.m.u.jobs.count);
        rc = 0;
    }
    link_in_release(&in);
    return s_close(&a, &r, rc);
}

/* The job and its images, as lines or JSON. */
static void s_show_job(const struct msg_job *j, const struct link_in *images, int json)
{
    const struct msg_image *im = images->m.u.images.images;
    uint32_t n = images->m.u.images.count;
    if (!json) {
        jobview_job_lines(stdout, j, im, n);
        return;
    }
    json_t *o = jobview_job_json(j), *arr = json_array();
    for (uint32_t i = 0; i < n; i++)
        json_array_append_new(arr, jobview_image_json(&im[i]));
    json_object_set_new(o, "images", arr);
    jobview_print_json(stdout, o);
}

int cmd_job(int argc, char **argv)
{
    struct remote_args_cmd cmd = {
        .name = "job", .help = s_job_help, .min_pos = 1, .max_pos = 1, .pos_usage = "a job ID"};
    struct remote_args a;
    struct remote *r = NULL;
    uint64_t id;
    int rc = remote_args_parse(&cmd, argc, argv, &a);
    if (rc >= 0)
        return rc;
    if ((rc = remote_args_job_id("job", a.pos[0], &id)) >= 0) {
        remote_args_free(&a);
        return rc;
    }
    if ((rc = s_connect(&a, &r)) >= 0)
        return rc;
    struct diag d;
    diag_clear(&d);
    struct link_in job, images;
    if (s_query(r, PROTO_QUERY_JOB, id, MSG_JOBS, &job, &d) != 0)
        return s_close(&a, &r, remote_args_report(&d));
    if (s_one_job(r, &job, id, &d) != 0 ||
        s_query(r, PROTO_QUERY_IMAGES, id, MSG_IMAGES, &images, &d) != 0) {
        link_in_release(&job);
        return s_close(&a, &r, remote_args_report(&d));
    }
    s_show_job(&job.m.u.jobs.jobs[0], &images, a.json);
    link_in_release(&images);
    link_in_release(&job);
    return s_close(&a, &r, 0);
}

int cmd_workers(int argc, char **argv)
{
    struct remote_args_cmd cmd = {
        .name = "workers", .help = s_workers_help, .min_pos = 0, .max_pos = 0, .pos_usage = ""};
    struct remote_args a;
    struct remote *r = NULL;
    int rc = s_open(&cmd, argc, argv, &a, &r);
    if (rc >= 0)
        return rc;
    struct diag d;
    diag_clear(&d);
    struct link_in in;
    if (s_query(r, PROTO_QUERY_WORKERS, 0, MSG_WORKERS, &in, &d) != 0)
        return s_close(&a, &r, remote_args_report(&d));
    if (a.json) {
        json_t *arr = json_array();
        for (uint32_t i = 0; i < in.m.u.workers.count; i++)
            json_array_append_new(arr, jobview_worker_json(&in.m.u.workers.workers[i]));
        rc = jobview_print_json(stdout, arr) ? 1 : 0;
    } else {
        jobview_workers_table(stdout, in.m.u.workers.workers, in.m.u.workers.count);
        rc = 0;
    }
    link_in_release(&in);
    return s_close(&a, &r, rc);
}

/* ---- changing a job ---------------------------------------------------------------- */

/* CONTROL(id, action, value) and the job's new state. */
static int s_control(const struct remote_args_cmd *cmd, int argc, char **argv, int action)
{
    struct remote_args a;
    struct remote *r = NULL;
    uint64_t id;
    long value = 0;
    int rc = remote_args_parse(cmd, argc, argv, &a);
    if (rc >= 0)
        return rc;
    if ((rc = remote_args_job_id(cmd->name, a.pos[0], &id)) < 0 && action == PROTO_ACT_PRIORITY &&
        cmd_parse_int(a.pos[1], PROTO_PRIORITY_MIN, PROTO_PRIORITY_MAX, &value))
        rc = cmd_usage_error(cmd->name, "a priority is %d..%d, not '%s'", PROTO_PRIORITY_MIN,
                             PROTO_PRIORITY_MAX, a.pos[1]);
    if (rc >= 0) {
        remote_args_free(&a);
        return rc;
    }
    if ((rc = s_connect(&a, &r)) >= 0)
        return rc;
    struct msg m;
    memset(&m, 0, sizeof m);
    m.type = MSG_CONTROL;
    m.u.control.job = id;
    m.u.control.action = (uint8_t)action;
    m.u.control.value = (int32_t)value;
    struct diag d;
    diag_clear(&d);
    struct link_in in;
    if (remote_call(r, &m, REMOTE_REPLY(MSG_JOBS), &in, &d) != 0)
        return s_close(&a, &r, remote_args_report(&d));
    if (s_one_job(r, &in, id, &d) != 0)
        rc = remote_args_report(&d);
    else if (a.json)
        rc = jobview_print_json(stdout, jobview_job_json(&in.m.u.jobs.jobs[0])) ? 1 : 0;
    else {
        jobview_state_line(stdout, &in.m.u.jobs.jobs[0]);
        rc = 0;
    }
    link_in_release(&in);
    return s_close(&a, &r, rc);
}

int cmd_cancel(int argc, char **argv)
{
    struct remote_args_cmd cmd = {.name = "cancel",
                                  .help = s_cancel_help,
                                  .min_pos = 1,
                                  .max_pos = 1,
                                  .pos_usage = "a job ID"};
    return s_control(&cmd, argc, argv, PROTO_ACT_CANCEL);
}

int cmd_pause(int argc, char **argv)
{
    struct remote_args_cmd cmd = {
        .name = "pause", .help = s_pause_help, .min_pos = 1, .max_pos = 1, .pos_usage = "a job ID"};
    return s_control(&cmd, argc, argv, PROTO_ACT_PAUSE);
}

int cmd_resume(int argc, char **argv)
{
    struct remote_args_cmd cmd = {.name = "resume",
                                  .help = s_resume_help,
                                  .min_pos = 1,
                                  .max_pos = 1,
                                  .pos_usage = "a job ID"};
    return s_control(&cmd, argc, argv, PROTO_ACT_RESUME);
}

int cmd_priority(int argc, char **argv)
{
    struct remote_args_cmd cmd = {.name = "priority",
                                  .help = s_priority_help,
                                  .min_pos = 2,
                                  .max_pos = 2,
                                  .pos_usage = "a job ID and a priority"};
    return s_control(&cmd, argc, argv, PROTO_ACT_PRIORITY);
}
