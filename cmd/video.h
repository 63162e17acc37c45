/* cmd/video.h: a job's frames as one video file (--video of render, coordinator
 * and submit --wait).
 *
 * Owns: finding ffmpeg on PATH, making the video's folder before any frame is
 * rendered (so a bad --video path is said at once, not after the frames), and
 * the assembly: the frames, in the order given, linked under numbered names in
 * a temporary folder (whatever their own names), encoded with H.264 (yuv420p,
 * sides padded to even), written to a temporary name and renamed when ffmpeg
 * succeeded.
 *
 * Not here: which frames a job made (coordinator/, submit.c). */
#ifndef TESSERA_CMD_VIDEO_H
#define TESSERA_CMD_VIDEO_H

#include <stddef.h>

#include "base/diag.h"

/* Finds ffmpeg (its path into ffmpeg, n bytes) and makes the folder of
 * `video`. 0, or DIAG_EUSAGE (no ffmpeg) or the folder's error in *d. */
int video_prepare(const char *video, char *ffmpeg, size_t n, struct diag *d);

/* Encodes the n frames (PNG paths, in order) into `video` at fps frames a
 * second. 0, or DIAG_EUSAGE (no frames) or DIAG_EIO in *d. */
int video_make(const char *ffmpeg, char *const *frames, int n, const char *video, long fps,
               struct diag *d);

#endif
