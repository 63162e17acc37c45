/* coordinator/dispatch.c: see dispatch.h. */
#include "coordinator/dispatch.h"

#include <stdlib.h>
#include <string.h>

#include "base/log.h"
#include "base/xmalloc.h"
#include "coordinator/conversation.h"
#include "proto/msg.h"

/* ---- who gets which tiles ------------------------------------------------------- */

/* The threads w is planned for (COORD_START_THREADS). */
static uint32_t s_threads_of(const struct registry_worker *w)
{
    uint64_t shown = COORD_START_THREADS + w->answered;
    return w->threads < shown ? w->threads : (uint32_t)shown;
}

/* The render threads of all reachable workers. */
static uint32_t s_threads(struct farm *F)
{
    uint32_t n = 0;
    for (uint32_t i = 0; i < registry_count(F->reg); i++) {
        const struct registry_worker *w = registry_at(F->reg, i);
        if (w->heard && !w->silent)
            n += s_threads_of(w);
    }
    return n;
}

/* What the next lease to a worker may be (see COORD_SPAN_MS): `span` tiles, only
 * while the worker holds fewer than `hold` tiles in all, overdue after `due_ms`. */
struct s_plan {
    uint32_t span, hold;
    double due_ms;
};

static struct s_plan s_plan_lease(const struct farm *F, const struct farm_job *J,
                                  const struct registry_worker *w, uint32_t threads, double now)
{
    uint32_t wt = s_threads_of(w);
    struct s_plan p = {1, COORD_TAIL_PER_THREAD * wt, now + F->o->timeout_ms};
    int64_t next = jobs_next_new(J->jobs);
    if (next < 0 || threads == 0)
        return p;
    const struct jobs_image *ji = jobs_image(J->jobs, jobs_tile_image(J->jobs, (uint32_t)next));
    int arg = farm_arg_of(J, ji->scene);
    double us = J->tile_us[arg];
    const struct assets_scene *sc = assets_scene(F->assets, (int)ji->scene);
    if (w->loaded != (int)ji->scene + 1)
        p.due_ms += COORD_LOAD_FACTOR * (sc->parse_ms + J->rep->scenes[arg].build_ms);
    if (us <= 0.0)
        return p; /* no tile of this scene back yet: one by one */
    /* tiles are issued in index order, so these are the image's never-issued
     * ones; a lease takes at most 1 / COORD_SPAN_SHARE of their fair share */
    uint32_t left = ji->first_tile + ji->ntiles - (uint32_t)next;
    double share_ms = (double)left * us * 1e-3 / (COORD_SPAN_SHARE * (double)threads);
    double n = (share_ms < COORD_SPAN_MS ? share_ms : COORD_SPAN_MS) * 1e3 / us;
    struct jobs_rect r;
    jobs_tile_rect(J->jobs, (uint32_t)next, &r);
    double limits[] = {COORD_SPAN_MAX_TILES,
                       (double)(COORD_SPAN_MAX_PIXELS / ((uint64_t)r.w * r.h)),
                       (double)(PROTO_MAX_TILE / r.w)};
    for (size_t i = 0; i < sizeof limits / sizeof *limits; i++)
        n = n < limits[i] ? n : limits[i];
    p.span = n >= 2.0 ? (uint32_t)n : 1;
    /* the rest of the row in even spans: 13 tiles at 10 a lease go as 7 + 6 */
    uint32_t in_row = ji->tiles_x - ((uint32_t)next - ji->first_tile) % ji->tiles_x;
    if (p.span > 1 && in_row > p.span) {
        uint32_t k = (in_row + p.span - 1) / p.span;
        p.span = (in_row + k - 1) / k;
    }
    /* three leases per thread, or COORD_QUEUE_MS of tiles when leases are
     * smaller, and no more than a fair share of the image's unfinished tiles */
    double unfinished_ms =
        (double)(ji->ntiles - ji->tiles_done) * us * 1e-3 / (COORD_SPAN_SHARE * (double)threads);
    double queue_ms = unfinished_ms < COORD_QUEUE_MS ? unfinished_ms : COORD_QUEUE_MS;
    double hold = queue_ms * 1e3 / us, floor3 = 3.0 * p.span;
    hold = hold > floor3 ? hold : floor3;
    hold = hold > COORD_TAIL_PER_THREAD ? hold : COORD_TAIL_PER_THREAD;
    hold *= wt;
    p.hold = hold < (double)UINT32_MAX ? (uint32_t)hold : UINT32_MAX;
    /* overdue: its worker's queue and this lease, at the scene's pace, times a margin */
    p.due_ms += COORD_LEASE_FACTOR * (w->tiles_out + p.span) * us * 1e-3 / wt;
    return p;
}

