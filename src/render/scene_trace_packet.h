/* scene_trace_packet.h - scene_trace and scene_shadow for packets of up to
 * 8 coherent rays (the eye rays of 8 neighbouring pixels, the shadow rays
 * from their hits towards one light): every object's box and the sphere,
 * square, box and cylinder tests run with a ray in each SIMD lane (AVX2, or SSE2 where
 * the CPU has no AVX2), meshes through the triangle BVH's packet kernel
 * (accel/mesh_bvh_packet.h), the rest ray by ray. Each ray's answer is
 * scene_trace's / scene_shadow's, bit for bit: the lanes compute the same
 * numbers, and the winning hit is finished by the single-ray code. Serves
 * flat object hierarchies (object_bvh_is_flat); elsewhere, and for the
 * lanes a packet cannot decide, the single-ray queries run. */
#ifndef PRISM_SCENE_TRACE_PACKET_H
#define PRISM_SCENE_TRACE_PACKET_H

#include "../accel/object_bvh.h"
#include "../math/lane_const.h"
#include "scene_trace.h"

#define SCENE_PACKET_SIZE 8

/* What the lanes need of a scene's flat objects, made once per render. */
typedef struct {
    size_t n;                              /* objects in the flat hierarchy */
    lane_const box[OBJECT_BVH_FLAT_MAX][6];     /* world box: lo x, y, z, hi x, y, z */
    lane_const inv[OBJECT_BVH_FLAT_MAX][12];    /* world -> object, rows of 4 */
    lane_const fwd[OBJECT_BVH_FLAT_MAX][12];    /* object -> world, rows of 4 */
    lane_const fwd_abs[OBJECT_BVH_FLAT_MAX][12]; /* |fwd| (the error boxes) */
    int shape[OBJECT_BVH_FLAT_MAX];        /* packet_shape */
    lane_const square_ng[OBJECT_BVH_FLAT_MAX][3]; /* a square's world normal, every hit's (packet_square_normal) */
    bool boxes_ordered;      /* every box has lo <= hi on each axis (none NaN): the lanes' regular slab test */
    uint32_t inv_diag;       /* bit j: object j's inverse is a diagonal and a translation (packet_shape_lanes.h) */
    uint32_t fwd_diag;       /* bit j: so is its forward transform (the finish's rows, scene_packet_kernel.h) */
    uint32_t fwd_flat;       /* bit j: its forward transform's z column finite, no translation -0 (a square's
                                finish leaves z = 0 out) */
} packet_objects;

typedef enum {
    PACKET_SHAPE_OTHER,
    PACKET_SHAPE_SPHERE,
    PACKET_SHAPE_SQUARE,
    PACKET_SHAPE_BOX,
    PACKET_SHAPE_CYLINDER,       /* open */
    PACKET_SHAPE_CAPPED_CYLINDER /* with its end discs */
} packet_shape;

/* What the shadow packets need of the flat objects (scene_shadow_packet). */
typedef struct {
    uint32_t points;                      /* lane shapes that let light through: their hits feed the walk */
    uint32_t other;                       /* objects without lane shapes */
    uint32_t opaque;                      /* objects that block: not transmissive, not a light's surface */
    uint32_t light_surface;               /* objects that cast no shadow (a light's own surface) */
    uint32_t crossed_spheres;             /* spheres whose kt is a surface crossing's: crossings counted in lanes */
    rgb crossed_tint[OBJECT_BVH_FLAT_MAX][2]; /* a crossed sphere's answers for one and two crossings */
} packet_shadow;

