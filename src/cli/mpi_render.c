/* mpi_render.c - a frame across MPI ranks: a master-worker tile queue on rank
 * 0 (tiles handed out as ranks ask, spare tiles re-issued to idle ranks at the
 * end, so a slow host cannot hold the frame back), render threads on every
 * rank, heartbeats and timeouts so a dead or vanished rank fails the job fast.
 * Without PRISM_HAVE_MPI only the detection and an install hint. docs/mpi.md. */
#include "mpi_render.h"
#include "mpi_launcher.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifndef PRISM_HAVE_MPI

int mpi_requested(void) { return mpi_launcher_job_size() > 1; }

int mpi_render(const prism_scene *scene, const prism_render_options *opt, const prism_image_write_options *wo,
               const char *out_path, int quiet)
{
    (void)scene, (void)opt, (void)wo, (void)out_path, (void)quiet;
    fprintf(stderr, "prism: started as one of %d MPI processes, but this prism was built without MPI.\n"
                    "prism: install MPI and rebuild, e.g. 'apt-get install libopenmpi-dev openmpi-bin', then\n"
                    "prism: re-run cmake and the build; or split the frame with --region and 'prism merge'.\n",
            mpi_launcher_job_size());
    return 2;
}

int mpi_scene_failed(const char *msg)
{
    fprintf(stderr, "%s\n", msg);
    return 2;
}

#else /* PRISM_HAVE_MPI */

#include <errno.h>
#include <mpi.h>
#include <pthread.h>
#include <stdint.h>
#include <time.h>
#include <unistd.h>

#include "merge.h"

enum {
    TAG_ASSIGN = 1, /* rank 0 -> worker: a tile_msg; id -1 = stop */
    TAG_RESULT = 2, /* worker -> rank 0: a result_head and the tile's pixels */
    TAG_BEAT = 3,   /* either way: "still here" */
    TAG_BYE = 4,    /* worker -> rank 0 after the stop: nothing more will come */
    DEFAULT_TILE = 32,
    MAX_THREADS = 256,
    QUOTA_PER_THREAD = 4, /* tiles a rank holds per render thread */
};
static const double BEAT_SECONDS = 0.5;     /* a rank that sent nothing for this long sends a beat */
static const double DEFAULT_TIMEOUT = 10.0; /* silence after which a peer counts as gone */
static const long POLL_NS = 500000;         /* comm-thread sleep when nothing happened */

typedef struct {
    int32_t id, x0, y0, x1, y1; /* tile index and pixels x0 <= x < x1, y0 <= y < y1 of the frame */
} tile_msg;

typedef struct {
    int32_t id;     /* tile index */
    int32_t status; /* prism_status of the tile's render */
    char msg[240];  /* formatted error when status != PRISM_OK */
} result_head;      /* followed by (x1-x0)*(y1-y0)*3 floats, row-major from the top */

/* What each rank reports once after MPI_Init, gathered on rank 0. */
typedef struct {
    int32_t ok;      /* the scene loaded */
    int32_t threads; /* render threads on that rank */
    char host[64];
    char msg[440];   /* why the scene did not load */
} rank_hello;

static double now_seconds(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}


static double env_double(const char *name, double def)
{
    const char *v = getenv(name);
    char *end;
    double d = v ? strtod(v, &end) : 0;
    return v && end != v && d > 0 ? d : def;
}

/* ---------------------------------------------------------------- engine */

/* The render threads of one rank: they take tiles from `queue`, render each
 * with one library thread (the tiles are the unit of parallelism here) and put
 * the result in `done`. They are the library's thread pool
 * (prism_parallel_for, one job per thread), started from one background
 * thread so that the comm (main) thread, the only one calling MPI, goes on. */
typedef struct {
    tile_msg t;
    prism_image *img;
    prism_status st;
    char msg[240];
} tile_result;

