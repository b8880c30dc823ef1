/* scene_trace_packet.c - scene_trace for packets of rays
 * (scene_trace_packet.h; their shadow rays: scene_shadow_packet.c). The lanes (scene_packet_lanes.h) give every ray's
 * box tests and the t of its sphere and square tests; each ray then walks
 * its candidates exactly as closest_hit / scene_shadow in scene_trace.c do
 * (same order, same cut-offs), taking a lane's t where the single test
 * would run, running the single test for other shapes, and waiting for the
 * packet mesh query where it reaches a mesh. The winner is finished by the
 * single-ray code. */
#include "scene_trace_packet.h"

#include <float.h>
#include <math.h>
#include <stdatomic.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>
#ifdef __SSE2__
#include <emmintrin.h>
#endif
#ifdef __x86_64__
#include <immintrin.h>
#endif

#include "../accel/mesh_bvh_packet.h"
#include "../math/float_err.h"
#include "../scene/scene_accel.h"
#include "../scene/texture.h"
#include "course_model.h"
#include "mesh_finish_lanes.h"
#include "object_space.h"
#include "scene_packet_lanes.h"
#include "scene_packet_private.h"
#include "scene_trace_private.h"

atomic_int packet_sse2_forced;

void packet_force_sse2(int on) { atomic_store(&packet_sse2_forced, on ? 1 : 0); }

atomic_int packet_avx2_forced;

void packet_force_avx2(int on) { atomic_store(&packet_avx2_forced, on ? 1 : 0); }

bool packet_kernels_use_avx2(void)
{
#ifdef __x86_64__
    return __builtin_cpu_supports("avx2") && !atomic_load_explicit(&packet_sse2_forced, memory_order_relaxed);
#else
    return false;
#endif
}

bool packet_cpu_runs_avx512(void)
{
#ifdef __x86_64__
    const char *avx512 = getenv("PRISM_PACKET_AVX512"); /* "0": AVX2 instead, for A/B measurements */
    return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
           !(avx512 && strcmp(avx512, "0") == 0);
#else
    return false;
#endif
}

void packet_square_normal(const transform *xf, double ng[3])
{
    const double n[3] = {0, 0, 1};
    double q[3];
    for (int c = 0; c < 3; c++) /* the inverse's transpose, the lanes' order */
        q[c] = (xf->inv.m[0][c] * n[0] + xf->inv.m[1][c] * n[1]) + xf->inv.m[2][c] * n[2];
    double len = sqrt((q[0] * q[0] + q[1] * q[1]) + q[2] * q[2]);
    double inv = 1.0 / len;
    for (int c = 0; c < 3; c++)
        ng[c] = len > 0 ? q[c] * inv : q[c];
}

/* Whether the 3x4 rows m are a diagonal and a translation the lanes fold
 * (packet_shape_lanes.h's object_ray_diag_lanes, the finish's
 * diag_row_lanes): every other entry +-0, no translation -0, each diagonal
 * entry's size in [1e-10, 1e10]. */
static bool diag_rows(const double m[3][4])
{
    for (int r = 0; r < 3; r++) {
        for (int c = 0; c < 3; c++)
            if (c != r && m[r][c] != 0)
                return false;
        double d = fabs(m[r][r]);
        if (!(d >= 1e-10 && d <= 1e10))
            return false;
        if (m[r][3] == 0 && signbit(m[r][3]))
            return false;
    }
    return true;
}

/* Whether the finish may leave a square's z = 0 out of the rows m
 * (scene_packet_kernel.h's flat_row_lanes): z entries finite (their
 * products with 0 are zeros), no translation -0. */
static bool flat_rows(const double m[3][4])
{
    for (int r = 0; r < 3; r++)
        if (!isfinite(m[r][2]) || (m[r][3] == 0 && signbit(m[r][3])))
            return false;
    return true;
}

void packet_object_place(packet_objects *obj, size_t j, const transform *xf)
{
    for (int c = 0; c < 12; c++) {
        obj->inv[j][c] = lane_const_of(xf->inv.m[c / 4][c % 4]);
        obj->fwd[j][c] = lane_const_of(xf->fwd.m[c / 4][c % 4]);
        obj->fwd_abs[j][c] = lane_const_of(fabs(xf->fwd.m[c / 4][c % 4]));
    }
    uint32_t bit = 1u << j;
    obj->inv_diag = diag_rows(xf->inv.m) ? obj->inv_diag | bit : obj->inv_diag & ~bit;
    obj->fwd_diag = diag_rows(xf->fwd.m) ? obj->fwd_diag | bit : obj->fwd_diag & ~bit;
    obj->fwd_flat = flat_rows(xf->fwd.m) ? obj->fwd_flat | bit : obj->fwd_flat & ~bit;
}

void packet_scene_make(const scene *s, packet_scene *ps)
{
    memset(ps, 0, sizeof *ps);
    for (size_t i = 0; i < s->n_materials; i++) {
        const material *m = &s->materials[i];
        ps->some_kd_black |= rgb_is_black(m->color[MAT_KD]) && m->color_map[MAT_KD] < 0 &&
                             (!rgb_is_black(m->color[MAT_KS]) || m->color_map[MAT_KS] >= 0);
    }
    const scene_accel *a = s->accel;
    if (!a || !a->bvh || !object_bvh_is_flat(a->bvh))
        return;
    const double *col;
    size_t stride;
    const uint32_t *leaves;
    size_t n = object_bvh_flat_boxes(a->bvh, &col, &stride, &leaves);
    if (n == 0 || n > OBJECT_BVH_FLAT_MAX)
        return;
    ps->flat = true;
    ps->single = object_bvh_flat_single(a->bvh);
#ifdef __x86_64__
    ps->avx2 = __builtin_cpu_supports("avx2");
    ps->avx512 = ps->avx2 && packet_cpu_runs_avx512();
#endif
    ps->obj.n = n;
    ps->obj.boxes_ordered = true;
    for (size_t j = 0; j < n; j++) {
        for (int c = 0; c < 6; c++)
            ps->obj.box[j][c] = lane_const_of(col[c * stride + j]);
        for (int c = 0; c < 3; c++)
            ps->obj.boxes_ordered &= col[c * stride + j] <= col[(c + 3) * stride + j];
        ps->leaf[j] = leaves[j];
        ps->lane_of_leaf[leaves[j]] = (int)j;
        uint32_t id = s->accel_ids[leaves[j]];
        ps->id[j] = id;
        const object *o = &s->objects[id];
        packet_object_place(&ps->obj, j, &o->xf);
        ps->obj.shape[j] = o->kind == OBJ_SPHERE   ? PACKET_SHAPE_SPHERE
                           : o->kind == OBJ_SQUARE ? PACKET_SHAPE_SQUARE
                           : o->kind == OBJ_BOX    ? PACKET_SHAPE_BOX
                           : o->kind == OBJ_CYLINDER ? (o->capped ? PACKET_SHAPE_CAPPED_CYLINDER : PACKET_SHAPE_CYLINDER)
                                                   : PACKET_SHAPE_OTHER;
        if (ps->obj.shape[j] == PACKET_SHAPE_SQUARE) {
            double ng[3];
            packet_square_normal(&o->xf, ng);
            for (int c = 0; c < 3; c++)
                ps->obj.square_ng[j][c] = lane_const_of(ng[c]);
        }
        ps->closest_lanes |= ps->obj.shape[j] != PACKET_SHAPE_OTHER;
        const material *mat = &s->materials[o->material];
        ps->mat_form[j] = o->kind == OBJ_MESH || material_has_maps(mat) ? PACKET_MATERIAL_RESOLVE : PACKET_MATERIAL_OWN;
        if (o->kind != OBJ_MESH && material_checker_forms(s, mat, ps->checker_mat[j], &ps->checker[j]))
            ps->mat_form[j] = PACKET_MATERIAL_CHECKER;
    }
    /* With meshes the walk takes the tree's order from object_bvh_flat_closest
     * (walk_start), not the lanes' boxes: the lanes serve closest hits only
     * for the lanes' shapes, a single object, or a scene without meshes. */
    ps->closest_lanes |= ps->single || s->n_meshes == 0;
    ps->lane_lists = s->n_meshes && !ps->single && n > 2;
    ps->own_leaf = (uint32_t)object_bvh_flat_own_leaves(a->bvh);
    for (size_t j = 0; j < n; j++) {
        const object *o = &s->objects[ps->id[j]];
        ps->mesh_lanes |= (uint32_t)mesh_finish_lanes_serve(s, o) << j;
        if (o->kind != OBJ_MESH)
            continue;
        const material *mat = &s->materials[o->material];
        ps->mesh_own_material |= (uint32_t)(!s->meshes[o->mesh]->vertex_material && !material_has_maps(mat)) << j;
        ps->mesh_may_hide |= (uint32_t)(course_may_hide(o) && mat->model == SHADING_COURSE) << j;
    }
    ps->analytic = s->n_meshes == 0 && a->n_unbounded == 0;
    for (size_t j = 0; j < n; j++)
        ps->analytic &= ps->obj.shape[j] != PACKET_SHAPE_OTHER;
    packet_shadow_make(s, ps);
}

