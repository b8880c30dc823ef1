/* scene_packet_lanes.h - the SIMD part of the packet queries (private to
 * src/render): for 8 rays, every flat object's box test and, for spheres,
 * squares, boxes and cylinders, the shape's t, in lanes. One body (scene_packet_kernel.h)
 * compiled for AVX-512, AVX2 and SSE2 (scene_packet_avx512.c, _avx2.c, _sse2.c). */
#ifndef PRISM_SCENE_PACKET_LANES_H
#define PRISM_SCENE_PACKET_LANES_H

#include <stdint.h>
#ifdef __SSE2__
#include <emmintrin.h>
#endif

#include "scene_trace_packet.h"

typedef struct packet_rays {
    _Alignas(32) double o[3][SCENE_PACKET_SIZE];
    _Alignas(32) double d[3][SCENE_PACKET_SIZE];
    _Alignas(32) double tmax[SCENE_PACKET_SIZE];
} packet_rays;

/* The rays in pr's lanes 0 .. n-1 as records r[0 .. n-1] (moves only: the
 * same bits); r has room for SCENE_PACKET_SIZE rays (an odd n writes r[n]
 * too, from lane n). Inline: a wave's few rays cost less than the call. */
static inline void packet_rays_records(const packet_rays *pr, int n, ray r[SCENE_PACKET_SIZE])
{
    for (int i = 0; i < n; i += 2) {
#ifdef __SSE2__
        /* two lanes' six coordinates, pair by pair, as two rays */
        __m128d ox = _mm_load_pd(pr->o[0] + i), oy = _mm_load_pd(pr->o[1] + i), oz = _mm_load_pd(pr->o[2] + i);
        __m128d dx = _mm_load_pd(pr->d[0] + i), dy = _mm_load_pd(pr->d[1] + i), dz = _mm_load_pd(pr->d[2] + i);
        double *a = &r[i].org.x, *b = &r[i + 1].org.x;
        _mm_storeu_pd(a, _mm_unpacklo_pd(ox, oy)), _mm_storeu_pd(a + 2, _mm_unpacklo_pd(oz, dx));
        _mm_storeu_pd(a + 4, _mm_unpacklo_pd(dy, dz));
        _mm_storeu_pd(b, _mm_unpackhi_pd(ox, oy)), _mm_storeu_pd(b + 2, _mm_unpackhi_pd(oz, dx));
        _mm_storeu_pd(b + 4, _mm_unpackhi_pd(dy, dz));
#else
        for (int k = i; k < i + 2; k++)
            r[k] = ray_make(v3(pr->o[0][k], pr->o[1][k], pr->o[2][k]), v3(pr->d[0][k], pr->d[1][k], pr->d[2][k]));
#endif
    }
}

#define PACKET_HIT_ROWS 7 /* a box's or cylinder's: x, y, z, their errors, the face or part */

typedef struct {
    _Alignas(32) double entry[OBJECT_BVH_FLAT_MAX][SCENE_PACKET_SIZE]; /* where each ray enters the box */
    _Alignas(32) double t[OBJECT_BVH_FLAT_MAX][SCENE_PACKET_SIZE];     /* spheres, squares: the hit's t, or inf */
    /* and the hit: a sphere's point (x, y, z), a square's x, y and their
     * error bounds (shape_lanes.h), a box's or cylinder's point, its error
     * bound and the face or part (box_lanes.h, cylinder_lanes.h) */
    _Alignas(32) double p[PACKET_HIT_ROWS][OBJECT_BVH_FLAT_MAX][SCENE_PACKET_SIZE];
    _Alignas(32) double meets[OBJECT_BVH_FLAT_MAX][SCENE_PACKET_SIZE]; /* all ones: ray i meets the box */
    uint8_t box[OBJECT_BVH_FLAT_MAX];                                 /* bit i: ray i meets the box */
} packet_lanes;

/* active: the rays wanted; the others' results are not looked at. points:
 * the hits' points too (p), else t alone (shadow rays). */
void packet_lanes_avx2(const packet_objects *obj, const packet_rays *r, unsigned active, bool points,
                       packet_lanes *out);
void packet_lanes_sse2(const packet_objects *obj, const packet_rays *r, unsigned active, bool points,
                       packet_lanes *out);
void packet_lanes_avx512(const packet_objects *obj, const packet_rays *r, unsigned active, bool points,
                         packet_lanes *out);