typedef struct {
    const prism_scene *scene;
    prism_render_options opt; /* the frame's options; region/threads/progress replaced per tile */
    pthread_mutex_t lock;
    pthread_cond_t wake;      /* a tile was queued, or stop */
    pthread_cond_t done_cv;   /* a tile was rendered */
    tile_msg *queue;          /* ring of cap */
    int q_head, q_len;
    tile_result *done;        /* ring of cap */
    int d_head, d_len;
    int cap;                  /* queue + done + rendering never exceed it (the rank's quota) */
    int stop;                 /* threads exit when set */
    atomic_int cancel;        /* tile renders in flight stop at their next 32x32 tile */
    pthread_t pool;           /* runs prism_parallel_for over the render threads */
    int n_threads;
} engine;

static void render_thread(void *arg, size_t job, int worker)
{
    (void)job, (void)worker;
    engine *e = arg;
    for (;;) {
        pthread_mutex_lock(&e->lock);
        while (!e->stop && e->q_len == 0)
            pthread_cond_wait(&e->wake, &e->lock);
        if (e->stop) {
            pthread_mutex_unlock(&e->lock);
            return;
        }
        tile_msg t = e->queue[e->q_head];
        e->q_head = (e->q_head + 1) % e->cap, e->q_len--;
        pthread_mutex_unlock(&e->lock);

        prism_render_options o = e->opt;
        o.region[0] = t.x0, o.region[1] = t.y0, o.region[2] = t.x1, o.region[3] = t.y1;
        o.n_threads = 1;
        o.progress = NULL;
        o.progress_user = NULL;
        o.cancel = &e->cancel;
        tile_result r = {t, NULL, PRISM_OK, ""};
        prism_error err = {0};
        r.st = prism_render(e->scene, &o, &r.img, &err);
        if (r.st != PRISM_OK)
            prism_error_format(&err, r.msg, sizeof r.msg);

        pthread_mutex_lock(&e->lock);
        e->done[(e->d_head + e->d_len) % e->cap] = r;
        e->d_len++;
        pthread_cond_signal(&e->done_cv);
        pthread_mutex_unlock(&e->lock);
    }
}

/* A thread the pool cannot start leaves its job to the others, which take it
 * (and return at once) when they stop: every queued tile is still rendered. */
static void *render_pool(void *arg)
{
    engine *e = arg;
    prism_parallel_for((size_t)e->n_threads, e->n_threads, render_thread, e);
    return NULL;
}

static int engine_start(engine *e, const prism_scene *scene, const prism_render_options *opt, int n_threads)
{
    memset(e, 0, sizeof *e);
    e->scene = scene;
    e->opt = *opt;
    e->cap = QUOTA_PER_THREAD * n_threads;
    e->queue = calloc((size_t)e->cap, sizeof *e->queue);
    e->done = calloc((size_t)e->cap, sizeof *e->done);
    if (!e->queue || !e->done) {
        free(e->queue), free(e->done);
        return -1;
    }
    pthread_mutex_init(&e->lock, NULL);
    pthread_cond_init(&e->wake, NULL);
    pthread_condattr_t ca;
    pthread_condattr_init(&ca);
    pthread_condattr_setclock(&ca, CLOCK_MONOTONIC);
    pthread_cond_init(&e->done_cv, &ca);
    pthread_condattr_destroy(&ca);
    e->n_threads = n_threads;
    if (pthread_create(&e->pool, NULL, render_pool, e) != 0) {
        pthread_mutex_destroy(&e->lock);
        pthread_cond_destroy(&e->wake);
        pthread_cond_destroy(&e->done_cv);
        free(e->queue), free(e->done);
        return -1;
    }
    return 0;
}

/* The caller keeps queued + rendering + done within cap. */
static void engine_push(engine *e, tile_msg t)
{
    pthread_mutex_lock(&e->lock);
    e->queue[(e->q_head + e->q_len) % e->cap] = t;
    e->q_len++;
    pthread_cond_signal(&e->wake);
    pthread_mutex_unlock(&e->lock);
}

static int engine_pop_done(engine *e, tile_result *r)
{
    pthread_mutex_lock(&e->lock);
    int got = e->d_len > 0;
    if (got) {
        *r = e->done[e->d_head];
        e->d_head = (e->d_head + 1) % e->cap, e->d_len--;
    }
    pthread_mutex_unlock(&e->lock);
    return got;
}

