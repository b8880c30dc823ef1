/* scene_packet_kernel.h - the body of the packet lane kernels
 * (scene_packet_lanes.h: packet_lanes_avx512 / _avx2 / _sse2 and the rest),
 * included once by each compilation with PACKET_LANES_NAME set, and
 * LANES_AVX512 or LANES_AVX2 (shape_lanes.h). */
#include <string.h>

#include "../geometry/shape_lanes.h"
#include "../accel/object_bvh_lanes.h"
#include "packet_shape_lanes.h"
#include "scene_packet_lanes.h"

/* affine_point / affine_vector of a world ray into object space, same order. */
#define LC(c) vd_const(c) /* a lane_const, read where an operand is */

LANES_FN ray_lanes to_object_lanes(const lane_const m[12], vd ox, vd oy, vd oz, vd dx, vd dy, vd dz)
{
    ray_lanes q;
#define APPLY(r, x, y, z) vd_add(vd_add(vd_mul(LC(m[r]), x), vd_mul(LC(m[r + 1]), y)), vd_mul(LC(m[r + 2]), z))
    q.ox = vd_add(APPLY(0, ox, oy, oz), LC(m[3]));
    q.dx = APPLY(0, dx, dy, dz);
    q.oy = vd_add(APPLY(4, ox, oy, oz), LC(m[7]));
    q.dy = APPLY(4, dx, dy, dz);
    q.oz = vd_add(APPLY(8, ox, oy, oz), LC(m[11]));
    q.dz = APPLY(8, dx, dy, dz);
#undef APPLY
    return q;
}

/* slab_lanes_hit (accel/object_bvh_lanes.h) with each plane's t computed
 * as (o - plane) (-1/d) (ninv: the -1/d) instead of (plane - o) (1/d):
 * the box is then a memory operand of the subtraction and the blends pick
 * among computed t, two instructions an axis fewer. The values are the
 * same but for the sign of a zero, which neither the entry (a max with +0
 * first, which keeps +0 on ties) nor the comparison sees. */
LANES_FN int slab_hit_lanes(const slab_lanes *s, vd nix, vd niy, vd niz, const lane_const box[6], vd *entry,
                            vd *meets)
{
    const vd widen = vd_set1(1 + 2 * gamma_n(3));
    vd lx = vd_mul(vd_sub(s->ox, LC(box[0])), nix), hx = vd_mul(vd_sub(s->ox, LC(box[3])), nix);
    vd ly = vd_mul(vd_sub(s->oy, LC(box[1])), niy), hy = vd_mul(vd_sub(s->oy, LC(box[4])), niy);
    vd lz = vd_mul(vd_sub(s->oz, LC(box[2])), niz), hz = vd_mul(vd_sub(s->oz, LC(box[5])), niz);
    vd t0 = vd_max(vd_blend(s->negx, lx, hx), vd_zero());
    vd t1 = vd_min(vd_mul(vd_blend(s->negx, hx, lx), widen), s->tmax);
    t0 = vd_max(vd_blend(s->negy, ly, hy), t0);
    t1 = vd_min(vd_mul(vd_blend(s->negy, hy, ly), widen), t1);
    t0 = vd_max(vd_blend(s->negz, lz, hz), t0);
    t1 = vd_min(vd_mul(vd_blend(s->negz, hz, lz), widen), t1);
    *entry = t0;
    *meets = vd_le(t0, t1);
    return vd_mask(*meets);
}

/* q's origin from eye's terms for object j (the rows that made it are then
 * left out by the compiler). */
LANES_FN void eye_origin(const packet_eye *eye, size_t j, ray_lanes *q)
{
    q->ox = LC(eye->o[j][0]), q->oy = LC(eye->o[j][1]), q->oz = LC(eye->o[j][2]);
}

/* One group's box tests and shape tests; regular: the rays are regular
 * and the boxes ordered (slab_regular_lanes, object_ray_diag_lanes), else
 * sl the general slab test's; eye: NULL, or the rays' shared origin's
 * terms (the same bits: the fold's too), and misses the objects whose box
 * no ray of the packet meets (packet_eye_misses: their meets cleared, no
 * test). (Inlined with regular and whether eye is NULL constants.) */
