/* test_parallel.c - the thread pool (base/parallel.h): every job runs exactly
 * once for any thread count, worker indices are dense and in range, loops
 * nest, the thread count follows the request, and the public wrappers
 * (prism_parallel_for, prism_thread_count) are the same pool. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <stdatomic.h>
#include <stdlib.h>
#include <unistd.h>

#include "base/parallel.h"
#include "prism.h"

typedef struct {
    atomic_int *runs;     /* per job */
    atomic_int max_worker;
    int n_threads;
} count_ctx;

static void count_job(void *p, size_t job, int worker)
{
    count_ctx *c = p;
    atomic_fetch_add(&c->runs[job], 1);
    int m = atomic_load(&c->max_worker);
    while (worker > m && !atomic_compare_exchange_weak(&c->max_worker, &m, worker))
        ;
}

static void check_loop(size_t n_jobs, int n_threads)
{
    count_ctx c;
    c.runs = calloc(n_jobs ? n_jobs : 1, sizeof *c.runs);
    assert_non_null(c.runs);
    atomic_init(&c.max_worker, -1);
    c.n_threads = n_threads;
    parallel_for(n_jobs, n_threads, count_job, &c);
    for (size_t i = 0; i < n_jobs; i++)
        assert_int_equal(atomic_load(&c.runs[i]), 1);
    int max_worker = atomic_load(&c.max_worker);
    if (n_jobs == 0) {
        assert_int_equal(max_worker, -1);
    } else {
        int limit = parallel_thread_count(n_threads);
        if ((size_t)limit > n_jobs)
            limit = (int)n_jobs;
        assert_true(max_worker >= 0 && max_worker < limit);
    }
    free(c.runs);
}

static void test_every_job_once(void **state)
{
    (void)state;
    const size_t jobs[] = {0, 1, 2, 3, 7, 64, 1000, 10007};
    const int threads[] = {0, 1, 2, 3, 8, 17};
    for (size_t j = 0; j < sizeof jobs / sizeof jobs[0]; j++)
        for (size_t t = 0; t < sizeof threads / sizeof threads[0]; t++)
            check_loop(jobs[j], threads[t]);
}

/* A job of the outer loop runs an inner loop of its own (as the BVH build
 * forks at several levels); each (outer, inner) pair runs once. */
enum { OUTER = 6, INNER = 50 };
static atomic_int nested_runs[OUTER][INNER];

typedef struct {
    size_t outer;
} inner_ctx;

static void inner_job(void *p, size_t job, int worker)
{
    (void)worker;
    inner_ctx *c = p;
    atomic_fetch_add(&nested_runs[c->outer][job], 1);
}

static void outer_job(void *p, size_t job, int worker)
{
    (void)p, (void)worker;
    inner_ctx c = {job};
    parallel_for(INNER, 3, inner_job, &c);
}

static void test_nested(void **state)
{
    (void)state;
    parallel_for(OUTER, 4, outer_job, NULL);
    for (int i = 0; i < OUTER; i++)
        for (int j = 0; j < INNER; j++)
            assert_int_equal(atomic_load(&nested_runs[i][j]), 1);
}

/* Worker ids name threads: two jobs with the same worker never overlap, so
 * per-worker scratch needs no lock. Each job bumps its worker's slot twice
 * with a yield between; a shared slot would be seen mid-update. */
static atomic_int busy[PARALLEL_MAX_THREADS];
static atomic_int overlaps;

static void scratch_job(void *p, size_t job, int worker)
{
    (void)p, (void)job;
    if (atomic_fetch_add(&busy[worker], 1) != 0)
        atomic_fetch_add(&overlaps, 1);
    usleep(100);
    atomic_fetch_sub(&busy[worker], 1);
}

static void test_worker_scratch(void **state)
{
    (void)state;
    parallel_for(400, 4, scratch_job, NULL);
    assert_int_equal(atomic_load(&overlaps), 0);
}

static void test_thread_count(void **state)
{
    (void)state;
    long cores = sysconf(_SC_NPROCESSORS_ONLN);
    assert_int_equal(parallel_thread_count(0), cores > 0 ? (cores > PARALLEL_MAX_THREADS ? PARALLEL_MAX_THREADS : cores) : 1);
    assert_int_equal(parallel_thread_count(-3), parallel_thread_count(0));
    assert_int_equal(parallel_thread_count(1), 1);
    assert_int_equal(parallel_thread_count(5), 5);
    assert_int_equal(parallel_thread_count(100000), PARALLEL_MAX_THREADS);
    assert_int_equal(prism_thread_count(0), parallel_thread_count(0));
    assert_int_equal(prism_thread_count(7), 7);
}

static void test_public_wrapper(void **state)
{
    (void)state;
    atomic_int runs[300];
    for (int i = 0; i < 300; i++)
        atomic_init(&runs[i], 0);
    count_ctx c = {runs, 0, 2};
    atomic_init(&c.max_worker, -1);
    prism_parallel_for(300, 2, count_job, &c);
    for (int i = 0; i < 300; i++)
        assert_int_equal(atomic_load(&runs[i]), 1);
    assert_true(atomic_load(&c.max_worker) <= 1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_every_job_once), cmocka_unit_test(test_nested),
        cmocka_unit_test(test_worker_scratch), cmocka_unit_test(test_thread_count),
        cmocka_unit_test(test_public_wrapper),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
