/* coordinator/conversation.c: see conversation.h and proto/PROTOCOL.md. */
#include "coordinator/conversation.h"

#include <stdio.h>
#include <string.h>

#include "base/log.h"
#include "base/xmalloc.h"
#include "coordinator/dispatch.h"
#include "proto/msg.h"

static void s_text(struct msg_str *s, const char *t)
{
    s->p = t;
    s->len = (uint16_t)strlen(t);
}

/* ---- sending ------------------------------------------------------------------ */

/* To a worker's session: 0, LINK_BUSY (its queue is full: no more tiles for it
 * this turn) or an error (it is gone). */
int conversation_send(struct farm *F, struct registry_worker *w, const struct msg *m)
{
    struct diag d;
    diag_clear(&d);
    int rc = link_send(F->sock, w->id, w->idlen, m, &d);
    if (rc == 0)
        w->last_send = farm_now_ms();
    else if (rc == LINK_BUSY)
        w->busy = 1;
    return rc;
}

/* To a connection without a session (a refusal): best effort. */
static void s_send_to(struct farm *F, const uint8_t *id, size_t n, const struct msg *m)
{
    struct diag d;
    diag_clear(&d);
    link_send(F->sock, id, n, m, &d);
}

void conversation_goodbye(struct farm *F, const uint8_t *id, size_t n, const char *reason)
{
    struct msg g;
    memset(&g, 0, sizeof g);
    g.type = MSG_GOODBYE;
    s_text(&g.u.goodbye.reason, reason);
    s_send_to(F, id, n, &g);
}

static void s_error_to(struct farm *F, const uint8_t *id, size_t n, int code, const char *text)
{
    struct msg e;
    memset(&e, 0, sizeof e);
    e.type = MSG_ERROR;
    e.u.error.code = (uint32_t)(-code);
    s_text(&e.u.error.text, text);
    s_send_to(F, id, n, &e);
}

/* ---- faults ------------------------------------------------------------------- */

/* Every lease of a session, in every job, is void: its tiles return. */
static uint32_t s_release_everywhere(struct farm *F, uint32_t key)
{
    uint32_t all = 0;
    for (uint32_t i = 0; i < F->njobs; i++) {
        uint32_t n = jobs_release_worker(F->jobs[i]->jobs, key);
        F->jobs[i]->rep->tiles_requeued += n;
        all += n;
    }
    return all;
}

void farm_job_ident(const struct farm *F, const struct farm_job *J, const char *ident,
                    char out[REGISTRY_IDENT_MAX])
{
    if (F->service && J)
        snprintf(out, REGISTRY_IDENT_MAX, "job%llu/%s", (unsigned long long)J->id, ident);
    else
        snprintf(out, REGISTRY_IDENT_MAX, "%s", ident);
}

/* A session ends (goodbye, violation, gone, forgotten): its tiles return. */
void conversation_end(struct farm *F, struct registry_worker *w, const char *why)
{
    uint32_t n = s_release_everywhere(F, w->key);
    log_msg(LOG_INFO, "tessera: worker %s left: %s (%u tiles back in the queue)", w->name, why, n);
    registry_close(F->reg, w);
    conversation_check_suspects(
        F); /* a tile failed by every worker still here can no longer be rendered */
}

/* A worker did something only a faulty or hostile worker does; at
 * COORD_MAX_WORKER_FAULTS it is blocklisted for the rest of the job (J; NULL:
 * a fault against the farm, a protocol violation). In a service a job's
 * blocklist is the job's: the worker goes on with the other jobs. */
void conversation_fault(struct farm *F, struct farm_job *J, const char *ident, const char *name,
                        const char *why)
{
    char judged[REGISTRY_IDENT_MAX];
    farm_job_ident(F, J, ident, judged);
    if (registry_blocked(F->reg, judged) || registry_blocked(F->reg, ident))
        return; /* judged already */
    uint32_t n = registry_fault(F->reg, judged);
    struct coord_report *rep = J ? J->rep : F->rep;
    rep->worker_faults++;
    log_msg(LOG_ERROR, "tessera: worker %s: fault %u of %d: %s", name, n, COORD_MAX_WORKER_FAULTS,
            why);
    if (n < COORD_MAX_WORKER_FAULTS)
        return;
    if (registry_block(F->reg, judged) == 1)
        rep->workers_blocklisted++;
    if (F->service && J) {
        log_msg(LOG_ERROR, "tessera: worker %s is blocklisted for job %llu", name,
                (unsigned long long)J->id);
        for (uint32_t i = 0; i < registry_count(F->reg); i++) {
            struct registry_worker *w = registry_at(F->reg, i);
            if (!strcmp(w->ident, ident))
                J->rep->tiles_requeued += jobs_release_worker(J->jobs, w->key);
        }
        return;
    }
    log_msg(LOG_ERROR, "tessera: worker %s is blocklisted for this job", name);
    for (uint32_t i = 0; i < registry_count(F->reg); i++) {
        struct registry_worker *w = registry_at(F->reg, i);
        if (!strcmp(w->ident, ident)) {
            conversation_goodbye(F, w->id, w->idlen, "blocklisted for this job");
            conversation_end(F, w, "blocklisted");
            i = (uint32_t)-1; /* the list changed: again from the start */
        }
    }
}

