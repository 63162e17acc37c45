/* coordinator/coordinator.c: see coordinator.h and proto/PROTOCOL.md. The run
 * of one job: set up, the loop (every message waiting, dispatch, one result's
 * pixels, the writer's results, timers, status), wound up; its parts are in
 * farm.h. */
#include "coordinator/coordinator.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/random.h>
#include <unistd.h>
#include <zmq.h>

#include "base/fileio.h"
#include "base/log.h"
#include "base/xmalloc.h"
#include "coordinator/conversation.h"
#include "coordinator/dispatch.h"
#include "coordinator/farm.h"
#include "coordinator/layout.h"
#include "coordinator/status.h"
#include "proto/link.h"

void farm_say(const struct diag *d)
{
    char line[DIAG_FILE_MAX + DIAG_MSG_MAX + 16];
    diag_format(d, line, sizeof line);
    log_msg(LOG_ERROR, "tessera: %s", line);
}

void coord_report_release(struct coord_report *rep)
{
    for (int i = 0; i < rep->nimages; i++)
        free(rep->images[i]);
    free(rep->images);
    rep->images = NULL;
    rep->nimages = 0;
}

/* Whether a failed write was the output folder's, not its image's: no image
 * can be written there now. */
static int s_folder_failed(int err)
{
    return err == ENOSPC || err == EDQUOT || err == EROFS || err == EIO || err == ENOENT ||
           err == ENOTDIR || err == EACCES || err == EPERM;
}

struct farm_job *farm_job_of_lease(const struct farm *F, uint64_t lease)
{
    uint16_t slot = (uint16_t)(lease >> FARM_SLOT_SHIFT);
    for (uint32_t i = 0; i < F->njobs; i++)
        if (F->jobs[i]->slot == slot)
            return F->jobs[i];
    return NULL;
}

/* What the image assembly reports: faults, written images, a full disk. */
static void s_on_event(struct farm *F, struct farm_job *J, const struct assembly_event *ev)
{
    if (ev->kind == ASSEMBLY_DIFFERING) {
        J->rep->duplicates_differing++;
        char ident[REGISTRY_IDENT_MAX], name[128];
        if (registry_who(F->reg, ev->worker, ident, name))
            conversation_fault(F, J, ident, name,
                               "a duplicate result whose pixels differ from the accepted ones");
    } else if (ev->kind == ASSEMBLY_JOURNAL_LOST) {
        char line[DIAG_FILE_MAX + DIAG_MSG_MAX + 16];
        diag_format(&ev->d, line, sizeof line);
        log_msg(LOG_ERROR,
                "tessera: %s; continuing without a journal (a restarted coordinator "
                "would render this job's unfinished images again)",
                line);
    } else if (ev->kind == ASSEMBLY_WRITTEN || ev->kind == ASSEMBLY_WRITE_FAILED) {
        const struct jobs_image *ji = jobs_image(J->jobs, ev->image);
        int arg = farm_arg_of(J, ji->scene);
        if (ev->kind == ASSEMBLY_WRITTEN) {
            J->images_written++;
            J->rep->scenes[arg].images++;
        } else if (!s_folder_failed(ev->d.err)) {
            farm_say(&ev->d); /* this image's own trouble (a folder under its name) */
            farm_fail(J, 1);
            J->rep->scenes[arg].ok = 0;
        } else {
            /* the output folder cannot take the images (full, read-only, gone):
             * the job stops at the first, keeping what is written and
             * journaled for --resume, instead of rendering every frame to fail
             * it too */
            if (!J->halted) {
                char line[DIAG_FILE_MAX + DIAG_MSG_MAX + 16];
                diag_format(&ev->d, line, sizeof line);
                log_msg(LOG_ERROR,
                        "tessera: %s; stopping the job (%u of %u images written; "
                        "--resume renders the rest)",
                        line, J->images_written + (uint32_t)J->rep->skipped,
                        jobs_image_count(J->jobs) + (uint32_t)J->rep->skipped);
                J->halted = 1;
            }
            farm_fail(J, 1);
            J->rep->scenes[arg].ok = 0;
        }
        farm_image_settled(J, ev->image);
    }
}