/* The comm thread's idle wait: until a render thread finishes a tile, or
 * POLL_NS passes (messages cannot wake a condition variable, so MPI is polled
 * that often). Without it local tiles would wait out the whole sleep. */
static void engine_wait(engine *e)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    t.tv_nsec += POLL_NS;
    if (t.tv_nsec >= 1000000000L)
        t.tv_sec++, t.tv_nsec -= 1000000000L;
    pthread_mutex_lock(&e->lock);
    if (e->d_len == 0 && !e->stop)
        pthread_cond_timedwait(&e->done_cv, &e->lock, &t);
    pthread_mutex_unlock(&e->lock);
}

/* Stops and joins the threads, dropping queued tiles and unsent results. */
static void engine_stop(engine *e)
{
    atomic_store(&e->cancel, 1);
    pthread_mutex_lock(&e->lock);
    e->stop = 1;
    pthread_cond_broadcast(&e->wake);
    pthread_mutex_unlock(&e->lock);
    pthread_join(e->pool, NULL);
    tile_result r;
    while (engine_pop_done(e, &r))
        prism_image_free(r.img);
    pthread_mutex_destroy(&e->lock);
    pthread_cond_destroy(&e->wake);
    pthread_cond_destroy(&e->done_cv);
    free(e->queue), free(e->done);
}

static int render_threads(const prism_render_options *opt)
{
    int n = prism_thread_count(opt->n_threads);
    return n > MAX_THREADS ? MAX_THREADS : n;
}

/* ------------------------------------------------------------ failure exits */

static void mpi_err_string(int code, char *buf, size_t size)
{
    char s[MPI_MAX_ERROR_STRING];
    int len = 0;
    if (MPI_Error_string(code, s, &len) != MPI_SUCCESS)
        snprintf(s, sizeof s, "MPI error %d", code);
    snprintf(buf, size, "%s", s);
}

/* Rank 0's failure: say why, make sure no file appears, take the job down.
 * MPI_Abort kills every rank, including hung ones, and makes mpirun exit with
 * `code`. */
static void master_abort(engine *e, int code, const char *why)
{
    fprintf(stderr, "prism: %s\nprism: MPI render failed; no output written\n", why);
    fflush(stderr);
    atomic_store(&e->cancel, 1); /* our threads stop; MPI_Abort need not wait for them */
    MPI_Abort(MPI_COMM_WORLD, code);
    _exit(code); /* MPI_Abort does not return; in case it does */
}

static void worker_abort(int rank, const char *host, int code, const char *why)
{
    fprintf(stderr, "prism: rank %d (%s): %s\n", rank, host, why);
    fflush(stderr);
    MPI_Abort(MPI_COMM_WORLD, code);
    _exit(code);
}

/* --------------------------------------------------------------- master */

typedef struct {
    int state;  /* 0 waiting, 1 handed out, 2 done */
    int copies; /* ranks it was handed to (at most 2: the end-game re-issue) */
    int owner;  /* first rank it went to */
} tile_state;

typedef struct {
    int quota, outstanding; /* tiles a rank may hold; tiles it holds */
    double last_heard;      /* now_seconds() of its last message */
    int tiles_done;         /* tiles it delivered first */
    int bye;                /* it has said TAG_BYE */
    char host[64];
} rank_state;

typedef struct {
    int rx0, ry0, rx1, ry1; /* the region rendered (the frame when no region) */
    int tile, tiles_x, n_tiles;
    int *order;             /* hand-out order: 0..n_tiles-1, shuffled for tests */
    int next;               /* order[next] is the next fresh tile */
    tile_state *tiles;
    rank_state *ranks;
    int n_ranks;
    prism_image *img;       /* region-sized */
    int n_done;
} master;

static tile_msg tile_rect(const master *m, int id)
{
    tile_msg t;
    t.id = id;
    t.x0 = m->rx0 + (id % m->tiles_x) * m->tile;
    t.y0 = m->ry0 + (id / m->tiles_x) * m->tile;
    t.x1 = t.x0 + m->tile < m->rx1 ? t.x0 + m->tile : m->rx1;
    t.y1 = t.y0 + m->tile < m->ry1 ? t.y0 + m->tile : m->ry1;
    return t;
}