/* The job w's next lease comes from: the highest priority, and within it the
 * job served least so far, among the running jobs with tiles left that w may
 * take (not `tried` this call, not blocklisted for w); -1 when none. */
static int s_pick(const struct farm *F, const struct registry_worker *w, const uint8_t *tried)
{
    int best = -1;
    for (uint32_t i = 0; i < F->njobs; i++) {
        const struct farm_job *J = F->jobs[i];
        if (tried[i] || J->state != FARM_JOB_RUNNING || J->halted || jobs_finished(J->jobs))
            continue;
        if (F->service) {
            char judged[REGISTRY_IDENT_MAX];
            farm_job_ident(F, J, w->ident, judged);
            if (registry_blocked(F->reg, judged))
                continue;
        }
        const struct farm_job *B = best >= 0 ? F->jobs[best] : NULL;
        if (!B || J->priority > B->priority ||
            (J->priority == B->priority && J->served < B->served))
            best = (int)i;
    }
    return best;
}

/* What a lease costs its job's share: its tiles at the job's mean tile time so
 * far (us; a mean over all its tiles, not the scene's recent one, so that two
 * jobs of the same work are charged alike), or at the farm's last one while
 * the job has none. */
static double s_cost(struct farm *F, const struct farm_job *J, uint32_t tiles)
{
    double us;
    if (J->spent_tiles > 0) {
        us = J->spent_us / (double)J->spent_tiles;
        F->tile_us = us;
    } else {
        us = F->tile_us > 0.0 ? F->tile_us : 1000.0;
    }
    return us * tiles;
}

/* One TILE (the scene's MANIFEST ahead of it when w needs it) for a lease of
 * J's; 0, or the send's error (the lease is released). */
static int s_send_tile(struct farm *F, struct farm_job *J, struct registry_worker *w, int64_t ti,
                       uint64_t lease)
{
    const struct jobs_image *ji = jobs_image(J->jobs, jobs_tile_image(J->jobs, (uint32_t)ti));
    const struct assets_scene *sc = assets_scene(F->assets, (int)ji->scene);
    int arg = farm_arg_of(J, ji->scene);
    double now = farm_now_ms();
    if (J->first_tile_ms[arg] == 0.0) {
        J->first_tile_ms[arg] = now;
        if (J->job_first_tile_ms == 0.0)
            J->job_first_tile_ms = now;
    }
    struct msg m;
    memset(&m, 0, sizeof m);
    m.type = MSG_TILE;
    m.u.tile.lease = farm_wire_lease(J, lease);
    memcpy(m.u.tile.scene, sc->hash, PROTO_HASH_SIZE);
    m.u.tile.camera = ji->camera;
    struct jobs_rect r;
    jobs_lease_rect(J->jobs, lease, &r);
    m.u.tile.x = r.x, m.u.tile.y = r.y, m.u.tile.w = r.w, m.u.tile.h = r.h;
    m.u.tile.image_w = ji->width, m.u.tile.image_h = ji->height;
    m.u.tile.flags = J->jo.tile_flags;
    int rc =
        w->offered == (int)ji->scene + 1 ? 0 : conversation_send_manifest(F, w, (int)ji->scene);
    if (rc == 0) {
        w->offered = (int)ji->scene + 1;
        rc = conversation_send(F, w, &m);
    }
    if (rc != 0) {
        jobs_release(J->jobs, lease, w->key, 0);
        return rc;
    }
    uint32_t tiles = jobs_lease_tiles(J->jobs, lease);
    J->rep->leases++;
    J->served += s_cost(F, J, tiles);
    w->job = J->id;
    registry_book(w, m.u.tile.lease, tiles);
    return 0;
}

/* Leases tiles to w while its credit lasts and it holds fewer than the plan
 * says, from the job the schedule picks for each lease. */
