/* mesh_bvh_build.c - builds the 4- or 8-wide triangle BVH: binned SAH (Wald
 * 2007, "On fast construction of SAH-based BVHs") with optional spatial splits
 * (Stich, Friedrich, Dietrich 2009, "Spatial splits in BVHs"). Each node is
 * grown Embree-style by splitting its largest child until it is full; nodes
 * and leaf blocks are written in place. Near the top, threads of the pool
 * (base/parallel.h) take a node's subtrees as jobs, and the root node's
 * splits are binned and partitioned on all of them. This file: the
 * recursion, leaves, references and entry points; the split search is in
 * mesh_bvh_binning.c and mesh_bvh_spatial.c, partitioning in
 * mesh_bvh_partition.c, the memory in base/big_malloc.c. Traversal is in
 * mesh_bvh_traverse*.c. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>

#include "../base/big_malloc.h"
#include "../base/parallel.h"
#include "mesh_bvh_build_private.h"

typedef struct {
    chunk_fn fn;
    void *ctx;
    int n_chunks;
} chunk_loop;

static void chunk_job(void *p, size_t chunk, int worker)
{
    (void)worker;
    chunk_loop *l = p;
    l->fn(l->ctx, (int)chunk, l->n_chunks);
}

void run_chunks(chunk_fn fn, void *ctx, int n)
{
    chunk_loop l = {fn, ctx, n};
    parallel_for((size_t)n, n, chunk_job, &l);
}

/* Nodes and blocks are handed to each thread in chunks, so that a subtree
 * one thread builds lies together in memory in depth-first order, as a
 * one-thread build lays it out; taken one at a time from a shared counter,
 * two threads' nodes interleave and the dragon traces 5-8% slower. A chunk's
 * unused tail stays untouched (virtual) memory, never referenced. */
#define NODE_CHUNK 64
#define BLOCK_CHUNK 256

static size_t take(atomic_size_t *counter, size_t *next, size_t *end, size_t n, size_t chunk)
{
    if (*end - *next < n) {
        size_t grab = chunk > n ? chunk : n;
        *next = atomic_fetch_add(counter, grab);
        *end = *next + grab;
    }
    size_t first = *next;
    *next += n;
    return first;
}

/* The first block of a leaf of nb blocks. A block is 160 bytes, so a leaf
 * at an even block index starts on a cache line and a two-block leaf spans
 * 5 lines, at an odd one 6: leaves of two or more blocks start at even
 * indices (chunks start at even ones), and the odd block skipped to get
 * there is kept for the task's next one-block leaf: fewer cache misses a
 * ray (bench/README.md, "The tree (issue 18, session 7)"); the tree and its
 * answers are the same. */
static size_t take_blocks(bctx *c, task_stats *ts, size_t nb)
{
    if (nb == 1 && ts->spare_block) {
        size_t first = ts->spare_block - 1;
        ts->spare_block = 0;
        return first;
    }
    if (nb >= 2 && (ts->block_next & 1) && ts->block_next < ts->block_end) {
        size_t odd = take(&c->n_blocks, &ts->block_next, &ts->block_end, 1, BLOCK_CHUNK);
        if (!ts->spare_block)
            ts->spare_block = odd + 1;
    }
    return take(&c->n_blocks, &ts->block_next, &ts->block_end, nb, BLOCK_CHUNK);
}

static uint32_t make_leaf(bctx *c, task_stats *ts, const bset *s, int depth)
{
    size_t nb = (s->n + 3) / 4;
    size_t first = take_blocks(c, ts, nb);
    if (first + nb > c->cap_blocks || first + nb > MBVH_MAX_BLOCKS) {
        atomic_store(&c->failed, 1);
        return MBVH_EMPTY;
    }
    atomic_fetch_add_explicit(&c->n_refs, s->n, memory_order_relaxed);
    for (size_t k = 0; k < nb; k++) {
        mbvh_tri4 *blk = &c->blocks[first + k];
        for (int lane = 0; lane < MBVH_WIDTH; lane++) {
            size_t i = 4 * k + (size_t)lane;
            if (i < s->n) {
                uint32_t id = s->r[i].id;
                const uint32_t *ix = c->idx + 3 * (size_t)id;
                for (int v = 0; v < 3; v++) {
                    const float *p = c->pos + 3 * (size_t)ix[v];
                    blk->v[v][0][lane] = p[0];
                    blk->v[v][1][lane] = p[1];
                    blk->v[v][2][lane] = p[2];
                }
                blk->prim[lane] = id;
            } else {
                for (int v = 0; v < 3; v++)
                    for (int a = 0; a < 3; a++)
                        blk->v[v][a][lane] = NAN;
                blk->prim[lane] = 0xffffffffu;
            }
        }
    }
    ts->n_leaves++;
    ts->sah += BLOCK_COST * box_area(&s->b) * (double)nb;
    if (depth > ts->max_depth)
        ts->max_depth = depth;
    return MBVH_LEAF_BIT | ((uint32_t)(nb - 1) << MBVH_BLOCK_SHIFT) | (uint32_t)first;
}

