/* mesh_build_ahead.c - see mesh_build_ahead.h. One builder thread a scene,
 * started by the first mesh the parser finishes: while the main thread reads
 * the next mesh's text, the other core builds the trees of those already
 * finished. Each tree is mesh_bvh_build's with scene_prepare's options, so
 * the same tree as a build after the parse; only the time it is made moves. */
#include "mesh_build_ahead.h"

#include <pthread.h>
#include <stdbool.h>
#include <stdlib.h>

#include "../accel/mesh_bvh.h"
#include "../base/parallel.h"

struct mesh_build_ahead {
    pthread_t thread;
    pthread_mutex_t lock;
    pthread_cond_t wake;
    mesh **queue; /* meshes waiting, in the order they were finished */
    size_t head, n, cap;
    bool closed;
};

prism_status mesh_build_ahead_tree(mesh *m)
{
    prism_status st = PRISM_OK;
    mesh_bvh_options opt = {.spatial_splits = 0};
    m->bvh = mesh_bvh_build(m->positions, m->n_vertices, m->indices, m->n_triangles, &opt, &st);
    return m->bvh ? PRISM_OK : st ? st : PRISM_ERR_NOMEM;
}

static void *builder_main(void *arg)
{
    mesh_build_ahead *b = arg;
    pthread_mutex_lock(&b->lock);
    for (;;) {
        while (b->head == b->n && !b->closed)
            pthread_cond_wait(&b->wake, &b->lock);
        if (b->head == b->n)
            break;
        mesh *m = b->queue[b->head++];
        pthread_mutex_unlock(&b->lock);
        mesh_build_ahead_tree(m); /* a failure leaves m->bvh NULL: scene_prepare builds again and reports it */
        pthread_mutex_lock(&b->lock);
    }
    pthread_mutex_unlock(&b->lock);
    return NULL;
}

static mesh_build_ahead *builder_start(void)
{
    mesh_build_ahead *b = calloc(1, sizeof *b);
    if (!b)
        return NULL;
    if (pthread_mutex_init(&b->lock, NULL) != 0) {
        free(b);
        return NULL;
    }
    if (pthread_cond_init(&b->wake, NULL) != 0) {
        pthread_mutex_destroy(&b->lock);
        free(b);
        return NULL;
    }
    if (pthread_create(&b->thread, NULL, builder_main, b) != 0) {
        pthread_cond_destroy(&b->wake);
        pthread_mutex_destroy(&b->lock);
        free(b);
        return NULL;
    }
    return b;
}

void mesh_build_ahead_add(mesh_build_ahead **bp, mesh *m)
{
    if (!*bp) {
        /* One core: nothing to overlap with; scene_prepare builds as before. */
        if (parallel_thread_count(0) < 2 || !(*bp = builder_start()))
            return;
    }
    mesh_build_ahead *b = *bp;
    pthread_mutex_lock(&b->lock);
    if (b->n == b->cap) {
        size_t cap = b->cap ? 2 * b->cap : 16;
        mesh **q = realloc(b->queue, cap * sizeof *q);
        if (!q) { /* left to scene_prepare */
            pthread_mutex_unlock(&b->lock);
            return;
        }
        b->queue = q;
        b->cap = cap;
    }
    b->queue[b->n++] = m;
    pthread_cond_signal(&b->wake);
    pthread_mutex_unlock(&b->lock);
}

void mesh_build_ahead_finish(mesh_build_ahead **bp)
{
    mesh_build_ahead *b = *bp;
    if (!b)
        return;
    pthread_mutex_lock(&b->lock);
    b->closed = true;
    pthread_cond_signal(&b->wake);
    pthread_mutex_unlock(&b->lock);
    pthread_join(b->thread, NULL);
    pthread_cond_destroy(&b->wake);
    pthread_mutex_destroy(&b->lock);
    free(b->queue);
    free(b);
    *bp = NULL;
}
