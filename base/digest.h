/* base/digest.h: a fast 64-bit digest of bytes.
 *
 * Owns: the non-cryptographic checksum the coordinator compares duplicate
 * tiles by and the journal guards its records with: four multiply-xorshift
 * lanes over little-endian 8-byte words, so the multiplies overlap and it
 * runs many times faster than a cryptographic hash such as BLAKE2b, cheap
 * enough for every tile the coordinator takes in. It tells
 * accidents (a torn write, a flipped bit, a differing render) from equal
 * bytes with a 2^-64 chance of missing one; it is no defence against someone
 * who crafts a collision, and nothing that relies on it needs one.
 *
 * The seed chains calls: digest64(b, nb, digest64(a, na, 0)) digests a then b
 * (not the same value as one call over the two, and not meant to be).
 *
 * Not here: content addressing of scenes and blobs (BLAKE2b, proto/). */
#ifndef TESSERA_BASE_DIGEST_H
#define TESSERA_BASE_DIGEST_H

#include <stddef.h>
#include <stdint.h>

uint64_t digest64(const void *p, size_t len, uint64_t seed);

#endif