/* Next tile for `rank`: a fresh one, or at the end a tile another rank still
 * holds (the earliest handed out), so a slow rank's last tiles are raced. -1: none. */
static int pick_tile(master *m, int rank)
{
    if (m->next < m->n_tiles)
        return m->order[m->next++];
    for (int k = 0; k < m->n_tiles; k++) {
        int id = m->order[k];
        tile_state *s = &m->tiles[id];
        if (s->state == 1 && s->copies == 1 && s->owner != rank)
            return id;
    }
    return -1;
}

/* Fills rank's quota. Rank 0's tiles go to its own engine. */
static void top_up(master *m, engine *e, int rank)
{
    rank_state *r = &m->ranks[rank];
    while (r->outstanding < r->quota) {
        int id = pick_tile(m, rank);
        if (id < 0)
            return;
        tile_state *s = &m->tiles[id];
        if (s->copies++ == 0)
            s->owner = rank;
        s->state = 1;
        r->outstanding++;
        tile_msg t = tile_rect(m, id);
        if (rank == 0) {
            engine_push(e, t);
        } else {
            int rc = MPI_Send(&t, (int)sizeof t, MPI_BYTE, rank, TAG_ASSIGN, MPI_COMM_WORLD);
            if (rc != MPI_SUCCESS) {
                char why[512], s2[256];
                mpi_err_string(rc, s2, sizeof s2);
                snprintf(why, sizeof why, "cannot send work to rank %d (%s): %s", rank, r->host, s2);
                master_abort(e, 1, why);
            }
        }
    }
}

static void accept_tile(master *m, engine *e, int rank, int id, int status, const char *msg, const float *px)
{
    rank_state *r = &m->ranks[rank];
    if (id < 0 || id >= m->n_tiles) {
        char why[256];
        snprintf(why, sizeof why, "rank %d (%s) sent tile %d of %d: ranks disagree about the frame", rank, r->host,
                 id, m->n_tiles);
        master_abort(e, 1, why);
    }
    r->outstanding--;
    tile_state *s = &m->tiles[id];
    if (s->state == 2)
        return; /* the other copy won; same pixels */
    if (status != PRISM_OK) {
        char why[512];
        snprintf(why, sizeof why, "rank %d (%s) failed on tile %d: %s", rank, r->host, id, msg);
        master_abort(e, status == PRISM_ERR_NOMEM || status == PRISM_ERR_IO ? 1 : 2, why);
    }
    tile_msg t = tile_rect(m, id);
    int w = t.x1 - t.x0;
    for (int y = t.y0; y < t.y1; y++)
        memcpy(m->img->pixels + 3 * ((size_t)(y - m->ry0) * m->img->width + (size_t)(t.x0 - m->rx0)),
               px + 3 * (size_t)(y - t.y0) * w, sizeof(float) * 3 * (size_t)w);
    s->state = 2;
    r->tiles_done++;
    m->n_done++;
}

/* Deterministic shuffle of the hand-out order (PRISM_MPI_SHUFFLE_SEED), to
 * show the image does not depend on which tile goes where when. */
static void shuffle(int *v, int n, uint64_t seed)
{
    uint64_t x = seed * 0x9e3779b97f4a7c15u + 1;
    for (int i = n - 1; i > 0; i--) {
        x ^= x << 13, x ^= x >> 7, x ^= x << 17; /* xorshift64 */
        int j = (int)(x % (uint64_t)(i + 1));
        int tmp = v[i];
        v[i] = v[j], v[j] = tmp;
    }
}

