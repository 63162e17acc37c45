/* cmd/video.c: see video.h. */
#include "cmd/video.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include "base/fileio.h"

/* The path of program `name` on PATH into out, or 0 if it is not there. */
static int s_find_program(const char *name, char *out, size_t n)
{
    const char *path = getenv("PATH");
    if (!path || !*path)
        path = "/usr/local/bin:/usr/bin:/bin";
    while (*path) {
        const char *colon = strchr(path, ':');
        size_t len = colon ? (size_t)(colon - path) : strlen(path);
        snprintf(out, n, "%.*s/%s", (int)len, len ? path : ".", name);
        if (access(out, X_OK) == 0)
            return 1;
        path += len + (colon ? 1 : 0);
    }
    return 0;
}

int video_prepare(const char *video, char *ffmpeg, size_t n, struct diag *d)
{
    if (!s_find_program("ffmpeg", ffmpeg, n))
        return diag_set(d, DIAG_EUSAGE, NULL, 0,
                        "--video needs ffmpeg, which is not installed (apt-get install ffmpeg); "
                        "without --video the frames are rendered all the same");
    char vdir[4096];
    fileio_dirname(video, vdir, sizeof vdir);
    return fileio_mkdirs(vdir, d);
}

/* Runs ffmpeg on the numbered frames of `pattern` into tmp; 0 or DIAG_EIO. */
static int s_encode(const char *ffmpeg, const char *pattern, const char *tmp, const char *video,
                    long fps, struct diag *d)
{
    char rate[32];
    snprintf(rate, sizeof rate, "%ld", fps);
    pid_t pid = fork();
    if (pid == 0) {
        execl(ffmpeg, "ffmpeg", "-hide_banner", "-loglevel", "error", "-y", "-framerate", rate,
              "-i", pattern, "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-c:v", "libx264", "-pix_fmt",
              "yuv420p", "-crf", "18", tmp, (char *)NULL);
        _exit(127);
    }
    int st = 0;
    if (pid < 0 || waitpid(pid, &st, 0) < 0 || !WIFEXITED(st) || WEXITSTATUS(st) != 0)
        return diag_set(d, DIAG_EIO, NULL, 0, "ffmpeg could not make %s (exit status %d)", video,
                        WIFEXITED(st) ? WEXITSTATUS(st) : -1);
    return 0;
}

int video_make(const char *ffmpeg, char *const *frames, int n, const char *video, long fps,
               struct diag *d)
{
    if (n == 0)
        return diag_set(d, DIAG_EUSAGE, NULL, 0, "no frames to make %s from", video);
    char dir[] = "/tmp/tessera-video.XXXXXX";
    if (!mkdtemp(dir))
        return diag_set(d, DIAG_EIO, NULL, 0, "cannot create a temporary folder for the video");
    int rc = 0;
    for (int i = 0; i < n && !rc; i++) {
        char link[4096], target[4096];
        snprintf(link, sizeof link, "%s/frame_%06d.png", dir, i);
        if (!realpath(frames[i], target) || symlink(target, link) != 0)
            rc = diag_set(d, DIAG_EIO, NULL, 0, "cannot link frame %s", frames[i]);
    }
    char tmp[4096], pattern[4096];
    snprintf(tmp, sizeof tmp, "%s.tmp.%ld.mp4", video, (long)getpid());
    snprintf(pattern, sizeof pattern, "%s/frame_%%06d.png", dir);
    if (!rc) {
        rc = s_encode(ffmpeg, pattern, tmp, video, fps, d);
        if (!rc && rename(tmp, video) != 0)
            rc = diag_set(d, DIAG_EIO, NULL, 0, "cannot rename the video onto %s", video);
        if (rc)
            unlink(tmp);
    }
    for (int i = 0; i < n; i++) {
        char link[4096];
        snprintf(link, sizeof link, "%s/frame_%06d.png", dir, i);
        unlink(link);
    }
    rmdir(dir);
    return rc;
}