static uint32_t build_node(bctx *c, int task, bset *s, int depth, int n_threads);

/* Below this many triangles the build's arrays stay on 4 KiB pages. Huge
 * pages pay for big trees (fewer faults while building, fewer TLB misses
 * while tracing), but a small tree touches a few KiB of each array and the
 * first touch of a huge page zeroes all 2 MiB of it: polymesh/turtle, 60
 * meshes of a few dozen triangles, spent 85% of its 33 ms of loading in the
 * kernel's clear_page (perf), 180 MB zeroed for trees of a few KiB. */
#define HUGE_PAGE_MIN_TRIANGLES 65536

static void *build_map(size_t bytes, size_t n_triangles)
{
    void *p = big_map(bytes);
#ifdef MADV_NOHUGEPAGE
    if (p && n_triangles < HUGE_PAGE_MIN_TRIANGLES)
        madvise(p, bytes, MADV_NOHUGEPAGE); /* advice only, as big_map's */
#endif
    return p;
}

/* The references are scratch, freed when the tree is built: a small tree's
 * come from malloc, so a scene of many small meshes reuses one block (and,
 * in the prism command, the heap's huge pages) instead of faulting in a
 * fresh mapping for each mesh. 64-byte aligned, as the vector loads want. */
static bref *refs_alloc(size_t bytes, size_t n_triangles)
{
    if (n_triangles >= HUGE_PAGE_MIN_TRIANGLES)
        return build_map(bytes, n_triangles);
    void *p = NULL;
    return posix_memalign(&p, 64, bytes) == 0 ? p : NULL;
}

static void refs_free(bref *refs, size_t bytes, size_t n_triangles)
{
    if (n_triangles >= HUGE_PAGE_MIN_TRIANGLES)
        big_map_free(refs, bytes);
    else
        free(refs);
}

/* A node's inner children as jobs for a few threads: each thread takes the
 * next job, the largest first (longest-processing-time order), so a thread
 * that finishes early takes more. Handing each of two threads a fixed half of
 * the references instead left one of them waiting: on the dragon 147 against
 * 237 ms in one build, and the halves' work differs by more than their
 * reference counts. */
typedef struct {
    bctx *c;
    bset *sets;
    uint32_t *out;
    int order[MBVH_WIDTH8]; /* children to build, most references first */
    int threads[MBVH_WIDTH8]; /* threads each may use in turn */
    int task[MBVH_WIDTH8];    /* the build task of each worker of the loop */
    int n_jobs;
    int depth;
} job_queue;

/* One child subtree: a job of the parallel loop; worker w builds with task
 * q->task[w] (its node and reference chunks, its statistics). */
static void subtree_job(void *p, size_t k, int worker)
{
    job_queue *q = p;
    int i = q->order[k];
    q->out[i] = build_node(q->c, q->task[worker], &q->sets[i], q->depth, q->threads[k]);
}

static int new_task(bctx *c)
{
    int t = atomic_fetch_add(&c->n_tasks, 1);
    return t < MAX_TASKS ? t : -1;
}

/* Splits s into l and r by sp, or by the median where sp's partition
 * cannot be made; *owned: a reference array the caller frees (or NULL). */
static void split_in_two(bctx *c, const bset *s, split sp, bset *l, bset *r, bref **owned, int par)
{
    if (!do_split(c, s, &sp, l, r, owned, par)) {
        sp.kind = SPLIT_MEDIAN;
        do_split(c, s, &sp, l, r, owned, par);
    }
}