static int run_master(const prism_scene *scene, const prism_render_options *opt, const prism_image_write_options *wo,
                      const char *out_path, int quiet, const rank_hello *hello, int n_ranks)
{
    const double timeout = env_double("PRISM_MPI_TIMEOUT", DEFAULT_TIMEOUT);
    const double t_start = now_seconds();
    master m;
    memset(&m, 0, sizeof m);
    m.n_ranks = n_ranks;
    m.rx0 = 0, m.ry0 = 0, m.rx1 = opt->width, m.ry1 = opt->height;
    if (region_is_set(opt)) {
        m.rx0 = opt->region[0], m.ry0 = opt->region[1], m.rx1 = opt->region[2], m.ry1 = opt->region[3];
        if (m.rx0 < 0 || m.ry0 < 0 || m.rx1 > opt->width || m.ry1 > opt->height || m.rx0 >= m.rx1 ||
            m.ry0 >= m.ry1) {
            fprintf(stderr, "prism: region %d,%d,%d,%d is not inside %dx%d\n", m.rx0, m.ry0, m.rx1, m.ry1,
                    opt->width, opt->height);
            return 2;
        }
    }
    m.tile = (int)env_double("PRISM_MPI_TILE", DEFAULT_TILE);
    m.tiles_x = (m.rx1 - m.rx0 + m.tile - 1) / m.tile;
    m.n_tiles = m.tiles_x * ((m.ry1 - m.ry0 + m.tile - 1) / m.tile);
    m.order = malloc(sizeof(int) * (size_t)m.n_tiles);
    m.tiles = calloc((size_t)m.n_tiles, sizeof *m.tiles);
    m.ranks = calloc((size_t)n_ranks, sizeof *m.ranks);
    m.img = prism_image_create(m.rx1 - m.rx0, m.ry1 - m.ry0);
    size_t max_px = (size_t)m.tile * m.tile * 3;
    size_t buf_size = sizeof(result_head) + max_px * sizeof(float);
    unsigned char *buf = malloc(buf_size);
    engine e;
    int started = -1;
    if (m.order && m.tiles && m.ranks && m.img && buf)
        started = engine_start(&e, scene, opt, hello[0].threads);
    if (started != 0) {
        fprintf(stderr, "prism: out of memory or threads for the MPI render\n");
        MPI_Abort(MPI_COMM_WORLD, 1);
        return 1;
    }
    for (int i = 0; i < m.n_tiles; i++)
        m.order[i] = i;
    const char *seed = getenv("PRISM_MPI_SHUFFLE_SEED");
    if (seed && *seed)
        shuffle(m.order, m.n_tiles, strtoull(seed, NULL, 10));
    for (int r = 0; r < n_ranks; r++) {
        /* tiles per thread beyond the one rendering wait in the rank, so no
         * thread idles on the network even for tiny tiles; the end-game
         * re-issue keeps a slow rank's backlog from holding the frame */
        m.ranks[r].quota = QUOTA_PER_THREAD * hello[r].threads;
        if (r == 0)
            m.ranks[r].quota = e.cap;
        m.ranks[r].last_heard = t_start;
        snprintf(m.ranks[r].host, sizeof m.ranks[r].host, "%s", hello[r].host);
    }
    for (int r = 0; r < n_ranks; r++)
        top_up(&m, &e, r);

    MPI_Request req;
    MPI_Status status;
    int rc = MPI_Irecv(buf, (int)buf_size, MPI_BYTE, MPI_ANY_SOURCE, MPI_ANY_TAG, MPI_COMM_WORLD, &req);
    double last_beat = t_start;
    int last_progress = -1, stop_sent = 0, byes = 0;
    char why[600], s[256];
    /* Until every tile is in; then stop the ranks and wait for each one's
     * goodbye, so no message (a re-issued copy's result) is left unmatched. */
    while (m.n_done < m.n_tiles || byes < n_ranks - 1) {
        int busy = 0;
        for (;;) {
            int flag = 0;
            if (rc == MPI_SUCCESS)
                rc = MPI_Test(&req, &flag, &status);
            if (rc != MPI_SUCCESS) {
                mpi_err_string(rc, s, sizeof s);
                snprintf(why, sizeof why, "lost contact with the other ranks: %s", s);
                master_abort(&e, 1, why);
            }
            if (!flag)
                break;
            busy = 1;
            int src = status.MPI_SOURCE;
            m.ranks[src].last_heard = now_seconds();
            if (status.MPI_TAG == TAG_RESULT) {
                result_head h;
                memcpy(&h, buf, sizeof h);
                h.msg[sizeof h.msg - 1] = 0;
                accept_tile(&m, &e, src, h.id, h.status, h.msg, (const float *)(buf + sizeof h));
                top_up(&m, &e, src);
            } else if (status.MPI_TAG == TAG_BYE && !m.ranks[src].bye) {
                m.ranks[src].bye = 1;
                byes++;
            }
            rc = MPI_Irecv(buf, (int)buf_size, MPI_BYTE, MPI_ANY_SOURCE, MPI_ANY_TAG, MPI_COMM_WORLD, &req);
        }
        tile_result r;
        while (engine_pop_done(&e, &r)) {
            busy = 1;
            accept_tile(&m, &e, 0, r.t.id, r.st, r.msg, r.img ? r.img->pixels : NULL);
            prism_image_free(r.img);
            top_up(&m, &e, 0);
        }
        if (opt->progress && m.n_done != last_progress) {
            last_progress = m.n_done;
            opt->progress(opt->progress_user, m.n_done, m.n_tiles);
        }
        if (opt->cancel && atomic_load(opt->cancel)) {
            /* The job is being torn down already (or will be when we exit
             * without MPI_Finalize): no MPI_Abort, whose banner adds nothing. */
            fprintf(stderr, "prism: stopped by a signal (Ctrl-C, or mpirun ending the job because a rank "
                            "failed); no output written\n");
            fflush(stderr);
            _exit(130);
        }
        if (m.n_done == m.n_tiles && !stop_sent) {
            /* every tile is in: stop the ranks, dropping re-issued copies */
            stop_sent = 1;
            atomic_store(&e.cancel, 1);
            tile_msg stop = {-1, 0, 0, 0, 0};
            for (int k = 1; k < n_ranks; k++) {
                MPI_Send(&stop, (int)sizeof stop, MPI_BYTE, k, TAG_ASSIGN, MPI_COMM_WORLD);
                m.ranks[k].last_heard = now_seconds();
            }
        }
        double t = now_seconds();
        for (int k = 1; k < n_ranks; k++)
            if ((m.ranks[k].outstanding > 0 || (stop_sent && !m.ranks[k].bye)) &&
                t - m.ranks[k].last_heard > timeout) {
                snprintf(why, sizeof why,
                         "rank %d (%s) has sent nothing for %.0f s while holding %d tile(s): its process or host "
                         "is gone or hung (PRISM_MPI_TIMEOUT=%g)",
                         k, m.ranks[k].host, t - m.ranks[k].last_heard, m.ranks[k].outstanding, timeout);
                master_abort(&e, 1, why);
            }
        if (!stop_sent && t - last_beat > BEAT_SECONDS) {
            last_beat = t;
            int32_t beat = 0;
            for (int k = 1; k < n_ranks; k++)
                MPI_Send(&beat, 1, MPI_INT32_T, k, TAG_BEAT, MPI_COMM_WORLD);
        }
        if (!busy)
            engine_wait(&e);
    }
    MPI_Cancel(&req);
    MPI_Wait(&req, MPI_STATUS_IGNORE);
    engine_stop(&e);
    prism_error err = {0};
    prism_status st = region_write(m.img, opt, wo, out_path, &err);
    int code = 0;
    if (st != PRISM_OK) {
        char msg[1200];
        prism_error_format(&err, msg, sizeof msg);
        fprintf(stderr, "prism: %s\n", msg);
        code = st == PRISM_ERR_IO || st == PRISM_ERR_NOMEM ? 1 : 2;
    } else if (!quiet) {
        fprintf(stderr, "prism: %d tiles of %dx%d on %d rank(s) in %.2f s:", m.n_tiles, m.tile, m.tile, n_ranks,
                now_seconds() - t_start);
        for (int k = 0; k < n_ranks; k++)
            fprintf(stderr, " %d@%s", m.ranks[k].tiles_done, m.ranks[k].host);
        fputc('\n', stderr);
    }
    prism_image_free(m.img);
    free(m.order), free(m.tiles), free(m.ranks), free(buf);
    return code;
}

