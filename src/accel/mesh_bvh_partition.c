/* mesh_bvh_partition.c - moving a set's references to its two children:
 * a stable partition into the other reference array on all threads for big
 * sets, in place otherwise, and the duplicating partition of a spatial split;
 * then the children's bounds and their share of the split budget. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "mesh_bvh_build_private.h"

static void set_bounds(bset *s)
{
    vbox b = vbox_empty(), cb = vbox_empty();
    for (size_t i = 0; i < s->n; i++)
        grow_bounds(&b, &cb, _mm_load_ps(s->r[i].lo), _mm_load_ps(s->r[i].hi));
    s->b = vbox_get(b);
    s->cb = vbox_get(cb);
}

/* ---- partitioning ------------------------------------------------------ */

/* Where a set of the reference arrays is partitioned to: the same span of
 * the other array; NULL for a set elsewhere (spatial splits' own arrays). */
static bref *other_array(const bctx *c, const bref *r, size_t n)
{
    if (!c->pong)
        return NULL;
    uintptr_t p = (uintptr_t)r, a = (uintptr_t)c->ping, b = (uintptr_t)c->pong, len = c->n_base * sizeof *r;
    if (p >= a && p + n * sizeof *r <= a + len)
        return c->pong + (r - c->ping);
    if (p >= b && p + n * sizeof *r <= b + len)
        return c->ping + (r - c->pong);
    return NULL;
}

typedef struct {
    const bref *src;
    bref *dst;
    size_t n;
    const split *sp;
    size_t n_left[PAR_MAX];           /* per chunk, from part_count */
    size_t left_at[PAR_MAX], right_at[PAR_MAX];
    vbox lb[PAR_MAX], lc[PAR_MAX], rb[PAR_MAX], rc[PAR_MAX];
} part_job;

static inline int goes_left(const bref *ref, const split *sp)
{
    return obj_bin(ref->lo[sp->axis] + ref->hi[sp->axis], sp->origin, sp->scale) < sp->bin;
}

static void part_count(void *ctx, int k, int n_chunks)
{
    part_job *j = ctx;
    size_t b = chunk_begin(j->n, k, n_chunks), e = chunk_begin(j->n, k + 1, n_chunks), nl = 0;
    for (size_t i = b; i < e; i++)
        nl += (size_t)goes_left(&j->src[i], j->sp);
    j->n_left[k] = nl;
}

static void part_scatter(void *ctx, int k, int n_chunks)
{
    part_job *j = ctx;
    size_t b = chunk_begin(j->n, k, n_chunks), e = chunk_begin(j->n, k + 1, n_chunks);
    size_t li = j->left_at[k], ri = j->right_at[k];
    vbox lb = vbox_empty(), lc = vbox_empty(), rb = vbox_empty(), rc = vbox_empty();
    for (size_t i = b; i < e; i++) {
        const bref *ref = &j->src[i];
        __m128 lo = _mm_load_ps(ref->lo), hi = _mm_load_ps(ref->hi);
        if (goes_left(ref, j->sp)) {
            j->dst[li++] = *ref;
            grow_bounds(&lb, &lc, lo, hi);
        } else {
            j->dst[ri++] = *ref;
            grow_bounds(&rb, &rc, lo, hi);
        }
    }
    j->lb[k] = lb, j->lc[k] = lc, j->rb[k] = rb, j->rc[k] = rc;
}

/* l and r: the first nl and the other n - nl references at a, with their
 * bounds and centroid bounds. */
static void set_children(bset *l, bset *r, bref *a, size_t nl, size_t n, vbox lb, vbox lc, vbox rb, vbox rc)
{
    l->r = a;
    l->n = nl;
    r->r = a + nl;
    r->n = n - nl;
    l->b = vbox_get(lb);
    l->cb = vbox_get(lc);
    r->b = vbox_get(rb);
    r->cb = vbox_get(rc);
}

/* An object split of a big set: a stable partition into dst, in chunks
 * (count, then scatter), so the same children in the same order for any
 * number of threads. Returns 0 when a side would be empty. */
static int stable_split(const bset *s, const split *sp, bref *dst, bset *l, bset *r, int n_threads)
{
    part_job j = {.src = s->r, .dst = dst, .n = s->n, .sp = sp};
    int nc = par_chunks(s->n, n_threads);
    run_chunks(part_count, &j, nc);
    size_t nl = 0;
    for (int k = 0; k < nc; k++)
        nl += j.n_left[k];
    if (nl == 0 || nl == s->n)
        return 0;
    size_t li = 0, ri = nl;
    for (int k = 0; k < nc; k++) {
        j.left_at[k] = li;
        j.right_at[k] = ri;
        li += j.n_left[k];
        ri += chunk_begin(s->n, k + 1, nc) - chunk_begin(s->n, k, nc) - j.n_left[k];
    }
    run_chunks(part_scatter, &j, nc);
    vbox lb = vbox_empty(), lc = vbox_empty(), rb = vbox_empty(), rc = vbox_empty();
    for (int k = 0; k < nc; k++) {
        lb = vbox_union(lb, j.lb[k]), lc = vbox_union(lc, j.lc[k]);
        rb = vbox_union(rb, j.rb[k]), rc = vbox_union(rc, j.rc[k]);
    }
    set_children(l, r, dst, nl, s->n, lb, lc, rb, rc);
    return 1;
}