/* A node's children while it grows: the sets, which of them stay leaves,
 * and the reference arrays their splits made. */
typedef struct {
    bset ch[MBVH_WIDTH8];
    int is_leaf[MBVH_WIDTH8];
    int n;
    bref *owned[MBVH_WIDTH8 - 1];
    int n_owned;
} children;

static void children_free(children *k)
{
    for (int i = 0; i < k->n_owned; i++)
        free(k->owned[i]);
}

/* Grows the node to c->width children by splitting the child of largest
 * area while one can be split. */
static void grow_children(bctx *c, children *k, int depth, int n_threads, int par)
{
    while (k->n < c->width) {
        int best = -1;
        float best_area = -1;
        for (int i = 0; i < k->n; i++) {
            float ar = box_area(&k->ch[i].b);
            if (!k->is_leaf[i] && k->ch[i].n > 1 && ar > best_area) {
                best_area = ar;
                best = i;
            }
        }
        if (best < 0)
            break;
        split cs = find_split(c, &k->ch[best], depth + 1, n_threads);
        if (cs.kind == SPLIT_LEAF) {
            k->is_leaf[best] = 1;
            continue;
        }
        bset l, r;
        bref *o;
        split_in_two(c, &k->ch[best], cs, &l, &r, &o, par);
        if (o)
            k->owned[k->n_owned++] = o;
        k->ch[best] = l;
        k->ch[k->n++] = r;
    }
}

/* Builds every child of node set s into refs: the leaves here, the inner
 * children as jobs of the pool (see job_queue). */
static void build_children(bctx *c, int task, const bset *s, children *k, uint32_t *refs, int depth, int n_threads)
{
    task_stats *ts = &c->stats[task];
    job_queue q = {.c = c, .sets = k->ch, .out = refs, .depth = depth + 1};
    for (int i = 0; i < k->n; i++) {
        if (k->is_leaf[i]) {
            refs[i] = make_leaf(c, ts, &k->ch[i], depth + 1);
            continue;
        }
        int j = q.n_jobs++;
        for (; j > 0 && k->ch[q.order[j - 1]].n < k->ch[i].n; j--)
            q.order[j] = q.order[j - 1];
        q.order[j] = i;
    }
    /* A job of more than its share of the references (Sponza's root: one
     * child of 211k of 262k) may use all the threads for its own children,
     * or the others would wait for it; the rest use their share. */
    int n_workers = 1;
    for (int j = 0; j < q.n_jobs; j++)
        q.threads[j] = 1;
    if (n_threads > 1 && s->n >= FORK_MIN_REFS) {
        n_workers = n_threads < q.n_jobs ? n_threads : q.n_jobs;
        for (int j = 0; j < q.n_jobs; j++) {
            int share = n_threads / n_workers;
            q.threads[j] = k->ch[q.order[j]].n * (size_t)n_workers > s->n ? n_threads : share;
        }
    }
    q.task[0] = task;
    for (int j = 1; j < n_workers; j++) {
        q.task[j] = new_task(c);
        if (q.task[j] < 0) {
            n_workers = j;
            break;
        }
    }
    parallel_for((size_t)q.n_jobs, n_workers, subtree_job, &q);
}

/* Children in order of decreasing surface area. The any-hit traversal
 * enters child 0 and stacks the others, so it visits the largest box
 * first and then the rest from the smallest up. Measured against build
 * order (each alternative built and timed): Sponza shadow rays 125 ->
 * 79 ms, dragon and bunny -2 to -3%; largest to smallest throughout was
 * slower than build order (155 ms), as was smallest first (121) or most
 * triangles first (134). Closest-hit traversal sorts by distance. */
static void sort_by_area(bset *ch, uint32_t *refs, int n)
{
    for (int i = 1; i < n; i++) {
        bset cs = ch[i];
        uint32_t cr = refs[i];
        float ca = box_area(&cs.b);
        int j = i;
        for (; j > 0 && box_area(&ch[j - 1].b) < ca; j--) {
            ch[j] = ch[j - 1];
            refs[j] = refs[j - 1];
        }
        ch[j] = cs;
        refs[j] = cr;
    }
}