/* closest_hit's walk over a flat scene of spheres and squares (at most
 * PACKET_WALK_MAX objects) from the lanes, a ray a lane: the candidates
 * (boxes met) visited near first (stable in object order) while they start
 * before the closest hit so far; win[i] the winner's object lane (-1: none)
 * and t[i] its t, for the rays in active. The same winner and t as that
 * walk: object b is visited exactly when its entry is at most every t of
 * the candidates before it, and the winner is the first visited one of
 * least t. Returns the rays of active that hit (win[i] >= 0); wins[j] gets
 * bit i where ray i of active has win[i] == j. The renderer reaches the
 * walk through packet_hits_* (lanes, walk and finish in one call); this
 * entry is the walk alone, for test_scene_trace_packet's lanes drawn to
 * tie everywhere, which no ray set makes. */
#define PACKET_WALK_MAX 4
unsigned packet_closest_avx2(const packet_objects *obj, const packet_lanes *pl, unsigned active,
                             double win[SCENE_PACKET_SIZE], double t[SCENE_PACKET_SIZE],
                             uint8_t wins[PACKET_WALK_MAX]);
unsigned packet_closest_sse2(const packet_objects *obj, const packet_lanes *pl, unsigned active,
                             double win[SCENE_PACKET_SIZE], double t[SCENE_PACKET_SIZE],
                             uint8_t wins[PACKET_WALK_MAX]);
unsigned packet_closest_avx512(const packet_objects *obj, const packet_lanes *pl, unsigned active,
                               double win[SCENE_PACKET_SIZE], double t[SCENE_PACKET_SIZE],
                               uint8_t wins[PACKET_WALK_MAX]);

/* The closest hits finished in world space, a ray a lane: what
 * closest_finish (scene_trace.c) computes from the winning lane shape's
 * object-space hit, with the same operations in the same order. */
typedef struct packet_finish {
    _Alignas(32) double p[3][SCENE_PACKET_SIZE];     /* xf_point */
    _Alignas(32) double p_err[3][SCENE_PACKET_SIZE]; /* affine_point_error */
    _Alignas(32) double ng[3][SCENE_PACKET_SIZE];    /* v3_normalize(xf_normal) */
} packet_finish;

/* wins[j]: bit i set where ray i takes object lane j's hit (all
 * OBJECT_BVH_FLAT_MAX bytes set; those past obj->n are ignored); win[i]: that
 * j, as a double, for every ray in some wins[j] (other lanes' results,
 * whatever their win, are not looked at). Every winner is a lane shape (not
 * PACKET_SHAPE_OTHER). */
void packet_finish_avx2(const packet_objects *obj, const packet_lanes *pl, const double win[SCENE_PACKET_SIZE],
                        const uint8_t wins[OBJECT_BVH_FLAT_MAX], packet_finish *out);
void packet_finish_sse2(const packet_objects *obj, const packet_lanes *pl, const double win[SCENE_PACKET_SIZE],
                        const uint8_t wins[OBJECT_BVH_FLAT_MAX], packet_finish *out);
void packet_finish_avx512(const packet_objects *obj, const packet_lanes *pl, const double win[SCENE_PACKET_SIZE],
                          const uint8_t wins[OBJECT_BVH_FLAT_MAX], packet_finish *out);

/* packet_lanes (with points), packet_closest and, where some ray hits,
 * packet_finish, for a scene of at most PACKET_WALK_MAX objects: the same
 * results (pl, win, t, wins and out); returns the hit mask. wins: all
 * OBJECT_BVH_FLAT_MAX bytes zero before the call. */
unsigned packet_hits_avx2(const packet_objects *obj, const packet_rays *r, unsigned active, packet_lanes *pl,
                          double win[SCENE_PACKET_SIZE], double t[SCENE_PACKET_SIZE],
                          uint8_t wins[OBJECT_BVH_FLAT_MAX], packet_finish *out);
unsigned packet_hits_sse2(const packet_objects *obj, const packet_rays *r, unsigned active, packet_lanes *pl,
                          double win[SCENE_PACKET_SIZE], double t[SCENE_PACKET_SIZE],
                          uint8_t wins[OBJECT_BVH_FLAT_MAX], packet_finish *out);
unsigned packet_hits_avx512(const packet_objects *obj, const packet_rays *r, unsigned active, packet_lanes *pl,
                            double win[SCENE_PACKET_SIZE], double t[SCENE_PACKET_SIZE],
                            uint8_t wins[OBJECT_BVH_FLAT_MAX], packet_finish *out);

/* A list of object lanes: j[0 .. n-1] ascending, and each as a double
 * (the walk's winner values). */
typedef struct {
    size_t n;
    uint32_t j[PACKET_WALK_MAX];
    double jd[PACKET_WALK_MAX];
} packet_walk_list;

/* What every eye ray of a render shares, made once (packet_eye_make,
 * scene_trace_packet.h) with the lanes' operations: the eye's differences
 * from each object's box planes (slab_regular_lanes' o - plane) and the eye
 * in each object's space (to_object_lanes' origin rows). */
