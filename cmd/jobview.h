/* cmd/jobview.h: what a service says about its jobs and workers, for people
 * and for scripts.
 *
 * Owns: the words for states (queued, running, paused, done, failed,
 * cancelled; idle, busy, silent; pending, written, failed), times (ISO 8601
 * UTC; durations such as 4.2s, 3m05s, 2h07m), and the views of the records a
 * service sends (proto/msg.h): a table of jobs and one of workers for people
 * (columns as wide as their widest cell, names cut at JOBVIEW_MAX_CELL
 * characters), one job as "key: value" lines, its state in one line, and
 * JSON for scripts (jansson). Every string from the network is shown through
 * remote_clean: control characters and bytes that are not UTF-8 become '?'.
 *
 * Not here: asking for the records (jobs.c). */
#ifndef TESSERA_CMD_JOBVIEW_H
#define TESSERA_CMD_JOBVIEW_H

#include <jansson.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "proto/msg.h"

/* Longest name or owner in a table, in characters (the rest is cut to
 * "..."): 40 keeps a row of a job table within 100 columns. `tessera job ID`
 * and --json show them whole. */
#define JOBVIEW_MAX_CELL 40

const char *jobview_job_state(int state);    /* "queued" ... "cancelled", "unknown" */
const char *jobview_worker_state(int state); /* "idle", "busy", "silent", "unknown" */
const char *jobview_image_state(int state);  /* "pending", "written", "failed", "unknown" */
/* 1 for done, failed and cancelled: the job will not change any more. */
int jobview_finished(int state);

/* Unix time in microseconds as "2025-03-01T12:00:05Z" ("-" when out of range). */
void jobview_time(uint64_t us, char *out, size_t n);
/* Seconds as "4.2s", "3m05s" or "2h07m". */
void jobview_duration(double s, char *out, size_t n);

/* ID NAME OWNER STATE PRIORITY IMAGES ETA: a header and a row per job. */
void jobview_jobs_table(FILE *f, const struct msg_job *jobs, uint32_t n);
/* NAME THREADS STATE JOB TILES/S LAST-HEARD. */
void jobview_workers_table(FILE *f, const struct msg_worker *w, uint32_t n);
/* The job as "key: value" lines, then a line per image ("image NAME: state"). */
void jobview_job_lines(FILE *f, const struct msg_job *j, const struct msg_image *images,
                       uint32_t n);
/* "job 12 anim: paused (priority 5, 3/10 images)". */
void jobview_state_line(FILE *f, const struct msg_job *j);

/* New JSON objects (the caller owns them): a job's fields as --json shows
 * them (eta_s null when there is none), a worker's, an image's. */
json_t *jobview_job_json(const struct msg_job *j);
json_t *jobview_worker_json(const struct msg_worker *w);
json_t *jobview_image_json(const struct msg_image *im);
/* Writes v, indented, and a newline; takes the reference. 0 or -1. */
int jobview_print_json(FILE *f, json_t *v);

#endif