void conversation_violation(struct farm *F, struct registry_worker *w, const char *why)
{
    char ident[REGISTRY_IDENT_MAX], name[128], text[DIAG_MSG_MAX + 32];
    snprintf(ident, sizeof ident, "%s", w->ident);
    snprintf(name, sizeof name, "%s", w->name);
    snprintf(text, sizeof text, "protocol violation: %s", why);
    F->rep->violations++;
    conversation_goodbye(F, w->id, w->idlen, "protocol violation");
    conversation_end(F, w, why);
    conversation_fault(F, NULL, ident, name, text);
}

/* ---- HELLO -------------------------------------------------------------------- */

static void s_welcome(struct farm *F, struct registry_worker *w)
{
    struct msg r;
    memset(&r, 0, sizeof r);
    r.type = MSG_WELCOME;
    r.u.welcome.version = PROTO_VERSION;
    r.u.welcome.heartbeat_ms = F->o->heartbeat_ms;
    r.u.welcome.timeout_ms = F->o->timeout_ms;
    r.u.welcome.session = F->session;
    conversation_send(F, w, &r);
}

static void s_on_hello(struct farm *F, const struct link_in *in)
{
    const struct msg *m = &in->m;
    if (m->u.hello.version_min > PROTO_VERSION || m->u.hello.version_max < PROTO_VERSION) {
        s_error_to(F, in->peer, in->peer_len, DIAG_EUSAGE, "no common protocol version");
        return;
    }
    char name[128], ident[REGISTRY_IDENT_MAX], key[64], source[REGISTRY_SOURCE_MAX];
    snprintf(name, sizeof name, "%.*s", (int)m->u.hello.name.len, m->u.hello.name.p);
    for (char *p = name; *p; p++)
        if ((unsigned char)*p < 0x20 || (unsigned char)*p == 0x7f)
            *p = '?';
    int keyed = link_in_property(in, "User-Id", key, sizeof key) == 0;
    snprintf(ident, sizeof ident, keyed ? "key:%s" : "name:%s", keyed ? key : name);
    /* a source is a key, or where the connection comes from */
    if (keyed)
        snprintf(source, sizeof source, "key:%s", key);
    else if (link_in_property(in, "Peer-Address", key, sizeof key) == 0)
        snprintf(source, sizeof source, "addr:%s", key);
    else
        snprintf(source, sizeof source, "local");
    if (registry_blocked(F->reg, ident)) {
        conversation_goodbye(F, in->peer, in->peer_len, "blocklisted for this job");
        return;
    }
    if (keyed && F->may_work && !F->may_work(F->ctx, key)) {
        conversation_goodbye(F, in->peer, in->peer_len,
                             "this key may submit jobs, not take tiles (--allow)");
        return;
    }
    uint32_t threads = m->u.hello.threads ? m->u.hello.threads : 1;
    double now = farm_now_ms();
    struct registry_worker *w = registry_find(F->reg, in->peer, in->peer_len);
    if (w && !w->heard && !strcmp(w->ident, ident) && w->threads == threads) {
        /* nothing else since its WELCOME: the same handshake repeated (the
         * worker says HELLO again after WORKER_HELLO_MS unanswered) */
        w->last_recv = now;
        s_welcome(F, w);
        return;
    }
    if (w) { /* a reconnect on the same connection: a new session */
        uint32_t n = s_release_everywhere(F, registry_restart(F->reg, w));
        log_msg(LOG_INFO, "tessera: worker %s said HELLO again (%u tiles back in the queue)",
                w->name, n);
    } else {
        int evicted;
        uint32_t old;
        w = registry_open(F->reg, in->peer, in->peer_len, source, now, &evicted, &old);
        if (!w) {
            s_error_to(F, in->peer, in->peer_len, DIAG_ELIMIT, "too many workers");
            return;
        }
        if (evicted) {
            F->rep->sessions_evicted++;
            s_release_everywhere(F, old);
        }
    }
    snprintf(w->name, sizeof w->name, "%s", name);
    snprintf(w->ident, sizeof w->ident, "%s", ident);
    w->threads = threads;
    w->welcomed_ms = w->last_recv = now;
    F->rep->sessions++;
    s_welcome(F, w);
    log_msg(LOG_INFO, "tessera: worker %s joined", w->name);
}

