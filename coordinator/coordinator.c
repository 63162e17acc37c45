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

/* What the image assembly reports: faults, written images, a full disk. */
static void s_on_event(struct farm *F, const struct assembly_event *ev)
{
    if (ev->kind == ASSEMBLY_DIFFERING) {
        F->rep->duplicates_differing++;
        char ident[REGISTRY_IDENT_MAX], name[128];
        if (registry_who(F->reg, ev->worker, ident, name))
            conversation_fault(F, ident, name,
                               "a duplicate result whose pixels differ from the accepted ones");
    } else if (ev->kind == ASSEMBLY_JOURNAL_LOST) {
        char line[DIAG_FILE_MAX + DIAG_MSG_MAX + 16];
        diag_format(&ev->d, line, sizeof line);
        log_msg(LOG_ERROR,
                "tessera: %s; continuing without a journal (a restarted coordinator "
                "would render this job's unfinished images again)",
                line);
    } else if (ev->kind == ASSEMBLY_WRITTEN || ev->kind == ASSEMBLY_WRITE_FAILED) {
        const struct jobs_image *ji = jobs_image(F->jobs, ev->image);
        int arg = F->arg_of_assets[ji->scene];
        if (ev->kind == ASSEMBLY_WRITTEN) {
            F->images_written++;
            F->rep->scenes[arg].images++;
        } else if (!s_folder_failed(ev->d.err)) {
            farm_say(&ev->d); /* this image's own trouble (a folder under its name) */
            farm_fail(F, 1);
            F->rep->scenes[arg].ok = 0;
        } else {
            /* the output folder cannot take the images (full, read-only, gone):
             * the job stops at the first, keeping what is written and
             * journaled for --resume, instead of rendering every frame to fail
             * it too */
            if (!F->halted) {
                char line[DIAG_FILE_MAX + DIAG_MSG_MAX + 16];
                diag_format(&ev->d, line, sizeof line);
                log_msg(LOG_ERROR,
                        "tessera: %s; stopping the job (%u of %u images written; "
                        "--resume renders the rest)",
                        line, F->images_written + (uint32_t)F->rep->skipped,
                        jobs_image_count(F->jobs) + (uint32_t)F->rep->skipped);
                F->halted = 1;
            }
            farm_fail(F, 1);
            F->rep->scenes[arg].ok = 0;
        }
        double now = farm_now_ms();
        if (--F->images_left[arg] == 0)
            F->rep->scenes[arg].render_ms = now - F->first_tile_ms[arg];
        if (F->job_first_tile_ms > 0.0)
            F->rep->render_ms = now - F->job_first_tile_ms;
    }
}

