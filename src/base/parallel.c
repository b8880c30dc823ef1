/* parallel.c - fork-join loops over a shared atomic job counter (parallel.h).
 * Threads are started per loop and joined at its end: the loops here are few
 * and long (a frame's tiles, a BVH subtree), so a start costs far less than
 * the work, and nested loops (the BVH build forks at several levels) need no
 * work stealing. */
#include "parallel.h"

#include "prism.h"

#include <pthread.h>
#include <stdatomic.h>
#include <unistd.h>

/* The online cores, asked once a process: glibc reads
 * /sys/devices/system/cpu/online at every sysconf call (an open, a read and
 * a close), and the loads and builds ask for each mesh. */
static long online_cores(void)
{
    static atomic_long cores;
    long n = atomic_load_explicit(&cores, memory_order_relaxed);
    if (n == 0) {
        n = sysconf(_SC_NPROCESSORS_ONLN);
        atomic_store_explicit(&cores, n, memory_order_relaxed);
    }
    return n;
}

int parallel_thread_count(int requested)
{
    long n = requested > 0 ? requested : online_cores();
    if (n < 1)
        return 1;
    return n > PARALLEL_MAX_THREADS ? PARALLEL_MAX_THREADS : (int)n;
}

typedef struct {
    parallel_fn fn;
    void *ctx;
    size_t n_jobs;
    atomic_size_t next;
} loop;

typedef struct {
    loop *l;
    int worker;
} loop_thread;

static void run(loop *l, int worker)
{
    for (;;) {
        size_t job = atomic_fetch_add_explicit(&l->next, 1, memory_order_relaxed);
        if (job >= l->n_jobs)
            return;
        l->fn(l->ctx, job, worker);
    }
}

static void *thread_main(void *arg)
{
    loop_thread *t = arg;
    run(t->l, t->worker);
    return NULL;
}

void parallel_for(size_t n_jobs, int n_threads, parallel_fn fn, void *ctx)
{
    if (n_jobs == 0)
        return;
    int n = parallel_thread_count(n_threads);
    if ((size_t)n > n_jobs)
        n = (int)n_jobs;
    loop l = {fn, ctx, n_jobs, 0};
    atomic_init(&l.next, 0);
    pthread_t th[PARALLEL_MAX_THREADS];
    loop_thread lt[PARALLEL_MAX_THREADS];
    int started = 0;
    for (int i = 1; i < n; i++) {
        lt[started] = (loop_thread){&l, started + 1};
        if (pthread_create(&th[started], NULL, thread_main, &lt[started]) != 0)
            break; /* fewer threads still run every job */
        started++;
    }
    run(&l, 0);
    for (int i = 0; i < started; i++)
        pthread_join(th[i], NULL);
}

int prism_thread_count(int requested) { return parallel_thread_count(requested); }

void prism_parallel_for(size_t n_jobs, int n_threads, prism_job_fn fn, void *ctx)
{
    parallel_for(n_jobs, n_threads, fn, ctx);
}