void dispatch_worker(struct farm *F, struct registry_worker *w)
{
    uint32_t threads = s_threads(F);
    double now = farm_now_ms();
    uint8_t stack[64], *tried = stack;
    if (F->njobs > sizeof stack)
        tried = xcalloc(F->njobs, 1);
    else
        memset(stack, 0, sizeof stack);
    while (w->heard && !w->silent && !w->busy && registry_held(w) < w->window) {
        int pick = s_pick(F, w, tried);
        if (pick < 0)
            break; /* none left, or none this worker may take: the next may */
        struct farm_job *J = F->jobs[pick];
        struct s_plan p = s_plan_lease(F, J, w, threads, now);
        if (w->tiles_out && w->tiles_out + p.span > p.hold)
            break;
        uint64_t lease;
        int64_t ti = jobs_lease_span(J->jobs, w->key, p.span, p.due_ms, &lease);
        int64_t spent;
        while ((spent = jobs_exhausted(J->jobs)) >= 0)
            conversation_tile_exhausted(F, J, (uint32_t)spent);
        if (ti < 0) {
            tried[pick] = 1; /* nothing of this job for w: another job may have */
            continue;
        }
        int rc = s_send_tile(F, J, w, ti, lease);
        if (rc != 0) {
            /* full (it is not reading fast enough: next turn) or gone */
            if (rc != LINK_BUSY)
                conversation_end(F, w, "cannot be reached");
            break;
        }
    }
    if (tried != stack)
        free(tried);
}

uint32_t dispatch_alive(struct farm *F)
{
    uint32_t n = 0;
    for (uint32_t i = 0; i < registry_count(F->reg); i++) {
        const struct registry_worker *w = registry_at(F->reg, i);
        n += (uint32_t)!w->silent;
    }
    return n;
}

void dispatch_all(struct farm *F)
{
    if (!F->started) {
        if (dispatch_alive(F) < F->o->min_workers)
            return; /* --min-workers: the farm is not all here yet */
        F->started = 1;
    }
    for (uint32_t i = 0; i < registry_count(F->reg); i++) {
        struct registry_worker *w = registry_at(F->reg, i);
        w->busy = 0; /* a new turn: its queue may have room again */
        dispatch_worker(F, w);
    }
}

/* Silence, forgetting, unproven sessions, heartbeats and overdue leases. */
void dispatch_timers(struct farm *F, double now)
{
    for (uint32_t i = 0; i < registry_count(F->reg); i++) {
        struct registry_worker *w = registry_at(F->reg, i);
        if (w->silent) {
            if (now - w->last_recv > COORD_FORGET_MS) {
                conversation_end(F, w, "stayed silent");
                i--; /* the list changed: its last session is at i now */
            }
            continue;
        }
        if (now - w->last_recv > F->o->timeout_ms) {
            uint32_t n = 0;
            for (uint32_t j = 0; j < F->njobs; j++) {
                uint32_t k = jobs_overdue_worker(F->jobs[j]->jobs, w->key);
                F->jobs[j]->rep->tiles_requeued += k;
                n += k;
            }
            w->silent = 1;
            w->tiles_out = 0;
            log_msg(LOG_INFO, "tessera: worker %s went silent (%u tiles back in the queue)",
                    w->name, n);
            conversation_check_suspects(F);
            continue;
        }
        if (now - w->last_send >= F->o->heartbeat_ms) {
            struct msg hb;
            memset(&hb, 0, sizeof hb);
            hb.type = MSG_HEARTBEAT;
            int rc = conversation_send(F, w, &hb);
            if (rc != 0 && rc != LINK_BUSY) {
                /* its connection is gone (ZMQ_ROUTER_MANDATORY): so is it */
                conversation_end(F, w, "its connection is gone");
                i--;
            }
        }
    }
    for (uint32_t j = 0; j < F->njobs; j++) {
        struct farm_job *J = F->jobs[j];
        uint64_t lease;
        uint32_t key;
        while (jobs_overdue(J->jobs, now, &lease, &key)) {
            J->rep->leases_overdue++;
            J->rep->tiles_requeued += jobs_lease_tiles(J->jobs, lease);
            struct registry_worker *w = registry_by_key(F->reg, key);
            log_msg(LOG_INFO, "tessera: worker %s: a lease is overdue; its tiles go out again",
                    w ? w->name : "?");
        }
    }
}
