/* parallel.h - the one way Prism runs work on several threads: a fork-join
 * loop over N jobs handed out from a shared atomic counter, the calling
 * thread working too. The render (tiles), the BVH build (chunks, subtrees),
 * trace-rays (ray batches) and, through prism_parallel_for, the MPI front
 * end's render threads all use it; the thread count comes from here alone. */
#ifndef PRISM_PARALLEL_H
#define PRISM_PARALLEL_H

#include <stddef.h>

#define PARALLEL_MAX_THREADS 256

/* The number of threads to use: requested when > 0 (at most
 * PARALLEL_MAX_THREADS), else the online cores (at least 1). */
int parallel_thread_count(int requested);

/* fn(ctx, job, worker) once for every job < n_jobs, on up to n_threads
 * threads (parallel_thread_count(n_threads), at most n_jobs); returns when all
 * are done. worker (0 = the calling thread) is dense in [0, threads started)
 * and names the thread running the job, for per-thread scratch. A thread that
 * cannot be started leaves its jobs to the others, so every job still runs.
 * Which thread runs which job varies; results that must not depend on the
 * thread count have to be a function of the job alone. Calls may nest. */
typedef void (*parallel_fn)(void *ctx, size_t job, int worker);
void parallel_for(size_t n_jobs, int n_threads, parallel_fn fn, void *ctx);

#endif