/* Writes node me: both node types are SoA, box rows of `width` floats, then
 * the children and their triangle counts; unused slots hold empty boxes. */
static void write_node(bctx *c, size_t me, const bset *ch, const uint32_t *refs, int n)
{
    int w = c->width;
    char *nd = c->nodes + me * c->node_size;
    float *box = (float *)nd;
    uint32_t *child = (uint32_t *)(nd + 6 * (size_t)w * sizeof(float));
    uint32_t *ntris = child + w;
    for (int i = 0; i < w; i++) {
        int used = i < n && refs[i] != MBVH_EMPTY;
        for (int a = 0; a < 3; a++) {
            box[(2 * a) * w + i] = used ? ch[i].b.lo[a] : INFINITY;
            box[(2 * a + 1) * w + i] = used ? ch[i].b.hi[a] : -INFINITY;
        }
        child[i] = used ? refs[i] : MBVH_EMPTY;
        ntris[i] = used && (refs[i] & MBVH_LEAF_BIT) ? (uint32_t)ch[i].n : 0;
    }
}

static uint32_t build_node(bctx *c, int task, bset *s, int depth, int n_threads)
{
    task_stats *ts = &c->stats[task];
    if (atomic_load_explicit(&c->failed, memory_order_relaxed))
        return MBVH_EMPTY;
    split sp = find_split(c, s, depth, n_threads);
    if (sp.kind == SPLIT_LEAF)
        return make_leaf(c, ts, s, depth);

    children k = {.n = 2};
    bref *o;
    /* The splits of the root node run on all threads (see do_split). */
    int par = depth == 0 ? n_threads : 0;
    split_in_two(c, s, sp, &k.ch[0], &k.ch[1], &o, par);
    if (o)
        k.owned[k.n_owned++] = o;
    grow_children(c, &k, depth, n_threads, par);

    size_t me = take(&c->n_nodes, &ts->node_next, &ts->node_end, 1, NODE_CHUNK);
    ts->n_nodes++;
    if (me >= c->cap_nodes || me >= MBVH_LEAF_BIT) {
        atomic_store(&c->failed, 1);
        children_free(&k);
        return MBVH_EMPTY;
    }
    ts->sah += TRAV_COST * box_area(&s->b);
    uint32_t refs[MBVH_WIDTH8];
    build_children(c, task, s, &k, refs, depth, n_threads);
    sort_by_area(k.ch, refs, k.n);
    write_node(c, me, k.ch, refs, k.n);
    children_free(&k);
    return (uint32_t)me;
}

typedef struct {
    const float *pos;
    const uint32_t *idx;
    size_t n_vertices, n_triangles;
    bref *refs;
    size_t count[PAR_MAX]; /* references made by each chunk, from its first triangle's slot on */
    int bad[PAR_MAX];      /* a vertex index out of range */
    vbox b[PAR_MAX], cb[PAR_MAX];
} ref_job;

static void make_refs_chunk(void *ctx, int k, int n_chunks)
{
    ref_job *j = ctx;
    size_t t0 = chunk_begin(j->n_triangles, k, n_chunks), t1 = chunk_begin(j->n_triangles, k + 1, n_chunks);
    bref *out = j->refs + t0;
    size_t n = 0;
    vbox all = vbox_empty(), call = vbox_empty();
    j->bad[k] = 0;
    for (size_t t = t0; t < t1; t++) {
        const uint32_t *ix = j->idx + 3 * t;
        if (ix[0] >= j->n_vertices || ix[1] >= j->n_vertices || ix[2] >= j->n_vertices) {
            j->bad[k] = 1;
            break;
        }
        const float *p0 = j->pos + 3 * (size_t)ix[0], *p1 = j->pos + 3 * (size_t)ix[1],
                    *p2 = j->pos + 3 * (size_t)ix[2];
        if (!(isfinite(p0[0]) && isfinite(p0[1]) && isfinite(p0[2]) && isfinite(p1[0]) && isfinite(p1[1]) &&
              isfinite(p1[2]) && isfinite(p2[0]) && isfinite(p2[1]) && isfinite(p2[2])))
            continue;
        __m128 a = _mm_set_ps(0, p0[2], p0[1], p0[0]), b = _mm_set_ps(0, p1[2], p1[1], p1[0]),
               d = _mm_set_ps(0, p2[2], p2[1], p2[0]);
        __m128 lo = _mm_min_ps(_mm_min_ps(a, b), d), hi = _mm_max_ps(_mm_max_ps(a, b), d);
        bref *r = &out[n++];
        _mm_store_ps(r->lo, lo);
        _mm_store_ps(r->hi, hi);
        r->id = (uint32_t)t;
        r->pad = 0;
        grow_bounds(&all, &call, lo, hi);
    }
    j->count[k] = n;
    j->b[k] = all;
    j->cb[k] = call;
}

