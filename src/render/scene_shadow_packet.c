/* scene_shadow_packet.c - scene_shadow for packets of rays
 * (scene_trace_packet.h): the lanes (shadow_lanes.h) decide every opaque
 * lane shape and opaque mesh blocker at once; the rays left walk
 * scene_shadow's candidates with the lanes' hits (shadow_walk_hits) or
 * through the single-ray walk (shadow_walk), so each answer is
 * scene_shadow's, bit for bit. */
#include "scene_trace_packet.h"

#include <math.h>
#include <string.h>

#include "../accel/mesh_bvh_packet.h"
#include "../scene/scene_accel.h"
#include "scene_packet_private.h"
#include "scene_trace_private.h"
#include "shadow_lanes.h"

/* The 8x8 bit matrix in x (byte r, bit c) transposed (Hacker's Delight 7-3). */
static uint64_t transpose8(uint64_t x)
{
    uint64_t t;
    t = (x ^ (x >> 7)) & 0x00AA00AA00AA00AAull, x ^= t ^ (t << 7);
    t = (x ^ (x >> 14)) & 0x0000CCCC0000CCCCull, x ^= t ^ (t << 14);
    t = (x ^ (x >> 28)) & 0x00000000F0F0F0F0ull, x ^= t ^ (t << 28);
    return x;
}

/* box[j] bit i (ray i meets object j's box) as cand[i] bit j. */
static void candidates_of_rays(const uint8_t box[OBJECT_BVH_FLAT_MAX], size_t n, uint32_t cand[SCENE_PACKET_SIZE])
{
    _Static_assert(SCENE_PACKET_SIZE == 8 && OBJECT_BVH_FLAT_MAX <= 16, "two 8x8 bit blocks");
    uint64_t lo = 0, hi = 0;
    for (size_t j = 0; j < n; j++) {
        if (j < 8)
            lo |= (uint64_t)box[j] << (8 * j);
        else
            hi |= (uint64_t)box[j] << (8 * (j - 8));
    }
    lo = transpose8(lo);
    if (n <= 8) {
        for (int i = 0; i < SCENE_PACKET_SIZE; i++)
            cand[i] = (uint32_t)(lo >> (8 * i) & 0xff);
        return;
    }
    hi = transpose8(hi);
    for (int i = 0; i < SCENE_PACKET_SIZE; i++)
        cand[i] = (uint32_t)(lo >> (8 * i) & 0xff) | (uint32_t)(hi >> (8 * i) & 0xff) << 8;
}

void packet_shadow_make(const scene *s, packet_scene *ps)
{
    packet_shadow *sh = &ps->shadow;
    memset(sh, 0, sizeof *sh);
    for (size_t j = 0; j < ps->obj.n; j++) {
        const object *o = &s->objects[ps->id[j]];
        bool transmissive = material_is_transmissive(&s->materials[o->material]);
        if (ps->obj.shape[j] == PACKET_SHAPE_OTHER)
            sh->other |= 1u << j;
        else if (transmissive)
            sh->points |= 1u << j;
        if (o->light_surface)
            sh->light_surface |= 1u << j;
        else if (!transmissive)
            sh->opaque |= 1u << j;
        else if (ps->obj.shape[j] == PACKET_SHAPE_SPHERE &&
                 s->materials[o->material].transmission == TRANSMIT_SURFACE) {
            sh->crossed_spheres |= 1u << j;
            for (int n = 1; n <= 2; n++)
                sh->crossed_tint[j][n - 1] = shadow_crossings_tint(&s->materials[o->material], n);
        }
    }
}

/* Ray i of the lanes (a ray the caller gave only in lanes). */
static ray lane_ray(const packet_rays *pr, int i)
{
    return ray_make(v3(pr->o[0][i], pr->o[1][i], pr->o[2][i]), v3(pr->d[0][i], pr->d[1][i], pr->d[2][i]));
}

/* The rays among walking whose walk meets one crossed sphere alone
 * (ps->shadow.crossed_spheres, remain[j] the rays whose walk visits object
 * j): their answers from the crossings the lanes count
 * (shadow_sphere_crossings_*), shadow_walk_hits' bit for bit. Returns the
 * rays answered. */
