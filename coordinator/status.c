/* coordinator/status.c: see status.h. */
#include "coordinator/status.h"

#include <stdio.h>
#include <string.h>

#include "base/fileio.h"
#include "coordinator/dispatch.h"

double status_eta_s(double elapsed_s, uint64_t base, uint64_t done, uint64_t total)
{
    if (done >= total)
        return 0.0;
    if (done <= base)
        return -1.0;
    return elapsed_s * (double)(total - done) / (double)(done - base);
}

void status_update(struct farm *F, struct farm_job *J, double now, int final, int stopped)
{
    if (!final && now - J->last_progress < COORD_PROGRESS_MS)
        return;
    J->last_progress = now;
    struct coord_progress p;
    memset(&p, 0, sizeof p);
    p.elapsed_s = (now - J->t0) / 1e3;
    p.tiles_done = jobs_tiles_done(J->jobs);
    p.tiles_total = jobs_tile_count(J->jobs);
    p.tiles_restored = J->rep->tiles_restored;
    /* images a resume found complete count as done: the totals are the job's */
    p.images_done = jobs_images_done(J->jobs) + (uint32_t)J->rep->skipped;
    p.images_total = jobs_image_count(J->jobs) + (uint32_t)J->rep->skipped;
    p.workers = dispatch_alive(F);
    p.rays_per_s = p.elapsed_s > 0 ? (double)J->rays / p.elapsed_s : 0.0;
    p.eta_s = status_eta_s(p.elapsed_s, p.tiles_restored, p.tiles_done, p.tiles_total);
    p.final = final;
    if (J->jo.on_progress)
        J->jo.on_progress(J->jo.progress_ctx, &p);
    if (!J->jo.status_path || (!final && now - J->last_status < COORD_STATUS_MS))
        return;
    J->last_status = now;
    struct fileio_tmp t;
    struct diag d;
    diag_clear(&d);
    if (fileio_tmp_open(&t, J->jo.status_path, &d) != 0)
        return;
    char etas[32] = "null"; /* no rate yet */
    if (p.eta_s >= 0)
        snprintf(etas, sizeof etas, "%.3f", p.eta_s);
    fprintf(t.f,
            "{\"elapsed_s\": %.3f, \"tiles_done\": %llu, \"tiles_total\": %llu, "
            "\"images_done\": %u, \"images_total\": %u, \"workers\": %u, "
            "\"rays_per_s\": %.0f, \"eta_s\": %s, \"finished\": %s, \"stopped\": %s}\n",
            p.elapsed_s, (unsigned long long)p.tiles_done, (unsigned long long)p.tiles_total,
            p.images_done, p.images_total, p.workers, p.rays_per_s, etas,
            final && !stopped ? "true" : "false", final && stopped ? "true" : "false");
    fileio_tmp_commit(&t, &d);
}