/* --------------------------------------------------------------- worker */

static int run_worker(const prism_scene *scene, const prism_render_options *opt, int rank, const char *host,
                      int n_threads)
{
    const double timeout = env_double("PRISM_MPI_TIMEOUT", DEFAULT_TIMEOUT);
    engine e;
    int tile = (int)env_double("PRISM_MPI_TILE", DEFAULT_TILE);
    size_t max_px = (size_t)tile * tile * 3;
    size_t buf_size = sizeof(result_head) + max_px * sizeof(float);
    unsigned char *buf = malloc(buf_size);
    if (!buf || engine_start(&e, scene, opt, n_threads) != 0)
        worker_abort(rank, host, 1, "out of memory or threads");
    tile_msg in;
    MPI_Request rreq, sreq = MPI_REQUEST_NULL;
    MPI_Status status;
    char why[512], s[256];
    int rc = MPI_Irecv(&in, (int)sizeof in, MPI_BYTE, 0, MPI_ANY_TAG, MPI_COMM_WORLD, &rreq);
    double last_heard = now_seconds(), last_sent = last_heard;
    int stopped = 0;
    double stop_time = 0;
    /* After the stop, only the result already in flight is finished. */
    while (!stopped || sreq != MPI_REQUEST_NULL) {
        int busy = 0, flag = 0;
        if (!stopped && rc == MPI_SUCCESS)
            rc = MPI_Test(&rreq, &flag, &status);
        if (rc != MPI_SUCCESS) {
            mpi_err_string(rc, s, sizeof s);
            snprintf(why, sizeof why, "lost contact with rank 0: %s", s);
            worker_abort(rank, host, 1, why);
        }
        if (flag) {
            busy = 1;
            last_heard = now_seconds();
            if (status.MPI_TAG == TAG_ASSIGN) {
                if (in.id < 0) {
                    stopped = 1;
                    stop_time = last_heard;
                    atomic_store(&e.cancel, 1); /* re-issued copies still rendering are not needed */
                } else if ((in.x1 - in.x0) * (in.y1 - in.y0) * 3 > (int)max_px) {
                    worker_abort(rank, host, 2, "rank 0 sent a tile larger than agreed (PRISM_MPI_TILE differs?)");
                } else {
                    engine_push(&e, in);
                }
            }
            if (!stopped)
                rc = MPI_Irecv(&in, (int)sizeof in, MPI_BYTE, 0, MPI_ANY_TAG, MPI_COMM_WORLD, &rreq);
        }
        /* One result in flight at a time: buf is reused. */
        if (sreq != MPI_REQUEST_NULL && rc == MPI_SUCCESS) {
            int sflag = 0;
            rc = MPI_Test(&sreq, &sflag, MPI_STATUS_IGNORE);
        }
        tile_result r;
        if (!stopped && sreq == MPI_REQUEST_NULL && rc == MPI_SUCCESS && engine_pop_done(&e, &r)) {
            busy = 1;
            result_head h = {r.t.id, r.st, ""};
            snprintf(h.msg, sizeof h.msg, "%s", r.msg);
            memcpy(buf, &h, sizeof h);
            size_t n = 0;
            if (r.img) {
                n = (size_t)r.img->width * r.img->height * 3;
                memcpy(buf + sizeof h, r.img->pixels, n * sizeof(float));
            }
            prism_image_free(r.img);
            rc = MPI_Isend(buf, (int)(sizeof h + n * sizeof(float)), MPI_BYTE, 0, TAG_RESULT, MPI_COMM_WORLD,
                           &sreq);
            last_sent = now_seconds();
        }
        double t = now_seconds();
        if (!stopped && sreq == MPI_REQUEST_NULL && t - last_sent > BEAT_SECONDS && rc == MPI_SUCCESS) {
            int32_t beat = 0;
            rc = MPI_Send(&beat, 1, MPI_INT32_T, 0, TAG_BEAT, MPI_COMM_WORLD);
            last_sent = t;
        }
        if (opt->cancel && atomic_load(opt->cancel))
            _exit(130); /* as on rank 0; rank 0 speaks for the job */
        if (t - (stopped ? stop_time : last_heard) > timeout) {
            snprintf(why, sizeof why, "rank 0 has sent nothing for %.0f s: its process or host is gone or hung",
                     t - last_heard);
            worker_abort(rank, host, 1, why);
        }
        if (!busy)
            engine_wait(&e);
    }
    int32_t bye = 0;
    rc = MPI_Send(&bye, 1, MPI_INT32_T, 0, TAG_BYE, MPI_COMM_WORLD);
    engine_stop(&e);
    free(buf);
    return 0;
}