/* ---- results and errors --------------------------------------------------------- */

/* Does a RESULT carry the rectangle of its lease (a span's, for a span)? */
static int s_rect_matches(const struct farm_job *J, uint64_t lease, const struct msg *m)
{
    if (!jobs_lease_tiles(J->jobs, lease))
        return 1; /* its image's records are gone: nothing to check it against */
    struct jobs_rect r;
    jobs_lease_rect(J->jobs, lease, &r);
    return m->u.result.x == r.x && m->u.result.y == r.y && m->u.result.w == r.w &&
           m->u.result.h == r.h;
}

/* A RESULT: its lease is settled (the worker's next tiles go out now) and its
 * pixels wait in the intake. 1 when the intake took the message. */
static int s_on_result(struct farm *F, struct registry_worker *w, struct link_in *in)
{
    const struct msg *m = &in->m;
    int mine = registry_answered(w, m->u.result.lease) > 0;
    struct farm_job *J = farm_job_of_lease(F, m->u.result.lease);
    if (!J) { /* its job is no longer in work (finished, cancelled): late */
        if (!mine && !F->service) {
            conversation_violation(F, w, "a result for a tile it was never given");
            return 0;
        }
        F->rep->results_dropped++;
        if (mine)
            dispatch_worker(F, w);
        return 0;
    }
    uint64_t lease = farm_local_lease(m->u.result.lease);
    if (jobs_tile_of_lease(J->jobs, lease) < 0) {
        conversation_violation(F, w, "a result for a tile it was never given");
        return 0;
    }
    if (!s_rect_matches(J, lease, m)) {
        conversation_violation(F, w, "a result's rectangle does not match its lease");
        return 0;
    }
    struct jobs_verdict v;
    jobs_result(J->jobs, lease, w->key, &v);
    if (v.foreign) {
        conversation_violation(F, w, "a result for a tile leased to another worker");
        return 0;
    }
    if (!v.accepted)
        J->rep->results_dropped++;
    uint32_t image = jobs_tile_image(J->jobs, (uint32_t)v.tile);
    int arg = farm_arg_of(J, jobs_image(J->jobs, image)->scene);
    uint32_t n = 0;
    for (uint32_t k = 0; k < v.n; k++)
        n += v.accepted >> k & 1;
    if (n) {
        double us = (double)m->u.result.render_us / v.n, *mean = &J->tile_us[arg];
        us = us > 1.0 ? us : 1.0;
        *mean = *mean > 0.0 ? (1.0 - COORD_SPAN_WEIGHT) * *mean + COORD_SPAN_WEIGHT * us : us;
        J->rep->tiles_rendered += n;
        J->spent_us += (double)m->u.result.render_us * n / v.n;
        J->spent_tiles += n;
        J->rays += m->u.result.rays;
        J->rep->scenes[arg].rays += m->u.result.rays;
    }
    if (mine)
        dispatch_worker(F, w);
    int kept = assembly_take(J->images, in, w->key, (uint32_t)v.tile, v.n, v.accepted, v.duplicate);
    /* the workers that failed these tiles failed where another succeeded */
    for (uint32_t k = 0; k < v.n; k++) {
        if (!(v.accepted >> k & 1))
            continue;
        const struct jobs_tile *t = jobs_tile(J->jobs, (uint32_t)v.tile + k);
        for (uint8_t f = 0; f < t->nfailed; f++) {
            char ident[REGISTRY_IDENT_MAX], name[128];
            if (t->failed_by[f] != w->key && registry_who(F->reg, t->failed_by[f], ident, name))
                conversation_fault(F, J, ident, name, "failed a tile that another worker rendered");
        }
    }
    return kept;
}

static void s_fail_image(struct farm *F, struct farm_job *J, uint32_t image, int code,
                         const char *why)
{
    const struct jobs_image *ji = jobs_image(J->jobs, image);
    if (ji->failed || assembly_image_busy(J->images, image))
        return;
    const struct assets_scene *sc = assets_scene(F->assets, (int)ji->scene);
    struct diag d;
    diag_clear(&d);
    diag_set(&d, DIAG_EINTERNAL, sc->file, 0, "image %s failed: %s",
             sc->cameras[ji->camera].image_name, why);
    farm_say(&d);
    farm_fail(J, diag_exit_status(code) == 2 ? 2 : 1);
    int arg = farm_arg_of(J, ji->scene);
    J->rep->scenes[arg].ok = 0;
    J->rep->images_failed++;
    jobs_fail_image(J->jobs, image);
    assembly_fail_image(J->images, image);
    jobs_image_release(J->jobs, image);
    farm_image_settled(J, image);
}

