/* coordinator/conversation.h: what each message from a worker does.
 *
 * Owns: the coordinator's side of the conversation with a worker (HELLO and
 * its admission, CREDIT, RESULT, ERROR, FETCH, LOADED, HEARTBEAT, GOODBYE; what
 * each unexpected message costs the sender: PROTOCOL.md), sending to a
 * worker with back-pressure (a full queue is LINK_BUSY, never a drop), ending
 * sessions, faults and the blocklist, and failing a tile's image when the tile
 * fails everywhere.
 *
 * Not here: who gets which tiles (dispatch.c), the images (assembly.c). */
#ifndef TESSERA_COORDINATOR_CONVERSATION_H
#define TESSERA_COORDINATOR_CONVERSATION_H

#include "coordinator/farm.h"
#include "proto/link.h"

/* One message in; 1 when the image assembly took it (and its frame). */
int conversation_on_message(struct farm *F, struct link_in *in);

/* To a worker's session: 0, LINK_BUSY (its queue is full: it gets nothing more
 * this turn, w->busy) or an error (it is gone). */
int conversation_send(struct farm *F, struct registry_worker *w, const struct msg *m);
/* A scene's MANIFEST, unasked, ahead of its first TILE (PROTOCOL.md). */
int conversation_send_manifest(struct farm *F, struct registry_worker *w, int scene);
/* GOODBYE to a connection, best effort. */
void conversation_goodbye(struct farm *F, const uint8_t *id, size_t n, const char *reason);

/* A session ends: its tiles return, tiles failed by every worker left fail. */
void conversation_end(struct farm *F, struct registry_worker *w, const char *why);
/* A proven fault of identity `ident` (named `name` in the log) in job J (NULL:
 * against the farm); at COORD_MAX_WORKER_FAULTS it is blocklisted (for J in a
 * service) and its sessions end (in a service: its tiles of J return). */
void conversation_fault(struct farm *F, struct farm_job *J, const char *ident, const char *name,
                        const char *why);
/* A tile issued JOBS_MAX_EPOCH times fails its image. */
void conversation_tile_exhausted(struct farm *F, struct farm_job *J, uint32_t tile);
/* A protocol violation: GOODBYE, the session ends, one fault. */
void conversation_violation(struct farm *F, struct registry_worker *w, const char *why);
/* Tiles some worker failed: those failed by every worker there is fail their image. */
void conversation_check_suspects(struct farm *F);

#endif