/* The socket, bound with its keys; NULL and *d on failure. */
static void *s_listen(void *zctx, const struct coord_opts *o, size_t max_in, struct diag *d)
{
    void *sock = link_socket(zctx, LINK_ROUTER, d);
    if (!sock)
        return NULL;
    link_set_max_message(sock, max_in);
    int curve = 0;
    for (int i = 0; i < o->nbinds; i++) {
        /* options apply to the endpoints bound after them: the in-process
         * worker's inproc:// endpoint (bound first) stays plain */
        if (o->server_key && !curve && strncmp(o->binds[i], "inproc://", 9) != 0) {
            if (security_server(sock, o->server_key, d) != 0)
                break;
            curve = 1;
        }
        if (link_bind(sock, o->binds[i], d) != 0)
            break;
        const char *port = strrchr(o->binds[i], ':');
        char ep[256];
        if (port && (!strcmp(port, ":*") || !strcmp(port, ":0")) &&
            link_last_endpoint(sock, ep, sizeof ep) == 0)
            log_msg(LOG_ERROR, "tessera: listening on %s", ep);
    }
    if (d->code)
        link_close(&sock);
    return sock;
}

/* Whether every job's intake has room for another result. */
static int s_room(const struct farm *F)
{
    for (uint32_t i = 0; i < F->njobs; i++)
        if (!assembly_has_room(F->jobs[i]->images))
            return 0;
    return 1;
}

static void s_take_messages(struct farm *F)
{
    for (int k = 0; k < 4096 && s_room(F); k++) {
        struct link_in in;
        struct diag md;
        diag_clear(&md);
        int got = link_recv(F->sock, LINK_ROUTER, &in, &md), kept = 0;
        if (got == 1) {
            kept = conversation_on_message(F, &in);
        } else if (got == DIAG_EINPUT) {
            struct registry_worker *w = registry_find(F->reg, in.peer, in.peer_len);
            if (w)
                conversation_violation(F, w, md.msg);
        }
        if (!kept)
            link_in_release(&in);
        if (got == 0 || got == DIAG_EIO)
            break;
    }
}

int farm_job_done(const struct farm_job *J)
{
    return J->halted ||
           (jobs_finished(J->jobs) && !assembly_waiting(J->images) && !assembly_writing(J->images));
}

/* Every message waiting (while the intakes have room), then the pixels of one
 * result per job: a worker's next tiles never wait for another worker's pixels. */
void farm_turn(struct farm *F, int timeout_ms)
{
    zmq_pollitem_t stack[17], *it = stack;
    if (F->njobs + 1 > sizeof stack / sizeof *stack)
        it = xmallocarray(F->njobs + 1, sizeof *it);
    it[0] = (zmq_pollitem_t){F->sock, 0, ZMQ_POLLIN, 0};
    for (uint32_t i = 0; i < F->njobs; i++) {
        it[i + 1] = (zmq_pollitem_t){NULL, assembly_fd(F->jobs[i]->images), ZMQ_POLLIN, 0};
        if (assembly_waiting(F->jobs[i]->images))
            timeout_ms = 0;
    }
    zmq_poll(it, (int)F->njobs + 1, timeout_ms);
    if (it != stack)
        free(it);
    double gap = farm_now_ms() - F->last_turn;
    if (F->last_turn > 0 && gap > COORD_STALL_MS) {
        /* the coordinator was not running (SIGSTOP, a suspended machine):
         * a worker's deadline counts only time it could be heard */
        for (uint32_t i = 0; i < registry_count(F->reg); i++)
            registry_at(F->reg, i)->last_recv += gap;
    }
    s_take_messages(F);
    dispatch_all(F);
    double now = farm_now_ms();
    for (uint32_t i = 0; i < F->njobs; i++) {
        struct farm_job *J = F->jobs[i];
        struct assembly_event ev;
        if (assembly_step(J->images, &ev))
            s_on_event(F, J, &ev);
        while (assembly_collect(J->images, 0, &ev))
            s_on_event(F, J, &ev);
    }
    dispatch_timers(F, now);
    for (uint32_t i = 0; i < F->njobs; i++) {
        struct farm_job *J = F->jobs[i];
        struct assembly_event ev;
        status_update(F, J, now, 0, 0);
        assembly_sync(J->images, now, &ev);
        s_on_event(F, J, &ev);
    }
    for (uint32_t i = 0; F->on_job_end && i < F->njobs; i++) {
        struct farm_job *J = F->jobs[i];
        if (J->state != FARM_JOB_FINISHED && farm_job_done(J)) {
            J->state = FARM_JOB_FINISHED;
            F->on_job_end(F->ctx, J); /* takes it out of the farm */
            i = (uint32_t)-1;
        }
    }
    F->last_turn = farm_now_ms();
}

void farm_job_remove(struct farm *F, struct farm_job *J)
{
    /* stopped or not, the tiles taken in go into their images (and the
     * journal), and the images complete are written */
    struct assembly_event ev;
    while (assembly_step(J->images, &ev))
        s_on_event(F, J, &ev);
    while (assembly_collect(J->images, 1, &ev))
        s_on_event(F, J, &ev);
    int stopped = !jobs_finished(J->jobs);
    assembly_finish(J->images, !stopped);
    status_update(F, J, farm_now_ms(), 1, stopped);
    if (stopped)
        farm_fail(J, 1);
    J->state = FARM_JOB_FINISHED;
    assets_release_scenes(F->assets, J->assets_base, J->nassets);
    for (uint32_t i = 0; i < F->njobs; i++)
        if (F->jobs[i] == J) {
            memmove(F->jobs + i, F->jobs + i + 1, (F->njobs - i - 1) * sizeof *F->jobs);
            F->njobs--;
            break;
        }
}