/* A tile that failed on COORD_MAX_TILE_FAILURES workers, or on every worker
 * there is, fails its image; the rest of the job goes on. */
static void s_check_tile(struct farm *F, struct farm_job *J, uint32_t tile, int code,
                         const char *why)
{
    const struct jobs_tile *t = jobs_tile(J->jobs, tile);
    if (t->state != JOBS_PENDING || t->nfailed == 0)
        return;
    int everywhere = t->nfailed >= COORD_MAX_TILE_FAILURES;
    if (!everywhere) {
        uint32_t alive = 0, failed = 0;
        for (uint32_t i = 0; i < registry_count(F->reg); i++) {
            const struct registry_worker *w = registry_at(F->reg, i);
            if (w->silent)
                continue;
            alive++;
            for (uint8_t k = 0; k < t->nfailed; k++)
                failed += t->failed_by[k] == w->key;
        }
        everywhere = alive && failed == alive;
    }
    if (!everywhere)
        return;
    char text[DIAG_MSG_MAX];
    snprintf(text, sizeof text, "a tile failed on %u worker%s: %s", t->nfailed,
             t->nfailed == 1 ? "" : "s", why);
    s_fail_image(F, J, jobs_tile_image(J->jobs, tile), code, text);
}

void conversation_check_suspects(struct farm *F)
{
    for (uint32_t j = 0; j < F->njobs; j++) {
        struct farm_job *J = F->jobs[j];
        size_t k = 0;
        for (size_t i = 0; i < J->nsuspects; i++) {
            uint32_t tile = J->suspects[i];
            s_check_tile(F, J, tile, DIAG_EINTERNAL, "and no other worker is connected");
            uint8_t st = jobs_tile(J->jobs, tile)->state;
            if (st == JOBS_PENDING || st == JOBS_LEASED)
                J->suspects[k++] = tile;
        }
        J->nsuspects = k;
    }
}

void conversation_tile_exhausted(struct farm *F, struct farm_job *J, uint32_t tile)
{
    s_fail_image(F, J, jobs_tile_image(J->jobs, tile), DIAG_EINTERNAL,
                 "a tile was issued the most times a tile may be");
}

static void s_on_error(struct farm *F, struct registry_worker *w, const struct msg *m)
{
    if (m->u.error.lease == 0 || !registry_answered(w, m->u.error.lease))
        return; /* not about a lease, or not one it holds (stale) */
    struct farm_job *J = farm_job_of_lease(F, m->u.error.lease);
    if (!J)
        return; /* its job is no longer in work */
    uint64_t lease = farm_local_lease(m->u.error.lease);
    int code = -(int)m->u.error.code;
    if (code >= 0 || code < -200)
        code = DIAG_EINTERNAL;
    if (code == DIAG_ELIMIT) {
        /* the worker is full (a tile beyond its credit, too many scenes): not
         * the tile's fault; it goes to whoever has room, and the worker gets
         * fewer at once */
        J->rep->tiles_requeued += jobs_release(J->jobs, lease, w->key, 0);
        if (w->window > 1)
            w->window--;
        return;
    }
    uint32_t n = jobs_release(J->jobs, lease, w->key, 1);
    J->rep->tile_errors++;
    J->rep->tiles_requeued += n;
    char why[PROTO_MAX_STRING + 64];
    snprintf(why, sizeof why, "%.*s", (int)m->u.error.text.len, m->u.error.text.p);
    for (char *p = why; *p; p++)
        if ((unsigned char)*p < 0x20)
            *p = '?';
    log_msg(LOG_INFO, "tessera: worker %s failed a tile: %s", w->name, why);
    int64_t first = jobs_tile_of_lease(J->jobs, lease);
    uint32_t tiles = jobs_lease_tiles(J->jobs, lease);
    for (uint32_t k = 0; first >= 0 && k < tiles; k++) {
        if (J->nsuspects == J->cap_suspects) {
            J->cap_suspects = J->cap_suspects ? 2 * J->cap_suspects : 64;
            J->suspects = xreallocarray(J->suspects, J->cap_suspects, sizeof *J->suspects);
        }
        J->suspects[J->nsuspects++] = (uint32_t)first + k;
        s_check_tile(F, J, (uint32_t)first + k, code, why);
    }
    if (J->nsuspects > 4 * jobs_leased(J->jobs) + 1024)
        conversation_check_suspects(F); /* prune settled ones */
}

