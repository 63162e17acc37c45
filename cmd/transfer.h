/* cmd/transfer.h: blobs up to a service, images down from it.
 *
 * Owns: sending one blob as PUTs of PROTO_MAX_CHUNK bytes in order from
 * offset 0, TRANSFER_WINDOW of them unanswered at most, each answered by a
 * STORED (have: the bytes the service holds; == total: stored and its hash
 * checked); sending again from `have` when a STORED says less than its PUT
 * made (the service lost a partial upload: a restart), and from the last
 * answered byte when the service goes silent (on a new connection from the
 * second time). Fetching one image of a job with GETs, chunk after chunk, into
 * a file that carries its final name only when complete (base/fileio.h), and
 * the rule for the image names a service may give (a file name in the output
 * folder, never a path).
 *
 * Not here: which blobs a service needs (submit.c), the conversation's
 * request numbers and timeouts (remote.h). */
#ifndef TESSERA_CMD_TRANSFER_H
#define TESSERA_CMD_TRANSFER_H

#include <stdint.h>

#include "base/diag.h"
#include "cmd/remote.h"
#include "proto/msg.h"

/* PUTs in flight: 4 MiB keeps a LAN's pipe full (a round trip of a
 * millisecond moves a chunk or more) without making the service hold much
 * for one client. */
#define TRANSFER_WINDOW 4
/* Times in a row a service may lose what was sent of one blob before the
 * upload is given up: a restart or two is expected, a loop is not. */
#define TRANSFER_MAX_LOSSES 16

/* Sends the blob (size bytes, hash its BLAKE2b-256) until the service has it
 * whole. 0, or a negative code with *d (as remote_call's). */
int transfer_put(struct remote *r, const uint8_t hash[PROTO_HASH_SIZE], const uint8_t *data,
                 uint32_t size, struct diag *d);

/* Fetches image `name` of `job` into `path` (expect: the size IMAGES gave, or
 * 0 for any). 0 with *bytes; 1 when this image cannot be had, and others
 * may (*d: the service's ERROR, DATA that does not follow, a name that is
 * not a file name: transfer_name_ok); or a negative code with *d for what
 * ends every download (a local file's error, no answer, interrupted). */
int transfer_get(struct remote *r, uint64_t job, const char *name, uint64_t expect,
                 const char *path, uint64_t *bytes, struct diag *d);

/* 1 when a name from the service can be a file of the output folder: 1 to
 * PROTO_MAX_STRING bytes, not "." or "..", no '/', and printable as it is
 * (UTF-8 without control characters: remote_clean leaves it unchanged). */
int transfer_name_ok(const char *name);

#endif