LANES_FN void lanes_group(const packet_objects *obj, const packet_eye *eye, unsigned misses, const packet_rays *r,
                          int g, unsigned want, bool points, bool regular, const slab_lanes *sl, vd nix, vd niy,
                          vd niz, packet_lanes *out)
{
    vd ox = vd_load(r->o[0] + g), oy = vd_load(r->o[1] + g), oz = vd_load(r->o[2] + g);
    vd tmax = vd_load(r->tmax + g);
    const size_t n = obj->n; /* (read once: the stores to out could alias it for the compiler) */
    for (size_t j = 0; j < n; j++) {
        vd entry, meets;
        unsigned hit;
        if (eye && misses >> j & 1) {
            vd_store(out->meets[j] + g, vd_zero()); /* (the box bits are clear; entry and t are read where meets) */
            continue;
        }
        if (regular && eye) {
            const vd o_lo[3] = {LC(eye->o_lo[j][0]), LC(eye->o_lo[j][1]), LC(eye->o_lo[j][2])};
            const vd o_hi[3] = {LC(eye->o_hi[j][0]), LC(eye->o_hi[j][1]), LC(eye->o_hi[j][2])};
            hit = (unsigned)slab_regular_diffs_lanes(o_lo, o_hi, nix, niy, niz, tmax, &entry, &meets);
        } else {
            hit = regular ? (unsigned)slab_regular_lanes(ox, oy, oz, nix, niy, niz, tmax, obj->box[j], &entry, &meets)
                          : (unsigned)slab_hit_lanes(sl, nix, niy, niz, obj->box[j], &entry, &meets);
        }
        vd_store(out->entry[j] + g, entry);
        vd_store(out->meets[j] + g, meets);
        out->box[j] |= (uint8_t)(hit << g);
        if (!(hit & want) || obj->shape[j] == PACKET_SHAPE_OTHER)
            continue;
        vd dx = vd_load(r->d[0] + g), dy = vd_load(r->d[1] + g), dz = vd_load(r->d[2] + g);
        if (regular && obj->inv_diag >> j & 1 && obj->shape[j] == PACKET_SHAPE_SPHERE) {
            ray_lanes q = object_ray_diag_lanes(obj->inv[j], ox, oy, oz, dx, dy, dz);
            if (eye)
                eye_origin(eye, j, &q);
            packet_shape_lanes(PACKET_SHAPE_SPHERE, &q, points, out, j, g);
        } else {
            ray_lanes q = to_object_lanes(obj->inv[j], ox, oy, oz, dx, dy, dz);
            if (eye)
                eye_origin(eye, j, &q);
            packet_shape_lanes(obj->shape[j], &q, points, out, j, g);
        }
    }
}

/* eye: NULL, or every ray's origin is eye->eye (lanes_group, and its misses). */
LANES_FN void lanes_packet(const packet_objects *obj, const packet_eye *eye, unsigned misses, const packet_rays *r,
                           unsigned active, bool points, packet_lanes *out)
{
    memset(out->box, 0, sizeof out->box); /* (a constant size: two stores, not a call) */
    const vd one = vd_set1(1.0);
    for (int g = 0; g < SCENE_PACKET_SIZE; g += LANES_W) {
        unsigned want = active >> g & ((1u << LANES_W) - 1);
        if (!want)
            continue;
        vd ix = vd_div(one, vd_load(r->d[0] + g)), iy = vd_div(one, vd_load(r->d[1] + g));
        vd iz = vd_div(one, vd_load(r->d[2] + g));
        vd nix = vd_neg(ix), niy = vd_neg(iy), niz = vd_neg(iz);
        if (obj->boxes_ordered &&
            regular_lanes(vd_load(r->o[0] + g), vd_load(r->o[1] + g), vd_load(r->o[2] + g), nix, niy, niz)) {
            lanes_group(obj, eye, misses, r, g, want, points, true, NULL, nix, niy, niz, out);
        } else {
            /* slab_lanes_make's, from the quotients made above */
            slab_lanes sl = {.ox = vd_load(r->o[0] + g), .oy = vd_load(r->o[1] + g), .oz = vd_load(r->o[2] + g),
                             .ix = ix, .iy = iy, .iz = iz, .tmax = vd_load(r->tmax + g),
                             .negx = vd_lt(ix, vd_zero()), .negy = vd_lt(iy, vd_zero()), .negz = vd_lt(iz, vd_zero())};
            lanes_group(obj, eye, misses, r, g, want, points, false, &sl, nix, niy, niz, out);
        }
    }
}