mesh_bvh *mesh_bvh_build(const float *positions, size_t n_vertices, const uint32_t *indices, size_t n_triangles,
                         const mesh_bvh_options *opt, prism_status *status)
{
    return mesh_bvh_build_width(positions, n_vertices, indices, n_triangles, opt, 0, status);
}

/* The references of the finite triangles, packed to the front of refs
 * (n_triangles slots) in triangle order; *n, their bounds *b and centroid
 * bounds *cb. PRISM_ERR_INVALID_ARG for a vertex index out of range. */
static prism_status make_references(const float *positions, size_t n_vertices, const uint32_t *indices,
                                    size_t n_triangles, int n_threads, bref *refs, size_t *n, box3 *b, box3 *cb)
{
    ref_job rj = {.pos = positions, .idx = indices, .n_vertices = n_vertices, .n_triangles = n_triangles,
                  .refs = refs};
    int n_chunks = par_chunks(n_triangles, n_threads);
    run_chunks(make_refs_chunk, &rj, n_chunks);
    size_t m = 0;
    vbox all = vbox_empty(), call = vbox_empty();
    for (int k = 0; k < n_chunks; k++) {
        if (rj.bad[k])
            return PRISM_ERR_INVALID_ARG;
        /* Chunks skipping a non-finite triangle leave a gap to close. */
        size_t at = chunk_begin(n_triangles, k, n_chunks);
        if (at != m)
            memmove(refs + m, refs + at, rj.count[k] * sizeof *refs);
        m += rj.count[k];
        all = vbox_union(all, rj.b[k]);
        call = vbox_union(call, rj.cb[k]);
    }
    *n = m;
    *b = vbox_get(all);
    *cb = vbox_get(call);
    return PRISM_OK;
}

#define HEAP_ARRAYS_MAX_TRIANGLES 8192 /* the copy stays a few hundred KiB at most */

static void *aligned_block(size_t bytes)
{
    void *p = NULL;
    return posix_memalign(&p, 64, bytes ? bytes : 64) == 0 ? p : NULL;
}

/* A small tree's arrays: the worst case reserved from malloc, so that a
 * scene of many small meshes reuses the same memory (in the prism command
 * the heap's huge pages, already faulted in) instead of mapping, advising,
 * trimming and unmapping fresh pages for each mesh, each unmap a TLB
 * shoot-down of the other threads' cores; the tree keeps a copy of the used
 * part. A copy that cannot be had keeps the whole block. */
static void *heap_fit(void *block, size_t used)
{
    void *fit = aligned_block(used);
    if (!fit)
        return block;
    memcpy(fit, block, used);
    free(block);
    return fit;
}

/* Reserves the node and block arrays for n references and a spatial-split
 * budget, and the second reference array of the big partitions. */
static bool reserve_arrays(bctx *c, bref *refs, size_t n, size_t budget)
{
    size_t max_refs = n + budget;
    /* Worst cases: a node and a block per reference, plus the chunks' tails
     * (reserved address space only, see big_map). */
    c->cap_nodes = max_refs + MAX_TASKS * NODE_CHUNK;
    c->cap_blocks = max_refs + max_refs / 32 + MAX_TASKS * (BLOCK_CHUNK + MBVH_MAX_LEAF_TRIS / 4);
    c->heap = n < HEAP_ARRAYS_MAX_TRIANGLES;
    if (c->heap) {
        c->nodes = aligned_block(c->cap_nodes * c->node_size);
        c->blocks = aligned_block(c->cap_blocks * sizeof *c->blocks);
    } else {
        c->nodes = build_map(c->cap_nodes * c->node_size, n);
        c->blocks = build_map(c->cap_blocks * sizeof *c->blocks, n);
    }
    if (!c->nodes || !c->blocks)
        return false;
    /* Without the second array the big sets are partitioned in place, as
     * the small ones are. */
    if (n >= PAR_MIN_REFS) {
        c->pong = build_map(n * sizeof *refs, n);
        c->ping = refs;
        c->n_base = n;
    }
    return true;
}