void farm_job_free(struct farm_job *J)
{
    if (!J)
        return;
    assembly_destroy(&J->images);
    jobs_destroy(&J->jobs);
    free(J->assets_of_arg);
    free(J->arg_of_assets);
    free(J->first_tile_ms);
    free(J->tile_us);
    free(J->images_left);
    free(J->suspects);
    J->assets_of_arg = J->arg_of_assets = J->images_left = NULL;
    J->first_tile_ms = J->tile_us = NULL;
    J->suspects = NULL;
}

/* A slot no job in work has (leases name their job by it). */
static uint16_t s_free_slot(const struct farm *F, uint64_t id)
{
    for (uint32_t tries = 0;; tries++) {
        uint16_t slot = (uint16_t)(id + tries);
        int taken = 0;
        for (uint32_t i = 0; i < F->njobs && !taken; i++)
            taken = F->jobs[i]->slot == slot;
        if (!taken)
            return slot;
    }
}

/* A new job starts at the least service of the running jobs of its priority:
 * it shares from now on, it is not owed the past. */
static double s_start_served(const struct farm *F, int priority)
{
    double least = -1.0;
    for (uint32_t i = 0; i < F->njobs; i++) {
        const struct farm_job *o = F->jobs[i];
        if (o->priority == priority && o->state == FARM_JOB_RUNNING &&
            (least < 0 || o->served < least))
            least = o->served;
    }
    return least > 0 ? least : 0.0;
}

void farm_job_set(struct farm *F, struct farm_job *J, int state, int priority)
{
    int back =
        (state == FARM_JOB_RUNNING && J->state != FARM_JOB_RUNNING) || priority != J->priority;
    J->state = FARM_JOB_PAUSED; /* not among those it is measured against */
    if (back) {
        double least = s_start_served(F, priority);
        J->served = J->served > least ? J->served : least;
    }
    J->state = state;
    J->priority = priority;
}

/* An output folder made if missing, and writable: 0, or *d. */
static int s_outdir_ok(const char *outdir, struct diag *d)
{
    if (fileio_mkdirs(outdir, d) != 0)
        return d->code;
    if (access(outdir, W_OK | X_OK) != 0)
        return diag_set(d, DIAG_EIO, NULL, 0, "cannot write in the output folder %s: %s", outdir,
                        strerror(errno));
    return 0;
}

int farm_job_add(struct farm *F, struct farm_job *J, char *const *names, int nscenes,
                 farm_load_fn load, void *ctx, struct diag *d)
{
    const struct farm_job_opts *jo = &J->jo;
    if (s_outdir_ok(jo->outdir, d) != 0)
        return d->code;
    if (jo->status_path) { /* an unwritable status file is found now, not silently later */
        struct fileio_tmp t;
        if (fileio_tmp_open(&t, jo->status_path, d) != 0)
            return d->code;
        fileio_tmp_abort(&t);
    }
    J->rep->status = 0;
    J->rep->nscenes = nscenes;
    J->jobs = jobs_new();
    J->nscenes = nscenes;
    J->assets_of_arg = xcalloc((size_t)nscenes + 1, sizeof *J->assets_of_arg);
    J->arg_of_assets = xmallocarray((size_t)nscenes + 1, sizeof *J->arg_of_assets);
    J->first_tile_ms = xcalloc((size_t)nscenes + 1, sizeof *J->first_tile_ms);
    J->tile_us = xcalloc((size_t)nscenes + 1, sizeof *J->tile_us);
    J->images_left = xcalloc((size_t)nscenes + 1, sizeof *J->images_left);
    J->t0 = farm_now_ms();
    struct assembly_opts ao = {jo->outdir, jo->rounding, jo->resume};
    if (!(J->images = assembly_new(&ao, J->jobs, d)))
        return d->code;
    struct coord_report *rep = J->rep;
    int complete = layout_job(F, J, names, nscenes, load, ctx);
    rep->tiles_total = jobs_tile_count(J->jobs);
    uint8_t fp[JOURNAL_FINGERPRINT_SIZE];
    layout_fingerprint(J, F->assets, nscenes, fp);
    rep->stale_removed += fileio_remove_stale(jo->outdir, JOURNAL_NAME ".tmp.");
    if (rep->stale_removed)
        log_msg(LOG_ERROR, "tessera: removed %d temporary file%s left by an interrupted run",
                rep->stale_removed, rep->stale_removed == 1 ? "" : "s");
    uint32_t images = 0;
    int dropped = 0;
    struct assembly_event ev;
    J->slot = s_free_slot(F, J->id);
    J->served = s_start_served(F, J->priority);
    if (F->njobs == F->cap_jobs) {
        F->cap_jobs = F->cap_jobs ? 2 * F->cap_jobs : 8;
        F->jobs = xreallocarray(F->jobs, F->cap_jobs, sizeof *F->jobs);
    }
    F->jobs[F->njobs++] = J;
    rep->tiles_restored = assembly_start(J->images, fp, &images, &dropped, &ev);
    s_on_event(F, J, &ev);
    if (jo->resume && !F->service)
        log_msg(LOG_ERROR,
                "tessera: resuming: %d image%s complete on disk, %llu tile%s of %u image%s "
                "restored from the journal: not rendered again%s",
                complete, complete == 1 ? "" : "s", (unsigned long long)rep->tiles_restored,
                rep->tiles_restored == 1 ? "" : "s", images, images == 1 ? "" : "s",
                dropped ? " (a torn last record was dropped)" : "");
    return 0;
}