static void run_lanes(const packet_scene *ps, const packet_rays *pr, unsigned active, bool points, packet_lanes *out)
{
    if (packet_lanes_avx512_on(ps))
        packet_lanes_avx512(&ps->obj, pr, active, points, out);
    else if (packet_lanes_avx2_on(ps))
        packet_lanes_avx2(&ps->obj, pr, active, points, out);
    else
        packet_lanes_sse2(&ps->obj, pr, active, points, out);
}

/* Lanes not in active repeat the first active ray (their answers are not
 * looked at; this keeps them finite). */
static void run_finish(const packet_scene *ps, const packet_lanes *pl, const double win[SCENE_PACKET_SIZE],
                       const uint8_t wins[OBJECT_BVH_FLAT_MAX], packet_finish *out)
{
    if (packet_lanes_avx512_on(ps))
        packet_finish_avx512(&ps->obj, pl, win, wins, out);
    else if (packet_lanes_avx2_on(ps))
        packet_finish_avx2(&ps->obj, pl, win, wins, out);
    else
        packet_finish_sse2(&ps->obj, pl, win, wins, out);
}

/* run_lanes, the walk in lanes and run_finish in one kernel call (at most
 * PACKET_WALK_MAX objects); eye: NULL, or the rays' shared origin's terms
 * and misses the objects no ray meets (packet_eye_misses). */
static unsigned run_hits(const packet_scene *ps, const packet_eye *eye, unsigned misses, const packet_rays *pr,
                         unsigned active, packet_lanes *pl, double win[SCENE_PACKET_SIZE], double t[SCENE_PACKET_SIZE],
                         uint8_t wins[OBJECT_BVH_FLAT_MAX], packet_finish *out)
{
    if (eye && packet_lanes_avx512_on(ps))
        return packet_hits_eye_avx512(&ps->obj, eye, misses, pr, active, pl, win, t, wins, out);
    if (eye)
        return (packet_lanes_avx2_on(ps) ? packet_hits_eye_avx2 : packet_hits_eye_sse2)(&ps->obj, eye, misses, pr,
                                                                                       active, pl, win, t, wins, out);
    if (packet_lanes_avx512_on(ps))
        return packet_hits_avx512(&ps->obj, pr, active, pl, win, t, wins, out);
    if (packet_lanes_avx2_on(ps))
        return packet_hits_avx2(&ps->obj, pr, active, pl, win, t, wins, out);
    return packet_hits_sse2(&ps->obj, pr, active, pl, win, t, wins, out);
}

void packet_eye_make(const packet_scene *ps, vec3 eye, packet_eye *pe)
{
    memset(pe, 0, sizeof *pe);
    const double e[3] = {eye.x, eye.y, eye.z};
    for (int c = 0; c < 3; c++)
        pe->eye[c] = e[c];
    for (size_t j = 0; j < ps->obj.n; j++) {
        for (int c = 0; c < 3; c++) { /* slab_regular_lanes' differences */
            pe->o_lo[j][c] = lane_const_of(e[c] - ps->obj.box[j][c].v[0]);
            pe->o_hi[j][c] = lane_const_of(e[c] - ps->obj.box[j][3 + c].v[0]);
        }
        const lane_const *m = ps->obj.inv[j];
        for (int r = 0; r < 3; r++) /* to_object_lanes' origin rows, in their order */
            pe->o[j][r] = lane_const_of(((m[4 * r].v[0] * e[0] + m[4 * r + 1].v[0] * e[1]) + m[4 * r + 2].v[0] * e[2]) +
                                        m[4 * r + 3].v[0]);
    }
    /* each misses answer's objects left, for the eye kernel's walk */
    const size_t n = ps->obj.n <= PACKET_WALK_MAX ? ps->obj.n : 0;
    for (unsigned mask = 0; mask < 1u << n; mask++) {
        packet_walk_list *w = &pe->walk[mask];
        for (uint32_t j = 0; j < n; j++)
            if (!(mask >> j & 1))
                w->j[w->n] = j, w->jd[w->n++] = j;
    }
}

static void cross3(const double a[3], const double b[3], double out[3])
{
    out[0] = a[1] * b[2] - a[2] * b[1], out[1] = a[2] * b[0] - a[0] * b[2], out[2] = a[0] * b[1] - a[1] * b[0];
}