/* Hands the built arrays over to bvh, trimmed to what they span (the
 * chunks' tails included), with its root and bounds. */
static void publish(mesh_bvh *bvh, bctx *c, uint32_t root, size_t n, box3 allb)
{
    size_t n_nodes = atomic_load(&c->n_nodes), n_blocks = atomic_load(&c->n_blocks);
    n_nodes = n_nodes < c->cap_nodes ? n_nodes : c->cap_nodes;
    n_blocks = n_blocks < c->cap_blocks ? n_blocks : c->cap_blocks;
    if (c->heap) {
        c->nodes = heap_fit(c->nodes, n_nodes * c->node_size);
        c->blocks = heap_fit(c->blocks, n_blocks * sizeof *c->blocks);
    } else {
        big_map_trim(c->nodes, c->cap_nodes * c->node_size, n_nodes * c->node_size);
        big_map_trim(c->blocks, c->cap_blocks * sizeof *c->blocks, n_blocks * sizeof *c->blocks);
    }
    bvh->heap_arrays = c->heap;
    bvh->width = c->width;
    if (c->width == 8)
        bvh->nodes8 = (mbvh_node8 *)c->nodes;
    else
        bvh->nodes = (mbvh_node *)c->nodes;
    bvh->blocks = c->blocks;
    c->nodes = NULL;
    c->blocks = NULL;
    bvh->n_nodes = n_nodes;
    bvh->n_blocks = n_blocks;
    bvh->root = root;
    for (int a = 0; a < 3; a++) {
        bvh->lo[a] = n ? allb.lo[a] : INFINITY;
        bvh->hi[a] = n ? allb.hi[a] : -INFINITY;
    }
    float extent = 0;
    for (int a = 0; a < 3; a++)
        extent = n && allb.hi[a] - allb.lo[a] > extent ? allb.hi[a] - allb.lo[a] : extent;
    bvh->fused_slack_max = extent * 0x1p-12f;
    bvh->has_split_refs = atomic_load(&c->n_refs) > n;
}

/* The build tasks' statistics summed into bvh->stats; PRISM_ERR_RANGE if
 * the tree is deeper than the traversal stacks hold. */
static prism_status sum_stats(mesh_bvh *bvh, const bctx *c, size_t n_triangles)
{
    task_stats sum = {0};
    int n_tasks = atomic_load(&c->n_tasks);
    for (int i = 0; i < n_tasks && i < MAX_TASKS; i++) {
        sum.sah += c->stats[i].sah;
        sum.n_leaves += c->stats[i].n_leaves;
        sum.n_nodes += c->stats[i].n_nodes;
        if (c->stats[i].max_depth > sum.max_depth)
            sum.max_depth = c->stats[i].max_depth;
    }
    /* The traversal stacks hold MBVH_STACK_SIZE entries: guaranteed by the
     * median splits below MEDIAN_DEPTH, checked here all the same. */
    if (sum.max_depth >= MBVH_MAX_DEPTH)
        return PRISM_ERR_RANGE;
    prism_accel_stats *ps = &bvh->stats;
    ps->n_triangles = n_triangles;
    ps->n_references = atomic_load(&c->n_refs);
    ps->n_nodes = sum.n_nodes;
    ps->n_leaves = sum.n_leaves;
    ps->max_depth = sum.max_depth;
    ps->sah_cost = c->root_area > 0 ? sum.sah / c->root_area : 0;
    ps->bytes = sizeof *bvh + bvh->n_nodes * c->node_size + bvh->n_blocks * sizeof(mbvh_tri4);
    return PRISM_OK;
}