typedef struct packet_eye {
    lane_const o_lo[OBJECT_BVH_FLAT_MAX][3], o_hi[OBJECT_BVH_FLAT_MAX][3]; /* eye - lo, eye - hi per axis */
    lane_const o[OBJECT_BVH_FLAT_MAX][3];                                 /* the eye in object space */
    double eye[3];
    /* packet_eye_aim: object j's box is missed by every ray of a block of
     * pixels (image x in [x0, x1], y in [y0, y1]) whose edge k (x0, x1, y0,
     * y1) lies strictly inside (cull[j][k][0], cull[j][k][1]); objects
     * n_aimed and on: never */
    double cull[OBJECT_BVH_FLAT_MAX][4][2];
    size_t n_aimed;
    /* walk[m]: the objects not in m (a packet_eye_misses answer), in object
     * order, which packet_hits_eye_* walk (for at most PACKET_WALK_MAX
     * objects; packet_eye_make) */
    packet_walk_list walk[1u << PACKET_WALK_MAX];
} packet_eye;

/* The objects (bit j) whose box no eye ray meets whose direction is look +
 * u x + v y (before its normalization, up to its rounding) for some x in
 * xr, y in yr: pe's camera (packet_eye_aim) through a block of pixels, the
 * block's x and y widened by a fraction of a pixel. */
static inline unsigned packet_eye_misses(const packet_eye *pe, const double xr[2], const double yr[2])
{
    const double e[4] = {xr[0], xr[1], yr[0], yr[1]};
    unsigned misses = 0;
    for (size_t j = 0; j < pe->n_aimed; j++) {
        bool out = false;
        for (int k = 0; k < 4; k++)
            out |= pe->cull[j][k][0] < e[k] && e[k] < pe->cull[j][k][1];
        misses |= (unsigned)out << j;
    }
    return misses;
}

/* packet_hits_* for rays that all start at eye->eye (every lane's origin,
 * active or not): the same results, the origin's terms read from eye; but
 * for the objects of misses (bit j: no ray of the packet meets object j's
 * box, packet_eye_misses), whose box bits are clear and entry, t and meets
 * not written: the lanes and the walk take the others alone (eye->walk). */
unsigned packet_hits_eye_avx512(const packet_objects *obj, const packet_eye *eye, unsigned misses,
                                const packet_rays *r, unsigned active, packet_lanes *pl, double win[SCENE_PACKET_SIZE],
                                double t[SCENE_PACKET_SIZE], uint8_t wins[OBJECT_BVH_FLAT_MAX], packet_finish *out);
unsigned packet_hits_eye_avx2(const packet_objects *obj, const packet_eye *eye, unsigned misses,
                              const packet_rays *r, unsigned active, packet_lanes *pl, double win[SCENE_PACKET_SIZE],
                              double t[SCENE_PACKET_SIZE], uint8_t wins[OBJECT_BVH_FLAT_MAX], packet_finish *out);
unsigned packet_hits_eye_sse2(const packet_objects *obj, const packet_eye *eye, unsigned misses,
                              const packet_rays *r, unsigned active, packet_lanes *pl, double win[SCENE_PACKET_SIZE],
                              double t[SCENE_PACKET_SIZE], uint8_t wins[OBJECT_BVH_FLAT_MAX], packet_finish *out);

/* A row of eye rays' directions in lanes (pixel_sample_setup_row,
 * pixel_sample.c): the sample's place in its pixel, the image coordinates
 * and camera_ray's direction, normalized, with the same operations in the
 * same order as pixel_sample_setup and camera_ray. */
typedef enum { CAMERA_JITTER, CAMERA_CENTRE, CAMERA_CORNER } packet_camera_mode;

typedef struct {
    double look[3], u[3], v[3]; /* the camera's */
    double sx, sy, n;           /* the sample's stratum and the strata per axis */
    double W, H;                /* the image's size */
    _Alignas(32) double row[SCENE_PACKET_SIZE];     /* each lane's H - 1 - py (y counts from the bottom) */
    packet_camera_mode mode;    /* jittered in the stratum, the pixel's centre, its corner (--compat) */
    _Alignas(32) double px[SCENE_PACKET_SIZE];      /* each lane's pixel column */
    _Alignas(32) double jitter[2][SCENE_PACKET_SIZE]; /* CAMERA_JITTER: the sample's x, y in [0, 1) */
} packet_camera_in;

void packet_camera_avx2(const packet_camera_in *in, double dir[3][SCENE_PACKET_SIZE]);
void packet_camera_avx512(const packet_camera_in *in, double dir[3][SCENE_PACKET_SIZE]);
void packet_camera_sse2(const packet_camera_in *in, double dir[3][SCENE_PACKET_SIZE]);

#endif
