/* coordinator/store.h: a service's files by content, on disk.
 *
 * Owns: DIR/blobs/XX/HASH (XX: the hash's first two hex digits), each a file
 * whose BLAKE2b-256 is its name; uploads in progress (DIR/blobs/incoming/),
 * taken chunk by chunk in order, hashed as they come, and renamed into place
 * only once complete and matching (so a blob either is whole or is not there:
 * a killed service leaves at most a partial upload, removed at the next
 * start); the bytes stored, for the service's disk bound.
 *
 * Not here: which jobs use which blobs (service.c). */
#ifndef TESSERA_COORDINATOR_STORE_H
#define TESSERA_COORDINATOR_STORE_H

#include <stddef.h>
#include <stdint.h>

#include "base/diag.h"
#include "proto/msg.h"

/* Uploads in progress at once; a newer one ends the oldest (its client sends
 * it again from the start: STORED says how much the service holds). */
#define STORE_MAX_UPLOADS 64

struct store;

/* Opens (makes) the store under dir; NULL and *d. */
struct store *store_open(const char *dir, struct diag *d);
void store_close(struct store **s);

/* Whether a blob is stored; its size in *size. */
int store_has(const struct store *s, const uint8_t hash[PROTO_HASH_SIZE], uint64_t *size);
/* Its bytes (malloc'd, *len), at most max bytes; NULL and *d. */
uint8_t *store_read(const struct store *s, const uint8_t hash[PROTO_HASH_SIZE], size_t max,
                    size_t *len, struct diag *d);
/* One chunk of an upload. Returns the bytes held of that blob after it (the
 * blob's total once it is stored and its hash checked); a chunk that is not
 * the next one is not taken (the return says where to go on from). Negative
 * DIAG code and *d when the chunk is refused (the bytes do not match the hash:
 * the upload is dropped; the disk bound; a write error). */
int64_t store_put(struct store *s, const uint8_t hash[PROTO_HASH_SIZE], uint32_t total,
                  uint32_t offset, const uint8_t *data, uint32_t len, uint64_t max_bytes,
                  struct diag *d);
/* Bytes of the blobs stored. */
uint64_t store_bytes(const struct store *s);

#endif