mesh_bvh *mesh_bvh_build_width(const float *positions, size_t n_vertices, const uint32_t *indices,
                               size_t n_triangles, const mesh_bvh_options *opt, int width, prism_status *status)
{
    prism_status st = PRISM_OK;
    mesh_bvh *bvh = NULL;
    bref *refs = NULL;
    size_t refs_bytes = 0;
    bctx *c = NULL;
    if (n_triangles > 0 && (!positions || !indices)) {
        st = PRISM_ERR_INVALID_ARG;
        goto done;
    }
    if (n_triangles > (size_t)UINT32_MAX / 2) {
        st = PRISM_ERR_RANGE;
        goto done;
    }
    bvh = calloc(1, sizeof *bvh);
    c = calloc(1, sizeof *c);
    refs_bytes = (n_triangles ? n_triangles : 1) * sizeof *refs;
    refs = refs_alloc(refs_bytes, n_triangles);
    if (!bvh || !c || !refs) {
        st = PRISM_ERR_NOMEM;
        goto done;
    }
    c->pos = positions;
    c->idx = indices;
    c->spatial = opt && opt->spatial_splits;
    /* 8-wide nodes need the AVX2 traversal; otherwise 4-wide SSE2. */
    c->width = width != 4 && mesh_bvh_have_avx2() ? 8 : 4;
    c->node_size = c->width == 8 ? sizeof(mbvh_node8) : sizeof(mbvh_node);
    int n_threads = parallel_thread_count(opt ? opt->n_threads : 0);
    if (n_threads > MAX_TASKS / 2)
        n_threads = MAX_TASKS / 2;

    /* References: one per triangle with finite vertices (others can never be hit). */
    size_t n;
    box3 allb, centroids;
    if ((st = make_references(positions, n_vertices, indices, n_triangles, n_threads, refs, &n, &allb,
                              &centroids)) != PRISM_OK)
        goto done;
    size_t budget = c->spatial ? (size_t)(SPLIT_BUDGET * (double)n) : 0;
    if (!reserve_arrays(c, refs, n, budget)) {
        st = PRISM_ERR_NOMEM;
        goto done;
    }
    atomic_init(&c->n_nodes, 0);
    atomic_init(&c->n_blocks, 0);
    atomic_init(&c->n_refs, 0);
    atomic_init(&c->n_tasks, 1);
    atomic_init(&c->failed, 0);
    c->root_area = box_area(&allb);

    uint32_t root = MBVH_EMPTY;
    if (n > 0) {
        bset s = {refs, n, allb, centroids, budget};
        root = build_node(c, 0, &s, 0, n_threads);
    }
    if (atomic_load(&c->failed)) {
        st = PRISM_ERR_NOMEM;
        goto done;
    }
    publish(bvh, c, root, n, allb);
    bvh->avx512 = c->width == 8 && !(opt && opt->no_avx512) && mesh_bvh_have_avx512();
    st = sum_stats(bvh, c, n_triangles);

done:
    if (c) {
        big_map_free(c->pong, c->n_base * sizeof *refs);
        if (c->heap) {
            free(c->nodes);
            free(c->blocks);
        } else {
            big_map_free(c->nodes, c->cap_nodes * c->node_size);
            big_map_free(c->blocks, c->cap_blocks * sizeof *c->blocks);
        }
        free(c);
    }
    refs_free(refs, refs_bytes, n_triangles);
    if (st != PRISM_OK) {
        mesh_bvh_free(bvh);
        bvh = NULL;
    }
    if (status)
        *status = st;
    return bvh;
}

void mesh_bvh_free(mesh_bvh *bvh)
{
    if (!bvh)
        return;
    if (bvh->heap_arrays) {
        free(bvh->nodes);
        free(bvh->nodes8);
        free(bvh->blocks);
    } else {
        big_map_free(bvh->nodes, bvh->n_nodes * sizeof(mbvh_node));
        big_map_free(bvh->nodes8, bvh->n_nodes * sizeof(mbvh_node8));
        big_map_free(bvh->blocks, bvh->n_blocks * sizeof *bvh->blocks);
    }
    free(bvh);
}

void mesh_bvh_bounds(const mesh_bvh *bvh, float lo[3], float hi[3])
{
    for (int a = 0; a < 3; a++) {
        lo[a] = bvh->lo[a];
        hi[a] = bvh->hi[a];
    }
}

void mesh_bvh_stats(const mesh_bvh *bvh, prism_accel_stats *stats) { *stats = bvh->stats; }