LANES_TARGET
void PACKET_LANES_NAME(const packet_objects *obj, const packet_rays *r, unsigned active, bool points,
                       packet_lanes *out)
{
    lanes_packet(obj, NULL, 0, r, active, points, out);
}

/* One row of affine_point_error (transform.c), same order: m, |m| the row. */
LANES_FN vd row_error_lanes(const lane_const m[4], const lane_const am[4], vd px, vd py, vd pz, vd ex, vd ey, vd ez)
{
    vd own = vd_add(vd_add(vd_add(vd_abs(vd_mul(LC(m[0]), px)), vd_abs(vd_mul(LC(m[1]), py))),
                           vd_abs(vd_mul(LC(m[2]), pz))),
                    LC(am[3]));
    vd prop = vd_add(vd_add(vd_mul(LC(am[0]), ex), vd_mul(LC(am[1]), ey)), vd_mul(LC(am[2]), ez));
    return vd_add(vd_mul(vd_set1(gamma_n(3)), own), vd_mul(vd_set1(gamma_n(3) + 1), prop));
}

/* Row c of xf_point and of row_error_lanes for a point whose other
 * coordinates meet only +-0 entries of the row (finite coordinates): those
 * products are zeros, which leave the sum as it is but for a zero's sign,
 * and a translation that is not -0 then gives the same bits; in the error
 * they add +0 to sums of magnitudes. */
LANES_FN void diag_row_lanes(const lane_const m[4], const lane_const am[4], int c, vd pc, vd ec, double *p,
                             double *p_err)
{
    vd prod = vd_mul(LC(m[c]), pc);
    vd_store(p, vd_add(prod, LC(m[3])));
    vd own = vd_add(vd_abs(prod), LC(am[3]));
    vd_store(p_err, vd_add(vd_mul(vd_set1(gamma_n(3)), own), vd_mul(vd_set1(gamma_n(3) + 1), vd_mul(LC(am[c]), ec))));
}

/* A row of xf_point and of row_error_lanes for a square's point (z and its
 * error exactly 0, the row's z entry finite, its translation not -0): the
 * z terms are zeros, left out as in diag_row_lanes. */
LANES_FN void flat_row_lanes(const lane_const m[4], const lane_const am[4], vd px, vd py, vd ex, vd ey, double *p,
                             double *p_err)
{
    vd a = vd_mul(LC(m[0]), px), b = vd_mul(LC(m[1]), py);
    vd_store(p, vd_add(vd_add(a, b), LC(m[3])));
    vd own = vd_add(vd_add(vd_abs(a), vd_abs(b)), LC(am[3]));
    vd prop = vd_add(vd_mul(LC(am[0]), ex), vd_mul(LC(am[1]), ey));
    vd_store(p_err, vd_add(vd_mul(vd_set1(gamma_n(3)), own), vd_mul(vd_set1(gamma_n(3) + 1), prop)));
}

/* Object j's hits of group g in world space (closest_finish's point, error
 * box and normal), into out's lanes g .. (each row stored as it is made:
 * fewer values live at once). */