static unsigned answer_crossed_spheres(const packet_scene *ps, const packet_rays *pr, const packet_lanes *pl,
                                      const uint8_t remain[OBJECT_BVH_FLAT_MAX], unsigned walking,
                                      rgb answer[SCENE_PACKET_SIZE])
{
    unsigned some = 0, several = 0; /* the rays visiting some object, more than one */
    for (size_t j = 0; j < ps->obj.n; j++)
        several |= some & remain[j], some |= remain[j];
    unsigned done = 0;
    for (uint32_t sm = ps->shadow.crossed_spheres; sm; sm &= sm - 1) {
        int j = __builtin_ctz(sm);
        unsigned rays = remain[j] & walking & ~several;
        if (!rays)
            continue;
        unsigned twice, once = packet_lanes_avx2_on(ps) ? shadow_sphere_crossings_avx2(&ps->obj, j, pl, pr, rays, &twice)
                                                        : shadow_sphere_crossings_sse2(&ps->obj, j, pl, pr, rays, &twice);
        const rgb *tint = ps->shadow.crossed_tint[j];
        for (unsigned b = once | twice; b; b &= b - 1) {
            int i = __builtin_ctz(b);
            answer[i] = tint[twice >> i & 1];
        }
        done |= once | twice;
    }
    return done;
}

/* Both entry points' body: start_inside as bools (inside_of) or, where
 * inside_of is NULL, as bits; blocked NULL: every answer written (the
 * bools' caller wants them all), else as scene_shadow_packet_lanes says. */
