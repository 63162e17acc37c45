/* coordinator/registry.h: the workers a coordinator knows.
 *
 * Owns: worker sessions (one per connection that said HELLO): their peer id,
 * name, identity, threads, credit window, the leases each holds (its lease
 * book: what it was sent and has not answered), liveness times and state; the
 * rule for admitting a new session when the table is full; and each identity's
 * faults and the blocklist, which outlive sessions.
 *
 * A session is unproven from its WELCOME until the worker says anything else
 * (an honest worker grants credit at once): it holds no tiles. Admission
 * never ends a working session to make room: a new session takes a free slot,
 * else the oldest unproven one, else the oldest silent one; and one source (a
 * CURVE key, else the peer's address) holds at most REGISTRY_MAX_UNPROVEN
 * unproven sessions, its own oldest making room for its newest. So a peer that
 * says HELLO thousands of times pushes out its own sessions, not other
 * workers, and the table never locks honest workers out. (A session whose
 * connection is gone ends at the coordinator's next heartbeat to it, which
 * ZeroMQ refuses: dispatch.c.)
 *
 * A session's key (registry_worker.key) is unique for the coordinator's life:
 * it is what the job table records as a tile's holder, so a later session in
 * the same slot inherits nothing.
 *
 * Not here: messages (coordinator.c sends and reads), tiles (jobs.c). */
#ifndef TESSERA_COORDINATOR_REGISTRY_H
#define TESSERA_COORDINATOR_REGISTRY_H

#include <stddef.h>
#include <stdint.h>

#include "proto/link.h"

/* Live sessions at most (memory under a flood of connections). */
#define REGISTRY_MAX_SESSIONS 4096
/* Unproven sessions one source may hold at once: far more than a machine's
 * workers starting together take to send their first CREDIT. */
#define REGISTRY_MAX_UNPROVEN 64
/* Identities blocklisted at most, and identities whose faults are counted. */
#define REGISTRY_MAX_BLOCKED 1024
#define REGISTRY_MAX_FAULTY 65536
#define REGISTRY_IDENT_MAX 160
#define REGISTRY_SOURCE_MAX 128

struct hashmap;

struct registry_worker {
    uint32_t key; /* unique per session: the job table's holder id */
    uint8_t id[LINK_MAX_PEER_ID];
    size_t idlen;
    char name[128];
    /* who it is, for faults and the blocklist: "key:" its CURVE key, else "name:" */
    char ident[REGISTRY_IDENT_MAX];
    char source[REGISTRY_SOURCE_MAX]; /* where it connects from (admission) */
    uint32_t threads;                 /* as it said, at least 1 */
    uint32_t window;                  /* credit granted this session */
    struct hashmap *leases;           /* its lease book: lease -> tiles it covers */
    uint32_t tiles_out;               /* the book's tiles */
    uint64_t answered;                /* tiles it answered this session (results, errors) */
    double welcomed_ms, last_recv, last_send;
    int heard;  /* said something other than HELLO since its WELCOME: proven */
    int silent; /* past its deadline: its leases are overdue, its session kept */
    int busy;   /* its send queue was full: no more tiles for it this turn */
    /* 1 + the assets index of the scene whose MANIFEST went ahead of its last
     * TILE in this session (0: none yet), and of the last it reported loaded */
    int offered, loaded;
    uint64_t job; /* the service's job of its latest tile (0: none) */
};

struct registry;

struct registry *registry_new(void);
void registry_destroy(struct registry **r);

/* The live session on that connection, or NULL. */
struct registry_worker *registry_find(struct registry *r, const uint8_t *id, size_t n);
/* The live session of that key, or NULL (a departed session's key finds none). */
struct registry_worker *registry_by_key(struct registry *r, uint32_t key);

/* A new session for a connection that has none, from `source`, at now_ms;
 * its slot is zeroed but for key, id and source. When the table is full or the
 * source holds its share of unproven sessions, the one that makes room is
 * ended first and returned in *evicted (its key in *evicted_key; the caller
 * releases its tiles): its pointer is the new session's. NULL when every
 * session is working (the caller refuses the HELLO). */
struct registry_worker *registry_open(struct registry *r, const uint8_t *id, size_t n,
                                      const char *source, double now_ms, int *evicted,
                                      uint32_t *evicted_key);
/* Ends a session: its lease book goes, its key finds nothing any more. The
 * pointer stays valid until the next registry_open. */
void registry_close(struct registry *r, struct registry_worker *w);
/* The same connection starts over (a HELLO again): a new key, an empty book.
 * Returns the old key (for the caller to release its tiles). */
uint32_t registry_restart(struct registry *r, struct registry_worker *w);
/* A session is proven (the worker said something other than HELLO). */
void registry_heard(struct registry *r, struct registry_worker *w);

/* The live sessions, in no particular order: for (i < registry_count) registry_at(i).
 * Valid until the next registry_open or registry_close. */
uint32_t registry_count(const struct registry *r);
struct registry_worker *registry_at(struct registry *r, uint32_t i);

/* The lease book. */
void registry_book(struct registry_worker *w, uint64_t lease, uint32_t tiles);
/* Takes an answered lease out of the book: its tiles, or 0 if it was not there. */
uint32_t registry_answered(struct registry_worker *w, uint64_t lease);
/* Leases in the book. */
uint32_t registry_held(const struct registry_worker *w);

/* Faults and the blocklist, by identity. registry_fault counts one and
 * returns the identity's total (0 if it could not be recorded). */
uint32_t registry_fault(struct registry *r, const char *ident);
uint32_t registry_faults(const struct registry *r, const char *ident);
/* 1 when newly blocklisted, 0 when it was, -1 when the list is full. */
int registry_block(struct registry *r, const char *ident);
int registry_blocked(const struct registry *r, const char *ident);

/* Sessions opened since the start. */
uint64_t registry_opened(const struct registry *r);

/* Who a session key was: its identity and name, for a live session or one of
 * the last REGISTRY_MAX_SESSIONS ended (a fault found after it left is still
 * its). 0 when the key is not known. */
int registry_who(const struct registry *r, uint32_t key, char ident[REGISTRY_IDENT_MAX],
                 char name[128]);

#endif