LANES_FN void finish_object(const packet_objects *obj, const packet_lanes *pl, size_t j, int g, packet_finish *out)
{
    /* the object-space hit (lane_hit in scene_trace_packet.c) */
    vd p[3], e[3], n[3];
    if (obj->shape[j] == PACKET_SHAPE_SPHERE) {
        const vd g5 = vd_set1(gamma_n(5));
        for (int c = 0; c < 3; c++)
            p[c] = n[c] = vd_load(pl->p[c][j] + g), e[c] = vd_mul(vd_abs(p[c]), g5);
    } else if (obj->shape[j] != PACKET_SHAPE_SQUARE) { /* a box or a cylinder */
        for (int c = 0; c < 3; c++)
            p[c] = vd_load(pl->p[c][j] + g), e[c] = vd_load(pl->p[3 + c][j] + g);
        if (obj->shape[j] == PACKET_SHAPE_BOX)
            box_normal_lanes(vd_load(pl->p[6][j] + g), n);
        else
            cylinder_normal_lanes(vd_load(pl->p[6][j] + g), p, n);
    } else {
        p[0] = vd_load(pl->p[0][j] + g), p[1] = vd_load(pl->p[1][j] + g), p[2] = vd_zero();
        e[0] = vd_load(pl->p[2][j] + g), e[1] = vd_load(pl->p[3][j] + g), e[2] = vd_zero();
        n[0] = n[1] = n[2] = vd_zero(); /* (not read: the normal is the object's) */
    }
    const lane_const *iv = obj->inv[j];
    if (obj->shape[j] == PACKET_SHAPE_SPHERE && obj->fwd_diag >> j & 1) {
        for (int c = 0; c < 3; c++)
            diag_row_lanes(obj->fwd[j] + 4 * c, obj->fwd_abs[j] + 4 * c, c, p[c], e[c], out->p[c] + g,
                           out->p_err[c] + g);
    } else if (obj->shape[j] == PACKET_SHAPE_SQUARE && obj->fwd_flat >> j & 1) {
        for (int c = 0; c < 3; c++)
            flat_row_lanes(obj->fwd[j] + 4 * c, obj->fwd_abs[j] + 4 * c, p[0], p[1], e[0], e[1], out->p[c] + g,
                           out->p_err[c] + g);
    } else {
        for (int c = 0; c < 3; c++) {
            const lane_const *m = obj->fwd[j] + 4 * c;
            vd_store(out->p[c] + g, vd_add(vd_add(vd_add(vd_mul(LC(m[0]), p[0]), vd_mul(LC(m[1]), p[1])),
                                                  vd_mul(LC(m[2]), p[2])),
                                           LC(m[3])));
            vd_store(out->p_err[c] + g,
                     row_error_lanes(m, obj->fwd_abs[j] + 4 * c, p[0], p[1], p[2], e[0], e[1], e[2]));
        }
    }
    if (obj->shape[j] == PACKET_SHAPE_SQUARE) {
        for (int c = 0; c < 3; c++) /* every hit's: made once (packet_square_normal) */
            vd_store(out->ng[c] + g, LC(obj->square_ng[j][c]));
    } else {
        vd qn[3];
        for (int c = 0; c < 3; c++) /* xf_normal: the inverse's transpose */
            qn[c] = vd_add(vd_add(vd_mul(LC(iv[c]), n[0]), vd_mul(LC(iv[4 + c]), n[1])), vd_mul(LC(iv[8 + c]), n[2]));
        /* v3_normalize */
        vd len = vd_sqrt(vd_dot(qn[0], qn[1], qn[2], qn[0], qn[1], qn[2]));
        vd inv = vd_div(vd_set1(1.0), len), pos = vd_gt(len, vd_zero());
        for (int c = 0; c < 3; c++)
            vd_store(out->ng[c] + g, vd_blend(pos, qn[c], vd_mul(qn[c], inv)));
    }
}

/* out's lanes g .. where sel is set from more's. */
LANES_FN void finish_blend(vd sel, const packet_finish *more, int g, packet_finish *out)
{
    for (int c = 0; c < 3; c++) {
        vd_store(out->p[c] + g, vd_blend(sel, vd_load(out->p[c] + g), vd_load(more->p[c] + g)));
        vd_store(out->p_err[c] + g, vd_blend(sel, vd_load(out->p_err[c] + g), vd_load(more->p_err[c] + g)));
        vd_store(out->ng[c] + g, vd_blend(sel, vd_load(out->ng[c] + g), vd_load(more->ng[c] + g)));
    }
}