/* The socket, bound with its keys; NULL and *d on failure. */
static void *s_listen(void *zctx, const struct coord_opts *o, struct diag *d)
{
    void *sock = link_socket(zctx, LINK_ROUTER, d);
    if (!sock)
        return NULL;
    /* nothing a worker sends is larger than a RESULT of one lease */
    link_set_max_message(sock, COORD_MAX_IN_MESSAGE(o->tile));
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

/* Every message waiting (while the intake has room), then the pixels of one
 * result: a worker's next tiles never wait for another worker's pixels. */
static void s_turn(struct farm *F)
{
    for (int k = 0; k < 4096 && assembly_has_room(F->images); k++) {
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
    dispatch_all(F);
    struct assembly_event ev;
    if (assembly_step(F->images, &ev))
        s_on_event(F, &ev);
    while (assembly_collect(F->images, 0, &ev))
        s_on_event(F, &ev);
    double now = farm_now_ms();
    dispatch_timers(F, now);
    status_update(F, now, 0, 0);
    assembly_sync(F->images, now, &ev);
    s_on_event(F, &ev);
}

static void s_loop(struct farm *F)
{
    const struct coord_opts *o = F->o;
    double last_turn = farm_now_ms();
    /* the loop ends when every tile is in and every image on disk */
    while (
        (!jobs_finished(F->jobs) || assembly_waiting(F->images) || assembly_writing(F->images)) &&
        !(o->stop && *o->stop) && !F->halted) {
        zmq_pollitem_t it[2] = {{F->sock, 0, ZMQ_POLLIN, 0},
                                {NULL, assembly_fd(F->images), ZMQ_POLLIN, 0}};
        zmq_poll(it, 2, assembly_waiting(F->images) ? 0 : 100);
        double gap = farm_now_ms() - last_turn;
        if (gap > COORD_STALL_MS) {
            /* the coordinator was not running (SIGSTOP, a suspended machine):
             * a worker's deadline counts only time it could be heard */
            for (uint32_t i = 0; i < registry_count(F->reg); i++)
                registry_at(F->reg, i)->last_recv += gap;
        }
        s_turn(F);
        last_turn = farm_now_ms();
    }
    /* stopped or not, the tiles taken in go into their images (and the
     * journal), and the images complete are written */
    struct assembly_event ev;
    while (assembly_step(F->images, &ev))
        s_on_event(F, &ev);
    while (assembly_collect(F->images, 1, &ev))
        s_on_event(F, &ev);
}

/* The job's end: the journal kept or removed, the last status, a line if it
 * stopped, and GOODBYE to every worker. Returns whether GOODBYEs went out. */
static int s_wind_up(struct farm *F)
{
    int stopped = !jobs_finished(F->jobs);
    assembly_finish(F->images, !stopped);
    status_update(F, farm_now_ms(), 1, stopped);
    if (stopped && F->o->stop && *F->o->stop && !F->halted)
        log_msg(LOG_ERROR,
                "tessera: stopped: %llu of %llu tiles and %u of %u images done; --resume renders "
                "the rest",
                (unsigned long long)jobs_tiles_done(F->jobs),
                (unsigned long long)jobs_tile_count(F->jobs),
                F->images_written + (uint32_t)F->rep->skipped,
                jobs_image_count(F->jobs) + (uint32_t)F->rep->skipped);
    if (stopped)
        farm_fail(F, 1);
    int goodbyes = 0;
    for (uint32_t i = 0; i < registry_count(F->reg); i++) {
        struct registry_worker *w = registry_at(F->reg, i);
        conversation_goodbye(F, w->id, w->idlen, "job done");
        goodbyes = 1;
    }
    return goodbyes;
}

/* The parts of a run, made once its socket listens; the job's images laid out. */
static int s_setup(struct farm *F, char *const *scenes, int nscenes, struct diag *d)
{
    const struct coord_opts *o = F->o;
    F->assets = assets_new();
    F->jobs = jobs_new();
    F->reg = registry_new();
    F->assets_of_arg = xcalloc((size_t)nscenes + 1, sizeof *F->assets_of_arg);
    F->arg_of_assets = xmallocarray((size_t)nscenes + 1, sizeof *F->arg_of_assets);
    for (int i = 0; i <= nscenes; i++)
        F->arg_of_assets[i] = -1;
    F->first_tile_ms = xcalloc((size_t)nscenes + 1, sizeof *F->first_tile_ms);
    F->tile_us = xcalloc((size_t)nscenes + 1, sizeof *F->tile_us);
    F->images_left = xcalloc((size_t)nscenes + 1, sizeof *F->images_left);
    F->t0 = farm_now_ms();
    struct assembly_opts ao = {o->outdir, o->rounding, o->resume};
    if (!(F->images = assembly_new(&ao, F->jobs, d)))
        return d->code;
    struct coord_report *rep = F->rep;
    int complete = layout_job(F, scenes, nscenes);
    rep->tiles_total = jobs_tile_count(F->jobs);
    uint8_t fp[JOURNAL_FINGERPRINT_SIZE];
    layout_fingerprint(F, nscenes, fp);
    rep->stale_removed += fileio_remove_stale(o->outdir, JOURNAL_NAME ".tmp.");
    if (rep->stale_removed)
        log_msg(LOG_ERROR, "tessera: removed %d temporary file%s left by an interrupted run",
                rep->stale_removed, rep->stale_removed == 1 ? "" : "s");
    uint32_t images = 0;
    int dropped = 0;
    struct assembly_event ev;
    rep->tiles_restored = assembly_start(F->images, fp, &images, &dropped, &ev);
    s_on_event(F, &ev);
    if (o->resume)
        log_msg(LOG_ERROR,
                "tessera: resuming: %d image%s complete on disk, %llu tile%s of %u image%s "
                "restored from the journal: not rendered again%s",
                complete, complete == 1 ? "" : "s", (unsigned long long)rep->tiles_restored,
                rep->tiles_restored == 1 ? "" : "s", images, images == 1 ? "" : "s",
                dropped ? " (a torn last record was dropped)" : "");
    return 0;
}

int coord_run(void *zctx, const struct coord_opts *o, char *const *scenes, int nscenes,
              struct coord_report *rep, struct diag *d)
{
    struct farm F;
    memset(&F, 0, sizeof F);
    F.o = o;
    F.rep = rep;
    rep->status = 0;
    rep->nscenes = nscenes;
    struct security_zap *zap = NULL;
    int goodbyes = 0;
    if (fileio_mkdirs(o->outdir, d) != 0)
        goto out;
    if (access(o->outdir, W_OK | X_OK) != 0) {
        diag_set(d, DIAG_EIO, NULL, 0, "cannot write in the output folder %s: %s", o->outdir,
                 strerror(errno));
        goto out;
    }
    if (o->status_path) { /* an unwritable status file is found now, not silently later */
        struct fileio_tmp t;
        if (fileio_tmp_open(&t, o->status_path, d) != 0)
            goto out;
        fileio_tmp_abort(&t);
    }
    if (getrandom(&F.session, sizeof F.session, 0) != (ssize_t)sizeof F.session)
        F.session = (uint64_t)time(NULL);
    if (o->server_key && !(zap = security_zap_start(zctx, o->allow, d)))
        goto out;
    if (!(F.sock = s_listen(zctx, o, d)) || s_setup(&F, scenes, nscenes, d) != 0)
        goto out;
    s_loop(&F);
    goodbyes = s_wind_up(&F);
out:
    assembly_destroy(&F.images);
    registry_destroy(&F.reg);
    jobs_destroy(&F.jobs);
    assets_destroy(&F.assets);
    free(F.assets_of_arg);
    free(F.arg_of_assets);
    free(F.first_tile_ms);
    free(F.tile_us);
    free(F.images_left);
    free(F.suspects);
    link_close_flush(&F.sock, goodbyes ? COORD_GOODBYE_LINGER_MS : 0);
    if (zap)
        rep->auth_refused = security_zap_refused(zap);
    rep->io_errors_held = link_io_errors_held();
    security_zap_stop(&zap);
    return d->code;
}