typedef struct {
    bool flat;                         /* packets serve this scene */
    bool avx2;                         /* the lanes run on AVX2 */
    bool avx512;                       /* the closest hits' lanes run on AVX-512 (packet_scene_make) */
    bool single;                       /* one object, one leaf (object_bvh_flat_single) */
    bool closest_lanes;                /* closest hits read the lanes (else only shadows do) */
    bool analytic;                     /* only spheres, squares, boxes, cylinders, no unbounded objects: closest
                                          hits are found and finished in the lanes */
    bool lane_lists;                   /* with meshes, above two objects: each ray's object list from the lanes'
                                          box tests (walk_start) */
    uint32_t mesh_lanes;               /* bit j: lane j's hits are finished in lanes (mesh_finish_lanes_serve) */
    uint32_t mesh_own_material;        /* bit j: lane j is a mesh whose hits all shade with its own material
                                          (surface_material_ref resolves nothing: no vertex materials, no maps) */
    uint32_t mesh_may_hide;            /* bit j: lane j is a mesh of a course material (finish_trace's
                                          course_sees check applies) */
    uint32_t own_leaf;                 /* bit j: lane j is a leaf of its own (object_bvh_flat_own_leaves) */
    bool some_kd_black;                /* a material has no kd (nor its map) but a ks (whitted_shadows_ahead) */
    packet_objects obj;
    uint32_t leaf[OBJECT_BVH_FLAT_MAX];   /* lane -> BVH leaf */
    uint32_t id[OBJECT_BVH_FLAT_MAX];     /* lane -> object id */
    int lane_of_leaf[OBJECT_BVH_FLAT_MAX];
    /* each object lane's material as the packets hand it over by reference */
    int mat_form[OBJECT_BVH_FLAT_MAX];                   /* packet_material_form */
    const texture *checker[OBJECT_BVH_FLAT_MAX];         /* PACKET_MATERIAL_CHECKER: its parity */
    material checker_mat[OBJECT_BVH_FLAT_MAX][2];        /* ... and the material on even, odd squares */
    packet_shadow shadow;                                /* packet_shadow_make */
} packet_scene;

typedef enum {
    PACKET_MATERIAL_OWN,     /* the scene's material, nothing resolved at the hit */
    PACKET_MATERIAL_CHECKER, /* checkers of one size: one of two resolved forms */
    PACKET_MATERIAL_RESOLVE  /* resolved per hit (surface_material_ref) */
} packet_material_form;

/* Whether prism_render traces eye rays in packets where it would (eye) and
 * the eye hits' first shadow rays ahead as packets (shadows). Process-wide;
 * for tests and measurements. Defaults: both 1. Implemented in render.c. */
void render_packets(int eye, int shadows);

/* A square's world normal as packet_finish_* computes it for each hit
 * (closest_finish's v3_normalize(xf_normal) of (0, 0, 1), its operations
 * in its order): the same for every hit, so made once. */
void packet_square_normal(const transform *xf, double ng[3]);

/* Object lane j's transform in obj: inv, fwd, fwd_abs and its bits of
 * inv_diag, fwd_diag and fwd_flat. */
void packet_object_place(packet_objects *obj, size_t j, const transform *xf);

/* The packet view of a prepared scene (flat false: packets do not serve it). */
void packet_scene_make(const scene *s, packet_scene *ps);

/* Which lanes' code the packets run (for tests): 1 = SSE2 even where the
 * CPU has AVX2. Process-wide. */
void packet_force_sse2(int on);
/* 1 = the closest hits' lanes on AVX2 even where the CPU has AVX-512
 * (tests; PRISM_PACKET_AVX512=0 in the environment does the same for the
 * scenes prepared after it is read, for measurements). Process-wide. */
void packet_force_avx2(int on);
/* Whether the lanes' AVX2 compilation runs (the CPU has it and no test
 * forces SSE2): the one choice for every caller of the lane kernels. */
bool packet_kernels_use_avx2(void);
/* Whether the CPU runs the AVX-512 (F, DQ) kernels and the environment does
 * not say PRISM_PACKET_AVX512=0: the one test for every AVX-512 choice. */
bool packet_cpu_runs_avx512(void);

/* scene_trace(s, &r[i], kind, course_ties, &si[i], NULL) for each ray i in
 * active (bit i); returns the mask of those that found a surface. */
unsigned scene_trace_packet(const packet_scene *ps, const scene *s, const ray r[SCENE_PACKET_SIZE], unsigned active,
                            ray_kind kind, bool course_ties, surface_interaction si[SCENE_PACKET_SIZE]);

/* scene_trace_packet with the rays also given in lanes (scene_packet_lanes.h:
 * pr holds r's coordinates in the lanes of active, tmax infinite, any finite
 * ray in the other lanes; NULL: made from r): the kernels read pr instead of
 * a transposition of r. */