__attribute__((always_inline)) static inline unsigned shadow_packet(const packet_scene *ps, const scene *s, const ray r[SCENE_PACKET_SIZE],
                                     const struct packet_rays *given, const double t_max[SCENE_PACKET_SIZE],
                                     const int start_object[SCENE_PACKET_SIZE], const bool *inside_of,
                                     unsigned inside_bits, unsigned active, unsigned *blocked,
                                     rgb answer[SCENE_PACKET_SIZE])
{
    active &= (1u << SCENE_PACKET_SIZE) - 1;
    if (blocked)
        *blocked = 0;
#define RAY(i) (r ? r[i] : lane_ray(given, i))
#define INSIDE(i) (inside_of ? inside_of[i] : (inside_bits >> (i) & 1) != 0)
    if (!ps->flat) {
        for (unsigned m = active; m; m &= m - 1) {
            int i = __builtin_ctz(m);
            ray ri = RAY(i);
            answer[i] = scene_shadow(s, &ri, t_max[i], start_object[i], INSIDE(i), NULL);
        }
        return active;
    }
    if (!active)
        return 0;
    packet_rays own;
    const packet_rays *pr = given;
    if (!pr)
        packet_load_rays(&own, r, active, t_max), pr = &own;
    bool unbounded = s->accel->n_unbounded > 0;
    const uint32_t keep = (1u << ps->obj.n) - 1; /* (n <= OBJECT_BVH_FLAT_MAX) */
    /* Transmissive lane shapes: their lanes' hits feed the walk
     * (shadow_walk_hits), so the lanes give their points too. */
    const bool points = ps->shadow.points != 0;
    const uint32_t other = ps->shadow.other;
    packet_lanes pl;
    uint8_t below[OBJECT_BVH_FLAT_MAX];
    if (packet_lanes_avx2_on(ps))
        shadow_lanes_avx2(&ps->obj, pr, active, keep, keep & ps->shadow.points, &pl, below);
    else
        shadow_lanes_sse2(&ps->obj, pr, active, keep, keep & ps->shadow.points, &pl, below);
    /* Any opaque blocker makes the answer black, whatever else the ray
     * passes (scene_shadow stops at the first): lanes and opaque meshes
     * decide that first; the rest walk scene_shadow's candidates, less
     * those the lanes already saw missed: remain[j], the rays whose walk
     * still visits object j. */
    unsigned black = 0, walks = 0; /* walks: the rays with some remain[j] */
    uint8_t remain[OBJECT_BVH_FLAT_MAX];
    memset(remain, 0, sizeof remain);
    for (uint32_t km = keep; km; km &= km - 1) {
        int j = __builtin_ctz(km);
        unsigned on = pl.box[j] & active;
        if (!on)
            continue;
        bool opaque = ps->shadow.opaque >> j & 1;
        if (ps->obj.shape[j] != PACKET_SHAPE_OTHER) {
            if (ps->shadow.light_surface >> j & 1)
                continue; /* (it casts no shadow) */
            unsigned hit = below[j] & on;
            if (opaque)
                black |= hit;
            else
                remain[j] = (uint8_t)hit, walks |= hit;
            continue;
        }
        const object *o = &s->objects[ps->id[j]];
        if (o->kind == OBJ_MESH && opaque) {
            on &= ~black;
            if (!on)
                continue;
            mesh_ray8 mr;
            memset(&mr, 0, sizeof mr);
            for (unsigned m = on; m; m &= m - 1) {
                int i = __builtin_ctz(m);
                ray ri = RAY(i);
                packet_mesh_lane(&mr, i, o, &ri, t_max[i], NULL);
            }
            black |= mesh_bvh_occluded_packet(s->meshes[o->mesh]->bvh, &mr, on);
        } else {
            remain[j] = (uint8_t)on, walks |= on;
        }
    }
    /* the rays with nothing left to look at: black where blocked, else
     * scene_shadow's starting (1,1,1) */
    unsigned written = 0;
    if (blocked) {
        *blocked = black & active;
    } else {
        for (unsigned m = active; m; m &= m - 1) {
            int i = __builtin_ctz(m);
            answer[i] = rgb_gray(black >> i & 1 ? 0 : 1);
        }
        written = active;
    }
    if (!unbounded && !(walks & ~black))
        return written;
    unsigned todo = active & ~black;
    if (!unbounded && ps->shadow.crossed_spheres) {
        unsigned done = answer_crossed_spheres(ps, pr, &pl, remain, walks & todo, answer);
        written |= done, todo &= ~done;
        if (!(walks & todo))
            return written;
    }
    uint32_t left[SCENE_PACKET_SIZE], cand[SCENE_PACKET_SIZE];
    candidates_of_rays(remain, ps->obj.n, left);
    bool have_cand = false;
    for (unsigned m = todo; m; m &= m - 1) {
        int i = __builtin_ctz(m);
        if (!unbounded && !left[i])
            continue;
        written |= 1u << i;
        ray ri = RAY(i);
        if (points && !unbounded && !(left[i] & other)) {
            /* what the walk meets are lanes' hits (the rest it would miss) */
            uint32_t ids[OBJECT_BVH_FLAT_MAX];
            shape_hit hits[OBJECT_BVH_FLAT_MAX];
            size_t k = 0;
            for (uint32_t c = left[i]; c; c &= c - 1, k++) {
                int j = __builtin_ctz(c);
                ids[k] = ps->id[j];
                packet_lane_hit(&pl, j, i, ps->obj.shape[j], pl.t[j][i], &hits[k]);
            }
            answer[i] = shadow_walk_hits(s, &ri, t_max[i], start_object[i], INSIDE(i), ids, hits, k, NULL);
            continue;
        }
        /* object_bvh_flat_candidates' list: the lanes in order (objects
         * the cull dropped or whose box bits the lanes left clear are
         * misses, which the walk would skip) */
        if (!have_cand)
            candidates_of_rays(pl.box, ps->obj.n, cand), have_cand = true;
        uint32_t leaves[OBJECT_BVH_FLAT_MAX];
        uint32_t miss = 0;
        size_t k = 0;
        for (uint32_t c = cand[i]; c; c &= c - 1) {
            int j = __builtin_ctz(c);
            if (!(left[i] >> j & 1))
                miss |= 1u << k;
            leaves[k++] = ps->leaf[j];
        }
        answer[i] = shadow_walk(s, &ri, t_max[i], start_object[i], INSIDE(i), leaves, k, miss, NULL);
    }
#undef INSIDE
#undef RAY
    return written;
}

void scene_shadow_packet(const packet_scene *ps, const scene *s, const ray r[SCENE_PACKET_SIZE],
                         const double t_max[SCENE_PACKET_SIZE], const int start_object[SCENE_PACKET_SIZE],
                         const bool start_inside[SCENE_PACKET_SIZE], unsigned active, rgb answer[SCENE_PACKET_SIZE])
{
    shadow_packet(ps, s, r, NULL, t_max, start_object, start_inside, 0, active, NULL, answer);
}

unsigned scene_shadow_packet_lanes(const packet_scene *ps, const scene *s, const ray r[SCENE_PACKET_SIZE],
                                   const struct packet_rays *given, const double t_max[SCENE_PACKET_SIZE],
                                   const int start_object[SCENE_PACKET_SIZE], unsigned start_inside,
                                   unsigned active, unsigned *blocked, rgb answer[SCENE_PACKET_SIZE])
{
    return shadow_packet(ps, s, r, given, t_max, start_object, NULL, start_inside, active, blocked, answer);
}