int farm_open(struct farm *F, void *zctx, const struct coord_opts *o, size_t max_in, struct diag *d)
{
    F->o = o;
    F->t0 = farm_now_ms();
    if (getrandom(&F->session, sizeof F->session, 0) != (ssize_t)sizeof F->session)
        F->session = (uint64_t)time(NULL);
    F->assets = assets_new();
    F->reg = registry_new();
    if (o->server_key && !(F->zap = security_zap_start(zctx, o->allow, d)))
        return d->code;
    if (!(F->sock = s_listen(zctx, o, max_in, d)))
        return d->code;
    return 0;
}

void farm_close(struct farm *F, const char *why)
{
    int goodbyes = 0;
    for (uint32_t i = 0; why && F->sock && i < registry_count(F->reg); i++) {
        struct registry_worker *w = registry_at(F->reg, i);
        conversation_goodbye(F, w->id, w->idlen, why);
        goodbyes = 1;
    }
    registry_destroy(&F->reg);
    assets_destroy(&F->assets);
    free(F->jobs);
    F->jobs = NULL;
    F->njobs = 0;
    link_close_flush(&F->sock, goodbyes ? COORD_GOODBYE_LINGER_MS : 0);
    if (F->zap && F->rep)
        F->rep->auth_refused = security_zap_refused(F->zap);
    if (F->rep)
        F->rep->io_errors_held = link_io_errors_held();
    security_zap_stop(&F->zap);
}

/* The scene files of a one-job run, by path. */
static int s_load_path(void *ctx, int i, struct assets *a, struct diag *d)
{
    char *const *scenes = ctx;
    return assets_add_scene(a, scenes[i], d);
}

int coord_run(void *zctx, const struct coord_opts *o, char *const *scenes, int nscenes,
              struct coord_report *rep, struct diag *d)
{
    struct farm F;
    memset(&F, 0, sizeof F);
    F.rep = rep;
    rep->status = 0;
    rep->nscenes = nscenes;
    struct farm_job J;
    memset(&J, 0, sizeof J);
    J.rep = rep;
    J.jo = (struct farm_job_opts){o->outdir, o->tile,        o->rounding,    o->tile_flags,
                                  o->resume, o->status_path, o->on_progress, o->progress_ctx};
    /* the output folder is checked before the socket binds */
    int rc = s_outdir_ok(o->outdir, d);
    if (rc == 0)
        rc = farm_open(&F, zctx, o, COORD_MAX_IN_MESSAGE(o->tile), d);
    if (rc == 0)
        rc = farm_job_add(&F, &J, scenes, nscenes, s_load_path, (void *)scenes, d);
    const char *why = NULL;
    if (rc == 0) {
        while (!farm_job_done(&J) && !(o->stop && *o->stop))
            farm_turn(&F, 100);
        int stopped = !jobs_finished(J.jobs);
        farm_job_remove(&F, &J);
        if (stopped && o->stop && *o->stop && !J.halted)
            log_msg(LOG_ERROR,
                    "tessera: stopped: %llu of %llu tiles and %u of %u images done; --resume "
                    "renders the rest",
                    (unsigned long long)jobs_tiles_done(J.jobs),
                    (unsigned long long)jobs_tile_count(J.jobs),
                    J.images_written + (uint32_t)rep->skipped,
                    jobs_image_count(J.jobs) + (uint32_t)rep->skipped);
        why = "job done";
    }
    farm_close(&F, why);
    farm_job_free(&J);
    return d->code;
}
