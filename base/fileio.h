/* base/fileio.h: whole-file reads and crash-safe writes.
 *
 * Owns: reading a file into one heap buffer (with a size cap, so a hostile path
 * like /dev/zero cannot exhaust memory), and the temporary-name-then-rename
 * protocol by which every output file appears: a reader never sees a
 * half-written file under its final name.
 *
 * Not here: file formats (ply.c, image_png.c), path policy (scene_file.c). */
#ifndef TESSERA_BASE_FILEIO_H
#define TESSERA_BASE_FILEIO_H

#include <stddef.h>
#include <stdio.h>

#include "base/diag.h"

/* Largest file fileio_read_all accepts by default (4 GiB). */
#define FILEIO_MAX_READ ((size_t)4 << 30)

struct stat;

/* Opens `path` for reading if it is a regular file: a FIFO, a device, a
 * socket or a directory is refused (DIAG_EINPUT, "PATH is a FIFO, not a regular
 * file") without waiting for a writer or reading a byte. Returns the
 * descriptor (the caller closes it) with *st filled, or a negative DIAG code.
 * A missing file is DIAG_ENOENT; other failures to open (permissions, a
 * symbolic link loop) DIAG_EINPUT, and the system's own trouble (EIO, no
 * descriptors left) DIAG_EIO. */
int fileio_open_regular(const char *path, struct stat *st, struct diag *d);

/* Reads all of `path` into a new buffer (NUL-terminated one past *len, so text
 * parsers may rely on a terminator). Caller frees *buf. A missing file gives
 * DIAG_ENOENT "cannot open PATH: No such file or directory"; anything but a
 * regular file is refused as fileio_open_regular says, and a file larger
 * than `max_bytes` gives DIAG_ELIMIT. */
int fileio_read_all(const char *path, size_t max_bytes, char **buf, size_t *len, struct diag *d);

/* An output file being written under a temporary name beside its final one. */
struct fileio_tmp {
    FILE *f;
    char tmp_path[4096];
    char final_path[4096];
};

/* Opens "<dir of final>/.<base of final>.tmp.<pid>.<n>" for writing. Refuses
 * a final path that exists and is not a regular file (a device, a FIFO, a
 * directory), which the rename would otherwise replace. */
int fileio_tmp_open(struct fileio_tmp *t, const char *final_path, struct diag *d);
/* Flushes, fsyncs and renames onto the final name. On any failure the temporary
 * is removed and the final name is untouched. */
int fileio_tmp_commit(struct fileio_tmp *t, struct diag *d);
/* Closes and removes the temporary (after an error while writing). */
void fileio_tmp_abort(struct fileio_tmp *t);
/* Removes the temporaries of `final_path` that a process no longer running
 * left behind (killed while writing). Returns how many. */
int fileio_remove_stale_tmp(const char *final_path);
/* The same for the files "<dir>/<prefix><pid>[.<anything>]". */
int fileio_remove_stale(const char *dir, const char *prefix);
/* Removes every entry of `dir` that unlink removes (files, not folders); a
 * missing folder has none. */
void fileio_remove_files(const char *dir);

/* Directory part of `path` ("." when it has none) into out. */
void fileio_dirname(const char *path, char *out, size_t n);
/* Creates `dir` and its parents if missing (mode 0777 & umask). */
int fileio_mkdirs(const char *dir, struct diag *d);

#endif