/* ---------------------------------------------------------------- entry */

static int join_job(int *rank, int *size)
{
    int provided = 0;
    if (MPI_Init_thread(NULL, NULL, MPI_THREAD_FUNNELED, &provided) != MPI_SUCCESS) {
        fprintf(stderr, "prism: MPI_Init failed\n");
        return -1;
    }
    /* Failures come back as error codes, so rank 0 can say what happened. */
    MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_RETURN);
    MPI_Comm_rank(MPI_COMM_WORLD, rank);
    MPI_Comm_size(MPI_COMM_WORLD, size);
    if (provided < MPI_THREAD_FUNNELED) {
        fprintf(stderr, "prism: this MPI cannot be used from a threaded program (thread level %d)\n", provided);
        MPI_Abort(MPI_COMM_WORLD, 1);
    }
    return 0;
}

/* Everyone reports (scene loaded?, threads, host) to rank 0, which answers go
 * or stop. Returns 1 to go. */
static int hello_round(int rank, int size, const rank_hello *mine, rank_hello *all)
{
    MPI_Gather(mine, (int)sizeof *mine, MPI_BYTE, all, (int)sizeof *mine, MPI_BYTE, 0, MPI_COMM_WORLD);
    int go = 1;
    if (rank == 0) {
        int bad = 0;
        for (int r = 0; r < size; r++)
            if (!all[r].ok) {
                all[r].msg[sizeof all[r].msg - 1] = 0;
                fprintf(stderr, "prism: rank %d (%s): %s\n", r, all[r].host, all[r].msg);
                bad++;
            }
        if (bad) {
            fprintf(stderr,
                    "prism: %d of %d rank(s) could not load the scene; every host must be able to read the scene "
                    "file (and its textures, meshes, cube map) at the same path. No output written.\n",
                    bad, size);
            go = 0;
        }
    }
    MPI_Bcast(&go, 1, MPI_INT, 0, MPI_COMM_WORLD);
    return go;
}