/* Splits s into l and r. New arrays (spatial splits) are recorded in owned[]
 * for the caller to free once the subtree is built. Returns 0 on failure to
 * split (the caller then falls back to the median). par_threads > 0: the
 * splits that fill the root node, which are partitioned by stable_split on
 * that many threads; all others in place (Hoare), one pass over the data
 * where stable_split makes two and writes the other array. Chosen by depth,
 * not by thread count, so that the tree is the same for any number of
 * threads. */
static int split_refs(bctx *c, const bset *s, const split *sp, bset *l, bset *r, bref **owned, int par_threads)
{
    *owned = NULL;
    if (par_threads > 0 && sp->kind == SPLIT_OBJECT && s->n >= PAR_MIN_REFS) {
        bref *dst = other_array(c, s->r, s->n);
        if (dst)
            return stable_split(s, sp, dst, l, r, par_threads);
    }
    if (sp->kind == SPLIT_SPATIAL) {
        size_t cap = sp->n_left + sp->n_right;
        bref *arr = malloc(cap * sizeof *arr);
        if (!arr) {
            atomic_store(&c->failed, 1);
            return 0;
        }
        /* Left references fill from the front, right ones from the back. */
        size_t nl = 0, nr = 0;
        int a = sp->axis;
        for (size_t i = 0; i < s->n; i++) {
            const bref *ref = s->r + i;
            int b0 = sp_bin(ref->lo[a], sp->origin, sp->scale), b1 = sp_bin(ref->hi[a], sp->origin, sp->scale);
            if (b1 < sp->bin) {
                arr[nl++] = *ref;
            } else if (b0 >= sp->bin) {
                arr[cap - 1 - nr++] = *ref;
            } else {
                box3 lbx, rbx;
                int okl = clip_ref(c, ref, a, -INFINITY, sp->pos, &lbx);
                int okr = clip_ref(c, ref, a, sp->pos, INFINITY, &rbx);
                if (!okl && !okr) {
                    okl = 1; /* cannot happen for a finite triangle; keep it whole */
                    memcpy(lbx.lo, ref->lo, sizeof lbx.lo);
                    memcpy(lbx.hi, ref->hi, sizeof lbx.hi);
                }
                if (okl) {
                    bref t = *ref;
                    memcpy(t.lo, lbx.lo, sizeof t.lo);
                    memcpy(t.hi, lbx.hi, sizeof t.hi);
                    arr[nl++] = t;
                }
                if (okr) {
                    bref t = *ref;
                    memcpy(t.lo, rbx.lo, sizeof t.lo);
                    memcpy(t.hi, rbx.hi, sizeof t.hi);
                    arr[cap - 1 - nr++] = t;
                }
            }
        }
        if (nl == 0 || nr == 0) {
            free(arr);
            return 0;
        }
        if (cap > nl + nr) /* clipping left fewer references than binned */
            memmove(arr + nl, arr + cap - nr, nr * sizeof *arr);
        *owned = arr;
        l->r = arr;
        l->n = nl;
        r->r = arr + nl;
        r->n = nr;
    } else if (sp->kind == SPLIT_OBJECT) {
        /* Hoare partition that grows both sides' bounds on the way. */
        size_t i = 0, j = s->n;
        int a = sp->axis;
        vbox lb = vbox_empty(), lc = vbox_empty(), rb = vbox_empty(), rc = vbox_empty();
        bref *R = s->r;
#define GROW(B, C, ref) grow_bounds(&(B), &(C), _mm_load_ps((ref)->lo), _mm_load_ps((ref)->hi))
        for (;;) {
            while (i < j && obj_bin(R[i].lo[a] + R[i].hi[a], sp->origin, sp->scale) < sp->bin) {
                GROW(lb, lc, &R[i]);
                i++;
            }
            while (i < j && obj_bin(R[j - 1].lo[a] + R[j - 1].hi[a], sp->origin, sp->scale) >= sp->bin) {
                GROW(rb, rc, &R[j - 1]);
                j--;
            }
            if (i >= j)
                break;
            bref t = R[i];
            R[i] = R[j - 1];
            R[j - 1] = t;
            GROW(lb, lc, &R[i]);
            GROW(rb, rc, &R[j - 1]);
            i++;
            j--;
        }
#undef GROW
        if (i == 0 || i == s->n)
            return 0;
        set_children(l, r, s->r, i, s->n, lb, lc, rb, rc);
        return 1;
    } else {
        l->r = s->r;
        l->n = s->n / 2;
        r->r = s->r + l->n;
        r->n = s->n - l->n;
    }
    set_bounds(l);
    set_bounds(r);
    return 1;
}

/* split_refs, then the budget left after the references it added shared
 * by the children's reference counts (find_split only picks spatial splits
 * that fit the set's budget). */
int do_split(bctx *c, const bset *s, const split *sp, bset *l, bset *r, bref **owned, int par_threads)
{
    if (!split_refs(c, s, sp, l, r, owned, par_threads))
        return 0;
    size_t left = s->budget - (l->n + r->n - s->n);
    l->budget = (size_t)((uint64_t)left * l->n / (l->n + r->n));
    r->budget = left - l->budget;
    return 1;
}
