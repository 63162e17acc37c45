/* coordinator/dispatch.h: who gets which tiles, and when a worker or a lease
 * is given up on.
 *
 * Owns: the lease plan (how many tiles one lease covers, how many a worker
 * may hold, when a lease is overdue: coordinator.h, COORD_SPAN_MS and
 * COORD_LEASE_FACTOR), sending TILEs while a worker's credit and plan allow,
 * and the timers: unproven sessions that never speak, silent workers (their
 * leases overdue, their session kept), forgotten ones, heartbeats, and leases
 * past their deadline (their tiles issued again; the first result wins).
 *
 * Not here: what a worker's messages do (conversation.c), the job table's
 * rules (jobs.c). */
#ifndef TESSERA_COORDINATOR_DISPATCH_H
#define TESSERA_COORDINATOR_DISPATCH_H

#include "coordinator/farm.h"

/* Leases tiles to w while its credit lasts and it holds fewer than the plan says. */
void dispatch_worker(struct farm *F, struct registry_worker *w);
/* The same for every worker (once --min-workers are in). */
void dispatch_all(struct farm *F);
void dispatch_timers(struct farm *F, double now_ms);
/* Workers that have spoken and are not silent. */
uint32_t dispatch_alive(struct farm *F);

#endif