LANES_FN void finish_packet(const packet_objects *obj, const packet_lanes *pl, const double win[SCENE_PACKET_SIZE],
                            const uint8_t wins[OBJECT_BVH_FLAT_MAX], packet_finish *out)
{
    /* the objects' winner masks, a byte each, for all objects at once */
    _Static_assert(OBJECT_BVH_FLAT_MAX == 16, "the winner masks are one 16-byte load");
    const __m128i all = _mm_loadu_si128((const __m128i *)(const void *)wins);
    const uint32_t listed = (uint32_t)((1u << obj->n) - 1);
    for (int g = 0; g < SCENE_PACKET_SIZE; g += LANES_W) {
        /* bit j: object j has winners in this group */
        const __m128i group = _mm_and_si128(all, _mm_set1_epi8((char)(((1u << LANES_W) - 1) << g)));
        uint32_t objs = ~(uint32_t)_mm_movemask_epi8(_mm_cmpeq_epi8(group, _mm_setzero_si128())) & listed;
        if (!objs)
            continue; /* (no lane of the group is read) */
        /* the first object's lanes as they are (lanes no object won are not read) */
        finish_object(obj, pl, (size_t)__builtin_ctz(objs), g, out);
        if (!(objs & (objs - 1)))
            continue;
        /* then each other object's winners blended in */
        vd w = vd_load(win + g);
        packet_finish more;
        for (uint32_t om = objs & (objs - 1); om; om &= om - 1) {
            int j = __builtin_ctz(om);
            finish_object(obj, pl, (size_t)j, g, &more);
            finish_blend(vd_eq(w, vd_set1((double)j)), &more, g, out);
        }
    }
}

LANES_TARGET
void PACKET_FINISH_NAME(const packet_objects *obj, const packet_lanes *pl, const double win[SCENE_PACKET_SIZE],
                        const uint8_t wins[OBJECT_BVH_FLAT_MAX], packet_finish *out)
{
    finish_packet(obj, pl, win, wins, out);
}

/* One group of lanes of PACKET_CLOSEST_NAME for n objects (n constant
 * where it is inlined, so the loops unroll into registers): objects 0 ..
 * n-1, or list's n (NULL: the former). A list leaves out objects that are
 * no ray's candidate (no box met): the walk over the others is the same,
 * their order kept. */