static void fill_hello(rank_hello *h, int ok, int threads, const char *msg)
{
    memset(h, 0, sizeof *h);
    h->ok = ok;
    h->threads = threads;
    if (gethostname(h->host, sizeof h->host - 1) != 0)
        snprintf(h->host, sizeof h->host, "?");
    snprintf(h->msg, sizeof h->msg, "%s", msg ? msg : "");
}

int mpi_requested(void) { return mpi_launcher_job_size() >= 1; }

int mpi_render(const prism_scene *scene, const prism_render_options *opt, const prism_image_write_options *wo,
               const char *out_path, int quiet)
{
    int rank = 0, size = 1;
    if (join_job(&rank, &size) != 0)
        return 1;
    rank_hello mine, *all = NULL;
    fill_hello(&mine, 1, render_threads(opt), NULL);
    if (rank == 0 && !(all = calloc((size_t)size, sizeof *all))) {
        fprintf(stderr, "prism: out of memory\n");
        MPI_Abort(MPI_COMM_WORLD, 1);
    }
    int code;
    if (!hello_round(rank, size, &mine, all))
        code = 2;
    else if (rank == 0)
        code = run_master(scene, opt, wo, out_path, quiet, all, size);
    else
        code = run_worker(scene, opt, rank, mine.host, mine.threads);
    free(all);
    MPI_Finalize();
    return code;
}

int mpi_scene_failed(const char *msg)
{
    int rank = 0, size = 1;
    if (join_job(&rank, &size) != 0) {
        fprintf(stderr, "%s\n", msg);
        return 2;
    }
    rank_hello mine, *all = NULL;
    fill_hello(&mine, 0, 0, msg);
    if (rank == 0 && !(all = calloc((size_t)size, sizeof *all))) {
        fprintf(stderr, "%s\n", msg);
        MPI_Abort(MPI_COMM_WORLD, 2);
    }
    hello_round(rank, size, &mine, all);
    free(all);
    MPI_Finalize();
    return 2;
}

#endif /* PRISM_HAVE_MPI */