struct packet_rays;
/* Makes pr, whose lanes 0 .. n-1 hold rays (origins, directions), what
 * scene_trace_packet_lanes reads: lanes n.. repeat lane 0, every tmax
 * infinite. */
void packet_rays_complete(struct packet_rays *pr, int n);
unsigned scene_trace_packet_lanes(const packet_scene *ps, const scene *s, const ray r[SCENE_PACKET_SIZE],
                                  const struct packet_rays *pr, unsigned active, ray_kind kind, bool course_ties,
                                  surface_interaction si[SCENE_PACKET_SIZE]);
/* Bit i (of m): ray i of pr has a finite 1/d and origin in every component
 * (object_bvh_flat_closest's condition for its one-object short cut). */
unsigned packet_rays_finite(const packet_scene *ps, const struct packet_rays *pr, unsigned m);

/* scene_trace_packet_lanes that also hands out the hits as arrays where the
 * packet finishes them in lanes (ps->analytic): lane i of *hits holds
 * si[i].hit's p, p_err and ng for every ray i found (ns is ng), and *arrays
 * says whether it was written (else hits is untouched). */
struct packet_finish;
unsigned scene_trace_packet_hits(const packet_scene *ps, const scene *s, const ray r[SCENE_PACKET_SIZE],
                                 const struct packet_rays *pr, unsigned active, ray_kind kind, bool course_ties,
                                 surface_interaction si[SCENE_PACKET_SIZE], struct packet_finish *hits, bool *arrays);

/* The eye rays' shared terms of ps's objects for rays from eye
 * (scene_packet_lanes.h), and scene_trace_packet_hits for rays that all
 * start there (pr's every lane): the same answers. */
struct packet_eye;
void packet_eye_make(const packet_scene *ps, vec3 eye, struct packet_eye *pe);
/* pe's misses for eye rays of the camera look, u, v through a width x
 * height image (packet_eye_misses, scene_packet_lanes.h): per object and
 * edge of a block of pixels, the edge's places where no ray of the block
 * meets the object's box. (packet_eye_make: none.) */
void packet_eye_aim(const packet_scene *ps, struct packet_eye *pe, vec3 look, vec3 u, vec3 v, int width, int height);
/* misses: packet_eye_misses' answer for a block that holds every ray of
 * the packet (0: none claimed). */
unsigned scene_trace_packet_eye(const packet_scene *ps, const struct packet_eye *pe, unsigned misses, const scene *s,
                                const ray r[SCENE_PACKET_SIZE], const struct packet_rays *pr, unsigned active,
                                bool course_ties, surface_interaction si[SCENE_PACKET_SIZE],
                                struct packet_finish *hits, bool *arrays);

/* ps->shadow for the flat objects of ps (packet_scene_make). */
void packet_shadow_make(const scene *s, packet_scene *ps);

/* scene_shadow(s, &r[i], t_max[i], start_object[i], start_inside[i], NULL)
 * into answer[i] for each ray i in active. */
void scene_shadow_packet(const packet_scene *ps, const scene *s, const ray r[SCENE_PACKET_SIZE],
                         const double t_max[SCENE_PACKET_SIZE], const int start_object[SCENE_PACKET_SIZE],
                         const bool start_inside[SCENE_PACKET_SIZE], unsigned active, rgb answer[SCENE_PACKET_SIZE]);
/* scene_shadow_packet with the rays also given in lanes (pr: r's
 * coordinates and t_max in the lanes of active, any finite ray in the
 * others; NULL: made from r and t_max; r may be NULL where pr is given),
 * start_inside as bits. Returns the rays of active whose answer it wrote
 * into answer[]; every other ray of active answers black where *blocked
 * has its bit, else (1,1,1) (nothing in the way). */
unsigned scene_shadow_packet_lanes(const packet_scene *ps, const scene *s, const ray r[SCENE_PACKET_SIZE],
                                   const struct packet_rays *pr, const double t_max[SCENE_PACKET_SIZE],
                                   const int start_object[SCENE_PACKET_SIZE], unsigned start_inside,
                                   unsigned active, unsigned *blocked, rgb answer[SCENE_PACKET_SIZE]);

#endif