LANES_FN uint32_t closest_group(const packet_lanes *pl, int g, size_t n, const packet_walk_list *list, double *win,
                                double *t)
{
    const vd inf = vd_set1(INFINITY);
    vd e[PACKET_WALK_MAX], tj[PACKET_WALK_MAX], box[PACKET_WALK_MAX];
    size_t lane[PACKET_WALK_MAX]; /* the objects' lanes */
    vd id[PACKET_WALK_MAX];       /* ... as the winner's value */
#pragma GCC unroll 4
    for (size_t b = 0; b < n; b++) {
        lane[b] = list ? list->j[b] : b, id[b] = list ? vd_set1(list->jd[b]) : vd_set1((double)b);
        const size_t j = lane[b];
        e[b] = vd_load(pl->entry[j] + g), tj[b] = vd_load(pl->t[j] + g), box[b] = vd_load(pl->meets[j] + g);
    }
    vd best_t = inf, best_e = vd_set1(-INFINITY), best = vd_set1(-1);
    if (n == 1) {
        /* one candidate: the walk takes its hit where its box is met (an
         * entry is never NaN where it is, so the walk visits it) */
        vd take = vd_and(box[0], vd_lt(tj[0], inf));
        best_t = vd_blend(take, inf, tj[0]);
        best = vd_blend(take, best, id[0]);
        goto done;
    }
    /* First the candidate w of least t, first in the walk's order where t
     * ties. When its box starts at or before its hit (e[w] <= t[w], as a
     * hit inside its box does), the walk reaches it (every candidate
     * sorted before it has a larger t, and an entry at most e[w]) and
     * takes it, and nothing after it beats it: w is the walk's answer. */
#pragma GCC unroll 4
    for (size_t b = 0; b < n; b++) {
        vd beats = vd_or(vd_lt(tj[b], best_t), vd_and(vd_eq(tj[b], best_t), vd_lt(e[b], best_e)));
        vd take = vd_and(box[b], beats);
        best_t = vd_blend(take, best_t, tj[b]);
        best_e = vd_blend(take, best_e, e[b]);
        best = vd_blend(take, best, id[b]);
    }
    vd settled = vd_or(vd_le(best_e, best_t), vd_lt(best, vd_zero()));
    if (vd_mask(settled) == (1 << LANES_W) - 1)
        goto done;
    /* else the walk itself */
    best_t = inf, best_e = vd_set1(-INFINITY), best = vd_set1(-1);
#pragma GCC unroll 4
    for (size_t b = 0; b < n; b++) {
        /* the least t of the candidates sorted before b (equal entries: the
         * lower object first) */
        vd m = inf;
#pragma GCC unroll 4
        for (size_t a = 0; a < n; a++) {
            if (a == b)
                continue;
            vd before = vd_and(box[a], a < b ? vd_le(e[a], e[b]) : vd_lt(e[a], e[b]));
            m = vd_blend(before, m, vd_min(m, tj[a]));
        }
        vd visited = vd_and(box[b], vd_le(e[b], m));
        /* b (after the current best in object order) wins by a smaller t,
         * or an equal one where it comes first in the walk */
        vd beats = vd_or(vd_lt(tj[b], best_t), vd_and(vd_eq(tj[b], best_t), vd_lt(e[b], best_e)));
        vd take = vd_and(visited, beats);
        best_t = vd_blend(take, best_t, tj[b]);
        best_e = vd_blend(take, best_e, e[b]);
        best = vd_blend(take, best, id[b]);
    }
done:
    vd_store(win + g, best);
    vd_store(t + g, best_t);
    /* the winners' masks, object j in byte j */
    uint32_t wins = 0;
#pragma GCC unroll 4
    for (size_t b = 0; b < n; b++)
        wins |= (uint32_t)vd_mask(vd_eq(best, id[b])) << (8 * lane[b] + g);
    return wins;
}

/* closest_group over the packet's groups (those without an active ray:
 * no winner). */
LANES_FN uint32_t closest_groups(const packet_lanes *pl, unsigned active, size_t n, const packet_walk_list *list,
                                 double *win, double *t)
{
    uint32_t all = 0;
    for (int g = 0; g < SCENE_PACKET_SIZE; g += LANES_W) {
        if (!(active >> g & ((1u << LANES_W) - 1)))
            vd_store(win + g, vd_set1(-1));
        else
            all |= closest_group(pl, g, n, list, win, t);
    }
    return all;
}

/* list: NULL (every object), or the objects to walk (lanes_group's). */
LANES_FN unsigned closest_packet(const packet_objects *obj, const packet_walk_list *list, const packet_lanes *pl,
                                unsigned active, double win[SCENE_PACKET_SIZE], double t[SCENE_PACKET_SIZE],
                                uint8_t wins[PACKET_WALK_MAX])
{
    _Static_assert(PACKET_WALK_MAX == 4, "one case per object count");
    uint32_t all;
    switch (list ? list->n : obj->n) { /* once a packet: each case's groups unrolled for its count */
    case 0: all = closest_groups(pl, active, 0, list, win, t); break;
    case 1: all = closest_groups(pl, active, 1, list, win, t); break;
    case 2: all = closest_groups(pl, active, 2, list, win, t); break;
    case 3: all = closest_groups(pl, active, 3, list, win, t); break;
    default: all = closest_groups(pl, active, 4, list, win, t); break;
    }
    all &= active * 0x01010101u;
    memcpy(wins, &all, PACKET_WALK_MAX); /* (little-endian: byte j is object j's) */
    uint32_t hit = all | all >> 16;
    return (hit | hit >> 8) & 0xff;
}