/* ---- scenes ------------------------------------------------------------------- */

/* A scene's MANIFEST goes ahead of the first TILE of it in a session (and again
 * when a worker's tiles change scene): a worker that lacks the scene takes it as
 * the answer to the FETCH it would have sent (PROTOCOL.md). */
int conversation_send_manifest(struct farm *F, struct registry_worker *w, int scene)
{
    const struct assets_scene *sc = assets_scene(F->assets, scene);
    struct diag d;
    diag_clear(&d);
    int rc = link_send_raw(F->sock, w->id, w->idlen, sc->manifest, sc->manifest_len, &d);
    if (rc == 0)
        w->last_send = farm_now_ms();
    else if (rc == LINK_BUSY)
        w->busy = 1;
    return rc;
}

static void s_on_fetch(struct farm *F, struct registry_worker *w, const struct msg *m)
{
    int si = assets_find_scene(F->assets, m->u.fetch.hash);
    if (si >= 0) {
        conversation_send_manifest(F, w, si);
        return;
    }
    const struct assets_blob *b = assets_blob(F->assets, m->u.fetch.hash);
    struct msg r;
    memset(&r, 0, sizeof r);
    if (b) {
        r.type = MSG_BLOB;
        memcpy(r.u.blob.hash, b->hash, PROTO_HASH_SIZE);
        r.u.blob.size = b->size;
        r.u.blob.data = b->data;
    } else {
        r.type = MSG_ERROR;
        r.u.error.code = (uint32_t)(-DIAG_ENOENT);
        s_text(&r.u.error.text, "unknown blob");
    }
    conversation_send(F, w, &r);
}

static void s_on_loaded(struct farm *F, struct registry_worker *w, const struct msg *m)
{
    int si = assets_find_scene(F->assets, m->u.loaded.scene);
    struct farm_job *J = NULL;
    for (uint32_t i = 0; si >= 0 && i < F->njobs && !J; i++)
        if (farm_arg_of(F->jobs[i], (uint32_t)si) >= 0)
            J = F->jobs[i];
    if (!J)
        return; /* not a scene of the images in work */
    w->loaded = si + 1;
    J->rep->scene_loads++;
    struct coord_scene_report *r = &J->rep->scenes[farm_arg_of(J, (uint32_t)si)];
    if (r->build_ms == 0.0)
        r->build_ms = m->u.loaded.build_us / 1e3;
    r->triangles = m->u.loaded.triangles;
}

int conversation_on_message(struct farm *F, struct link_in *in)
{
    const struct msg *m = &in->m;
    if (m->type == MSG_HELLO) {
        s_on_hello(F, in);
        return 0;
    }
    if (m->type >= MSG_SUBMIT) { /* a client's request */
        if (F->on_client)
            return F->on_client(F->ctx, in);
        s_error_to(F, in->peer, in->peer_len, DIAG_EUSAGE,
                   "this is a coordinator of one job, not a service (tessera serve)");
        return 0;
    }
    struct registry_worker *w = registry_find(F->reg, in->peer, in->peer_len);
    if (!w) {
        if (m->type != MSG_GOODBYE)
            s_error_to(F, in->peer, in->peer_len, DIAG_EUSAGE, "say HELLO first");
        return 0;
    }
    w->last_recv = farm_now_ms();
    w->busy = 0;
    registry_heard(F->reg, w);
    if (w->silent) {
        w->silent = 0;
        log_msg(LOG_INFO, "tessera: worker %s is back", w->name);
    }
    switch (m->type) {
    case MSG_CREDIT:
        w->window += m->u.credit.tiles;
        if (w->window > 4 * PROTO_MAX_THREADS)
            w->window = 4 * PROTO_MAX_THREADS;
        break;
    case MSG_RESULT:
        return s_on_result(F, w, in);
    case MSG_ERROR:
        s_on_error(F, w, m);
        break;
    case MSG_FETCH:
        s_on_fetch(F, w, m);
        break;
    case MSG_LOADED:
        s_on_loaded(F, w, m);
        break;
    case MSG_HEARTBEAT:
        break;
    case MSG_GOODBYE:
        conversation_end(F, w, "said goodbye");
        break;
    default: /* a coordinator-only message from a worker */
        conversation_violation(F, w, "sent a coordinator-only message");
        break;
    }
    return 0;
}