static double dot3(const double a[3], const double b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

static double norm1(const double a[3]) { return fabs(a[0]) + fabs(a[1]) + fabs(a[2]); }

void packet_eye_aim(const packet_scene *ps, packet_eye *pe, vec3 look, vec3 u, vec3 v, int width, int height)
{
    pe->n_aimed = 0;
    if (!ps->flat || !ps->analytic || ps->obj.n > PACKET_WALK_MAX)
        return; /* (the eye kernel alone reads the misses) */
    const double L[3] = {look.x, look.y, look.z}, U[3] = {u.x, u.y, u.z}, V[3] = {v.x, v.y, v.z};
    /* The plane through the eye and the directions of image x = e is
     * (L + U e) x V, A + e B; of image y = e, (L + V e) x U. For a direction
     * d = L + U x + V y its normal's d is beta (e - x), beta (y - e) with
     * beta = det(L, U, V): signed so that the block's directions are on the
     * side n . d <= 0, edge by edge (left, right, bottom, top). */
    double A[2][3], B[2][3];
    cross3(L, V, A[0]), cross3(U, V, B[0]), cross3(L, U, A[1]), cross3(V, U, B[1]);
    const double *UV = B[0], beta = dot3(UV, L), nl = norm1(L), nu = norm1(U), nv = norm1(V);
    /* a camera whose pixels are far wider than the directions' rounding, and
     * a proper cone (the image plane well away from the eye's) */
    if (!(fabs(beta) >= 1e-3 * nl * nu * nv && nu >= 1e-6 * nl * width && nv >= 1e-6 * nl * height &&
          isfinite(beta * nl)))
        return;
    const double sb = beta > 0 ? 1 : -1;
    const double sign[4] = {sb, -sb, -sb, sb};
    for (size_t j = 0; j < ps->obj.n; j++) {
        double q[8][3], size = 0;
        for (int i = 0; i < 3; i++) {
            double lo = ps->obj.box[j][i].v[0], hi = ps->obj.box[j][3 + i].v[0];
            size += fabs(0.5 * (lo + hi) - pe->eye[i]) + fabs(0.5 * (hi - lo));
            for (int b = 0; b < 8; b++)
                q[b][i] = (b >> i & 1 ? hi : lo) - pe->eye[i];
        }
        for (int k = 0; k < 4; k++) {
            double *cull = pe->cull[j][k];
            cull[0] = cull[1] = 0; /* (empty) */
            if (!isfinite(size))
                continue;
            const double *a = A[k / 2], *bb = B[k / 2];
            /* The box is beyond edge e's plane when n . (p - eye) > M at its
             * corners: M far above the rounding of the rays' directions and
             * of the slab test (a few ulps of the distances), so no ray of
             * the cone passes the box test. n . q is affine in e: each corner
             * bounds e on one side (where its slope ga is near its rounding,
             * |c| is far beyond 1 or the corner's f within M/2 of M for every
             * |e| <= 1: either way no e is taken wrongly). (|e| <= 0.51: the
             * image and its pad.) The cone is also in front of the eye (g . d
             * = |beta| > 0 for g = sb UV), so in n - lambda g . d <= 0 for
             * every lambda >= 0: planes turned about u or v, which part a box
             * that reaches behind the eye (a floor) from the rays above it. */
            double g[3];
            for (int i = 0; i < 3; i++)
                g[i] = sb * UV[i];
            /* With lambda, corner b asks a e + b lambda > c (constant M0 and
             * M1 lambda, M1 lambda for the turned plane's margin): lambda
             * eliminated pair by pair (a lower bound on lambda below every
             * upper one, lambda >= 0 a lower one), which leaves bounds on e. */
            const double M0 = 1e-7 * (norm1(a) + 0.6 * norm1(bb)) * size, M1 = 1e-7 * norm1(g) * size;
            double ca[9], cb[9], cc[9];
            for (int b = 0; b < 8; b++)
                ca[b] = sign[k] * dot3(bb, q[b]), cb[b] = -(dot3(g, q[b]) + M1), cc[b] = M0 - sign[k] * dot3(a, q[b]);
            ca[8] = 0, cb[8] = 1, cc[8] = 0; /* (lambda >= 0: > 0 claims no more) */
            double lo = -1, hi = 1; /* (|e| < 1) */
            for (int i = 0; i < 9; i++) {
                if (cb[i] == 0) { /* a e > c */
                    double c = cc[i] / ca[i];
                    if (!isfinite(c))
                        lo = INFINITY;
                    else if (ca[i] > 0)
                        lo = fmax(lo, c);
                    else
                        hi = fmin(hi, c);
                    continue;
                }
                if (cb[i] < 0)
                    continue;
                for (int j = 0; j < 9; j++) { /* i: lambda > (c_i - a_i e) / b_i; j: lambda < (c_j - a_j e) / b_j */
                    if (!(cb[j] < 0))
                        continue;
                    double sl = ca[j] / cb[j] - ca[i] / cb[i], r = cc[j] / cb[j] - cc[i] / cb[i], c = r / sl;
                    if (!isfinite(c))
                        lo = INFINITY; /* (no claim) */
                    else if (sl > 0)
                        hi = fmin(hi, c);
                    else
                        lo = fmax(lo, c);
                }
            }
            if (lo < hi)
                cull[0] = lo, cull[1] = hi;
        }
    }
    pe->n_aimed = ps->obj.n;
}

#ifdef __x86_64__
/* load_rays' transposition four rays at a time in AVX2 registers: each ray's
 * org and dir.x as one load, its dir.y, dir.z as another (moves only: the
 * same bits). */
__attribute__((target("avx2"))) static void load_rays_avx2(packet_rays *pr, const ray r[SCENE_PACKET_SIZE],
                                                            const int q[SCENE_PACKET_SIZE])
{
    for (int i = 0; i < SCENE_PACKET_SIZE; i += 4) {
        const double *a = &r[q[i]].org.x, *b = &r[q[i + 1]].org.x, *c = &r[q[i + 2]].org.x,
                     *d = &r[q[i + 3]].org.x;
        __m256d va = _mm256_loadu_pd(a), vb = _mm256_loadu_pd(b), vc = _mm256_loadu_pd(c), vd = _mm256_loadu_pd(d);
        __m256d t0 = _mm256_unpacklo_pd(va, vb), t1 = _mm256_unpackhi_pd(va, vb); /* a0 b0 a2 b2, a1 b1 a3 b3 */
        __m256d t2 = _mm256_unpacklo_pd(vc, vd), t3 = _mm256_unpackhi_pd(vc, vd);
        _mm256_store_pd(pr->o[0] + i, _mm256_permute2f128_pd(t0, t2, 0x20));
        _mm256_store_pd(pr->o[2] + i, _mm256_permute2f128_pd(t0, t2, 0x31));
        _mm256_store_pd(pr->o[1] + i, _mm256_permute2f128_pd(t1, t3, 0x20));
        _mm256_store_pd(pr->d[0] + i, _mm256_permute2f128_pd(t1, t3, 0x31));
        __m256d ac = _mm256_insertf128_pd(_mm256_castpd128_pd256(_mm_loadu_pd(a + 4)), _mm_loadu_pd(c + 4), 1);
        __m256d bd = _mm256_insertf128_pd(_mm256_castpd128_pd256(_mm_loadu_pd(b + 4)), _mm_loadu_pd(d + 4), 1);
        _mm256_store_pd(pr->d[1] + i, _mm256_unpacklo_pd(ac, bd));
        _mm256_store_pd(pr->d[2] + i, _mm256_unpackhi_pd(ac, bd));
    }
}
#endif

void packet_load_rays(packet_rays *pr, const ray r[SCENE_PACKET_SIZE], unsigned active, const double *t_max)
{
    int first = __builtin_ctz(active);
#ifdef __x86_64__
    if (packet_kernels_use_avx2()) {
        int q[SCENE_PACKET_SIZE];
        for (int i = 0; i < SCENE_PACKET_SIZE; i++) {
            q[i] = active >> i & 1 ? i : first;
            pr->tmax[i] = t_max ? t_max[q[i]] : INFINITY;
        }
        load_rays_avx2(pr, r, q);
        return;
    }
#endif
    for (int i = 0; i < SCENE_PACKET_SIZE; i += 2) {
        int qa = active >> i & 1 ? i : first, qb = active >> (i + 1) & 1 ? i + 1 : first;
#ifdef __SSE2__
        /* two rays' six coordinates as three pairs each, interleaved */
        _Static_assert(sizeof(ray) == 6 * sizeof(double), "a ray is its six coordinates");
        const double *a = &r[qa].org.x, *b = &r[qb].org.x;
        __m128d a0 = _mm_loadu_pd(a), a1 = _mm_loadu_pd(a + 2), a2 = _mm_loadu_pd(a + 4);
        __m128d b0 = _mm_loadu_pd(b), b1 = _mm_loadu_pd(b + 2), b2 = _mm_loadu_pd(b + 4);
        _mm_store_pd(pr->o[0] + i, _mm_unpacklo_pd(a0, b0));
        _mm_store_pd(pr->o[1] + i, _mm_unpackhi_pd(a0, b0));
        _mm_store_pd(pr->o[2] + i, _mm_unpacklo_pd(a1, b1));
        _mm_store_pd(pr->d[0] + i, _mm_unpackhi_pd(a1, b1));
        _mm_store_pd(pr->d[1] + i, _mm_unpacklo_pd(a2, b2));
        _mm_store_pd(pr->d[2] + i, _mm_unpackhi_pd(a2, b2));
#else
        for (int k = 0; k < 2; k++) {
            const ray *q = &r[k ? qb : qa];
            pr->o[0][i + k] = q->org.x, pr->o[1][i + k] = q->org.y, pr->o[2][i + k] = q->org.z;
            pr->d[0][i + k] = q->dir.x, pr->d[1][i + k] = q->dir.y, pr->d[2][i + k] = q->dir.z;
        }
#endif
        pr->tmax[i] = t_max ? t_max[qa] : INFINITY;
        pr->tmax[i + 1] = t_max ? t_max[qb] : INFINITY;
    }
}

void packet_rays_complete(packet_rays *pr, int n)
{
    for (int i = 0; i < SCENE_PACKET_SIZE; i++)
        pr->tmax[i] = INFINITY;
    for (int c = 0; c < 3; c++)
        for (int i = n; i < SCENE_PACKET_SIZE; i++)
            pr->o[c][i] = pr->o[c][0], pr->d[c][i] = pr->d[c][0];
}

/* ---- closest hit --------------------------------------------------------- */

/* One ray's walk over its candidates (closest_hit in scene_trace.c): sorted
 * near first and cut once a box starts beyond the closest hit (no meshes),
 * or the tree's order with its per-leaf rule (meshes). */
typedef struct {
    uint32_t lane[OBJECT_BVH_FLAT_MAX]; /* candidates, as object lanes */
    double entry[OBJECT_BVH_FLAT_MAX];
    bool first[OBJECT_BVH_FLAT_MAX];
    size_t k, pos;
    bool sorted, take;
    double t_max;
    int best;          /* object lane of the closest hit so far, -1: none */
    bool best_lane_t;  /* its t came from the lanes (finish by the single test) */
    object_hit oh;     /* else its test's answer */
} walk;

/* Advances w until it is done (returns -1) or stands at a mesh the packet
 * kernel answers (returns its object lane). */
static inline __attribute__((always_inline)) int walk_run(walk *w, const packet_scene *ps, const scene *s,
                                                         const packet_lanes *pl, int i, const ray *r,
                                                         bool course_ties)
{
    for (; w->pos < w->k; w->pos++) {
        size_t p = w->pos;
        if (w->sorted) {
            if (!(w->entry[p] <= w->t_max))
                break;
        } else {
            if (w->first[p])
                w->take = w->entry[p] <= w->t_max;
            if (!w->take)
                continue;
        }
        uint32_t j = w->lane[p];
        const object *o = &s->objects[ps->id[j]];
        if (ps->obj.shape[j] != PACKET_SHAPE_OTHER) {
            double t = pl->t[j][i];
            if (t < w->t_max)
                w->t_max = t, w->best = (int)j, w->best_lane_t = true;
        } else if (o->kind == OBJ_MESH) {
            return (int)j;
        } else {
            object_hit oh;
            double t = intersect_object(s, o, r, w->t_max, &oh, course_ties);
            if (t < w->t_max)
                w->t_max = t, w->best = (int)j, w->best_lane_t = false, w->oh = oh;
        }
    }
    w->pos = w->k;
    return -1;
}

/* packet_rays_finite in AVX2 lanes: x - x is 0 exactly where x is finite. */
#ifdef __x86_64__
__attribute__((target("avx2"))) static unsigned finite_rays_avx2(const packet_rays *pr, unsigned m)
{
    const __m256d one = _mm256_set1_pd(1.0), zero = _mm256_setzero_pd();
    unsigned finite = 0;
    for (int g = 0; g < SCENE_PACKET_SIZE; g += 4) {
        __m256d sum = zero;
        for (int c = 0; c < 3; c++) {
            __m256d inv = _mm256_div_pd(one, _mm256_load_pd(pr->d[c] + g)), o = _mm256_load_pd(pr->o[c] + g);
            sum = _mm256_add_pd(sum, _mm256_add_pd(_mm256_sub_pd(inv, inv), _mm256_sub_pd(o, o)));
        }
        finite |= (unsigned)_mm256_movemask_pd(_mm256_cmp_pd(sum, zero, _CMP_EQ_OQ)) << g;
    }
    return finite & m;
}
#endif

unsigned packet_rays_finite(const packet_scene *ps, const packet_rays *pr, unsigned m)
{
#ifdef __x86_64__
    if (packet_lanes_avx2_on(ps))
        return finite_rays_avx2(pr, m);
#else
    (void)ps;
#endif
    unsigned finite = 0;
    for (; m; m &= m - 1) {
        int i = __builtin_ctz(m);
        bool all = true;
        for (int c = 0; c < 3; c++)
            all &= isfinite(1.0 / pr->d[c][i]) && isfinite(pr->o[c][i]);
        finite |= (unsigned)all << i;
    }
    return finite;
}

#ifdef __x86_64__
/* packet_mesh_lane for the rays of at towards a mesh placed by the identity,
 * four lanes an instruction from pr's lanes: object_ray's identity short cut
 * (o + 0; each direction component plus the others times 0, in its order),
 * its floats, and the rays q transposed back (moves only), for all eight
 * lanes (t_max infinite outside at). Returns the rays
 * of at whose origin or direction does not sum finite: those take
 * packet_mesh_lane (xf_ray_to_object). */
__attribute__((target("avx2"))) static unsigned identity_mesh_lanes_avx2(mesh_ray8 *mr, const packet_rays *pr,
                                                                          unsigned at,
                                                                          const double t_max[SCENE_PACKET_SIZE],
                                                                          ray q[SCENE_PACKET_SIZE])
{
    const __m256d zero = _mm256_setzero_pd(), flt_max = _mm256_set1_pd(FLT_MAX);
    unsigned left = 0;
    for (int g = 0; g < SCENE_PACKET_SIZE; g += 4) { /* every lane: those outside at hold finite rays too */
        __m256d o[3], d[3], qo[3];
        for (int c = 0; c < 3; c++)
            o[c] = _mm256_load_pd(pr->o[c] + g), d[c] = _mm256_load_pd(pr->d[c] + g),
            qo[c] = _mm256_add_pd(o[c], zero);
        __m256d z0 = _mm256_mul_pd(d[0], zero), z1 = _mm256_mul_pd(d[1], zero), z2 = _mm256_mul_pd(d[2], zero);
        __m256d qd[3] = {_mm256_add_pd(_mm256_add_pd(d[0], z1), z2), _mm256_add_pd(_mm256_add_pd(z0, d[1]), z2),
                         _mm256_add_pd(_mm256_add_pd(z0, z1), d[2])};
        __m256d so = _mm256_add_pd(_mm256_add_pd(o[0], o[1]), o[2]), sd = _mm256_add_pd(_mm256_add_pd(d[0], d[1]), d[2]);
        __m256d ok = _mm256_and_pd(_mm256_cmp_pd(_mm256_sub_pd(so, so), zero, _CMP_EQ_OQ),
                                   _mm256_cmp_pd(_mm256_sub_pd(sd, sd), zero, _CMP_EQ_OQ));
        left |= (unsigned)(~_mm256_movemask_pd(ok) & 15) << g;
        for (int c = 0; c < 3; c++) {
            _mm_store_ps(&mr->org[c][g], _mm256_cvtpd_ps(qo[c]));
            _mm_store_ps(&mr->dir[c][g], _mm256_cvtpd_ps(qd[c]));
        }
        __m256d tm = _mm256_loadu_pd(t_max + g);
        _mm_store_ps(&mr->tnear[g], _mm_set1_ps(FLT_MIN));
        _mm_store_ps(&mr->tfar[g], _mm_blendv_ps(_mm_set1_ps(INFINITY), _mm256_cvtpd_ps(tm),
                                                 _mm256_cvtpd_ps(_mm256_cmp_pd(tm, flt_max, _CMP_LT_OQ))));
        /* rows org x, y, z, dir x as each ray's first four doubles; dir y, z as its last two */
        __m256d t0 = _mm256_unpacklo_pd(qo[0], qo[1]), t1 = _mm256_unpackhi_pd(qo[0], qo[1]);
        __m256d t2 = _mm256_unpacklo_pd(qo[2], qd[0]), t3 = _mm256_unpackhi_pd(qo[2], qd[0]);
        __m256d yz0 = _mm256_unpacklo_pd(qd[1], qd[2]), yz1 = _mm256_unpackhi_pd(qd[1], qd[2]);
        _mm256_storeu_pd(&q[g].org.x, _mm256_permute2f128_pd(t0, t2, 0x20));
        _mm256_storeu_pd(&q[g + 1].org.x, _mm256_permute2f128_pd(t1, t3, 0x20));
        _mm256_storeu_pd(&q[g + 2].org.x, _mm256_permute2f128_pd(t0, t2, 0x31));
        _mm256_storeu_pd(&q[g + 3].org.x, _mm256_permute2f128_pd(t1, t3, 0x31));
        _mm_storeu_pd(&q[g].dir.y, _mm256_castpd256_pd128(yz0));
        _mm_storeu_pd(&q[g + 1].dir.y, _mm256_castpd256_pd128(yz1));
        _mm_storeu_pd(&q[g + 2].dir.y, _mm256_extractf128_pd(yz0, 1));
        _mm_storeu_pd(&q[g + 3].dir.y, _mm256_extractf128_pd(yz1, 1));
    }
    return left & at;
}
#endif

/* objs: where ps->lane_lists, bit j whether ray i meets object lane j's box
 * (the lanes' box tests); finite: whether ray i's 1/d and origin are
 * finite (packet_rays_finite). */
static void walk_start(walk *w, const packet_scene *ps, const scene *s, const packet_lanes *pl, int i, const ray *r,
                       unsigned objs, bool finite)
{
    w->k = w->pos = 0;
    w->take = false;
    w->t_max = INFINITY;
    w->best = -1;
    w->sorted = s->n_meshes == 0;
    if (w->sorted) {
        /* object_bvh_flat_candidates' list in lane order, then closest_hit's
         * stable insertion sort by entry */
        for (size_t j = 0; j < ps->obj.n; j++) {
            if (!(pl->box[j] >> i & 1))
                continue;
            double e = pl->entry[j][i];
            size_t q = w->k++;
            for (; q > 0 && w->entry[q - 1] > e; q--)
                w->lane[q] = w->lane[q - 1], w->entry[q] = w->entry[q - 1];
            w->lane[q] = (uint32_t)j, w->entry[q] = e;
        }
        return;
    }
    if (ps->single) { /* object_bvh_flat_closest's list from the lane's box test */
        if (pl->box[0] >> i & 1)
            w->lane[0] = 0, w->entry[0] = pl->entry[0][i], w->first[0] = true, w->k = 1;
        return;
    }
    uint32_t leaves[OBJECT_BVH_FLAT_MAX];
    if (ps->lane_lists) {
        /* object_bvh_flat_closest's short cut from the lanes' box tests (the
         * same slab tests, bit for bit): no object's box met, nothing listed;
         * one met with finite 1/d and origin: that object alone with its
         * leaf's entry (its own box's for a leaf of its own). Else its whole
         * walk. */
        if (!objs)
            return;
        if (!(objs & (objs - 1))) {
            int j = __builtin_ctz(objs);
            if (finite) {
                w->entry[0] = ps->own_leaf >> j & 1 ? pl->entry[j][i]
                                                    : object_bvh_flat_leaf_entry(s->accel->bvh, (size_t)j, r, INFINITY);
                w->lane[0] = (uint32_t)j, w->first[0] = true, w->k = 1;
                return;
            }
        } else {
            w->k = object_bvh_flat_closest_walk(s->accel->bvh, r, INFINITY, leaves, w->entry, w->first);
            for (size_t p = 0; p < w->k; p++)
                w->lane[p] = (uint32_t)ps->lane_of_leaf[leaves[p]];
            return;
        }
    }
    w->k = object_bvh_flat_closest(s->accel->bvh, r, INFINITY, leaves, w->entry, w->first);
    for (size_t p = 0; p < w->k; p++)
        w->lane[p] = (uint32_t)ps->lane_of_leaf[leaves[p]];
}

/* closest_hit's walk for a scene of the lanes' shapes only, from the
 * lanes: the candidates sorted near first (stable), visited while they
 * start before the closest hit so far. Returns the winner's object lane
 * (-1: none) and its t in *t. */
static int analytic_closest(const packet_scene *ps, const packet_lanes *pl, int i, double *t)
{
    uint32_t lane[OBJECT_BVH_FLAT_MAX];
    double entry[OBJECT_BVH_FLAT_MAX];
    size_t k = 0;
    for (size_t j = 0; j < ps->obj.n; j++) {
        if (!(pl->box[j] >> i & 1))
            continue;
        double e = pl->entry[j][i];
        size_t q = k++;
        for (; q > 0 && entry[q - 1] > e; q--)
            lane[q] = lane[q - 1], entry[q] = entry[q - 1];
        lane[q] = (uint32_t)j, entry[q] = e;
    }
    double t_max = INFINITY;
    int best = -1;
    for (size_t p = 0; p < k && entry[p] <= t_max; p++) {
        double tj = pl->t[lane[p]][i];
        if (tj < t_max)
            t_max = tj, best = (int)lane[p];
    }
    *t = t_max;
    return best;
}

#ifdef __x86_64__
/* texture_checker_odd(t, x + 0.5, y + 0.5) for the lanes of m (x, y the
 * square hits' rows): the same products, their floors (exact), and the
 * parity of their sum (exact below 2^53) as floor(s / 2) != s / 2. Lanes
 * where |u c| or |v c| reaches 2^52 (or is not a number) are left in *far
 * for texture_checker_odd. */
__attribute__((target("avx2"))) static unsigned checker_odd_avx2(const texture *tx, const double *x, const double *y,
                                                                  unsigned m, unsigned *far)
{
    const __m256d half = _mm256_set1_pd(0.5), c = _mm256_set1_pd(tx->checks_per_unit);
    const __m256d big = _mm256_set1_pd(4503599627370496.0), sign = _mm256_set1_pd(-0.0);
    unsigned odd = 0, out = 0;
    for (int g = 0; g < SCENE_PACKET_SIZE; g += 4) {
        if (!(m >> g & 15))
            continue;
        __m256d a = _mm256_mul_pd(_mm256_add_pd(_mm256_load_pd(x + g), half), c);
        __m256d b = _mm256_mul_pd(_mm256_add_pd(_mm256_load_pd(y + g), half), c);
        __m256d near = _mm256_and_pd(_mm256_cmp_pd(_mm256_andnot_pd(sign, a), big, _CMP_LT_OQ),
                                     _mm256_cmp_pd(_mm256_andnot_pd(sign, b), big, _CMP_LT_OQ));
        __m256d sum = _mm256_add_pd(_mm256_floor_pd(a), _mm256_floor_pd(b));
        __m256d h = _mm256_mul_pd(sum, half);
        __m256d is_odd = _mm256_and_pd(near, _mm256_cmp_pd(_mm256_floor_pd(h), h, _CMP_NEQ_OQ));
        odd |= (unsigned)_mm256_movemask_pd(is_odd) << g;
        out |= (unsigned)(~_mm256_movemask_pd(near) & 15) << g;
    }
    *far = out & m;
    return odd & m;
}
#endif

/* The odd squares of a checkered square's hits (rays m, object lane j). */
static unsigned square_checker_odd(const packet_scene *ps, const packet_lanes *pl, int j, unsigned m)
{
    const texture *tx = ps->checker[j];
    unsigned odd = 0, far = m;
#ifdef __x86_64__
    if (packet_lanes_avx2_on(ps))
        odd = checker_odd_avx2(tx, pl->p[0][j], pl->p[1][j], m, &far);
#endif
    for (; far; far &= far - 1) {
        int i = __builtin_ctz(far);
        odd |= (unsigned)texture_checker_odd(tx, pl->p[0][j][i] + 0.5, pl->p[1][j][i] + 0.5) << i;
    }
    return odd;
}

#ifdef __x86_64__
_Static_assert(offsetof(surface_hit, p) == 8 && offsetof(surface_hit, p_err) == 32 && offsetof(surface_hit, ng) == 56 &&
                   offsetof(surface_hit, ns) == 80 && offsetof(surface_hit, u) == 104 &&
                   offsetof(surface_interaction, hit) == 0,
               "finished_rows_avx2's three rows of a record: t p, p_err ng.x, ng.yz ns.xy");

/* The rows' transposition: lane k of a0 .. a3 into r[k] (moves only). */
__attribute__((target("avx2"))) static inline void transpose4(__m256d a0, __m256d a1, __m256d a2, __m256d a3,
                                                              __m256d r[4])
{
    __m256d t0 = _mm256_unpacklo_pd(a0, a1), t1 = _mm256_unpackhi_pd(a0, a1); /* a0[0] a1[0] a0[2] a1[2], ... */
    __m256d t2 = _mm256_unpacklo_pd(a2, a3), t3 = _mm256_unpackhi_pd(a2, a3);
    r[0] = _mm256_permute2f128_pd(t0, t2, 0x20), r[1] = _mm256_permute2f128_pd(t1, t3, 0x20);
    r[2] = _mm256_permute2f128_pd(t0, t2, 0x31), r[3] = _mm256_permute2f128_pd(t1, t3, 0x31);
}

/* finished_rows four lanes at a time: the arrays' rows transposed into the
 * records' first 96 bytes (t, p, p_err, ng, ns.x, ns.y), three 4x4
 * transpositions and twelve stores a group instead of ~20 scalar moves a
 * hit. Every lane of a group with a hit is written (the records of lanes
 * without one are not read). */
__attribute__((target("avx2"))) static void finished_rows_avx2(surface_interaction si[SCENE_PACKET_SIZE],
                                                                const packet_finish *pf, const double *t, unsigned hit)
{
    for (int g = 0; g < SCENE_PACKET_SIZE; g += 4) {
        if (!(hit >> g & 15))
            continue;
        __m256d ng0 = _mm256_load_pd(pf->ng[0] + g), ng1 = _mm256_load_pd(pf->ng[1] + g);
        __m256d r[4];
        transpose4(_mm256_load_pd(t + g), _mm256_load_pd(pf->p[0] + g), _mm256_load_pd(pf->p[1] + g),
                   _mm256_load_pd(pf->p[2] + g), r);
        for (int k = 0; k < 4; k++)
            _mm256_storeu_pd(&si[g + k].hit.t, r[k]);
        transpose4(_mm256_load_pd(pf->p_err[0] + g), _mm256_load_pd(pf->p_err[1] + g),
                   _mm256_load_pd(pf->p_err[2] + g), ng0, r);
        for (int k = 0; k < 4; k++)
            _mm256_storeu_pd(&si[g + k].hit.p_err.x, r[k]);
        transpose4(ng1, _mm256_load_pd(pf->ng[2] + g), ng0, ng1, r);
        for (int k = 0; k < 4; k++)
            _mm256_storeu_pd(&si[g + k].hit.ng.y, r[k]);
    }
}
#endif

/* The records' t, p, p_err, ng and ns but for ns.z from the finish's
 * arrays, for the rays of hit (t: the rays' t). */
static void finished_rows(const packet_scene *ps, surface_interaction si[SCENE_PACKET_SIZE], const packet_finish *pf,
                          const double *t, unsigned hit)
{
#ifdef __x86_64__
    if (packet_lanes_avx2_on(ps)) {
        finished_rows_avx2(si, pf, t, hit);
        return;
    }
#else
    (void)ps;
#endif
    for (unsigned m = hit; m; m &= m - 1) {
        int i = __builtin_ctz(m);
        surface_hit *h = &si[i].hit;
        h->t = t[i];
        h->p = v3(pf->p[0][i], pf->p[1][i], pf->p[2][i]);
        h->p_err = v3(pf->p_err[0][i], pf->p_err[1][i], pf->p_err[2][i]);
        h->ng = v3(pf->ng[0][i], pf->ng[1][i], pf->ng[2][i]);
        h->ns.x = h->ng.x, h->ns.y = h->ng.y;
    }
}

/* What every analytic hit of object id has but for its uv and part: the
 * record's fields from object to its end (object, prim, b1, b2, part, flat,
 * open, ns_turned) and the media (scene_trace_finish: analytic shapes hide
 * no face, course_may_hide), made once an object and copied by a move or
 * two a hit, not eight stores. */
typedef struct {
    unsigned char tail[sizeof(surface_hit) - offsetof(surface_hit, object)];
    int media[2];
} hit_consts;

_Static_assert(offsetof(surface_interaction, medium_outside) == offsetof(surface_interaction, medium_inside) + sizeof(int),
               "the media as one copy");

static inline hit_consts hit_consts_make(uint32_t id, bool flat, bool open)
{
#define TAIL(field) (c.tail + (offsetof(surface_hit, field) - offsetof(surface_hit, object)))
    hit_consts c;
    memset(&c, 0, sizeof c);
    memcpy(TAIL(object), &id, sizeof id);
    memcpy(TAIL(flat), &flat, sizeof flat);
    memcpy(TAIL(open), &open, sizeof open);
#undef TAIL
    c.media[0] = (int)id, c.media[1] = -1;
    return c;
}

/* What every analytic hit gets from the finish (ray i) besides
 * finished_rows'. */
static inline __attribute__((always_inline)) void finished_hit(surface_interaction *x, const packet_finish *pf,
                                                               int i, const hit_consts *c)
{
    x->hit.ns.z = pf->ng[2][i];
    memcpy(&x->hit.object, c->tail, sizeof c->tail);
    memcpy(&x->medium_inside, c->media, sizeof c->media);
}

/* finished_hit and a square's uv (ray i, object lane j). */
static inline __attribute__((always_inline)) void square_hit(surface_interaction *x, const packet_finish *pf,
                                                             const packet_lanes *pl, int j, int i, const hit_consts *c)
{
    finished_hit(x, pf, i, c);
    x->hit.u = pl->p[0][j][i] + 0.5;
    x->hit.v = pl->p[1][j][i] + 0.5;
}

/* The material a hit of object lane j shades with: by reference where the
 * hit resolves nothing (scene_trace_finish's part for analytic shapes). */
static inline const material *lane_material(const packet_scene *ps, const scene *s, int j, const material *mat,
                                            surface_interaction *x)
{
    int form = ps->mat_form[j];
    return form == PACKET_MATERIAL_OWN       ? mat
           : form == PACKET_MATERIAL_CHECKER ? &ps->checker_mat[j][texture_checker_odd(ps->checker[j], x->hit.u, x->hit.v)]
                                             : surface_material_ref(s, &x->hit, &x->material);
}

/* scene_trace_packet where ps->analytic: the hits found and finished in the
 * lanes; what closest_finish does besides (finish_closest in scene_trace.c)
 * for the lanes' shapes, then what scene_trace_finish does for them. Written
 * out object by object: the shape, the material's form and the constants of
 * a hit are the object's. The finish's arrays go to *hits unless NULL
 * (scene_trace_packet_hits). Inlined in both callers: a call costs more than
 * the hand-over saves. */
static inline __attribute__((always_inline)) unsigned trace_analytic(const packet_scene *ps, const scene *s,
                                                                     const ray r[SCENE_PACKET_SIZE],
                                                                     const packet_rays *given, unsigned active,
                                                                     surface_interaction si[SCENE_PACKET_SIZE],
                                                                     packet_finish *hits, const packet_eye *eye,
                                                                     unsigned misses)
{
    packet_rays own;
    packet_lanes pl;
    const packet_rays *pr = given;
    if (!pr)
        packet_load_rays(&own, r, active, NULL), pr = &own;
    _Alignas(32) double win[SCENE_PACKET_SIZE], t[SCENE_PACKET_SIZE];
    uint8_t wins[OBJECT_BVH_FLAT_MAX] = {0}; /* (the finish reads all of it) */
    packet_finish own_finish, *pf = hits ? hits : &own_finish;
    unsigned hit = 0;
    if (eye && misses == (1u << ps->obj.n) - 1)
        return 0; /* (no ray meets any box: the kernel's answer) */
    if (ps->obj.n <= PACKET_WALK_MAX) {
        hit = run_hits(ps, eye, misses, pr, active, &pl, win, t, wins, pf);
    } else {
        run_lanes(ps, pr, active, true, &pl);
        for (unsigned m = active; m; m &= m - 1) {
            int i = __builtin_ctz(m), j = analytic_closest(ps, &pl, i, &t[i]);
            win[i] = j;
            if (j >= 0)
                wins[j] |= (uint8_t)(1u << i), hit |= 1u << i;
        }
        if (hit)
            run_finish(ps, &pl, win, wins, pf);
    }
    if (!hit)
        return 0;
    finished_rows(ps, si, pf, t, hit);
    for (int j = 0; j < (int)ps->obj.n; j++) {
        unsigned mj = wins[j];
        if (!mj)
            continue;
        uint32_t id = ps->id[j];
        const object *o = &s->objects[id];
        const material *mat = &s->materials[o->material];
        int shape = ps->obj.shape[j];
        /* (each form's loop of its own: no test of the form a hit) */
        if (shape == PACKET_SHAPE_SQUARE) {
            const hit_consts hc = hit_consts_make(id, true, true);
            if (ps->mat_form[j] == PACKET_MATERIAL_CHECKER) {
                const unsigned odd = square_checker_odd(ps, &pl, j, mj);
                const material *const form[2] = {&ps->checker_mat[j][0], &ps->checker_mat[j][1]};
                for (unsigned m = mj; m; m &= m - 1) {
                    int i = __builtin_ctz(m);
                    square_hit(&si[i], pf, &pl, j, i, &hc);
                    si[i].mat = form[odd >> i & 1];
                }
            } else {
                for (unsigned m = mj; m; m &= m - 1) {
                    int i = __builtin_ctz(m);
                    square_hit(&si[i], pf, &pl, j, i, &hc);
                    si[i].mat = lane_material(ps, s, j, mat, &si[i]);
                }
            }
        } else if (shape == PACKET_SHAPE_SPHERE) {
            const hit_consts hc = hit_consts_make(id, false, false);
            if (ps->mat_form[j] == PACKET_MATERIAL_OWN) { /* no maps: no uv read */
                for (unsigned m = mj; m; m &= m - 1) {
                    int i = __builtin_ctz(m);
                    finished_hit(&si[i], pf, i, &hc);
                    si[i].hit.u = si[i].hit.v = 0;
                    si[i].mat = mat;
                }
            } else {
                for (unsigned m = mj; m; m &= m - 1) {
                    int i = __builtin_ctz(m);
                    surface_interaction *x = &si[i];
                    finished_hit(x, pf, i, &hc);
                    x->hit.u = x->hit.v = 0;
                    sphere_uv(v3(pl.p[0][j][i], pl.p[1][j][i], pl.p[2][j][i]), &x->hit.u, &x->hit.v);
                    x->mat = lane_material(ps, s, j, mat, x);
                }
            }
        } else if (shape == PACKET_SHAPE_BOX) {
            const hit_consts hc = hit_consts_make(id, false, false);
            for (unsigned m = mj; m; m &= m - 1) {
                int i = __builtin_ctz(m);
                surface_interaction *x = &si[i];
                finished_hit(x, pf, i, &hc);
                surface_hit *h = &x->hit;
                int face = (int)pl.p[6][j][i];
                h->part = face;
                if (mat->model == SHADING_COURSE) { /* course_shape_hit_applies: the course's uv, from p and face */
                    shape_hit sh = {.p = v3(pl.p[0][j][i], pl.p[1][j][i], pl.p[2][j][i]), .part = face};
                    course_shape_hit(o, &sh, h);
                } else {
                    shape_hit sh;
                    packet_lane_hit(&pl, j, i, PACKET_SHAPE_BOX, t[i], &sh);
                    h->u = sh.u, h->v = sh.v;
                }
                x->mat = lane_material(ps, s, j, mat, x);
            }
        } else { /* a cylinder */
            const hit_consts hc = hit_consts_make(id, false, shape == PACKET_SHAPE_CYLINDER);
            for (unsigned m = mj; m; m &= m - 1) {
                int i = __builtin_ctz(m);
                surface_interaction *x = &si[i];
                finished_hit(x, pf, i, &hc);
                surface_hit *h = &x->hit;
                shape_hit sh;
                packet_lane_hit(&pl, j, i, shape, t[i], &sh);
                h->u = sh.u, h->v = sh.v;
                h->part = sh.part;
                x->mat = lane_material(ps, s, j, mat, x);
            }
        }
    }
    return hit;
}

unsigned scene_trace_packet(const packet_scene *ps, const scene *s, const ray r[SCENE_PACKET_SIZE], unsigned active,
                            ray_kind kind, bool course_ties, surface_interaction si[SCENE_PACKET_SIZE])
{
    return scene_trace_packet_lanes(ps, s, r, NULL, active, kind, course_ties, si);
}

unsigned scene_trace_packet_hits(const packet_scene *ps, const scene *s, const ray r[SCENE_PACKET_SIZE],
                                 const packet_rays *given, unsigned active, ray_kind kind, bool course_ties,
                                 surface_interaction si[SCENE_PACKET_SIZE], packet_finish *hits, bool *arrays)
{
    active &= (1u << SCENE_PACKET_SIZE) - 1;
    *arrays = ps->flat && ps->analytic && active;
    if (*arrays)
        return trace_analytic(ps, s, r, given, active, si, hits, NULL, 0);
    return scene_trace_packet_lanes(ps, s, r, given, active, kind, course_ties, si);
}

unsigned scene_trace_packet_eye(const packet_scene *ps, const packet_eye *pe, unsigned misses, const scene *s,
                                const ray r[SCENE_PACKET_SIZE], const packet_rays *pr, unsigned active,
                                bool course_ties, surface_interaction si[SCENE_PACKET_SIZE], packet_finish *hits,
                                bool *arrays)
{
    active &= (1u << SCENE_PACKET_SIZE) - 1;
    *arrays = ps->flat && ps->analytic && active;
    if (*arrays)
        return trace_analytic(ps, s, r, pr, active, si, hits, pe, misses);
    return scene_trace_packet_lanes(ps, s, r, pr, active, RAY_CAMERA, course_ties, si);
}

unsigned scene_trace_packet_lanes(const packet_scene *ps, const scene *s, const ray r[SCENE_PACKET_SIZE],
                                  const packet_rays *given, unsigned active, ray_kind kind, bool course_ties,
                                  surface_interaction si[SCENE_PACKET_SIZE])
{
    active &= (1u << SCENE_PACKET_SIZE) - 1;
    if (!ps->flat) {
        unsigned found = 0;
        for (unsigned m = active; m; m &= m - 1) {
            int i = __builtin_ctz(m);
            if (scene_trace(s, &r[i], kind, course_ties, &si[i], NULL))
                found |= 1u << i;
        }
        return found;
    }
    if (!active)
        return 0;
    if (ps->analytic)
        return trace_analytic(ps, s, r, given, active, si, NULL, NULL, 0); /* (no course ties: no meshes) */
    packet_rays own;
    packet_lanes pl;
    const packet_rays *pr = given;
    if (ps->closest_lanes) {
        if (!pr)
            packet_load_rays(&own, r, active, NULL), pr = &own;
        run_lanes(ps, pr, active, true, &pl);
    }
    walk w[SCENE_PACKET_SIZE];
    int waiting[SCENE_PACKET_SIZE];
    unsigned pending = 0;
    /* With meshes (and not one object alone) each ray's walk comes from
     * object_bvh_flat_closest, which lists nothing when the root's box is
     * missed: that test for the whole packet first, in vector lanes
     * (trimesh1: 41% of its eye rays escape), then the walks of the rest. */
    unsigned meets = active;
    if (s->n_meshes && !ps->single) {
        if (!pr)
            packet_load_rays(&own, r, active, NULL), pr = &own;
        meets = object_bvh_flat_root_packet(s->accel->bvh, pr->o, pr->d, active, INFINITY);
    }
    /* Above two objects, the objects' boxes for the rays that meet the root,
     * in the lanes (once a packet, not once a ray), as each ray's list of
     * the objects met (walk_start). */
    unsigned objs[SCENE_PACKET_SIZE] = {0}, finite = 0;
    if (ps->lane_lists && meets) {
        if (!ps->closest_lanes)
            run_lanes(ps, pr, meets, false, &pl);
        for (size_t j = 0; j < ps->obj.n; j++)
            for (unsigned m = pl.box[j] & meets; m; m &= m - 1)
                objs[__builtin_ctz(m)] |= 1u << j;
        finite = packet_rays_finite(ps, pr, meets);
    }
    for (unsigned m = active; m; m &= m - 1) {
        int i = __builtin_ctz(m);
        if (!(meets >> i & 1)) {
            w[i].k = w[i].pos = 0, w[i].t_max = INFINITY, w[i].best = -1;
            continue;
        }
        walk_start(&w[i], ps, s, &pl, i, &r[i], objs[i], finite >> i & 1);
        waiting[i] = walk_run(&w[i], ps, s, &pl, i, &r[i], course_ties);
        if (waiting[i] >= 0)
            pending |= 1u << i;
    }
    /* Rays standing at a mesh: the first one's mesh, for every ray at it, in
     * one packet query; then those rays walk on. */
    while (pending) {
        int j = waiting[__builtin_ctz(pending)];
        const object *o = &s->objects[ps->id[j]];
        const mesh *me = s->meshes[o->mesh];
        mesh_ray8 mr;
        ray q[SCENE_PACKET_SIZE];
        unsigned at = 0;
        for (unsigned m = pending; m; m &= m - 1) {
            int i = __builtin_ctz(m);
            at |= (unsigned)(waiting[i] == j) << i;
        }
        unsigned one_by_one = at;
#ifdef __x86_64__
        if (pr && o->xf_identity && packet_lanes_avx2_on(ps)) {
            _Alignas(32) double t_max[SCENE_PACKET_SIZE];
            for (int i = 0; i < SCENE_PACKET_SIZE; i++)
                t_max[i] = at >> i & 1 ? w[i].t_max : INFINITY;
            one_by_one = identity_mesh_lanes_avx2(&mr, pr, at, t_max, q);
        }
#endif
        if (one_by_one == at)
            memset(&mr, 0, sizeof mr); /* lanes outside at: never read, but defined */
        for (unsigned m = one_by_one; m; m &= m - 1) {
            int i = __builtin_ctz(m);
            packet_mesh_lane(&mr, i, o, &r[i], w[i].t_max, &q[i]);
        }
        mesh_hit mh[MESH_PACKET_SIZE];
        unsigned hit = mesh_bvh_intersect_packet(me->bvh, &mr, at, mh);
        /* course_mesh_intersect: the BVH's closest hit stands unless the
         * course's double test finds it on an edge (the hits' tests four at a
         * time); then (rarely) the whole course query decides. */
        unsigned ties = 0;
        for (unsigned m = course_ties ? hit & at : 0; m;) {
            const mesh_hit *th[4];
            const ray *tq[4];
            int lane[4], n = 0;
            for (; m && n < 4; m &= m - 1) {
                int i = __builtin_ctz(m);
                th[n] = &mh[i], tq[n] = &q[i], lane[n++] = i;
            }
            unsigned tk = course_triangle_ties(me, th, tq, n);
            for (int k = 0; k < n; k++)
                ties |= (tk >> k & 1) << lane[k];
        }
        for (unsigned m = at; m; m &= m - 1) {
            int i = __builtin_ctz(m);
            if (ties >> i & 1) {
                hit &= ~(1u << i);
                mesh_hit c;
                if (course_mesh_intersect(me, &q[i], w[i].t_max, &c))
                    hit |= 1u << i, mh[i] = c;
            }
            if (hit >> i & 1 && mh[i].t < w[i].t_max) {
                w[i].t_max = mh[i].t, w[i].best = j, w[i].best_lane_t = false;
                w[i].oh.mh = mh[i];
            }
            w[i].pos++;
            waiting[i] = walk_run(&w[i], ps, s, &pl, i, &r[i], course_ties);
            if (waiting[i] < 0)
                pending &= ~(1u << i);
        }
    }
    const scene_accel *a = s->accel;
    unsigned found = 0, at_mesh = 0;
    double t_at[SCENE_PACKET_SIZE];
    const uint32_t mesh_lanes = packet_lanes_avx2_on(ps) ? ps->mesh_lanes : 0;
    for (unsigned m = active; m; m &= m - 1) {
        int i = __builtin_ctz(m);
        walk *wi = &w[i];
        double t_max = wi->t_max;
        uint32_t best_id = wi->best >= 0 ? ps->id[wi->best] : 0;
        bool lane_t = wi->best >= 0 && wi->best_lane_t;
        bool any = wi->best >= 0;
        for (size_t u = 0; u < a->n_unbounded; u++) {
            uint32_t id = a->unbounded[u];
            object_hit oh;
            double t = intersect_object(s, &s->objects[id], &r[i], t_max, &oh, course_ties);
            if (t < t_max)
                t_max = t, best_id = id, wi->oh = oh, lane_t = false, any = true;
        }
        if (!any)
            continue;
        if (!lane_t && wi->best >= 0 && mesh_lanes >> wi->best & 1 && best_id == ps->id[wi->best]) {
            at_mesh |= 1u << i, t_at[i] = t_max; /* finished below, in lanes */
            continue;
        }
        if (lane_t)
            packet_lane_hit(&pl, wi->best, i, ps->obj.shape[wi->best], t_max, &wi->oh.sh);
        closest_finish(s, best_id, &wi->oh, t_max, &si[i].hit);
        if (scene_trace_finish(s, &r[i], kind, course_ties, &si[i], NULL))
            found |= 1u << i;
    }
    /* The mesh hits, four of one mesh at a time (mesh_finish_lanes). */
    while (at_mesh) {
        int j = w[__builtin_ctz(at_mesh)].best;
        uint32_t id = ps->id[j];
        const mesh_hit *mh[4];
        double t4[4];
        surface_hit *h[4];
        int lane[4], n = 0;
        for (unsigned m = at_mesh; m && n < 4; m &= m - 1) {
            int i = __builtin_ctz(m);
            if (w[i].best != j)
                continue;
            mh[n] = &w[i].oh.mh, t4[n] = t_at[i], h[n] = &si[i].hit, lane[n++] = i;
            at_mesh &= ~(1u << i);
        }
        unsigned undone = mesh_finish_lanes(s, id, mh, t4, h, n);
        /* scene_trace_finish's answer where the object's own material serves
         * every hit and the face is seen: the material by reference, no
         * hidden face to pass */
        const material *own = ps->mesh_own_material >> j & 1 ? &s->materials[s->objects[id].material] : NULL;
        bool may_hide = ps->mesh_may_hide >> j & 1;
        for (int k = 0; k < n; k++) {
            int i = lane[k];
            if (undone >> k & 1)
                closest_finish(s, id, &w[i].oh, t4[k], &si[i].hit);
            if (own && (!may_hide || course_sees(s, &si[i].hit, r[i].dir, kind))) {
                si[i].mat = own;
                si[i].medium_inside = (int)id;
                si[i].medium_outside = -1;
                found |= 1u << i;
            } else if (scene_trace_finish(s, &r[i], kind, course_ties, &si[i], NULL)) {
                found |= 1u << i;
            }
        }
    }
    return found;
}