LANES_TARGET
unsigned PACKET_CLOSEST_NAME(const packet_objects *obj, const packet_lanes *pl, unsigned active,
                             double win[SCENE_PACKET_SIZE], double t[SCENE_PACKET_SIZE],
                             uint8_t wins[PACKET_WALK_MAX])
{
    return closest_packet(obj, NULL, pl, active, win, t, wins);
}

/* The three above in one call (one dispatch and one call a packet, not three). */
/* (eye: NULL, or with misses the walk over eye->walk[misses], the objects
 * left.) */
LANES_FN unsigned hits_packet(const packet_objects *obj, const packet_eye *eye, unsigned misses, const packet_rays *r,
                              unsigned active, packet_lanes *pl, double win[SCENE_PACKET_SIZE],
                              double t[SCENE_PACKET_SIZE], uint8_t wins[OBJECT_BVH_FLAT_MAX], packet_finish *out)
{
    lanes_packet(obj, eye, misses, r, active, true, pl);
    unsigned hit = closest_packet(obj, eye ? &eye->walk[misses] : NULL, pl, active, win, t, wins);
    if (hit)
        finish_packet(obj, pl, win, wins, out);
    return hit;
}

LANES_TARGET
unsigned PACKET_HITS_NAME(const packet_objects *obj, const packet_rays *r, unsigned active, packet_lanes *pl,
                          double win[SCENE_PACKET_SIZE], double t[SCENE_PACKET_SIZE],
                          uint8_t wins[OBJECT_BVH_FLAT_MAX], packet_finish *out)
{
    return hits_packet(obj, NULL, 0, r, active, pl, win, t, wins, out);
}

#ifdef PACKET_HITS_EYE_NAME
LANES_TARGET
unsigned PACKET_HITS_EYE_NAME(const packet_objects *obj, const packet_eye *eye, unsigned misses,
                              const packet_rays *r, unsigned active, packet_lanes *pl, double win[SCENE_PACKET_SIZE],
                              double t[SCENE_PACKET_SIZE], uint8_t wins[OBJECT_BVH_FLAT_MAX], packet_finish *out)
{
    if (!eye)
        __builtin_unreachable(); /* (so the eye paths alone are compiled in) */
    return hits_packet(obj, eye, misses, r, active, pl, win, t, wins, out);
}
#endif

#ifdef PACKET_CAMERA_NAME
LANES_TARGET
void PACKET_CAMERA_NAME(const packet_camera_in *in, double dir[3][SCENE_PACKET_SIZE])
{
    const vd half = vd_set1(0.5), W = vd_set1(in->W), H = vd_set1(in->H);
    for (int g = 0; g < SCENE_PACKET_SIZE; g += LANES_W) {
        vd jx, jy;
        if (in->mode == CAMERA_JITTER) {
            const vd n = vd_set1(in->n);
            jx = vd_div(vd_add(vd_set1(in->sx), vd_load(in->jitter[0] + g)), n);
            jy = vd_div(vd_add(vd_set1(in->sy), vd_load(in->jitter[1] + g)), n);
        } else {
            jx = jy = in->mode == CAMERA_CENTRE ? half : vd_zero();
        }
        vd x = vd_sub(vd_div(vd_add(vd_load(in->px + g), jx), W), half);
        vd y = vd_sub(vd_div(vd_add(vd_load(in->row + g), jy), H), half);
        /* look + (u (x - 0.5) + v (y - 0.5)), then v3_normalize */
        vd d[3];
        for (int c = 0; c < 3; c++)
            d[c] = vd_add(vd_set1(in->look[c]), vd_add(vd_mul(vd_set1(in->u[c]), x), vd_mul(vd_set1(in->v[c]), y)));
        vd len = vd_sqrt(vd_dot(d[0], d[1], d[2], d[0], d[1], d[2]));
        vd inv = vd_div(vd_set1(1.0), len), pos = vd_gt(len, vd_zero());
        for (int c = 0; c < 3; c++)
            vd_store(dir[c] + g, vd_blend(pos, d[c], vd_mul(d[c], inv)));
    }
}
#endif
